"""``GridEnv`` and ``PhysicsEnv``: Gymnasium environments over the compiled core."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tabletop import _core

# The paper's Table II order; a table of one row has no Go Up / Go Down.
ACTIONS = tuple(_core.ACTION_NAMES)

_SEED_BOUND = 2**63


def single_spaces(
    table: tuple, observation: str, cameras: tuple = ((), ())
) -> tuple[spaces.Space, spaces.Space]:
    """The action and observation spaces of one env on a table ``(width, height, states,
    actions, features)``: the paper's state code, the decoded state as flags, or (``cameras``,
    given the core's ``camera_specs()``) a ``Dict`` of both beside each camera's images."""
    _, _, states, actions, features = table
    if observation == "features":
        return spaces.Discrete(actions), spaces.MultiBinary(features)
    if observation == "cameras":
        return spaces.Discrete(actions), camera_space(states, features, *cameras)
    return spaces.Discrete(actions), spaces.Discrete(states)


def camera_space(states: int, features: int, specs: list, images: list) -> spaces.Dict:
    """``state`` (the code), ``features`` (the flags), and per camera ``NAME_rgb`` (uint8
    H×W×3), ``NAME_depth`` (float32 H×W, metres along the optical axis, 0 where nothing is
    within ``far``) and ``NAME_segmentation`` (uint16 H×W ids, 0 the background)."""
    d: dict[str, spaces.Space] = {
        "state": spaces.Discrete(states),
        "features": spaces.MultiBinary(features),
    }
    for name, width, height, far, segments in specs:
        if "rgb" in images:
            d[f"{name}_rgb"] = spaces.Box(0, 255, (height, width, 3), np.uint8)
        if "depth" in images:
            d[f"{name}_depth"] = spaces.Box(0.0, far, (height, width), np.float32)
        if "segmentation" in images:
            d[f"{name}_segmentation"] = spaces.Box(0, len(segments) - 1, (height, width), np.uint16)
    return spaces.Dict(d)


class _TabletopEnv(gym.Env):
    """The paper's task on one backend. See ``GridEnv`` for the options."""

    _backend = "grid"

    def __init__(
        self,
        scene: str = "3x1",
        *,
        max_episode_steps: Optional[int] = None,
        affordances: str = "rules",
        accuracy: float = 0.9,
        oracle_noise: str = "fixed",
        observation: str = "discrete",
        cameras: Optional[Sequence[str]] = None,
        images: Sequence[str] = ("rgb", "depth"),
        render_camera: Optional[str] = None,
        camera_threads: int = 1,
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
        if isinstance(cameras, str) or isinstance(images, str):
            raise TypeError("cameras and images take a list of names, such as ['front']")
        # What a copy is made from: the same arguments, then the calls since the affordance
        # source was last drawn (see __getstate__).
        self._arguments = dict(
            scene=scene,
            max_episode_steps=max_episode_steps,
            affordances=affordances,
            accuracy=accuracy,
            oracle_noise=oracle_noise,
            observation=observation,
            cameras=cameras,
            images=images,
            render_camera=render_camera,
            camera_threads=camera_threads,
            render_mode=render_mode,
            rerun=rerun,
        )
        self._calls: list[tuple] = []
        self._core = _core.Core(
            str(scene),
            self._backend,
            max_episode_steps,
            affordances,
            accuracy,
            oracle_noise,
            observation,
            rerun,
            None if cameras is None else [str(c) for c in cameras],
            [str(i) for i in images],
            render_camera,
            render_mode == "rgb_array",
            camera_threads,
        )
        self.scene = self._core.source
        self.max_episode_steps = max_episode_steps
        self.width, self.height = self._core.table[:2]
        self.action_space, self.observation_space = single_spaces(
            self._core.table, observation, self._core.camera_specs()
        )
        self._step = self._core.step

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """``options``: ``{"state": S}`` starts the episode from ``S`` instead of the scene's
        start — the paper's state code, or a decoded state as ``decoded_state()`` gives it
        (``arm``, ``cup``, ``sponge`` cells, ``held`` None/"cup"/"sponge", ``dirty`` cells);
        on the physics backend the world is built in that state. Any other key is refused."""
        start = reset_start(options)
        if start is not None:
            self._core.check_start(start)
        super().reset(seed=seed)
        # The core's draws come from np_random, so that Gymnasium's seeding fixes them; a new
        # seed also redraws the affordance source's noise.
        core_seed = int(self.np_random.integers(_SEED_BOUND))
        source_seed = int(self.np_random.integers(_SEED_BOUND)) if seed is not None else None
        result = self._core.reset(core_seed, source_seed, start)
        if source_seed is not None or self._arguments["oracle_noise"] != "per-query":
            # The source answers as it did at this reset: nothing before it is needed.
            self._calls = []
        self._calls.append(("reset", core_seed, source_seed, start))
        return result

    def step(self, action):
        result = self._step(action)
        self._calls.append(("step", action))
        return result

    def action_masks(self) -> np.ndarray:
        """The afforded actions in the current state, a fresh bool array (MaskablePPO reads
        this method)."""
        self._calls.append(("masks",))
        return self._core.action_masks()

    def __getstate__(self):
        """A copy (``pickle``, ``copy.deepcopy``) is the same arguments and the calls since the
        affordance source was last drawn, replayed on a fresh core: it steps, and its source
        answers, exactly as the original from then on. On the physics backend the replay
        carries the episode's actions out again (about 3 ms each on the shipped arm)."""
        if self._arguments["render_mode"] == "rerun":
            raise TypeError(
                "a PhysicsEnv recording to rerun cannot be copied (a recording has one writer): "
                "copy an env made without render_mode='rerun'"
            )
        state = self.__dict__.copy()
        del state["_core"], state["_step"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        arguments = dict(self._arguments)
        calls = self._calls
        fresh = type(self)(**arguments)
        self._core, self._step = fresh._core, fresh._step
        for call in calls:
            if call[0] == "reset":
                self._core.reset(*call[1:])
            elif call[0] == "step":
                self._core.step(call[1])
            else:
                self._core.action_masks()

    def decoded_state(self) -> dict[str, Any]:
        """The current state: dirty cells, the arm's, cup's and sponge's cells, what is held."""
        return self._core.state()

    def render(self):
        """``ansi``: the grid as text; ``rgb_array``: the render camera's picture (uint8
        H×W×3) of the current state."""
        if self.render_mode == "ansi":
            return _picture(self._core.state(), self.width, self.height)
        if self.render_mode == "rgb_array":
            return self._core.render_rgb()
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
    ``render_mode="rgb_array"``: the physics scene drawn at the grid state (the arm at hover
    height over its cell) by ``render_camera`` (the scene's first camera by default), so that
    ``gymnasium.wrappers.RecordVideo`` films it.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}
    _backend = "grid"


class PhysicsEnv(_TabletopEnv):
    """The same task carried out by a simulated arm: each action is a motion primitive in a
    rapier world, read back as a grid state. The GIL is released while the arm moves.
    ``render_mode="rerun"`` records the arm (``rerun=`` a ``.rrd`` path, or a viewer's URL;
    by default the local viewer); ``render_mode="rgb_array"`` renders ``render_camera``.

    ``observation="cameras"``: a ``Dict`` of the state code (``state``), its flags
    (``features``) and, for each of ``cameras`` (the scene's ``[[physics.camera]]``, or
    ``front`` and ``wrist``; all by default), the ``images`` asked for (``rgb``, ``depth``,
    ``segmentation``) as ``NAME_rgb``, ``NAME_depth``, ``NAME_segmentation``, rendered after
    every step on ``camera_threads`` threads with the GIL released."""

    metadata = {"render_modes": ["ansi", "rgb_array", "rerun"], "render_fps": 4}
    _backend = "physics"


RESET_OPTIONS = ("state",)


def reset_start(options: Optional[dict]):
    """The start state ``reset(options=…)`` asks for (None for the scene's), refusing any
    key but ``state``."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise TypeError(f"reset options {options!r}: expected a dict such as {{'state': 5}}")
    for key in options:
        if key not in RESET_OPTIONS:
            raise ValueError(
                f"reset option {key!r} is unknown: expected "
                + ", ".join(repr(k) for k in RESET_OPTIONS)
            )
    return options.get("state")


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
