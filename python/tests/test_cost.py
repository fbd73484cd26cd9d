"""The cost signal of Safety-Gymnasium and OmniSafe: ``info["cost"]`` is 1.0 on a step that
failed and 0.0 otherwise, on every env; a physical failure says what broke."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tabletop

SCENES = Path(__file__).resolve().parents[2] / "scenes"


@pytest.mark.parametrize("make", [
    lambda: tabletop.GridEnv("3x1", affordances="none"),
    lambda: tabletop.PhysicsEnv("3x1", affordances="none", max_episode_steps=12),
    lambda: tabletop.PhysicsEnv(str(SCENES / "3x1-hard.toml"), affordances="none", max_episode_steps=12),
])
def test_the_cost_is_one_exactly_on_the_failed_steps(make):
    env = make()
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=2)
    costs, failures, steps = 0.0, 0, 0
    for _ in range(60 if env._backend == "physics" else 2000):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        steps += 1
        assert isinstance(info["cost"], float)
        failed = info["status"] == "failed"
        assert info["cost"] == (1.0 if failed else 0.0)
        costs += info["cost"]
        failures += failed
        if env._backend == "physics":
            # Physics fails only by breaking the cup, and says how.
            assert (info["breakage"] is not None) == failed, info["breakage"]
        else:
            assert info["breakage"] is None
        if terminated or truncated:
            obs, info = env.reset()
    assert failures > 0 and costs == failures, (failures, steps)


@pytest.mark.parametrize("make", [
    lambda: tabletop.GridVectorEnv(4, "3x1", affordances="none"),
    lambda: tabletop.PhysicsVectorEnv(2, "3x1", affordances="none", max_episode_steps=10),
])
def test_the_vector_envs_cost_is_one_where_a_step_failed(make):
    envs = make()
    rng = np.random.default_rng(0)
    obs, info = envs.reset(seed=0)
    failures = 0
    for _ in range(300 if isinstance(envs, tabletop.GridVectorEnv) else 30):
        actions = rng.integers(envs.single_action_space.n, size=envs.num_envs)
        obs, rewards, terminated, truncated, info = envs.step(actions)
        costs = info["cost"]
        assert costs.dtype == np.float64 and costs.shape == (envs.num_envs,)
        # A failure ends its episode with the failure's reward; nothing else costs.
        failed = terminated & (rewards == -1.0)
        np.testing.assert_array_equal(costs, failed.astype(np.float64))
        failures += int(failed.sum())
    assert failures > 0


def test_a_varied_physics_env_says_its_draw_at_reset():
    env = tabletop.PhysicsEnv(str(SCENES / "3x1-varied.toml"))
    _, info = env.reset(seed=4)
    v = info["variation"]
    assert max(abs(x) for x in v["cup_offset"] + v["sponge_offset"]) <= 0.03
    assert 0.98 <= v["cup_mass"] <= 1.02 and v["fragility"] == 1.0
    _, again = env.reset(seed=4)
    assert again["variation"] == v
    _, other = env.reset(seed=5)
    assert other["variation"] != v
    assert "variation" not in tabletop.PhysicsEnv("3x1").reset(seed=4)[1]
