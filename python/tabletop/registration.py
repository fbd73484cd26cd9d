"""Gymnasium ids: ``tabletop/Grid-<size>-v0`` and ``tabletop/Physics-<size>-v0`` for every
shipped scene."""

from __future__ import annotations

import gymnasium as gym

from tabletop import _core

MAX_EPISODE_STEPS = 100


def ids() -> list[str]:
    """Every registered id."""
    paper, larger = _core.shipped_scenes()
    return [f"tabletop/{kind}-{size}-v0" for kind in ("Grid", "Physics") for size in paper + larger]


def register_envs() -> None:
    paper, larger = _core.shipped_scenes()
    for size in paper + larger:
        for kind, entry in (("Grid", "GridEnv"), ("Physics", "PhysicsEnv")):
            env_id = f"tabletop/{kind}-{size}-v0"
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point=f"tabletop.envs:{entry}",
                vector_entry_point=f"tabletop.vector:{kind}VectorEnv",
                # The spec's limit is the only one: `gymnasium.make` wraps the env (which then
                # has none of its own) in `TimeLimit`, and `make_vec` passes it to the vector
                # env, from the registry or from the caller's `max_episode_steps`.
                kwargs={"scene": size},
                max_episode_steps=MAX_EPISODE_STEPS,
            )
