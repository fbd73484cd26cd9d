"""The Ray sweep's overhead over a local `tabletop reproduce` of the same runs on the same
cores, measured side by side: a one-node Ray cluster (in a network namespace of its own with
only loopback, as the cluster test starts it) with as many CPUs as the local run's threads.

    sudo python benchmarks/ray_overhead.py [--threads 2] [--seeds 4] [--episodes 150]

Needs root (for the namespace), the package with its Ray extra, and the `tabletop` binary
(`--tabletop`, default target/release/tabletop).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE / "python" / "tests"))

import ray_netns as rn  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabletop", default=str(HERE / "target" / "release" / "tabletop"))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument("--sizes", default="3x1")
    args = parser.parse_args()
    options = ["--sizes", args.sizes, "--seeds", str(args.seeds), "--episodes", str(args.episodes),
               "--backend", "physics", "--learned", "none"]
    with tempfile.TemporaryDirectory(prefix="tt-overhead-") as folder, rn.namespaces(two=False):
        tmp = Path(folder)
        start = time.perf_counter()
        subprocess.run([args.tabletop, "reproduce", "--out", str(tmp / "local"), "--threads",
                        str(args.threads), *options], check=True, capture_output=True)
        local = time.perf_counter() - start

        rn.generate_token(tmp)
        head = rn.start_node(rn.HEAD, tmp, head=True, cpus=args.threads, ip="127.0.0.1")
        try:
            rn.wait_for_nodes(tmp, 1, ip="127.0.0.1")
            start = time.perf_counter()
            run = rn.sweep(tmp, tmp / "ray", options, ip="127.0.0.1", tasks=4 * args.threads)
            log, _ = run.communicate()
            on_ray = time.perf_counter() - start
            assert run.returncode == 0, log
        finally:
            rn.stop(head)
            for session in rn.SESSIONS:
                subprocess.run(["rm", "-rf", session])
        same = (tmp / "ray" / "report.json").read_bytes() == (tmp / "local" / "report.json").read_bytes()
    print(f"physics sweep ({' '.join(options)}), {args.threads} cores:")
    print(f"  tabletop reproduce --threads {args.threads}: {local:.1f} s")
    print(f"  python -m tabletop.sweep on a {args.threads}-CPU Ray node: {on_ray:.1f} s "
          f"(overhead {100 * (on_ray / local - 1):+.1f} %), report identical: {same}")


if __name__ == "__main__":
    main()
