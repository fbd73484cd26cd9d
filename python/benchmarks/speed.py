"""Speed of the Python front, as ratios measured side by side in one run (never a timed test).

    python python/benchmarks/speed.py [--steps N] [--json]

1. A Python loop over one grid env, through ``gymnasium.make`` and unwrapped, against
   Gymnasium's own ``Taxi-v4`` (pure Python) in the same loop, and against a bare Python env
   that only builds its return values and a fresh mask (the floor of any Python env).
2. The vector env: 256 grid envs stepped in Rust, random masked actions drawn with numpy.
3. One physics step from Python against the same steps in Rust.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import tabletop
from tabletop import _core


class BareEnv(gym.Env):
    """Builds what a step returns, a fresh mask included, and nothing else."""

    observation_space = gym.spaces.Discrete(500)
    action_space = gym.spaces.Discrete(6)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {"action_mask": np.ones(6, dtype=np.bool_)}

    def step(self, action):
        return 0, -1.0, False, False, {"action_mask": np.ones(6, dtype=np.bool_)}


def loop(env, steps: int, actions: np.ndarray) -> float:
    """Steps per second of the plain Gymnasium loop: step, reset when the episode ends."""
    env.reset(seed=0)
    step = env.step
    reset = env.reset
    todo = actions.tolist()
    n = len(todo)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = step(todo[i % n])
        if terminated or truncated:
            reset()
    return steps / (time.perf_counter() - start)


def best_of(repeats: int, measure) -> float:
    return max(measure() for _ in range(repeats))


def single_env(steps: int, repeats: int) -> dict:
    rng = np.random.default_rng(0)
    ours_actions = rng.integers(0, 5, size=4096)
    taxi_actions = rng.integers(0, 6, size=4096)
    rows = {}
    for name, make, actions in (
        ("tabletop/Grid-3x1-v0", lambda: gym.make("tabletop/Grid-3x1-v0"), ours_actions),
        ("Taxi-v4", lambda: gym.make("Taxi-v4"), taxi_actions),
        ("bare Python env", lambda: BareEnv(), taxi_actions),
    ):
        made = make()
        unwrapped = made.unwrapped
        rows[name] = {
            "make": best_of(repeats, lambda: loop(made, steps, actions)),
            "unwrapped": best_of(repeats, lambda: loop(unwrapped, steps, actions)),
        }
    ours, taxi = rows["tabletop/Grid-3x1-v0"], rows["Taxi-v4"]
    return {
        "steps_per_second": rows,
        "ratio_vs_taxi": {k: ours[k] / taxi[k] for k in ("make", "unwrapped")},
        "ratio_vs_bare": {k: ours[k] / rows["bare Python env"][k] for k in ("make", "unwrapped")},
    }


def vector_env(num_envs: int, calls: int, repeats: int) -> dict:
    envs = tabletop.GridVectorEnv(num_envs, "3x2")
    rng = np.random.default_rng(0)

    def measure() -> float:
        _, info = envs.reset(seed=0)
        mask = info["action_mask"]
        start = time.perf_counter()
        for _ in range(calls):
            # A random afforded action per env: the largest of uniform draws over the mask.
            actions = np.argmax(rng.random(mask.shape, dtype=np.float32) * mask, axis=1)
            _, _, _, _, info = envs.step(actions)
            mask = info["action_mask"]
        return calls * num_envs / (time.perf_counter() - start)

    rate = best_of(repeats, measure)
    return {"num_envs": num_envs, "steps_per_second": rate}


def physics(steps: int, repeats: int) -> dict:
    rng = np.random.default_rng(0)
    actions = [int(a) for a in rng.integers(0, 5, size=steps)]
    env = tabletop.PhysicsEnv("3x1")

    def from_python() -> float:
        # The scene's placement is fixed, so every reset starts the same episode as Rust's.
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return time.perf_counter() - start

    # Interleaved, best of each: the machine's drift falls on both alike.
    rust, python = [], []
    for _ in range(repeats):
        rust.append(_core.time_rollout("3x1", "physics", actions, 0))
        python.append(from_python())
    return {
        "steps": steps,
        "rust_seconds": min(rust),
        "python_seconds": min(python),
        "python_over_rust": min(python) / min(rust),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300_000, help="steps per single-env loop")
    parser.add_argument("--calls", type=int, default=4_000, help="vector env calls")
    parser.add_argument("--physics-steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = {
        "single_env": single_env(args.steps, args.repeats),
        "vector_env": vector_env(256, args.calls, args.repeats),
        "physics": physics(args.physics_steps, args.repeats),
    }
    if args.json:
        print(json.dumps(results, indent=2))
        return
    single = results["single_env"]
    for name, rates in single["steps_per_second"].items():
        print(f"{name:24} make {rates['make']:>12,.0f} steps/s   unwrapped {rates['unwrapped']:>12,.0f} steps/s")
    r = single["ratio_vs_taxi"]
    print(f"tabletop / Taxi-v4: make {r['make']:.2f}x, unwrapped {r['unwrapped']:.2f}x (target >= 3x)")
    b = single["ratio_vs_bare"]
    print(f"tabletop / bare Python env: make {b['make']:.2f}x, unwrapped {b['unwrapped']:.2f}x")
    v = results["vector_env"]
    print(f"vector env, {v['num_envs']} envs, numpy masked actions: {v['steps_per_second']:,.0f} steps/s on one core (target >= 10,000,000)")
    p = results["physics"]
    print(
        f"physics 3x1, {p['steps']} steps: Rust {p['rust_seconds']:.3f} s, Python {p['python_seconds']:.3f} s, "
        f"Python / Rust {p['python_over_rust']:.3f} (target <= 1.05)"
    )


if __name__ == "__main__":
    main()
