"""Shared fixtures: repository paths, the shared mocap data, and isolated ROS 2 graphs.

Every test that starts a graph gets its own ``ROS_DOMAIN_ID`` with discovery limited to
localhost, and every process it starts is stopped (and checked gone) when the test ends.
Nodes are started from the source tree (``src/<package>``) through the entry points declared
in each package's ``setup.py``, so tests always run the code under test; the installed
executables are exercised by the workspace and end-to-end tests.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SRC = REPO_ROOT / "src"
INTERFACES = SRC / "interfaces"
#: The project's ament_python packages, ``src/<name>/`` (the Python code).
PACKAGES = tuple(sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file()))
#: The interface packages, ``src/interfaces/<name>/`` (ament_cmake, rosidl: layer 0). Their
#: Python modules exist only once built: importable after ``make build`` and ``. ./env.sh``.
INTERFACE_PACKAGES = tuple(
    sorted(p.name for p in INTERFACES.glob("*") if (p / "package.xml").is_file())
)
SHARED_MOCAP = REPO_ROOT.parent / "shared" / "data" / "mocap"

# A test run started as a background job (CI, nohup) inherits SIGINT ignored, and every process
# it starts would too: a node or launch script then never sees the Ctrl-C a test sends it. With
# Python's handler here, the processes the tests start get SIGINT's default at exec.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

for _pkg in PACKAGES:
    if str(SRC / _pkg) not in sys.path:
        sys.path.insert(0, str(SRC / _pkg))


#: Test files whose every test drives processes (launch scripts, whole runs): the graph tier.
GRAPH_FILES = {
    "test_launch_scripts.py",
    "test_launch_supervisor.py",
    "test_e2e_imitation_run.py",
    "test_benchmarks.py",
}
GRAPH_FIXTURES = {"ros_graph", "rclpy_node"}


def pytest_collection_modifyitems(items):
    """Tiers: a test that starts a ROS graph is marked ``graph`` (``make test-fast`` leaves the
    graph tier and the ``slow`` cores out; ``make test`` runs everything)."""
    for item in items:
        if GRAPH_FIXTURES & set(getattr(item, "fixturenames", ())) or item.path.name in GRAPH_FILES:
            item.add_marker(pytest.mark.graph)


@pytest.fixture
def racing_c3d() -> Path:
    """The real recording ``../shared/data/mocap/racing_full.c3d`` (skips where it is absent)."""
    path = SHARED_MOCAP / "racing_full.c3d"
    if not path.is_file():
        pytest.skip(f"real mocap data not found at {path} (this clone has no ../shared)")
    return path


def entry_point(package: str, executable: str) -> tuple[str, str]:
    """(module, function) of ``executable`` as declared in ``src/<package>/setup.py``."""
    text = (SRC / package / "setup.py").read_text()
    match = re.search(rf'"{re.escape(executable)}\s*=\s*([\w.]+):(\w+)"', text)
    if not match:
        raise KeyError(f"{executable} is not an entry point of {package}")
    return match.group(1), match.group(2)


def release_domain_id(handle) -> None:
    from nao_common.ros_domains import release_domain_id as release

    release(handle)


def _reserve_domain_id():
    """A ROS_DOMAIN_ID no other test or benchmark on this machine holds, and the open lock
    that holds it (:mod:`nao_common.ros_domains`)."""
    from nao_common.ros_domains import reserve_domain_id

    return reserve_domain_id()


class RosGraph:
    """Processes of one isolated ROS 2 graph (own domain, localhost discovery)."""

    def __init__(self, tmp_path: Path):
        self.domain_id, self._domain_lock = _reserve_domain_id()
        self.tmp_path = tmp_path
        self.env = dict(os.environ)
        self.env.update(
            ROS_DOMAIN_ID=str(self.domain_id),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
            PYTHONUNBUFFERED="1",
            PYTHONPATH=os.pathsep.join(
                [str(SRC / p) for p in PACKAGES] + [os.environ.get("PYTHONPATH", "")]
            ),
        )
        venv = Path(sys.prefix)
        ament = self.env.get("AMENT_PREFIX_PATH", "")
        if str(venv) not in ament.split(os.pathsep):
            self.env["AMENT_PREFIX_PATH"] = os.pathsep.join(filter(None, [ament, str(venv)]))
        self.processes: list[tuple[str, subprocess.Popen, Path]] = []

    def start_script(self, name: str, code: str) -> subprocess.Popen:
        """Start ``python -c code`` in the graph's environment: a process a test writes itself
        (a publisher, an echo), stopped and checked gone like every node."""
        return self._spawn(name, [sys.executable, "-c", code])

    def start(
        self,
        package: str,
        executable: str,
        params: dict | None = None,
        ros_args: list[str] | None = None,
        args: list[str] | None = None,
        name: str | None = None,
    ) -> subprocess.Popen:
        """Start ``executable`` of ``package`` from source with ``-p name:=value`` parameters."""
        module, function = entry_point(package, executable)
        cmd = [
            sys.executable,
            "-c",
            f"import sys; from {module} import {function}; sys.exit({function}())",
        ]
        cmd += list(args or [])
        ros = list(ros_args or [])
        for key, value in (params or {}).items():
            ros += ["-p", f"{key}:={_param_text(value)}"]
        if ros:
            cmd += ["--ros-args", *ros]
        return self._spawn(name or executable, cmd)

    def _spawn(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = self.tmp_path / f"{name}-{len(self.processes)}.log"
        proc = subprocess.Popen(
            cmd,
            env=self.env,
            stdout=log.open("w"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.processes.append((name, proc, log))
        return proc

    def log(self, proc: subprocess.Popen) -> str:
        for _, p, log in self.processes:
            if p is proc:
                return log.read_text(errors="replace")
        raise KeyError(proc)

    def stop(self, proc: subprocess.Popen, timeout_s: float = 10.0) -> int:
        """Ctrl-C the process (as a user would), escalating to SIGTERM then SIGKILL."""
        for sig, wait_s in (
            (signal.SIGINT, timeout_s),
            (signal.SIGTERM, 3.0),
            (signal.SIGKILL, 3.0),
        ):
            if proc.poll() is not None:
                break
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(wait_s)
            except subprocess.TimeoutExpired:
                continue
        return proc.wait(5)

    def close(self) -> None:
        for _, proc, _ in self.processes:
            self.stop(proc)
        release_domain_id(self._domain_lock)
        for name, proc, _ in self.processes:
            assert proc.poll() is not None, f"{name} (pid {proc.pid}) is still running"


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return (
            "["
            + ",".join(_param_text(v) if not isinstance(v, str) else f"'{v}'" for v in value)
            + "]"
        )
    return str(value)


@pytest.fixture
def ros_graph(tmp_path, monkeypatch):
    """An isolated graph; also points this test process's own rclpy at the same domain."""
    graph = RosGraph(tmp_path)
    for key in (
        "ROS_DOMAIN_ID",
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
        "RMW_IMPLEMENTATION",
        "AMENT_PREFIX_PATH",
    ):
        monkeypatch.setenv(key, graph.env[key])
    yield graph
    graph.close()


@pytest.fixture
def rclpy_node(ros_graph):
    """A plain rclpy node in this process, on the graph's domain, with its own context."""
    import rclpy
    from rclpy.node import Node

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_graph.domain_id)
    node = Node(f"test_probe_{os.getpid()}", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


class SpinThread:
    """Spins ``node`` on an executor of its own (``executor``) in a daemon thread, a wait of
    ``step_s`` at the most, until :meth:`close`."""

    def __init__(self, node, step_s: float = 0.02):
        import threading

        import rclpy

        self.node, self.step_s = node, step_s
        self.executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=self.step_s)

    def close(self):
        self._stop.set()
        self._thread.join(2)
        self.executor.remove_node(self.node)


def diagnostics_values(node, status_name: str) -> dict:
    """A dict that ``node``, while spun, keeps current with the key/values of the diagnostics
    status ``status_name`` (e.g. ``/recorder``)."""
    from diagnostic_msgs.msg import DiagnosticArray

    values = {}

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name == status_name:
                values.update({kv.key: kv.value for kv in status.values})

    node.create_subscription(DiagnosticArray, "diagnostics", on_diagnostics, 10)
    return values


def poll_until(predicate, timeout_s: float, step_s: float = 0.05) -> bool:
    """Ask ``predicate()`` every ``step_s`` until it is true or ``timeout_s`` passes; returns
    the result (the graph is spun elsewhere)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step_s)
    return bool(predicate())


def spin_until(node, predicate, timeout_s: float = 10.0, step_s: float = 0.02) -> bool:
    """Spin ``node`` until ``predicate()`` is true or ``timeout_s`` passes; returns the result."""
    import rclpy

    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if predicate():
                return True
            executor.spin_once(timeout_sec=step_s)
        return bool(predicate())
    finally:
        executor.remove_node(node)
