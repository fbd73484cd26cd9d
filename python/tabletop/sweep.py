"""A sweep of ``tabletop reproduce`` spread over a Ray cluster (or local processes).

    python -m tabletop.sweep --out DIR [--address auto] [reproduce options…]

The driver trains the learned models once (into ``DIR/models``), then sends each task its
runs and the model files themselves, so a node needs nothing but this package: no shared file
system. Results come back through Ray; the driver saves each run as ``DIR/runs/NNNNN.json``
(as ``tabletop reproduce`` does, so a sweep stopped half-way goes on where it stopped, from
either) and writes ``report.md``, ``report.json`` and the figures, byte-identical to a local
``tabletop reproduce`` with the same options. A task lost with its node is retried by Ray.
Without ``--address`` the tasks run in local processes.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Optional

from tabletop import _core

# The options of `tabletop reproduce` that define a sweep, with its defaults.
OPTIONS = {
    "sizes": None,
    "seeds": 10,
    "episodes": 1000,
    "max_steps": 100,
    "accuracy": 0.9,
    "eval_episodes": 10,
    "window": 20,
    "backend": "grid",
    "alpha": 0.3,
    "gamma": 0.9,
    "epsilon": 0.1,
    "learned": None,
    "learned_sizes": None,
    "transformer_sizes": None,
    "model_steps": None,
}


def run_runs(options: dict[str, Any], models: dict[str, bytes], indices: list[int], threads: Optional[int]):
    """One task: the given runs of the sweep, on a node that has only this package."""
    with tempfile.TemporaryDirectory(prefix="tabletop-models-") as folder:
        for name, data in models.items():
            Path(folder, name).write_bytes(data)
        core = _core.SweepCore(folder, shipped=True, threads=threads, **options)
        return core.run(indices, threads=threads)


def warm_up_nodes(ray, cpus: int) -> None:
    """Starts one of this job's workers on every live node before the sweep's tasks go out: a
    node whose first worker is still starting when short tasks arrive sees them all taken by
    the nodes that are ready (Ray starts workers per job, on demand)."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    ready = ray.remote(num_cpus=cpus)(_ready)
    nodes = [n["NodeID"] for n in ray.nodes() if n["Alive"] and n["Resources"].get("CPU", 0) >= cpus]
    ray.get([ready.options(scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=True)).remote()
             for node in nodes])


def _ready() -> None:
    """A Ray task that does nothing: its worker is then started."""


def run_runs_on_node(options, models, indices, threads):
    """A Ray task: `run_runs`, and the address of the node that ran it."""
    import ray

    return ray.util.get_node_ip_address(), run_runs(options, models, indices, threads)


def model_files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.safetensors"))}


def plan(core, todo: set[int], tasks: int) -> list[list[int]]:
    """The runs still to do, in `tasks` lists balanced by expected cost."""
    lists = [[i for i in core.shard(k, tasks) if i in todo] for k in range(1, tasks + 1)]
    return [runs for runs in lists if runs]


def sweep(
    out: Path,
    options: dict[str, Any],
    *,
    address: Optional[str] = None,
    tasks: Optional[int] = None,
    task_threads: Optional[int] = 1,
    progress=sys.stderr,
) -> str:
    """Runs the sweep and writes its report into `out`; returns the report's Markdown."""
    out = Path(out)
    core = _core.SweepCore(str(out / "models"), **options)
    models = model_files(out / "models")
    digests: dict[int, str] = {}
    for i in range(core.runs):
        saved = core.saved_run(str(out), i)
        if saved is not None:
            digests[i] = saved
    todo = set(range(core.runs)) - set(digests)
    nodes: dict[str, int] = {}

    def finished(results) -> None:
        for index, digest in results:
            core.save_run(str(out), index, digest)
            digests[index] = digest
        if progress is not None:
            print(f"\rruns {len(digests)}/{core.runs}", end="", file=progress, flush=True)

    if todo:
        if address is not None:
            # No usage statistics leave the cluster (set before Ray is imported).
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            import ray

            ray.init(
                address=address,
                include_dashboard=False,
                log_to_driver=False,
                ignore_reinit_error=True,
            )
            count = tasks or max(1, 4 * int(ray.cluster_resources().get("CPU", 1)))
            warm_up_nodes(ray, task_threads or 1)
            # SPREAD: every node gets tasks from the start, rather than the driver's own node
            # taking short tasks as fast as they come (Ray's default prefers it).
            remote = ray.remote(max_retries=5, num_cpus=task_threads or 1, scheduling_strategy="SPREAD")(
                run_runs_on_node
            )
            shipped = ray.put(models)
            pending = [remote.remote(options, shipped, runs, task_threads) for runs in plan(core, todo, count)]
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                node, results = ray.get(ready[0])
                nodes[node] = nodes.get(node, 0) + 1
                finished(results)
        else:
            count = tasks or (os.cpu_count() or 1)
            with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
                pending = {pool.submit(run_runs, options, models, runs, task_threads) for runs in plan(core, todo, count)}
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        finished(future.result())
        if progress is not None:
            print(file=progress)
            for node, count in sorted(nodes.items()):
                print(f"node {node} ran {count} tasks", file=progress)
    return core.write_report(str(out), [digests[i] for i in range(core.runs)])


def parse(argv: Optional[list[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m tabletop.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="report.md, report.json, figures, runs/, models/")
    parser.add_argument("--address", help="a Ray cluster (`auto`: the one this machine is in); local processes without it")
    parser.add_argument("--tasks", type=int, help="how many tasks to split the runs into [default: 4 per CPU]")
    parser.add_argument("--task-threads", type=int, default=1, help="threads per task")
    parser.add_argument("--sizes", type=lambda s: s.split(","))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--max-steps", type=int, default=100)
    parser.add_argument("--accuracy", type=float, default=0.9)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--window", type=int, default=20)
    parser.add_argument("--backend", default="grid", choices=["grid", "physics"])
    parser.add_argument("--alpha", type=float, default=0.3)
    parser.add_argument("--gamma", type=float, default=0.9)
    parser.add_argument("--epsilon", type=float, default=0.1)
    parser.add_argument("--learned", type=lambda s: s.split(","))
    parser.add_argument("--learned-sizes", type=lambda s: s.split(","))
    parser.add_argument("--transformer-sizes", type=lambda s: s.split(","))
    parser.add_argument("--model-steps", type=int)
    return parser.parse_args(argv)


def main(argv: Optional[list[str]] = None) -> int:
    args = parse(argv)
    options = {name: getattr(args, name) for name in OPTIONS}
    try:
        sweep(args.out, options, address=args.address, tasks=args.tasks, task_threads=args.task_threads)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
