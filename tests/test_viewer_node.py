"""foxglove_server as a real node, with a real WebSocket client speaking foxglove.sdk.v1
(``websockets``): the graph's topics at their rates, latched topics for late clients, cpg's
parameters set through cpg's own service (its refusals reaching the client), localhost only."""

from __future__ import annotations

import asyncio
import re
import time
from pathlib import Path

import pytest
import websockets
from rcl_interfaces.srv import GetParameters
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from nao_description import joint_table
from nao_viewer.ws_client import FoxgloveClient

from conftest import REPO_ROOT, spin_until

KARATE_FIT = REPO_ROOT / "tests" / "data" / "karate_fit.yaml"
URL_LINE = re.compile(r"Foxglove WebSocket server on (ws://[\d.]+:\d+)")


def _url(ros_graph, proc, timeout_s: float = 40.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        match = URL_LINE.search(ros_graph.log(proc))
        if match:
            return match.group(1)
        assert proc.poll() is None, ros_graph.log(proc)
        time.sleep(0.2)
    raise AssertionError(f"no server URL in the log:\n{ros_graph.log(proc)}")


def _listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, /proc/net/tcp's) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, port_hex = local.rsplit(":", 1)
            if state == "0A" and int(port_hex, 16) == port:  # 0A: LISTEN
                found.add(address)
    return found


def test_a_client_gets_the_topics_at_their_rates_and_the_latched_ones_late(ros_graph, rclpy_node):
    server = ros_graph.start("nao_viewer", "foxglove_server", params={"port": 0})
    rsp = ros_graph.start("nao_robot_state", "robot_state_publisher")
    states = rclpy_node.create_publisher(JointState, "joint_states", 500)
    url = _url(ros_graph, server)
    port = int(url.rsplit(":", 1)[1])
    assert _listening_addresses(port) == {"0100007F"}, "bound to 127.0.0.1 only"
    assert spin_until(rclpy_node, lambda: states.get_subscription_count() > 0, 40)
    names = joint_table.joint_names()
    home = joint_table.home_posture()

    async def scenario():
        async with FoxgloveClient(url) as client:
            wanted = ("/tf", "/joint_states", "/tf_static", "/robot_description")
            assert await client.pump_until(lambda: set(wanted) <= set(client.channels), 30), sorted(
                client.channels
            )
            assert "parameters" in client.server_info["capabilities"]
            assert "clientPublish" not in client.server_info["capabilities"]
            tf = client.channels["/tf"]
            assert (tf["encoding"], tf["schemaName"], tf["schemaEncoding"]) == (
                "cdr",
                "tf2_msgs/msg/TFMessage",
                "ros2msg",
            )
            await client.subscribe(wanted)
            await client.pump(1.5)  # the on-demand subscriptions match
            sent = []
            t0 = time.monotonic()
            for k in range(300):  # 3 s at 100 Hz
                msg = JointState(name=list(names), position=[home[n] for n in names])
                msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + k, 0
                states.publish(msg)
                sent.append(1000 + k)
                await client.pump(max(0.0, t0 + 0.01 * (k + 1) - time.monotonic()))
            await client.pump(1.0)
            # the latched ones come once their subscriptions match (slower on a loaded machine:
            # beside two CI runs none had come 5.5 s after subscribing)
            await client.pump_until(
                lambda: client.of("/tf_static") and client.of("/robot_description"), 20
            )
            # a second client, connected after everything was published, gets the latched ones
            async with FoxgloveClient(url) as late:
                await late.pump_until(lambda: set(wanted) <= set(late.channels), 10)
                await late.subscribe(["/tf_static", "/robot_description"])
                await late.pump_until(
                    lambda: late.of("/tf_static") and late.of("/robot_description"), 10
                )
                late_static = late.of("/tf_static")
            return client, sent, late_static

    client, sent, late_static = asyncio.run(scenario())
    joint_stamps = [
        deserialize_message(r.data, JointState).header.stamp.sec for r in client.of("/joint_states")
    ]
    tf_stamps = [
        deserialize_message(r.data, TFMessage).transforms[0].header.stamp.sec
        for r in client.of("/tf")
    ]
    # at their rates: every message published while subscribed came, in order
    assert [s for s in joint_stamps if s >= 1000] == sent
    assert [s for s in tf_stamps if s >= 1000] == sent
    arrived = [r.arrived_ns for r in client.of("/tf")][-300:]
    rate_hz = (len(arrived) - 1) / ((arrived[-1] - arrived[0]) * 1e-9)
    assert 70.0 < rate_hz < 130.0, rate_hz
    static = deserialize_message(client.of("/tf_static")[0].data, TFMessage)
    assert {t.child_frame_id for t in static.transforms} >= {"LSole", "torso", "mocap_lab"}
    description = deserialize_message(client.of("/robot_description")[0].data, String)
    assert description.data.startswith("<?xml") and "LWristYaw" in description.data
    assert late_static and late_static[0].data == client.of("/tf_static")[0].data
    assert server.poll() is None and rsp.poll() is None


def test_the_older_subprotocol_is_refused(ros_graph):
    server = ros_graph.start("nao_viewer", "foxglove_server", params={"port": 0})
    url = _url(ros_graph, server)

    async def connect():
        async with websockets.connect(url, subprotocols=["foxglove.websocket.v1"]):
            pass

    with pytest.raises(websockets.exceptions.InvalidStatus, match="400"):
        asyncio.run(connect())


def test_cpgs_parameters_are_set_through_its_service_with_its_refusals(ros_graph, rclpy_node):
    cpg = ros_graph.start("nao_imitation_cpg", "cpg", params={"model": str(KARATE_FIT)})
    server = ros_graph.start("nao_viewer", "foxglove_server", params={"port": 0})
    url = _url(ros_graph, server)
    get = rclpy_node.create_client(GetParameters, "cpg/get_parameters")
    assert spin_until(rclpy_node, get.service_is_ready, 40), ros_graph.log(cpg)

    def cpg_value(name):
        future = get.call_async(GetParameters.Request(names=[name]))
        assert spin_until(rclpy_node, future.done, 10)
        return future.result().values[0].double_value

    async def scenario():
        async with FoxgloveClient(url) as client:
            names = ["/cpg.amplitude_scale", "/cpg.frequency_scale"]
            await client.subscribe_parameter_updates(names)

            async def ask(request_id):
                await client.get_parameters([], request_id)
                await client.pump_until(lambda: client.reply(request_id) is not None, 5)
                return {p["name"]: p["value"] for p in client.reply(request_id)["parameters"]}

            values = {}
            for k in range(100):  # until the server has read cpg's values
                values = await ask(f"get{k}")
                if len(values) == 2:
                    break
                await client.pump(0.3)
            await client.set_parameters({"/cpg.amplitude_scale": 0.8}, "ok")
            await client.pump_until(lambda: client.reply("ok") is not None, 10)
            await client.set_parameters({"/cpg.amplitude_scale": 3.0}, "beyond")
            await client.pump_until(
                lambda: client.reply("beyond") is not None and client.statuses, 10
            )
            return client, values

    client, values = asyncio.run(scenario())
    assert values == {"/cpg.amplitude_scale": 1.0, "/cpg.frequency_scale": 1.0}
    assert client.reply("ok")["parameters"] == [
        {"name": "/cpg.amplitude_scale", "type": "float64", "value": 0.8}
    ]
    assert cpg_value("amplitude_scale") == 0.8  # cpg itself took it
    # beyond NAO: cpg refuses (its reason names the joint and the largest feasible scale),
    # the reply holds the value cpg kept, and the refusal reaches the client as a status
    assert client.reply("beyond")["parameters"][0]["value"] == 0.8
    assert cpg_value("amplitude_scale") == 0.8
    (status,) = client.statuses
    assert "beyond NAO" in status["message"] and "largest feasible" in status["message"]
    assert server.poll() is None and cpg.poll() is None
