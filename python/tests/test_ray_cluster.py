"""A real two-node Ray cluster on this machine: a head and a worker in two network namespaces
of the test's own, joined by a veth pair, each started by the test and stopped by its process
id. The sweep's report is the local `tabletop reproduce`'s, byte for byte; both nodes run
tasks; a worker killed during a sweep leaves the report unchanged (Ray retries its tasks)."""

import shutil
import signal
import time

import pytest

ray = pytest.importorskip("ray", reason="the Ray extra: pip install ./python[ray]")

from ray_netns import (  # noqa: E402
    HEAD, HEAD_IP, SESSIONS, WORKER, WORKER_IP, can_make_namespaces, generate_token, namespaces,
    start_node, stop, sweep, wait_for_nodes,
)

OPTIONS = ["--sizes", "3x1,2x2", "--seeds", "3", "--episodes", "300", "--learned", "mlp",
           "--learned-sizes", "3x1", "--model-steps", "30"]

@pytest.mark.skipif(not can_make_namespaces(), reason="network namespaces need root and iproute2")
def test_a_two_node_ray_sweep_matches_the_local_report_even_when_a_worker_dies(tmp_path, cli):
    with namespaces():
        run_on_two_nodes(tmp_path, cli)


def run_on_two_nodes(tmp_path, cli):
    generate_token(tmp_path)
    head = start_node(HEAD, tmp_path, head=True)
    worker = start_node(WORKER, tmp_path, head=False)
    try:
        wait_for_nodes(tmp_path, 2)
        local = tmp_path / "local"
        cli("reproduce", "--out", str(local), *OPTIONS)

        out = tmp_path / "ray"
        run = sweep(tmp_path, out, OPTIONS)
        log, _ = run.communicate(timeout=600)
        assert run.returncode == 0, log
        for name in ("report.md", "report.json"):
            assert (out / name).read_bytes() == (local / name).read_bytes(), name
        assert f"node {HEAD_IP} ran" in log and f"node {WORKER_IP} ran" in log, log

        # A small physics sweep: the same report as the local one too.
        physics = ["--sizes", "3x1", "--seeds", "2", "--episodes", "6", "--backend", "physics",
                   "--learned", "none"]
        cli("reproduce", "--out", str(tmp_path / "local-physics"), *physics)
        run = sweep(tmp_path, tmp_path / "ray-physics", physics, tasks=4)
        log, _ = run.communicate(timeout=600)
        assert run.returncode == 0, log
        for name in ("report.md", "report.json"):
            ours = (tmp_path / "ray-physics" / name).read_bytes()
            assert ours == (tmp_path / "local-physics" / name).read_bytes(), name

        # The worker dies during a second sweep: Ray runs its tasks again on the head.
        out2 = tmp_path / "ray-killed"
        run = sweep(tmp_path, out2, OPTIONS)
        deadline = time.time() + 120
        while time.time() < deadline and len(list((out2 / "runs").glob("*.json"))) < 3:
            time.sleep(0.1)
        saved_at_kill = len(list((out2 / "runs").glob("*.json")))
        stop(worker, signal.SIGKILL)
        log, _ = run.communicate(timeout=600)
        total = len(list((out / "runs").glob("*.json")))
        assert saved_at_kill < total, "the sweep had finished before the worker was killed"
        assert run.returncode == 0, log
        for name in ("report.md", "report.json"):
            assert (out2 / name).read_bytes() == (local / name).read_bytes(), name
    finally:
        stop(worker)
        stop(head)
        for session in SESSIONS:
            shutil.rmtree(session, ignore_errors=True)
