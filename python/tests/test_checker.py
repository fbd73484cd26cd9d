"""Gymnasium's own checker, with its warnings as errors, and make / make_vec."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tabletop

PAPER, LARGER = tabletop._core.shipped_scenes()


@pytest.mark.parametrize("size", PAPER + LARGER)
@pytest.mark.parametrize("observation", ["discrete", "features"])
def test_check_env_passes_on_every_shipped_grid_scene(size, observation):
    env = gym.make(f"tabletop/Grid-{size}-v0", observation=observation).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)


def test_check_env_passes_on_the_physics_env():
    env = gym.make("tabletop/Physics-3x1-v0").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_every_shipped_scene_is_registered_with_its_step_limit():
    for size in PAPER + LARGER:
        for kind in ("Grid", "Physics"):
            spec = gym.spec(f"tabletop/{kind}-{size}-v0")
            assert spec.max_episode_steps == 100
    assert len(tabletop.ids()) == 2 * len(PAPER + LARGER)


def test_spaces_follow_the_paper():
    one_row = gym.make("tabletop/Grid-3x1-v0")
    two_rows = gym.make("tabletop/Grid-2x2-v0")
    assert one_row.action_space == gym.spaces.Discrete(5)
    assert two_rows.action_space == gym.spaces.Discrete(7)
    # Table III: 3x1 has 3·2^3·... codes; 7x1's 196,608 need features for one-hot agents.
    assert gym.make("tabletop/Grid-7x1-v0").observation_space == gym.spaces.Discrete(196_608)
    features = gym.make("tabletop/Grid-7x1-v0", observation="features")
    assert features.observation_space == gym.spaces.MultiBinary(4 * 7 + 3)
    assert tabletop.ACTION_NAMES[:5] == ["pick_up", "put_down", "clean", "go_left", "go_right"]


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_runs_sync_and_async(mode):
    envs = gym.make_vec("tabletop/Grid-3x1-v0", num_envs=3, vectorization_mode=mode)
    obs, info = envs.reset(seed=1)
    assert obs.shape == (3,)
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, reward, terminated, truncated, info = envs.step(rng.integers(0, 5, size=3))
        assert reward.dtype == np.float64
    envs.close()


def test_make_vec_builds_the_rust_vector_env():
    envs = gym.make_vec("tabletop/Grid-2x2-v0", num_envs=8, vectorization_mode="vector_entry_point")
    assert isinstance(envs, tabletop.GridVectorEnv)
    obs, info = envs.reset(seed=3)
    assert obs.shape == (8,) and info["action_mask"].shape == (8, 7)
    envs.close()


def test_a_random_masked_agent_never_fails_under_the_rules_masks():
    env = gym.make("tabletop/Grid-3x2-v0")
    rng = np.random.default_rng(0)
    for episode in range(20):
        obs, info = env.reset(seed=episode)
        while True:
            action = rng.choice(np.flatnonzero(info["action_mask"]))
            obs, reward, terminated, truncated, info = env.step(action)
            assert info["status"] != "failed"
            if terminated or truncated:
                break
