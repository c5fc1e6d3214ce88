"""A joining ros2lite stalls no stream (issue 23, defect 8's second half): it joins over UDP alone,
so no publisher of the graph opens a shared-memory port for it (whose health check blocked a
publisher's ``rcl_publish`` for ~330 ms, one join in six: benchmarks/bench_participant_gap.py).
The rules per discovery range, and, on a real graph, that a running ros2lite has no
shared-memory port while it talks to the graph."""

import re
import subprocess
import time

from std_msgs.msg import String

from nao_bag_tools.ros_joiner import LOCALHOST_PROFILE, join_without_shared_memory

from conftest import REPO_ROOT, spin_until

ROS2LITE = str(REPO_ROOT / "bin" / "ros2lite")


def test_each_discovery_range_joins_over_udp_alone_or_is_left_as_the_user_set_it():
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert join_without_shared_memory(env) == "UDPv4 only"
    assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    env = {}  # ROS's default range is SUBNET
    join_without_shared_memory(env)
    assert env == {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    join_without_shared_memory(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(LOCALHOST_PROFILE)
    assert LOCALHOST_PROFILE.is_file() and "127.0.0.1" in LOCALHOST_PROFILE.read_text()
    for own in (
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"},
        {"FASTRTPS_DEFAULT_PROFILES_FILE": "/my/profile.xml"},
        {"FASTDDS_BUILTIN_TRANSPORTS": "SHM"},
        {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
        {"NAO_JOINER_SHARED_MEMORY": "1"},
    ):
        before = dict(own)
        join_without_shared_memory(own)
        assert own == before, own


def _shm_ports_mapped(pid: int, domain_id: int) -> set[str]:
    """The Fast DDS shared-memory ports of a domain that process ``pid`` has mapped (its own,
    and those of the participants it writes to).

    Not the port files in /dev/shm: a participant killed without its clean-up leaves its file,
    and Fast DDS hands that port number to the next participant (a CI run beside two killed
    ones: the ros2lite joining with shared memory got a port whose file was there before it)."""
    first = 7400 + 250 * domain_id
    names = set()
    with open(f"/proc/{pid}/maps") as maps:
        for line in maps:
            match = re.search(r"/dev/shm/(fastrtps_port(\d+))$", line.strip())
            if match and first <= int(match.group(2)) < first + 250:
                names.add(match.group(1))
    return names


def _ports_while_ros2lite_listens(ros_graph, rclpy_node, pub, extra_env) -> tuple[set, str]:
    spin_until(rclpy_node, lambda: pub.get_subscription_count() == 0, 10)
    proc = subprocess.Popen(
        [ROS2LITE, "topic", "hz", "/chatter", "--duration", "4"],
        env={**ros_graph.env, **extra_env},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() > 0, 30)
    mapped = _shm_ports_mapped(proc.pid, ros_graph.domain_id)  # bin/ros2lite execs python
    spin_until(rclpy_node, lambda: proc.poll() is not None, 30)
    out, err = proc.communicate()
    assert proc.returncode == 0 and "average rate" in out, err
    return mapped, out


def test_a_running_ros2lite_talks_to_a_localhost_graph_without_a_shared_memory_port(
    ros_graph, rclpy_node
):
    assert ros_graph.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    pub = rclpy_node.create_publisher(String, "chatter", 10)
    rclpy_node.create_timer(0.05, lambda: pub.publish(String(data="hi")))
    mapped, _ = _ports_while_ros2lite_listens(ros_graph, rclpy_node, pub, {})
    assert mapped == set()  # it heard the graph over UDP alone
    time.sleep(0.5)
    # the same command joining with shared memory (as before ros_joiner) maps ports: its own
    # and those of the participants it writes to
    mapped, _ = _ports_while_ros2lite_listens(
        ros_graph, rclpy_node, pub, {"NAO_JOINER_SHARED_MEMORY": "1"}
    )
    assert mapped, "joining with shared memory, ros2lite mapped no port: the check sees none"
