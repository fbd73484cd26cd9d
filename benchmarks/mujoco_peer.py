"""The peer of `tabletop bench physics`: MuJoCo stepping a comparable scene, side by side.

    pip install mujoco
    python benchmarks/mujoco_peer.py [--tabletop PATH] [--scene FILE] [--seconds S] [--json]

The scene is the shipped arm's in MuJoCo's terms: six hinge joints with the same link lengths,
masses and collision shapes (capsules and cylinders), position actuators, a fixed base; a table
box, a cup (cylinder) and a sponge (box) resting on it; tabletop's time step (its bench reports
it: 1/180 by default, 1/240 before) and MuJoCo's default solver. The arm follows the targets `tabletop bench physics` gives its "arm moving" case
(ready pose + 0.3 sin(pi t) on every joint), fed per step through `mujoco.rollout`, so that no
Python runs between steps. Both are run here, interleaved (three times each by default, the best of each kept), on one
thread each, and the ratio is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np

READY = [0.0, 0.286065, 1.846446, 1.009082, 0.0, 0.0]

# (name, parent offset z, axis, geom: (type, size, pos z), mass)
LINKS = [
    ("shoulder", 0.10, "0 0 1", ("cylinder", "0.06 0.05", 0.05), 3.7),
    ("upper_arm", 0.10, "0 1 0", ("capsule", "0.05 0.1625", 0.2125), 8.4),
    ("forearm", 0.425, "0 1 0", ("capsule", "0.04 0.155", 0.195), 2.3),
    ("wrist_1", 0.39, "0 1 0", ("cylinder", "0.035 0.045", 0.045), 1.2),
    ("wrist_2", 0.09, "1 0 0", ("cylinder", "0.035 0.045", 0.045), 1.2),
    ("wrist_3", 0.09, "0 0 1", ("cylinder", "0.035 0.015", 0.015), 0.3),
]


def scene_xml(dt: float) -> str:
    body = ""
    for name, z, axis, (kind, size, gz), mass in reversed(LINKS):
        body = (
            f'<body name="{name}" pos="0 0 {z}">'
            f'<joint name="{name}_joint" type="hinge" axis="{axis}" range="-3.14 3.14" damping="1"/>'
            f'<geom type="{kind}" size="{size}" pos="0 0 {gz}" mass="{mass}"/>'
            f"{body}</body>"
        )
    actuators = "".join(
        f'<position joint="{name}_joint" kp="2000" kv="60" forcerange="-150 150"/>' for name, *_ in LINKS
    )
    return f"""
<mujoco model="tabletop peer">
  <option timestep="{dt}" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="table" type="box" size="0.24 0.24 0.025" pos="0.45 0 -0.025" friction="0.6"/>
    <body name="base" pos="0 0 0">
      <geom type="cylinder" size="0.08 0.05" pos="0 0 0.05" mass="4"/>
      {body}
    </body>
    <body name="cup" pos="0.45 0 0.04"><freejoint/><geom type="cylinder" size="0.035 0.04" mass="0.25" friction="0.5"/></body>
    <body name="sponge" pos="0.45 0.12 0.015"><freejoint/><geom type="box" size="0.045 0.03 0.015" mass="0.05" friction="0.8"/></body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>
"""


def mujoco_rate(seconds: float, dt: float) -> dict:
    import mujoco
    from mujoco import rollout

    model = mujoco.MjModel.from_xml_string(scene_xml(dt))
    data = mujoco.MjData(model)
    data.qpos[:6] = READY
    mujoco.mj_forward(model, data)
    chunk = 2400
    t = np.arange(chunk) * dt
    controls = np.asarray(READY)[None, :] + 0.3 * np.sin(np.pi * t)[:, None]
    state_size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(state_size)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        states, _ = rollout.rollout(model, data, state, controls[None])
        steps += chunk
    elapsed = time.perf_counter() - start
    return {
        "steps": steps, "seconds": elapsed, "steps_per_second": steps / elapsed,
        "version": mujoco.__version__, "time_step": dt,
    }


def tabletop_rate(binary: str, seconds: float, scene: str | None) -> dict:
    out = subprocess.run(
        [binary, "bench", "physics", "--seconds", str(seconds), "--json"]
        + (["--scene", scene] if scene else []),
        check=True, capture_output=True, text=True,
    ).stdout
    report = json.loads(out)
    cases = {c["case"]: c for c in report["cases"]}
    return {**cases["arm moving"], "time_step": report["time_step"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1]
    target = Path(os.environ.get("CARGO_TARGET_DIR", Path.home() / ".cache" / "tabletop" / "target"))
    parser.add_argument("--tabletop", default=str(target / "release" / "tabletop"))
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved runs; the best of each")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--label", default="tabletop", help="what the JSON calls this build")
    parser.add_argument(
        "--scene",
        help="the scene tabletop steps (its built-in 3x1 by default); scenes/3x1-explicit.toml "
        "integrates the velocity-dependent forces explicitly, as MuJoCo's Euler integrator does",
    )
    args = parser.parse_args()
    # Interleaved, best of each: the machine's drift falls on both alike.
    # MuJoCo steps at the time step tabletop's bench reports, so a step is the same span of time.
    runs = []
    for _ in range(args.repeats):
        ours = tabletop_rate(args.tabletop, args.seconds, args.scene)
        runs.append((ours, mujoco_rate(args.seconds, ours["time_step"])))
    ours = max((r[0] for r in runs), key=lambda c: c["steps_per_second"])
    peer = max((r[1] for r in runs), key=lambda c: c["steps_per_second"])
    result = {
        "build": args.label,
        "scene": args.scene or "built-in 3x1",
        "tabletop": ours,
        "mujoco": peer,
        "ratio": ours["steps_per_second"] / peer["steps_per_second"],
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"tabletop bench physics, arm moving: {ours['steps_per_second']:,.0f} steps/s")
        print(f"MuJoCo {peer['version']}, comparable scene: {peer['steps_per_second']:,.0f} steps/s")
        print(f"ratio tabletop / MuJoCo: {result['ratio']:.2f}")


if __name__ == "__main__":
    main()
