"""A real two-node Ray cluster on this machine: a head and a worker in two network namespaces
of the test's own, joined by a veth pair, each started by the test and stopped by its process
id. The sweep's report is the local `tabletop reproduce`'s, byte for byte; both nodes run
tasks; a worker killed during a sweep leaves the report unchanged (Ray retries its tasks)."""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="the Ray extra: pip install ./python[ray]")

TAG = f"tt{os.getpid() % 100000}"
HEAD, WORKER = f"{TAG}h", f"{TAG}w"
HEAD_IP, WORKER_IP = "10.231.7.1", "10.231.7.2"
PORT = "6391"
SESSIONS: list[str] = []
OPTIONS = ["--sizes", "3x1,2x2", "--seeds", "3", "--episodes", "300", "--learned", "mlp",
           "--learned-sizes", "3x1", "--model-steps", "30"]


def sh(*args: str) -> None:
    subprocess.run(args, check=True, capture_output=True)


@pytest.fixture(scope="module")
def namespaces():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("network namespaces need root and iproute2")
    try:
        for ns in (HEAD, WORKER):
            sh("ip", "netns", "add", ns)
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        sh("ip", "link", "add", f"{TAG}a", "type", "veth", "peer", "name", f"{TAG}b")
        sh("ip", "link", "set", f"{TAG}a", "netns", HEAD)
        sh("ip", "link", "set", f"{TAG}b", "netns", WORKER)
        sh("ip", "-n", HEAD, "addr", "add", f"{HEAD_IP}/24", "dev", f"{TAG}a")
        sh("ip", "-n", WORKER, "addr", "add", f"{WORKER_IP}/24", "dev", f"{TAG}b")
        sh("ip", "-n", HEAD, "link", "set", f"{TAG}a", "up")
        sh("ip", "-n", WORKER, "link", "set", f"{TAG}b", "up")
        yield
    finally:
        for ns in (HEAD, WORKER):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def ray_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update(
        RAY_USAGE_STATS_ENABLED="0",
        HOME=str(tmp),  # Ray keeps its session token under the home folder
        RAY_DISABLE_IMPORT_WARNING="1",
    )
    return env


def start_node(ns: str, tmp: Path, head: bool) -> subprocess.Popen:
    ray_exe = str(Path(sys.executable).with_name("ray"))
    # Ray's socket paths must stay under 108 bytes: a short folder of its own in /tmp.
    session = tempfile.mkdtemp(prefix=f"{ns}-", dir="/tmp")
    SESSIONS.append(session)
    args = ["ip", "netns", "exec", ns, ray_exe, "start", "--block", "--disable-usage-stats",
            "--num-cpus", "1", "--object-store-memory", str(80 * 2**20),
            "--temp-dir", session]
    if head:
        args += ["--head", "--node-ip-address", HEAD_IP, "--port", PORT, "--include-dashboard=false"]
    else:
        args += ["--address", f"{HEAD_IP}:{PORT}", "--node-ip-address", WORKER_IP]
    log = open(tmp / f"{ns}.log", "w")
    # Its own process group, so that stopping it by its id stops the processes it started.
    return subprocess.Popen(args, env=ray_env(tmp), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def stop(process: subprocess.Popen, sig=signal.SIGTERM) -> None:
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        return
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def sweep(tmp: Path, out: Path, options: list[str]) -> subprocess.Popen:
    args = ["ip", "netns", "exec", HEAD, sys.executable, "-m", "tabletop.sweep", "--address",
            f"{HEAD_IP}:{PORT}", "--out", str(out), "--tasks", "12", *options]
    return subprocess.Popen(args, env=ray_env(tmp), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for_nodes(tmp: Path, count: int) -> None:
    probe = ("import ray, time\n"
             "for _ in range(120):\n"
             "    try:\n"
             f"        ray.init(address='{HEAD_IP}:{PORT}', log_to_driver=False)\n"
             "        break\n"
             "    except Exception:\n"
             "        time.sleep(0.5)\n"
             "for _ in range(120):\n"
             f"    if sum(n['Alive'] for n in ray.nodes()) >= {count}: break\n"
             "    time.sleep(0.5)\n"
             f"else: raise SystemExit('fewer than {count} nodes')\n")
    subprocess.run(["ip", "netns", "exec", HEAD, sys.executable, "-c", probe], env=ray_env(tmp),
                   check=True, capture_output=True, timeout=120)


def test_a_two_node_ray_sweep_matches_the_local_report_even_when_a_worker_dies(namespaces, tmp_path, cli):
    # Ray authenticates its nodes with a token; the test's own, in its own home folder.
    subprocess.run([str(Path(sys.executable).with_name("ray")), "get-auth-token", "--generate"],
                   env=ray_env(tmp_path), check=True, capture_output=True)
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
