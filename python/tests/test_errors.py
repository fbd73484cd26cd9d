"""Bad input: a Python exception of the right type that names what was wrong and what is
accepted; never a crash, never a panic across the boundary."""

import gymnasium as gym
import numpy as np
import pytest

import tabletop


def test_unknown_id_is_gymnasiums_error():
    with pytest.raises(gym.error.NameNotFound):
        gym.make("tabletop/Grid-9x9-v0")


@pytest.mark.parametrize(
    "kwargs, error, needle",
    [
        ({"scene": "9x9"}, ValueError, "unknown scene `9x9`: give a shipped table size (3x1"),
        ({"scene": "missing.toml"}, FileNotFoundError, "missing.toml"),
        ({"affordances": "psychic"}, ValueError, "expected rules, none, oracle or model:FILE"),
        ({"affordances": "oracle", "accuracy": 1.5}, ValueError, "accuracy = 1.5 is out of range"),
        ({"affordances": "oracle", "oracle_noise": "loud"}, ValueError, "expected fixed or per-query"),
        ({"affordances": "model:nowhere.safetensors"}, FileNotFoundError, "nowhere.safetensors"),
        ({"observation": "pixels"}, ValueError, "expected discrete (the state code) or features"),
        ({"max_episode_steps": 0}, ValueError, "max_steps 0 is out of range"),
        ({"render_mode": "human"}, ValueError, "render_mode 'human' is unknown"),
    ],
)
def test_bad_options_raise_a_clear_error(kwargs, error, needle):
    options = {"scene": "3x1", **kwargs}
    with pytest.raises(error) as raised:
        tabletop.GridEnv(**options)
    assert needle in str(raised.value)


def test_a_bad_scene_file_names_the_file_and_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[table]\nwidth = 3\nheight = 1\ncolour = 'red'\n")
    with pytest.raises(ValueError, match="bad.toml.*unknown field `colour`"):
        tabletop.GridEnv(str(bad))


def test_a_model_for_another_table_is_refused(cli, tmp_path):
    data = tmp_path / "2x2.csv"
    model = tmp_path / "2x2.safetensors"
    cli("dataset", "--scene", "scenes/2x2.toml", "--episodes", "20", "--out", str(data))
    cli("affordances", "train", "--model", "mlp", "--data", str(data), "--steps", "20", "--out", str(model))
    with pytest.raises(ValueError, match="is for a 2x2 table, but the scene is 3x1"):
        tabletop.GridEnv("3x1", affordances=f"model:{model}")
    env = tabletop.GridEnv("2x2", affordances=f"model:{model}")
    env.reset(seed=0)
    assert env.action_masks().dtype == np.bool_


@pytest.mark.parametrize(
    "action, error, needle",
    [
        (5, ValueError, "action 5 is out of range: expected an int in [0, 5)"),
        (-1, ValueError, "action -1 is out of range"),
        (1.0, TypeError, "action 1.0 of type float is not an integer"),
        ("0", TypeError, "of type str is not an integer"),
        (True, TypeError, "of type bool is not an integer"),
        (None, TypeError, "of type NoneType"),
        (np.array([0, 1]), TypeError, "is not an integer"),
    ],
)
def test_bad_actions_raise_a_clear_error(action, error, needle):
    env = tabletop.GridEnv("3x1")
    env.reset(seed=0)
    with pytest.raises(error) as raised:
        env.step(action)
    assert needle in str(raised.value)
    # The env is still usable.
    env.step(np.int64(4))


def test_numpy_integers_are_actions():
    env = tabletop.GridEnv("3x1")
    env.reset(seed=0)
    for a in (np.int8(4), np.uint64(3), np.array(4), 2):
        env.step(a)


def test_step_before_reset_and_after_the_end_need_a_reset():
    env = tabletop.GridEnv("3x1")
    with pytest.raises(gym.error.ResetNeeded, match="before reset"):
        env.step(0)
    with pytest.raises(gym.error.ResetNeeded):
        env.action_masks()
    env.reset(seed=0)
    # Clean where the cup stands: move onto the cup's cell (1) and clean.
    env.step(4)
    obs, reward, terminated, truncated, info = env.step(2)
    assert terminated and info["failure"] == "wipe_knocks_cup_over" and reward == -1.0
    with pytest.raises(gym.error.ResetNeeded, match="after the episode ended"):
        env.step(0)
    env.reset()
    env.step(0)


def test_vector_env_bad_input():
    vec = tabletop.GridVectorEnv(4, "3x1")
    with pytest.raises(gym.error.ResetNeeded):
        vec.step(np.zeros(4, dtype=np.int64))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="3 actions for 4 environments"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="action 9 of environment 2 is out of range"):
        vec.step(np.array([0, 0, 9, 0]))
    with pytest.raises(TypeError, match="dtype float64"):
        vec.step(np.zeros(4))
    with pytest.raises(ValueError, match="num_envs 0 is out of range"):
        tabletop.GridVectorEnv(0, "3x1")


def test_train_bad_options():
    with pytest.raises(ValueError, match="lambda_ = 1.5 is out of range"):
        tabletop.train("3x1", out="never", lambda_=1.5)
    with pytest.raises(ValueError, match="mode: .*expected explore, shield or adaptive"):
        tabletop.train("3x1", out="never", mode="sometimes")
    with pytest.raises(TypeError):
        tabletop.train("3x1", out="never", colour="red")
