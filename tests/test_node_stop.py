"""run_node's start and stop, with real rclpy nodes in their own processes: a stop that hangs
ends the process within the deadline and says where it hung; the scheduling a launch script
asks for is taken once the node is built; the start-up's objects are frozen out of the GC."""

import os
import select
import signal
import subprocess
import sys
import time

import pytest

from conftest import spin_until

HANGING = (
    "import sys, time\n"
    "from rclpy.node import Node\n"
    "from nao_common.node_main import run_node\n"
    "class Hanging(Node):\n"
    "    def __init__(self):\n"
    "        super().__init__('hanging')\n"
    "        self.create_timer(0.05, lambda: print('spinning', flush=True))\n"
    "    def destroy_node(self):\n"
    "        time.sleep(60)  # a teardown that never returns (a middleware hang)\n"
    "sys.exit(run_node(Hanging, 'hanging'))\n"
)

CUT_BY_THE_STOP = (
    "import sys, rclpy\n"
    "from rclpy.node import Node\n"
    "from nao_common.node_main import run_node\n"
    "class Cut(Node):\n"
    "    def __init__(self):\n"
    "        super().__init__('cut')\n"
    "        self.create_timer(0.05, self.tick)\n"
    "    def tick(self):\n"
    "        rclpy.shutdown()  # the stop's signal handler did this ...\n"
    "        raise RuntimeError('Unable to convert call argument')  # ... inside a take\n"
    "sys.exit(run_node(Cut, 'cut'))\n"
)
FAILING = CUT_BY_THE_STOP.replace(
    "        rclpy.shutdown()  # the stop's signal handler did this ...\n", ""
)

SCHEDULED = (
    "import gc, os, sys, threading\n"
    "from rclpy.node import Node\n"
    "from nao_common.node_main import run_node\n"
    "def report(node):\n"
    "    nices = {int(open(f'/proc/self/task/{t}/stat').read().rsplit(')', 1)[1].split()[16])\n"
    "             for t in os.listdir('/proc/self/task')}\n"
    "    policy = []\n"
    "    later = threading.Thread(target=lambda: policy.append(os.sched_getscheduler(0)))\n"
    "    later.start(); later.join()\n"
    "    print('nices', sorted(nices), 'frozen', gc.get_freeze_count(), flush=True)\n"
    "    mask = ~os.SCHED_RESET_ON_FORK\n"
    "    print('policies', os.sched_getscheduler(0) & mask, policy[0] & mask, flush=True)\n"
    "    return 0\n"
    "sys.exit(run_node(lambda: Node('scheduled'), 'scheduled', run=report))\n"
)


def _start(code, env):
    return subprocess.Popen(
        [sys.executable, "-c", code],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def test_a_stop_that_hangs_ends_within_the_deadline_saying_where(ros_graph, rclpy_node):
    proc = _start(HANGING, ros_graph.env)
    try:
        assert spin_until(rclpy_node, lambda: "hanging" in rclpy_node.get_node_names(), 30.0)
        # on the graph is not yet spinning: a SIGINT during construction is a stop during start-up
        assert select.select([proc.stdout], [], [], 30.0)[0], "no output within 30 s"
        first = proc.stdout.readline()
        assert first.strip() == "spinning", first
        sent = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1, out
    # the 2.5 s deadline, plus the watchdog thread waking on a loaded machine
    assert took < 4.0, f"{took:.2f} s after SIGINT: {out}"
    assert "Timeout (0:00:02.500000)!" in out and "in destroy_node" in out, out


def _run(code, env):
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


def test_the_asked_scheduling_is_taken_once_built(ros_graph):
    out = _run(SCHEDULED, dict(ros_graph.env, NAO_SCHEDULING="nice:5"))  # needs no privilege
    assert "streaming at nice 5 on its" in out
    # every thread the node had when built runs at nice 5; the start-up's objects are frozen
    line = next(line for line in out.splitlines() if line.startswith("nices"))
    assert line.startswith("nices [5] frozen") and int(line.split()[-1]) > 10_000, line
    out = _run(SCHEDULED, dict(ros_graph.env, NAO_SCHEDULING="fifo:500"))
    assert "ignoring NAO_SCHEDULING='fifo:500'" in out and "streaming at" not in out


def test_real_time_where_permitted_and_what_it_starts_later_at_the_normal_priority(ros_graph):
    out = _run(SCHEDULED, dict(ros_graph.env, NAO_SCHEDULING="fifo:1"))
    if "streaming at SCHED_FIFO 1" not in out:
        pytest.skip(f"real-time scheduling is not permitted here: {out.splitlines()[0]}")
    policies = next(line for line in out.splitlines() if line.startswith("policies")).split()
    assert policies[1:] == [str(os.SCHED_FIFO), str(os.SCHED_OTHER)], policies


def test_an_error_from_a_callback_cut_by_the_stop_is_part_of_the_stop(ros_graph):
    out = _run(CUT_BY_THE_STOP, ros_graph.env)
    assert "stopped, a callback cut short (Unable to convert call argument)" in out, out
    failing = subprocess.run(
        [sys.executable, "-c", FAILING],
        env=ros_graph.env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert failing.returncode == 1, failing.stdout + failing.stderr  # no stop: a real failure
    assert "Traceback" in failing.stderr and "RuntimeError" in failing.stderr
