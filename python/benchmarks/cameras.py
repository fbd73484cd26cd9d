"""What cameras cost under Python, as ratios measured side by side in one run (never a timed test).

    python python/benchmarks/cameras.py [--steps N] [--repeats R] [--json]

1. Cost of a camera: ``PhysicsEnv`` on 3x1 stepping the same seeded masked random actions
   without cameras, and observing one 84×84 RGB-D camera (the default ``front`` camera's
   placement at 84², from a scene file written for it): the ratio of their times per step.
2. The vector env: ``PhysicsVectorEnv`` with 1 world on 1 thread, and 2 worlds on 2 threads,
   the same number of steps per world, with equal work in each world and with each world's own
   actions; then 8 worlds on 1 thread and on 2: the ratios of their grid steps per second; and,
   for the machine's own ceiling, two single envs rolled out in Rust on two threads at once.
Runs alternate, ``--repeats`` pairs; each figure is a median, each ratio the median of the
pairs' ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import tabletop


def scene_with_camera(folder: Path, side: int) -> str:
    """The shipped 3x1 scene with one camera where the default ``front`` one is, at ``side``²."""
    front = next(c for c in tabletop.camera_configs("3x1") if c["name"] == "front")
    fields = {**front, "name": "front", "width": side, "height": side}
    lines = ["[table]", "width = 3", "height = 1", "[start]", 'placement = "fixed"', "arm = 0", "sponge = 0", "cup = 1", "[[physics.camera]]"]
    for key, value in fields.items():
        lines.append(f"{key} = {json.dumps(value)}")
    path = folder / f"3x1-camera-{side}.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def rollout(env, steps: int, seed: int = 0) -> float:
    """Seconds for ``steps`` masked random steps (the same ones for any env of the scene)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(info["action_mask"])))
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            obs, info = env.reset()
    return time.perf_counter() - start


def paired(repeats: int, base, other) -> dict:
    """``base()`` and ``other()`` (rates) alternately, ``repeats`` times: each one's median, and
    the median of the ratios of each adjacent pair (the machine's drift falls on both alike)."""
    a, b = [], []
    for _ in range(repeats):
        a.append(base())
        b.append(other())
    median = lambda v: float(np.median(v))  # noqa: E731
    return {"base": median(a), "other": median(b), "ratio": median([y / x for x, y in zip(a, b)])}


def camera_cost(steps: int, repeats: int, scene: str) -> dict:
    plain = tabletop.PhysicsEnv(scene)
    seen = tabletop.PhysicsEnv(scene, observation="cameras", images=["rgb", "depth"])
    # Rates, so that the ratio of times is other / base inverted: time with / time without.
    r = paired(repeats, lambda: steps / rollout(seen, steps), lambda: steps / rollout(plain, steps))
    return {
        "steps": steps,
        "ms_per_step_without": 1e3 / r["other"],
        "ms_per_step_with_84px_rgbd": 1e3 / r["base"],
        "ratio": r["ratio"],
    }


def vector_rate(num_envs: int, threads: int, steps: int, same: bool) -> float:
    """Grid steps per second of ``num_envs`` worlds on ``threads`` threads: every world given
    the same masked random action (``same``: equal work in each), or each its own."""
    envs = tabletop.PhysicsVectorEnv(num_envs, "3x1", threads=threads)
    rng = np.random.default_rng(0)
    obs, info = envs.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        masks = info["action_mask"]
        if same:
            actions = np.full(num_envs, rng.choice(np.flatnonzero(masks[0])))
        else:
            actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        obs, rewards, terminated, truncated, info = envs.step(actions)
    return num_envs * steps / (time.perf_counter() - start)


def rollouts_in_threads(threads: int, steps: int) -> float:
    """Grid steps per second of ``threads`` single physics envs, each rolled out in Rust on its
    own Python thread (the GIL released): the machine's own scaling, no vector env involved."""
    import threading

    from tabletop import _core

    actions = np.random.default_rng(0).integers(0, 5, size=steps).tolist()
    workers = [threading.Thread(target=_core.time_rollout, args=("3x1", "physics", actions, 0)) for _ in range(threads)]
    start = time.perf_counter()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return threads * steps / (time.perf_counter() - start)


def vector_scaling(steps: int, repeats: int) -> dict:
    """Two worlds on two threads against one world on one, with equal work in each world and
    with each world's own actions (a call waits for its slowest world); and eight worlds on two
    threads against the same eight on one, which rayon's work stealing balances."""
    cases = {
        "two worlds, equal work": ((1, 1, True), (2, 2, True)),
        "two worlds, own actions": ((1, 1, False), (2, 2, False)),
        "eight worlds, own actions": ((8, 1, False), (8, 2, False)),
    }
    result = {"steps_per_world": steps, "cores": os.cpu_count()}
    for name, (base, wide) in cases.items():
        r = paired(
            repeats,
            lambda: vector_rate(*base[:2], steps, base[2]),
            lambda: vector_rate(*wide[:2], steps, wide[2]),
        )
        result[name] = {
            "one_thread_steps_per_second": r["base"],
            "two_threads_steps_per_second": r["other"],
            "ratio": r["ratio"],
        }
    r = paired(repeats, lambda: rollouts_in_threads(1, steps), lambda: rollouts_in_threads(2, steps))
    result["the machine: two single envs on two threads, equal work"] = {
        "one_thread_steps_per_second": r["base"],
        "two_threads_steps_per_second": r["other"],
        "ratio": r["ratio"],
    }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        scene = scene_with_camera(Path(folder), 84)
        result = {
            "camera_cost": camera_cost(args.steps, args.repeats, scene),
            "vector_env": vector_scaling(args.steps, args.repeats),
        }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    c, v = result["camera_cost"], result["vector_env"]
    print(
        f"a physics step: {c['ms_per_step_without']:.2f} ms without cameras, "
        f"{c['ms_per_step_with_84px_rgbd']:.2f} ms observing one 84x84 RGB-D camera: {c['ratio']:.2f}x"
    )
    for name, case in v.items():
        if isinstance(case, dict):
            print(
                f"PhysicsVectorEnv, {name}: {case['one_thread_steps_per_second']:.0f} steps/s on 1 thread, "
                f"{case['two_threads_steps_per_second']:.0f} on 2: {case['ratio']:.2f}x"
            )

if __name__ == "__main__":
    main()
