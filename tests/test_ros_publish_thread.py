"""nao_common.ros_publish_thread.PublishThread: a stream published from a thread of its own
through rcl's C API arrives whole and in order, a full queue drops its oldest (counted), and a
close publishes what is queued. Real rclpy nodes over DDS in this process (a domain of their
own); whether a middleware's block stops the caller is measured by the whole-run benchmark
(``benchmarks/bench_run_timing.py``: the bridge's physics lateness and its ``joint_states``)."""

import numpy as np
import pytest

from conftest import spin_until


def _joint_state(k):
    from sensor_msgs.msg import JointState

    msg = JointState(name=[f"joint{j}" for j in range(26)])
    msg.header.stamp.sec, msg.header.frame_id = k, "torso"
    msg.position = (np.arange(26) + k * 0.001).tolist()
    msg.velocity = [float(k)] * 26
    return msg


@pytest.fixture
def stream(rclpy_node):
    from sensor_msgs.msg import JointState

    got = []
    rclpy_node.create_subscription(JointState, "threaded", got.append, 1000)
    pub = rclpy_node.create_publisher(JointState, "threaded", 1000)
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() == 1, 20)
    return rclpy_node, pub, got


def test_messages_arrive_whole_and_in_order(stream):
    from nao_common.ros_publish_thread import PublishThread

    node, pub, got = stream
    thread = PublishThread(pub, depth=1000)
    sent = [_joint_state(k) for k in range(300)]
    for msg in sent:
        thread.publish(msg)
    assert spin_until(node, lambda: len(got) == 300, 30), len(got)
    thread.close()
    assert got == sent  # every field, every message, in order
    figures = thread.figures()
    assert (figures["published"], figures["dropped"], figures["failed"]) == (300, 0, 0)
    assert figures["wait_max_ms"] > 0.0


def test_the_bytes_on_the_wire_are_rclpys_own(rclpy_node):
    """The middleware serializes the message as rclpy's publish would (a recorder stores these
    bytes; rosbags refuses a JointState with trailing bytes)."""
    from sensor_msgs.msg import JointState

    from nao_common.ros_publish_thread import PublishThread

    raw = []
    rclpy_node.create_subscription(JointState, "wire", raw.append, 100, raw=True)
    pub = rclpy_node.create_publisher(JointState, "wire", 100)
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() == 1, 20)
    msg = JointState(name=[f"j{k}" for k in range(8)], position=[0.1] * 8, velocity=[0.2] * 8)
    pub.publish(msg)
    thread = PublishThread(pub)
    thread.publish(msg)
    assert spin_until(rclpy_node, lambda: len(raw) == 2, 20)
    thread.close()
    assert raw[0] == raw[1]


def test_a_full_queue_drops_its_oldest_and_counts_them(stream):
    from nao_common.ros_publish_thread import PublishThread

    node, pub, got = stream
    thread = PublishThread(pub, depth=50, start=False)  # held: nothing is published yet
    for k in range(55):
        thread.publish(_joint_state(k))
    thread.start()
    assert spin_until(node, lambda: len(got) == 50, 30), len(got)
    spin_until(node, lambda: False, 0.3)
    thread.close()
    assert [m.header.stamp.sec for m in got] == list(range(5, 55))
    assert thread.figures()["dropped"] == 5 and thread.figures()["queued_max"] == 50


def test_close_publishes_what_is_queued_then_takes_no_more(stream):
    from nao_common.ros_publish_thread import PublishThread

    node, pub, got = stream
    thread = PublishThread(pub, depth=100, start=False)
    for k in range(20):
        thread.publish(_joint_state(k))
    thread.start()
    thread.close(timeout_s=10.0)
    assert not thread._thread.is_alive()
    thread.publish(_joint_state(99))  # after the close: not published
    assert spin_until(node, lambda: len(got) >= 20, 20)
    spin_until(node, lambda: False, 0.3)
    assert [m.header.stamp.sec for m in got] == list(range(20))
    assert thread.figures()["published"] == 20
