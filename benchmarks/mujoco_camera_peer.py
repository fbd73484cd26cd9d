"""The peer of `tabletop bench camera`: MuJoCo's own renderer on the comparable scene, side by side.

    apt-get install libosmesa6 && pip install mujoco
    MUJOCO_GL=osmesa python benchmarks/mujoco_camera_peer.py [--tabletop PATH] [--seconds S] [--json]

The scene is `mujoco_peer.py`'s (the shipped arm's links as MuJoCo capsules and cylinders, the
table, the cup and the sponge) with a camera added where `tabletop bench camera` puts its
`front` camera on the 3x1 table (the same eye, target, up and vertical field of view, read from
its JSON), one directional light and shadows off (`shadowsize="0"`, `castshadow="false"`), as
the comparison asks. MuJoCo renders headless through OSMesa, its software OpenGL. Each image
kind (RGB; depth, `enable_depth_rendering`; segmentation, `enable_segmentation_rendering`) is
rendered back to back at 84², 128² and 256², its pixels read back into numpy each frame, as
`mujoco.Renderer.render` does. Both sides run interleaved, three times by default, and the best
of each is kept; the ratios are printed beside tabletop's one-thread and all-thread figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mujoco_peer import READY, scene_xml  # noqa: E402

SIDES = (84, 128, 256)
KINDS = ("rgb", "depth", "segmentation")


def with_camera(xml: str, placement: dict) -> str:
    """The peer scene with tabletop's camera: MuJoCo's camera looks along its −z with y up, so
    its x axis is ours (the image's right) and its y our image-down reversed."""
    eye, target, up = (np.asarray(placement[k], dtype=float) for k in ("eye", "target", "up"))
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    axes = " ".join(f"{v:.6f}" for v in (*right, *(-down)))
    camera = (
        f'<camera name="front" pos="{eye[0]:.6f} {eye[1]:.6f} {eye[2]:.6f}" '
        f'xyaxes="{axes}" fovy="{placement["fov_degrees"]}"/>'
        '<light directional="true" dir="-0.35 -0.3 -0.887" castshadow="false"/>'
    )
    visual = '<visual><quality shadowsize="0"/><global offwidth="512" offheight="512"/></visual>'
    return xml.replace("<worldbody>", f"{visual}<worldbody>{camera}", 1)


def mujoco_rates(placement: dict, seconds: float) -> dict:
    import mujoco

    model = mujoco.MjModel.from_xml_string(with_camera(scene_xml(), placement))
    data = mujoco.MjData(model)
    data.qpos[:6] = READY
    mujoco.mj_forward(model, data)
    rates = {}
    for side in SIDES:
        renderer = mujoco.Renderer(model, side, side)
        for kind in KINDS:
            renderer.disable_depth_rendering()
            renderer.disable_segmentation_rendering()
            if kind == "depth":
                renderer.enable_depth_rendering()
            elif kind == "segmentation":
                renderer.enable_segmentation_rendering()
            renderer.update_scene(data, camera="front")
            renderer.render()
            frames, start = 0, time.perf_counter()
            while time.perf_counter() - start < seconds:
                renderer.update_scene(data, camera="front")
                renderer.render()
                frames += 1
            rates[(side, kind)] = frames / (time.perf_counter() - start)
        renderer.close()
    return {"version": mujoco.__version__, "rates": rates}


def tabletop_rates(binary: str, seconds: float) -> dict:
    out = subprocess.run(
        [binary, "bench", "camera", "--seconds", str(seconds), "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    report = json.loads(out)
    scene = report["cameras"][0]["scene"]
    rates: dict = {}
    for c in report["cases"]:
        if c["scene"] == scene:
            rates[(c["width"], c["image"], c["threads"])] = c["frames_per_second"]
    return {"placement": report["cameras"][0], "rates": rates, "report": report}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1]
    target = Path(os.environ.get("CARGO_TARGET_DIR", here / "target"))
    parser.add_argument("--tabletop", default=str(target / "release" / "tabletop"))
    parser.add_argument("--seconds", type=float, default=1.0, help="per case and side")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved runs; the best of each")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    ours, peers = [], []
    for _ in range(args.repeats):
        ours.append(tabletop_rates(args.tabletop, args.seconds))
        peers.append(mujoco_rates(ours[-1]["placement"], args.seconds))
    best = lambda runs, key: max(r["rates"].get(key, 0.0) for r in runs)  # noqa: E731
    threads = sorted({k[2] for k in ours[0]["rates"]})
    rows = []
    for side in SIDES:
        for kind in KINDS:
            peer = best(peers, (side, kind))
            row = {"size": side, "image": kind, "mujoco": peer}
            for n in threads:
                mine = best(ours, (side, kind, n))
                row[f"tabletop_{n}_threads"] = mine
                row[f"ratio_{n}_threads"] = mine / peer
            rows.append(row)
    result = {"mujoco_version": peers[0]["version"], "threads": threads, "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"frames/s, best of {args.repeats} interleaved; MuJoCo {result['mujoco_version']} (OSMesa, shadows off)")
    head = "| size | image | MuJoCo | " + " | ".join(f"tabletop, {n} thread(s) | ratio" for n in threads) + " |"
    print(head)
    print("|" + "---|" * (3 + 2 * len(threads)))
    for r in rows:
        cells = [f"{r['size']}²", r["image"], f"{r['mujoco']:.0f}"]
        for n in threads:
            cells += [f"{r[f'tabletop_{n}_threads']:.0f}", f"{r[f'ratio_{n}_threads']:.2f}"]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
