"""``GridVectorEnv`` and ``PhysicsVectorEnv``: N environments stepped in one call in Rust (the
physics ones in parallel), numpy arrays in and out, with Gymnasium 1.x's next-step autoreset."""

from __future__ import annotations

from typing import Optional, Sequence, Union

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space

from tabletop import _core
from tabletop.envs import reset_start, single_spaces

_SEED_BOUND = 2**63


class GridVectorEnv(VectorEnv):
    """``num_envs`` copies of ``GridEnv`` (same options), stepped together in Rust.

    ``step(actions)`` takes one action per environment and returns arrays: observations,
    rewards (float64), terminated and truncated (bool), and ``info["action_mask"]``
    (``[num_envs, actions]`` bool). An environment that ended on one call is reset on the next
    (its action ignored, reward 0), as Gymnasium's ``AutoresetMode.NEXT_STEP``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scene: str = "3x1",
        *,
        max_episode_steps: Optional[int] = None,
        affordances: str = "rules",
        accuracy: float = 0.9,
        oracle_noise: str = "fixed",
        observation: str = "discrete",
        render_mode: Optional[str] = None,
    ):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: the vector environment does not render")
        self._core = _core.VectorCore(
            str(scene), num_envs, max_episode_steps, affordances, accuracy, oracle_noise, observation
        )
        self.num_envs = num_envs
        self.render_mode = None
        self.scene = self._core.source
        self.single_action_space, self.single_observation_space = single_spaces(
            self._core.table, observation
        )
        self.action_space = spaces.MultiDiscrete(np.full(num_envs, self.single_action_space.n))
        self.observation_space = batch_space(self.single_observation_space, num_envs)

    def reset(
        self,
        *,
        seed: Optional[Union[int, Sequence[int]]] = None,
        options: Optional[dict] = None,
    ):
        """``options``: ``{"state": S}`` starts every environment from ``S``, or from each
        entry of a list of ``num_envs`` (``None`` keeping the scene's start); a state is a code
        or a decoded state, as ``GridEnv.reset`` takes. Autoresets start from the scene's."""
        start = reset_start(options)
        if seed is None or isinstance(seed, (int, np.integer)):
            super().reset(seed=None if seed is None else int(seed))
            if seed is None:
                seeds = [int(s) for s in self.np_random.integers(_SEED_BOUND, size=self.num_envs)]
            else:
                seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"{len(seeds)} seeds for {self.num_envs} environments: expected one per environment"
                )
            super().reset(seed=seeds[0])
        source_seeds = None if seed is None else seeds
        obs, masks = self._core.reset(seeds, source_seeds, start)
        return obs, {"action_mask": masks}

    def step(self, actions):
        actions = _int_actions(actions, self.single_action_space.n)
        obs, rewards, terminated, truncated, masks, costs = self._core.step(actions.reshape(-1))
        return obs, rewards, terminated, truncated, {"action_mask": masks, "cost": costs}

    def action_masks(self) -> np.ndarray:
        return self._core.action_masks()


class PhysicsVectorEnv(VectorEnv):
    """``num_envs`` copies of ``PhysicsEnv`` (same options), stepped in parallel in Rust on
    ``threads`` threads (one per environment up to the machine's cores) with the GIL released.

    Environment ``i`` steps exactly as a single ``PhysicsEnv`` reset with seed ``seed + i``
    (or ``seed[i]``) and stepped with the same actions, resetting when its episode ends: each
    draws its episodes' seeds from its own ``np_random`` as the single environment does.
    ``observation="cameras"`` batches each camera image into ``[num_envs, …]`` arrays under
    the single environment's keys. Next-step autoreset, masks in ``info["action_mask"]``, as
    ``GridVectorEnv``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scene: str = "3x1",
        *,
        max_episode_steps: Optional[int] = None,
        affordances: str = "rules",
        accuracy: float = 0.9,
        oracle_noise: str = "fixed",
        observation: str = "discrete",
        cameras: Optional[Sequence[str]] = None,
        images: Sequence[str] = ("rgb", "depth"),
        threads: Optional[int] = None,
        render_mode: Optional[str] = None,
    ):
        if render_mode is not None:
            raise ValueError(
                f"render_mode {render_mode!r}: the vector environment does not render; "
                "observe with observation='cameras'"
            )
        if isinstance(cameras, str) or isinstance(images, str):
            raise TypeError("cameras and images take a list of names, such as ['front']")
        self._core = _core.PhysicsVectorCore(
            str(scene),
            num_envs,
            max_episode_steps,
            affordances,
            accuracy,
            oracle_noise,
            observation,
            None if cameras is None else [str(c) for c in cameras],
            [str(i) for i in images],
            threads,
        )
        self.num_envs = num_envs
        self.render_mode = None
        self.scene = self._core.source
        self.threads = self._core.threads
        self.single_action_space, self.single_observation_space = single_spaces(
            self._core.table, observation, self._core.camera_specs()
        )
        self.action_space = spaces.MultiDiscrete(np.full(num_envs, self.single_action_space.n))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._generators: list = [None] * num_envs
        self._next_seeds: list = [0] * num_envs

    def reset(
        self,
        *,
        seed: Optional[Union[int, Sequence[int]]] = None,
        options: Optional[dict] = None,
    ):
        """``options``: ``{"state": S}`` starts every environment from ``S``, or from each
        entry of a list of ``num_envs`` (``None`` keeping the scene's start); a state is a code
        or a decoded state, as ``GridEnv.reset`` takes. Autoresets start from the scene's."""
        start = reset_start(options)
        if seed is None or isinstance(seed, (int, np.integer)):
            super().reset(seed=None if seed is None else int(seed))
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"{len(seeds)} seeds for {self.num_envs} environments: expected one per environment"
                )
            super().reset(seed=seeds[0])
        # Each environment's draws, in a single PhysicsEnv's order: its episode's seed, its
        # source's (when seeded), then the next episode's, drawn ahead for the autoreset.
        core_seeds, source_seeds = [], []
        for i, s in enumerate(seeds):
            if s is not None or self._generators[i] is None:
                self._generators[i], _ = seeding.np_random(s)
            core_seeds.append(int(self._generators[i].integers(_SEED_BOUND)))
            if s is not None:
                source_seeds.append(int(self._generators[i].integers(_SEED_BOUND)))
        self._next_seeds = [int(g.integers(_SEED_BOUND)) for g in self._generators]
        obs, masks = self._core.reset(core_seeds, source_seeds if seed is not None else None, start)
        return obs, {"action_mask": masks}

    def step(self, actions):
        actions = _int_actions(actions, self.single_action_space.n)
        obs, rewards, terminated, truncated, masks, reset, costs = self._core.step(
            actions.reshape(-1), self._next_seeds
        )
        for i in np.flatnonzero(reset):
            self._next_seeds[i] = int(self._generators[i].integers(_SEED_BOUND))
        return obs, rewards, terminated, truncated, {"action_mask": masks, "cost": costs}

    def action_masks(self) -> np.ndarray:
        return self._core.action_masks()


def _int_actions(actions, n: int) -> np.ndarray:
    """Actions as an int64 array, refusing what is not integers."""
    if not (isinstance(actions, np.ndarray) and actions.dtype == np.int64):
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu":
            raise TypeError(f"actions of dtype {actions.dtype}: expected integers in [0, {n})")
        actions = actions.astype(np.int64)
    return actions
