"""A Ray cluster in network namespaces of the caller's own: a head, and a worker joined to it
by a veth pair, each started with usage statistics and the dashboard off, a capped object
store and their own auth token, and stopped by its process id (never by name). Used by the
cluster test and the overhead benchmark."""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TAG = f"tt{os.getpid() % 100000}"
HEAD, WORKER = f"{TAG}h", f"{TAG}w"
HEAD_IP, WORKER_IP = "10.231.7.1", "10.231.7.2"
PORT = "6391"
SESSIONS: list[str] = []

def sh(*args: str) -> None:
    subprocess.run(args, check=True, capture_output=True)


def can_make_namespaces() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None


@contextlib.contextmanager
def namespaces(two: bool = True):
    """The head's namespace, and the worker's joined to it by a veth pair (or the head's alone,
    with only its loopback)."""
    names = (HEAD, WORKER) if two else (HEAD,)
    try:
        for ns in names:
            sh("ip", "netns", "add", ns)
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        if not two:
            yield
            return
        sh("ip", "link", "add", f"{TAG}a", "type", "veth", "peer", "name", f"{TAG}b")
        sh("ip", "link", "set", f"{TAG}a", "netns", HEAD)
        sh("ip", "link", "set", f"{TAG}b", "netns", WORKER)
        sh("ip", "-n", HEAD, "addr", "add", f"{HEAD_IP}/24", "dev", f"{TAG}a")
        sh("ip", "-n", WORKER, "addr", "add", f"{WORKER_IP}/24", "dev", f"{TAG}b")
        sh("ip", "-n", HEAD, "link", "set", f"{TAG}a", "up")
        sh("ip", "-n", WORKER, "link", "set", f"{TAG}b", "up")
        yield
    finally:
        for ns in names:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def ray_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update(
        RAY_USAGE_STATS_ENABLED="0",
        HOME=str(tmp),  # Ray keeps its session token under the home folder
        RAY_DISABLE_IMPORT_WARNING="1",
    )
    return env


def generate_token(tmp: Path) -> None:
    """Ray authenticates its nodes with a token: the caller's own, in its own home folder."""
    subprocess.run([str(Path(sys.executable).with_name("ray")), "get-auth-token", "--generate"],
                   env=ray_env(tmp), check=True, capture_output=True)


def start_node(ns: str, tmp: Path, head: bool, cpus: int = 1, ip: str = "") -> subprocess.Popen:
    ray_exe = str(Path(sys.executable).with_name("ray"))
    # Ray's socket paths must stay under 108 bytes: a short folder of its own in /tmp.
    session = tempfile.mkdtemp(prefix=f"{ns}-", dir="/tmp")
    SESSIONS.append(session)
    args = ["ip", "netns", "exec", ns, ray_exe, "start", "--block", "--disable-usage-stats",
            "--num-cpus", str(cpus), "--object-store-memory", str(80 * 2**20),
            "--temp-dir", session]
    if head:
        args += ["--head", "--node-ip-address", ip or HEAD_IP, "--port", PORT, "--include-dashboard=false"]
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


def sweep(tmp: Path, out: Path, options: list[str], ip: str = "", tasks: int = 12) -> subprocess.Popen:
    args = ["ip", "netns", "exec", HEAD, sys.executable, "-m", "tabletop.sweep", "--address",
            f"{ip or HEAD_IP}:{PORT}", "--out", str(out), "--tasks", str(tasks), *options]
    return subprocess.Popen(args, env=ray_env(tmp), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for_nodes(tmp: Path, count: int, ip: str = "") -> None:
    probe = ("import ray, time\n"
             "for _ in range(120):\n"
             "    try:\n"
             f"        ray.init(address='{ip or HEAD_IP}:{PORT}', log_to_driver=False)\n"
             "        break\n"
             "    except Exception:\n"
             "        time.sleep(0.5)\n"
             "for _ in range(120):\n"
             # Alive, and its CPUs known to the scheduler: a node that is up before its
             # resources reach the head gets no task of a SPREAD sweep started at once.
             f"    if sum(n['Alive'] and n['Resources'].get('CPU', 0) > 0 for n in ray.nodes()) >= {count} \\\n"
             f"            and ray.available_resources().get('CPU', 0) >= {count}: break\n"
             "    time.sleep(0.5)\n"
             f"else: raise SystemExit('fewer than {count} nodes')\n")
    subprocess.run(["ip", "netns", "exec", HEAD, sys.executable, "-c", probe], env=ray_env(tmp),
                   check=True, capture_output=True, timeout=120)


