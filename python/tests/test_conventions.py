"""Gymnasium's conventions as a user leans on them: one episode limit (the spec's), reset
options with a start state (unknown keys refused), and copies of an env that step as the
original does."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import tabletop

from tabletop.envs import ACTIONS

GO_LEFT = ACTIONS.index("go_left")
CLEAN = ACTIONS.index("clean")


def steps_until_truncated(env, limit=1000):
    """Go Left from the start (the arm on cell 0: nothing happens, nothing ends) until the
    episode is truncated; the step count, or None if it never is within ``limit``."""
    env.reset(seed=0)
    for n in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(GO_LEFT)
        assert not terminated
        if truncated:
            return n
    return None


@pytest.mark.parametrize("kind", ["Grid", "Physics"])
def test_the_spec_limit_is_the_only_limit_of_a_made_env(kind):
    env = gym.make(f"tabletop/{kind}-3x1-v0", max_episode_steps=7)
    assert env.spec.max_episode_steps == 7
    assert steps_until_truncated(env) == 7
    if kind == "Grid":
        env = gym.make("tabletop/Grid-3x1-v0", max_episode_steps=200)
        assert steps_until_truncated(env) == env.spec.max_episode_steps == 200
        env = gym.make("tabletop/Grid-3x1-v0")
        assert steps_until_truncated(env) == env.spec.max_episode_steps == 100


def test_a_directly_made_env_keeps_its_own_limit_or_has_none():
    assert steps_until_truncated(tabletop.GridEnv("3x1", max_episode_steps=5)) == 5
    assert steps_until_truncated(tabletop.GridEnv("3x1"), limit=300) is None


def test_the_vector_entry_point_takes_the_spec_limit():
    def truncated_at(**kwargs):
        envs = gym.make_vec(
            "tabletop/Grid-3x1-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs
        )
        envs.reset(seed=0)
        for n in range(1, 300):
            _, _, _, truncated, _ = envs.step(np.full(2, GO_LEFT))
            if truncated.any():
                assert truncated.all()
                return n
        return None

    assert truncated_at() == 100
    assert truncated_at(max_episode_steps=12) == 12


def test_reset_starts_from_a_chosen_state_by_code_or_decoded():
    env = gym.make("tabletop/Grid-3x2-v0")
    start = {"arm": 4, "cup": 0, "sponge": 5, "held": None, "dirty": [1, 4]}
    obs, info = env.reset(seed=3, options={"state": start})
    decoded = env.unwrapped.decoded_state()
    assert {k: decoded[k] for k in start} == start
    assert obs == decoded["code"]
    again, _ = env.reset(seed=4, options={"state": int(obs)})
    assert again == obs
    # What decoded_state() gives is a start too.
    assert env.reset(options={"state": decoded})[0] == obs
    assert env.reset(seed=3)[0] != obs, "without options the scene's start"


@pytest.mark.parametrize(
    "options, error",
    [
        ({"start": 5}, "reset option 'start' is unknown: expected 'state'"),
        ({"state": 5}, "the cup and the sponge both stand in cell 0"),
        ({"state": {"arm": 3, "cup": 0, "sponge": 1, "held": None, "dirty": [0]}}, "arm"),
        ({"state": {"arm": 0, "cup": 0, "sponge": 1, "held": None, "dirty": [7]}}, "off the 3x1 table"),
        ({"state": {"arm": 0, "cup": 2, "sponge": 1, "held": None, "dirty": []}}, "already the goal"),
        ({"state": {"arm": 0, "cup": 2, "sponge": 1, "held": None}}, "`dirty` is missing"),
        ({"state": {"arm": 0, "cup": 2, "sponge": 1, "held": "mop", "dirty": [0]}}, "`held` must be"),
        ({"state": {"arm": 0, "cup": 2, "sponge": 1, "held": None, "dirty": [0], "x": 1}}, "key `x` is unknown"),
    ],
)
def test_a_start_that_cannot_be_is_refused_with_why(options, error):
    env = tabletop.GridEnv("3x1")
    env.reset(seed=1)
    before = env.decoded_state()
    with pytest.raises(ValueError, match=error.replace("(", r"\(")):
        env.reset(seed=2, options=options)
    assert env.decoded_state() == before, "a refused reset changes nothing"


def test_the_physics_env_builds_a_chosen_start():
    env = tabletop.PhysicsEnv("3x1", max_episode_steps=20)
    start = {"arm": 1, "cup": 0, "sponge": 1, "held": "sponge", "dirty": [1, 2]}
    env.reset(seed=0, options={"state": start})
    decoded = env.decoded_state()
    assert {k: decoded[k] for k in start} == start
    _, reward, terminated, _, info = env.step(CLEAN)
    assert not terminated and info["status"] == "running"
    assert env.decoded_state()["dirty"] == [2]


def test_vector_envs_take_a_batch_of_starts():
    one = {"arm": 2, "cup": 0, "sponge": 1, "held": None, "dirty": [2]}
    for envs in (tabletop.GridVectorEnv(3, "3x1"), tabletop.PhysicsVectorEnv(2, "3x1")):
        n = envs.num_envs
        default, _ = envs.reset(seed=0)
        code = tabletop.GridEnv("3x1")
        code.reset(options={"state": one})
        code = code.decoded_state()["code"]
        obs, _ = envs.reset(seed=0, options={"state": [one] + [None] * (n - 1)})
        assert obs[0] == code and list(obs[1:]) == list(default[1:])
        obs, _ = envs.reset(seed=0, options={"state": code})
        assert list(obs) == [code] * n
        with pytest.raises(ValueError, match="expected one per environment"):
            envs.reset(options={"state": [code] * (n + 1)})
        with pytest.raises(ValueError, match="reset option 'start' is unknown"):
            envs.reset(options={"start": code})


def play(env, actions, seed=None):
    """The outcomes of ``actions`` on ``env``, reset without a seed whenever an episode ends."""
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(int(a))
        out.append((int(obs), reward, terminated, truncated, info["action_mask"].tolist()))
        if terminated or truncated:
            obs, info = env.reset()
            out.append(("reset", int(obs), info["action_mask"].tolist()))
        out.append(env.unwrapped.action_masks().tolist())
    return out


@pytest.mark.parametrize("copier", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))])
def test_a_copied_grid_env_steps_as_the_original(copier):
    # Per-query noise: the affordance source's own stream must be copied too.
    env = gym.make("tabletop/Grid-3x2-v0", affordances="oracle", oracle_noise="per-query")
    env.reset(seed=5)
    actions = np.random.default_rng(0).integers(0, env.action_space.n, 1030)
    play(env, actions[:30])
    twin = copier(env)
    assert play(twin, actions[30:]) == play(env, actions[30:])


def test_a_copied_physics_env_steps_as_the_original():
    env = tabletop.PhysicsEnv("3x1", max_episode_steps=15)
    env.reset(seed=2)
    actions = np.random.default_rng(1).integers(0, env.action_space.n, 110)
    play(env, actions[:10])
    twin = copy.deepcopy(env)
    assert play(twin, actions[10:]) == play(env, actions[10:])
