"""nao_common.ros_executor.LeanExecutor: every kind of entity runs as under rclpy's executor.

Real rclpy nodes over DDS in this process (a domain of their own). Cost figures are not asserted
here: ``benchmarks/bench_ros_executor.py`` prints them.
"""

import time

import pytest


@pytest.fixture
def lean(rclpy_node):
    from nao_common.ros_executor import LeanExecutor

    executor = LeanExecutor(context=rclpy_node.context)
    executor.add_node(rclpy_node)
    yield rclpy_node, executor
    executor.shutdown(timeout_sec=0.0)


def _spin(executor, predicate, timeout_s=15.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not predicate():
        executor.spin_once(timeout_sec=0.05)
    return bool(predicate())


def test_every_message_of_a_burst_reaches_its_callback_in_order(lean):
    from std_msgs.msg import Int32

    node, executor = lean
    got, with_info = [], []
    node.create_subscription(Int32, "burst", lambda m: got.append(m.data), 500)
    node.create_subscription(Int32, "burst", lambda m, info: with_info.append(info), 500)
    pub = node.create_publisher(Int32, "burst", 500)
    assert _spin(executor, lambda: pub.get_subscription_count() == 2)
    for k in range(300):  # more than one wake-up takes (TAKE_LIMIT): the rest come next
        pub.publish(Int32(data=k))
    assert _spin(executor, lambda: len(got) == 300 and len(with_info) == 300)
    assert got == list(range(300))
    assert all(info["received_timestamp"] > 0 for info in with_info)


def test_timers_keep_their_rate_and_a_cancelled_timer_stays_quiet(lean):
    node, executor = lean
    ticks, quiet = [], []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    cancelled = node.create_timer(0.01, lambda: quiet.append(1))
    cancelled.cancel()
    assert _spin(executor, lambda: len(ticks) >= 100, timeout_s=20.0)
    rate_hz = (len(ticks) - 1) / (ticks[-1] - ticks[0])
    assert 50.0 < rate_hz < 110.0  # 100 Hz asked; a loaded machine may miss some, never add
    assert quiet == []


def test_services_clients_and_parameters_answer_across_nodes(lean):
    from rcl_interfaces.srv import SetParameters
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    node, executor = lean
    other = Node("lean_other", context=node.context)
    executor.add_node(other)
    other.declare_parameter("gain", 1.0)

    def answer(request, response):
        response.success, response.message = True, "done"
        return response

    other.create_service(Trigger, "lean_trigger", answer)
    trigger = node.create_client(Trigger, "lean_trigger")
    assert _spin(executor, trigger.service_is_ready)
    future = trigger.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=15.0)
    assert future.done() and future.result().message == "done"

    setter = node.create_client(SetParameters, "lean_other/set_parameters")
    assert _spin(executor, setter.service_is_ready)
    request = SetParameters.Request(parameters=[Parameter("gain", value=2.5).to_parameter_msg()])
    future = setter.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=15.0)
    assert future.result().results[0].successful
    assert other.get_parameter("gain").value == 2.5
    executor.remove_node(other)
    other.destroy_node()


def test_a_coroutine_callback_and_a_done_callback_run(lean):
    from std_msgs.msg import Int32

    node, executor = lean
    order = []

    async def on_message(msg):
        order.append(("callback", msg.data))

    node.create_subscription(Int32, "coroutine", on_message, 10)
    pub = node.create_publisher(Int32, "coroutine", 10)
    assert _spin(executor, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=7))
    task = executor.create_task(lambda: order.append(("task", 0)) or 42)
    task.add_done_callback(lambda f: order.append(("done", f.result())))
    assert _spin(executor, lambda: len(order) == 3)
    assert ("callback", 7) in order and ("task", 0) in order and ("done", 42) in order


def test_entities_added_and_destroyed_while_it_spins(lean):
    from std_msgs.msg import Int32

    node, executor = lean
    pub = node.create_publisher(Int32, "changing", 10)
    first, second = [], []
    sub = node.create_subscription(Int32, "changing", lambda m: first.append(m.data), 10)
    assert _spin(executor, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=1))
    assert _spin(executor, lambda: first == [1])
    node.destroy_subscription(sub)
    node.create_subscription(Int32, "changing", lambda m: second.append(m.data), 10)
    assert _spin(executor, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=2))
    assert _spin(executor, lambda: second == [2])
    assert first == [1]


def test_a_polled_subscription_is_left_to_its_owner(lean):
    from std_msgs.msg import Int32

    from nao_common.ros_polled import PolledCallbackGroup, never_called, take_all

    node, executor = lean
    polled = node.create_subscription(
        Int32, "left", never_called, 10, callback_group=PolledCallbackGroup()
    )
    pub = node.create_publisher(Int32, "left", 10)
    assert _spin(executor, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=3))
    got = []
    assert _spin(executor, lambda: got.extend(m.data for m, _ in take_all(polled)) or got == [3])


def test_an_exception_in_a_callback_reaches_the_spinner(lean):
    node, executor = lean

    def fail():
        raise RuntimeError("callback failed")

    node.create_timer(0.01, fail)
    with pytest.raises(RuntimeError, match="callback failed"):
        _spin(executor, lambda: False, timeout_s=5.0)


def test_shutdown_ends_spin_and_a_node_of_it_stops_cleanly(lean):
    import threading

    node, executor = lean
    spun = threading.Event()
    node.create_timer(0.01, spun.set)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    assert spun.wait(10.0)
    executor.shutdown(timeout_sec=0.0)
    thread.join(5.0)
    assert not thread.is_alive()
