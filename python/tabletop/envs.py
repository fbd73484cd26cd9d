"""``GridEnv`` and ``PhysicsEnv``: Gymnasium environments over the compiled core."""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tabletop import _core

# The paper's Table II order; a table of one row has no Go Up / Go Down.
ACTIONS = tuple(_core.ACTION_NAMES)

_SEED_BOUND = 2**63


def single_spaces(table: tuple, observation: str) -> tuple[spaces.Space, spaces.Space]:
    """The action and observation spaces of one env on a table ``(width, height, states,
    actions, features)``: the paper's state code, or the decoded state as flags."""
    _, _, states, actions, features = table
    if observation == "features":
        return spaces.Discrete(actions), spaces.MultiBinary(features)
    return spaces.Discrete(actions), spaces.Discrete(states)


class _TabletopEnv(gym.Env):
    """The paper's task on one backend. See ``GridEnv`` for the options."""

    _backend = "grid"

    def __init__(
        self,
        scene: str = "3x1",
        *,
        max_episode_steps: int = 100,
        affordances: str = "rules",
        accuracy: float = 0.9,
        oracle_noise: str = "fixed",
        observation: str = "discrete",
        render_mode: Optional[str] = None,
        rerun: Optional[str] = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is unknown: expected "
                + " or ".join(repr(m) for m in self.metadata["render_modes"])
                + " (or None)"
            )
        if render_mode == "rerun":
            # Streams to a running viewer unless a .rrd file is named.
            rerun = rerun or "connect"
        elif rerun is not None:
            raise ValueError("rerun= names where a recording goes: it needs render_mode='rerun'")
        self.render_mode = render_mode
        self._core = _core.Core(
            str(scene),
            self._backend,
            max_episode_steps,
            affordances,
            accuracy,
            oracle_noise,
            observation,
            rerun,
        )
        self.scene = self._core.source
        self.max_episode_steps = max_episode_steps
        self.width, self.height = self._core.table[:2]
        self.action_space, self.observation_space = single_spaces(self._core.table, observation)
        self._step = self._core.step

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        # The core's draws come from np_random, so that Gymnasium's seeding fixes them; a new
        # seed also redraws the affordance source's noise.
        core_seed = int(self.np_random.integers(_SEED_BOUND))
        source_seed = int(self.np_random.integers(_SEED_BOUND)) if seed is not None else None
        return self._core.reset(core_seed, source_seed)

    def step(self, action):
        return self._step(action)

    def action_masks(self) -> np.ndarray:
        """The afforded actions in the current state, a fresh bool array (MaskablePPO reads
        this method)."""
        return self._core.action_masks()

    def decoded_state(self) -> dict[str, Any]:
        """The current state: dirty cells, the arm's, cup's and sponge's cells, what is held."""
        return self._core.state()

    def render(self):
        if self.render_mode == "ansi":
            return _picture(self._core.state(), self.width, self.height)
        return None

    def close(self):
        self._core.close()
        super().close()


class GridEnv(_TabletopEnv):
    """The paper's table-cleaning task, stepped by the grid rules.

    ``scene``: a shipped table size (``"3x1"`` … ``"7x1"``, ``"2x2"``, ``"3x2"``, ``"3x3"``,
    ``"4x4"``) or a scene file. ``affordances``: where the masks come from, ``"rules"`` (the
    true safe set), ``"none"``, ``"oracle"`` (the rules with ``accuracy`` and ``oracle_noise``
    ``"fixed"`` or ``"per-query"``) or ``"model:FILE"``. ``observation``: ``"discrete"`` (the
    paper's state code) or ``"features"`` (dirty flags and one-hot cells, a ``MultiBinary``).
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}
    _backend = "grid"


class PhysicsEnv(_TabletopEnv):
    """The same task carried out by a simulated arm: each action is a motion primitive in a
    rapier world, read back as a grid state. The GIL is released while the arm moves.
    ``render_mode="rerun"`` records the arm (``rerun=`` a ``.rrd`` path, or a viewer's URL;
    by default the local viewer)."""

    metadata = {"render_modes": ["ansi", "rerun"], "render_fps": 30}
    _backend = "physics"


def _picture(state: dict[str, Any], width: int, height: int) -> str:
    """One character pair per cell: ``.`` clean, ``#`` dirty; ``A`` arm, ``c`` cup, ``s``
    sponge, uppercase ``C``/``S`` when held."""
    rows = []
    dirty = set(state["dirty"])
    for y in range(height):
        row = []
        for x in range(width):
            cell = y * width + x
            mark = "#" if cell in dirty else "."
            things = ""
            if state["arm"] == cell:
                things += "A"
            if state["cup"] == cell:
                things += "C" if state["held"] == "cup" else "c"
            if state["sponge"] == cell:
                things += "S" if state["held"] == "sponge" else "s"
            row.append(f"{mark}{things:<3}")
        rows.append(" ".join(row))
    return "\n".join(rows) + "\n"
