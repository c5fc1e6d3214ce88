"""The cpg node over DDS: learning from published targets, take-over, live parameters,
perturbation recovery, model loading, refusal."""

import time

import numpy as np
import pytest

from conftest import spin_until

F_HZ = 1.25


def _limits():
    from nao_imitation_cpg.limits import arm_limits

    return arm_limits()


def demo_q(t_s):
    """The demonstration: two harmonics, per-joint phase, 10 % of each joint's range."""
    lim = _limits()
    mid, span = (lim.lower_rad + lim.upper_rad) / 2, lim.upper_rad - lim.lower_rad
    th = 2 * np.pi * F_HZ * t_s + 0.6 * np.arange(8)
    return mid + 0.1 * span * (np.sin(th) + 0.3 * np.cos(2 * th))


def led(signal, t_s):
    """``signal`` (a function of time, 8 joints) as cpg sends it once the network runs: each joint
    its command lead ahead (``command_lead_s``'s default, nao_imitation_cpg.lead)."""
    from nao_imitation_cpg.lead import COMMAND_LEAD_S

    return np.array([signal(t_s + lead)[j] for j, lead in enumerate(COMMAND_LEAD_S)])


def led_cycle(fit, n=2000):
    """The fit's cycle as cpg sends it at frequency_scale 1: joint j its lead ahead."""
    from nao_imitation_cpg.lead import COMMAND_LEAD_S

    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack(
        [
            fit.position_at_phase(theta + 2 * np.pi * fit.frequency_hz * lead)[:, j]
            for j, lead in enumerate(COMMAND_LEAD_S)
        ]
    )


class Probe:
    """Collects cpg/joint_commands and diagnostics; publishes targets; calls parameter services."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.srv import GetParameters, SetParameters
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64

        self.node, self.commands, self.diag = node, [], {}
        self.names = list(_limits().names)
        self.pub = node.create_publisher(JointState, "imitation/joint_targets", 10)
        self.perturb_pub = node.create_publisher(Float64, "cpg/perturb", 10)
        node.create_subscription(JointState, "cpg/joint_commands", self._on_cmd, 100)
        node.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, 10)
        self.set_client = node.create_client(SetParameters, "cpg/set_parameters")
        self.get_client = node.create_client(GetParameters, "cpg/get_parameters")
        self.publishing = False
        node.create_timer(0.02, self._publish)

    def _on_cmd(self, msg):
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.commands.append((stamp, np.array(msg.position), np.array(msg.velocity)))

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.endswith("cpg"):
                self.diag = {kv.key: kv.value for kv in status.values}
                self.diag["_message"] = status.message

    def _publish(self):
        if not self.publishing:
            return
        from sensor_msgs.msg import JointState

        msg = JointState()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.name, msg.position = self.names, demo_q(time.time()).tolist()
        self.pub.publish(msg)

    def spin(self, seconds):
        spin_until(self.node, lambda: False, seconds)

    def set_param(self, name, value):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        assert self.set_client.wait_for_service(timeout_sec=10)
        req = SetParameters.Request()
        req.parameters = [
            Parameter(
                name=name,
                value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
                ),
            )
        ]
        future = self.set_client.call_async(req)
        assert spin_until(self.node, future.done, 10)
        return future.result().results[0]

    def get_param(self, name):
        from rcl_interfaces.srv import GetParameters

        assert self.get_client.wait_for_service(timeout_sec=10)
        future = self.get_client.call_async(GetParameters.Request(names=[name]))
        assert spin_until(self.node, future.done, 10)
        return future.result().values[0].double_value

    def arrays(self, since=-np.inf):
        rows = [c for c in self.commands if c[0] >= since]
        return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def away_from_late_ticks(stamps_s, period_s):
    """The commands not in a late tick's recovery (by their stamps, cpg's own): after a tick
    over 1.5 periods late the limiter spreads the catch-up over the next ticks, for up to about
    twice the lateness (limits.py; offline, 80 ms late at 200 Hz: 24 ticks)."""
    recovering = np.zeros(stamps_s.size, dtype=bool)
    for i in np.flatnonzero(np.diff(stamps_s) > 2.5 * period_s):
        late_s = stamps_s[i + 1] - stamps_s[i]
        recovering |= (stamps_s > stamps_s[i]) & (stamps_s < stamps_s[i + 1] + 2 * late_s + 0.05)
    return ~recovering


def max_rate(t, q, dt_s):
    """Largest |change| / max(time between stamps, loop period) of any joint (rad/s): a jump in
    the commanded position shows up as a rate far above the movement's own speed."""
    return np.max(np.abs(np.diff(q, axis=0)) / np.maximum(np.diff(t), dt_s)[:, None])


def demo_speed():
    t = np.linspace(0, 1 / F_HZ, 500)
    q = np.array([demo_q(x) for x in t])
    return np.max(np.abs(np.diff(q, axis=0)) / (t[1] - t[0]))


def test_learns_from_targets_takes_over_in_phase_and_carries_on(ros_graph, rclpy_node, tmp_path):
    fit_path = tmp_path / "learned.yaml"
    proc = ros_graph.start(
        "nao_imitation_cpg",
        "cpg",
        params={"learn_seconds": 8.0, "fitter": "ls", "rate_hz": 100.0, "save_fit": str(fit_path)},
    )
    probe = Probe(rclpy_node)
    probe.publishing = True
    assert spin_until(rclpy_node, lambda: probe.diag.get("state") == "running", 40), ros_graph.log(
        proc
    )
    t_takeover = time.time()
    assert float(probe.diag["demonstration_s"]) < 7.5  # stopped early on 4 periods
    probe.spin(4.0)
    probe.publishing = False
    t_stop = time.time()
    probe.spin(2.0)
    t, q = probe.arrays()
    span = _limits().upper_rad - _limits().lower_rad
    # passed through while learning, then the network: no jump anywhere
    assert t[0] < t_takeover - 2.0
    t_switch = float(probe.diag["takeover_stamp_s"])
    learning = t < t_switch - 0.2
    err = np.abs(q[learning] - np.array([demo_q(x) for x in t[learning]])) / span
    assert np.median(err) < 0.01  # passed through
    # the switch (from the last passed-through command on) and the network: no faster than the
    # movement itself. The pass-through before it is not held to that: on a loaded machine this
    # test's own publisher stalls, and the pass-through then catches up at NAO's speed limit
    around = t >= t_switch - 0.015
    assert max_rate(t[around], q[around], 0.01) < 1.5 * demo_speed()
    rates = np.abs(np.diff(q, axis=0)) / np.maximum(np.diff(t), 0.01)[:, None]
    assert np.all(rates <= 1.05 * _limits().velocity_rad_s)  # nowhere beyond NAO's speed
    # in phase with the demonstration after take-over (compared at each command's stamp), once
    # the take-over's correction (the gap from the last passed-through command, fading with
    # tau_takeover_s) is gone: 0.5 s after the switch a CI run was still 6.6 % of range off (six
    # runs here: 0.2-0.5 %, fading with the correction); the switch itself is checked above
    from nao_imitation_cpg.oscillators import NetworkGains

    run = (t > t_switch + 3 * NetworkGains().tau_takeover_s) & (t < t_stop)
    # the commands lead the demonstration by the robot's lag (command_lead_s)
    err = np.abs(q[run] - np.array([led(demo_q, x) for x in t[run]])) / span
    assert np.percentile(err, 95) < 0.01, np.percentile(err, 95)
    # carries on after the demonstration stopped, still on the rhythm
    after = t > t_stop + 0.5
    assert after.sum() > 100
    assert np.ptp(q[after], axis=0).min() > 0.15 * span.min()
    assert spin_until(rclpy_node, fit_path.is_file, 3)
    assert float(probe.diag["fit.rmse_pct_max"]) < 1.0


def test_parameters_are_validated_and_take_effect_smoothly(ros_graph, rclpy_node, tmp_path):
    from nao_imitation_cpg.demonstration import prepare_demonstration
    from nao_imitation_cpg.fit_file import load_fit, save_fit
    from nao_imitation_cpg.fit_ls import fit_frequency_ls

    t = np.arange(0, 4, 0.01)
    demo = prepare_demonstration(t, np.array([demo_q(x) for x in t]), _limits().names)
    path = save_fit(fit_frequency_ls(demo), tmp_path / "fit.yaml")
    fit = load_fit(path)
    proc = ros_graph.start(
        "nao_imitation_cpg", "cpg", params={"model": str(path), "rate_hz": 200.0}
    )
    probe = Probe(rclpy_node)
    assert spin_until(rclpy_node, lambda: len(probe.commands) > 320, 20), ros_graph.log(proc)
    assert probe.diag.get("state") in (None, "running")
    # model loaded: the commands follow the fitted curve (whatever the phase: distance to the cycle)
    cycle = led_cycle(fit)  # each joint its command lead ahead
    span = _limits().upper_rad - _limits().lower_rad

    def off_cycle(q):
        d = np.abs(q[:, None, :] - cycle[None]) / span
        return np.min(np.max(d, axis=2), axis=1)

    # A tick that comes late leaves the cycle for a while: the limiter spreads its step over
    # the next ticks, joint by joint (limits.py). Offline, a tick 40 ms late at 200 Hz is 0.011
    # of range off for 3 ticks, one 80 ms late 0.030 for 24; two CI runs side by side held
    # over a tenth of the samples so (0.028 at the 90th percentile, 24 Dec 2026). So the bound
    # is on the samples away from a late tick (by its stamp, cpg's own), and on most of them
    assert spin_until(rclpy_node, lambda: len(probe.commands) > 420, 20), ros_graph.log(proc)
    t, q = probe.arrays()
    clean = off_cycle(q[20:])[away_from_late_ticks(t[20:], 1 / 200.0)]
    assert clean.size > 100, (clean.size, t.size)
    assert np.median(clean) < 0.002 and np.percentile(clean, 90) < 0.01, np.percentile(
        clean, [50, 90]
    )
    rates = np.abs(np.diff(q, axis=0)) / np.maximum(np.diff(t), 0.005)[:, None]
    assert np.all(rates <= 1.05 * _limits().velocity_rad_s)  # spread, never a jump

    bad = probe.set_param("frequency_scale", -1.0)
    assert not bad.successful and "frequency_scale" in bad.reason
    assert not probe.set_param("amplitude_scale", -0.5).successful
    assert probe.get_param("frequency_scale") == 1.0
    t_change = time.time()
    assert probe.set_param("frequency_scale", 1.6).successful
    assert probe.set_param("amplitude_scale", 0.5).successful
    probe.spin(3.0)
    t, q = probe.arrays(since=t_change - 1.0)
    assert max_rate(t, q, 0.005) < 1.6 * 1.5 * demo_speed()
    assert probe.diag["saturated.velocity_saturated"] == "0"
    late = t > t_change + 2.0
    assert np.allclose(np.ptp(q[late], axis=0), 0.5 * np.ptp(cycle, axis=0), rtol=0.05)
    # the period shrank by 1.6: count upward zero crossings of joint 0 about its offset
    x = q[late, 0] - fit.offsets_rad[0]
    crossings = t[late][1:][(x[:-1] < 0) & (x[1:] >= 0)]
    assert np.median(np.diff(crossings)) == pytest.approx(1 / (1.6 * fit.frequency_hz), rel=0.05)

    # perturbation: the commands leave the cycle and come back by themselves
    assert probe.set_param("amplitude_scale", 1.0).successful
    assert probe.set_param("frequency_scale", 1.0).successful
    probe.spin(2.5)
    from std_msgs.msg import Float64

    t_kick = time.time()
    probe.perturb_pub.publish(Float64(data=0.8))
    probe.spin(3.0)
    t, q = probe.arrays(since=t_kick)
    dist = off_cycle(q)
    # the kick was felt: the network jumps off its cycle, and the command limiter spreads that
    # jump at 0.5 degrees per tick beyond the motion, so the commands leave the cycle by about
    # 0.03 of range (0.0298 in one run, 23 Dec 2026) where the network leaves it further
    assert dist.max() > 0.02
    # back within one period, and on the cycle after it. A tick that comes late later on leaves
    # the cycle again for a few ticks (the limiter spreads its step, above), so the return is the
    # first time the commands stay within 0.01 for 0.1 s, and after one period most samples are
    # within it, none further off than an 80 ms late tick leaves them (0.030). On rclpy's stock
    # executor at load average 10-14 this test failed in 2 of 2 runs (0 of 2 on the lean one), the
    # last sample over 0.01 2.1 s after the kick in one (24 Dec 2026); the return itself took
    # 0.06-0.2 s in the runs traced.
    period_s = 1.0 / fit.frequency_hz
    within = dist <= 0.01
    k = int(np.searchsorted(t, t[0] + 0.1))  # samples in 0.1 s
    peak = int(np.argmax(dist))
    settled = [i for i in range(peak, len(t) - k) if within[i : i + k].all()]
    assert settled and t[settled[0]] - t_kick < period_s, dist  # back within one period
    after = t > t_kick + period_s
    assert np.percentile(dist[after], 90) < 0.01 and np.max(dist[after]) < 0.035

    # asked for more than NAO can do: refused, the reply naming the joint and the largest
    # feasible scale, which is then accepted and run inside the limits without saturating
    from nao_imitation_bringup.demo_schedule import largest_feasible

    lim = _limits()
    refused = probe.set_param("amplitude_scale", 3.0)
    assert not refused.successful and "beyond NAO" in refused.reason, refused.reason
    assert "rad/s" in refused.reason and "largest feasible" in refused.reason
    assert probe.get_param("amplitude_scale") == 1.0
    feasible = largest_feasible(refused.reason, "amplitude_scale")
    assert 1.0 < feasible < 3.0
    assert spin_until(
        rclpy_node, lambda: float(probe.diag.get("feasible.amplitude_scale_max", 0)) > 1, 3
    )
    assert float(probe.diag["feasible.amplitude_scale_max"]) == pytest.approx(feasible, abs=2e-3)
    saturated_before = int(probe.diag["saturated.velocity_saturated"])
    t_big = time.time()
    assert probe.set_param("amplitude_scale", feasible).successful
    assert not probe.set_param("frequency_scale", 1.2).successful  # now beyond at this amplitude
    # the scale's ramp, then a whole period (a shorter window sees part of the swing only)
    probe.spin(2.0 + 1.2 / fit.frequency_hz)
    t, q = probe.arrays(since=t_big)
    assert np.all(q >= lim.lower_rad) and np.all(q <= lim.upper_rad)
    rate = np.abs(np.diff(q, axis=0)) / np.maximum(np.diff(t), 1e-3)[:, None]
    assert np.all(rate <= lim.velocity_rad_s * 1.05)
    grown = np.ptp(q[t > t_big + 2.0], axis=0).max() / np.ptp(cycle, axis=0).max()
    assert grown > min(feasible, 1.5) / 1.05, (grown, feasible)
    probe.spin(1.5)
    assert int(probe.diag["saturated.velocity_saturated"]) == saturated_before


def test_a_non_periodic_demonstration_is_refused(ros_graph, rclpy_node):
    proc = ros_graph.start(
        "nao_imitation_cpg", "cpg", params={"learn_seconds": 3.0, "fitter": "ls"}
    )
    probe = Probe(rclpy_node)
    rng = np.random.default_rng(0)
    walk = [np.zeros(8)]
    from rclpy.duration import Duration
    from sensor_msgs.msg import JointState

    start = rclpy_node.get_clock().now()

    def publish_walk():
        # stamped as a capture at 50 Hz would be (a late timer under load makes no holes)
        walk.append(np.clip(walk[-1] + rng.normal(0, 0.02, 8), -0.3, 0.3))
        msg = JointState(
            name=probe.names,
            position=(walk[-1] + (_limits().lower_rad + _limits().upper_rad) / 2).tolist(),
        )
        msg.header.stamp = (start + Duration(nanoseconds=20_000_000 * len(walk))).to_msg()
        probe.pub.publish(msg)

    rclpy_node.create_timer(0.02, publish_walk)
    assert spin_until(rclpy_node, lambda: probe.diag.get("state") == "refused", 40), ros_graph.log(
        proc
    )
    assert "not periodic" in probe.diag.get("refusal", "")
    assert "refused" in probe.diag["_message"]
    assert "demonstration refused" in ros_graph.log(proc)
    assert proc.poll() is None


def test_after_the_take_over_the_network_follows_a_demonstrator_who_speeds_up(
    ros_graph, rclpy_node
):
    """The follower live, over DDS, with the default fitter (PSO in the worker process): the
    demonstration goes on after the take-over and its tempo rises by 15 %; the commands stay in
    step with it (compared at their stamps), the network's tempo becomes the new one."""
    from sensor_msgs.msg import JointState

    proc = ros_graph.start("nao_imitation_cpg", "cpg", params={"learn_seconds": 8.0})
    probe = Probe(rclpy_node)
    step = {"at_s": None}
    factor = 1.15

    def demo_phase_rad(t_s):
        if step["at_s"] is None or t_s < step["at_s"]:
            return 2 * np.pi * F_HZ * t_s
        return 2 * np.pi * F_HZ * (step["at_s"] + factor * (t_s - step["at_s"]))

    def demo_at(t_s):
        return demo_q(demo_phase_rad(t_s) / (2 * np.pi * F_HZ))

    def publish():
        now = rclpy_node.get_clock().now()
        msg = JointState(name=probe.names, position=demo_at(now.nanoseconds * 1e-9).tolist())
        msg.header.stamp = now.to_msg()
        probe.pub.publish(msg)

    rclpy_node.create_timer(0.01, publish)
    assert spin_until(rclpy_node, lambda: probe.diag.get("state") == "running", 60), ros_graph.log(
        proc
    )
    probe.spin(2.0)
    step["at_s"] = time.time()
    probe.spin(12.0)  # 17 periods of the new tempo
    t, q = probe.arrays(since=step["at_s"] + 6.0)
    span = _limits().upper_rad - _limits().lower_rad
    err = np.abs(q - np.array([led(demo_at, x) for x in t])) / span  # led by command_lead_s
    # the network alone would be a third of a cycle off per 2 periods by now (15 % faster);
    # judged away from late ticks, and 0.04 (0.0301 at the 95th percentile beside a CI run)
    err = err[away_from_late_ticks(t, 0.01)]
    assert err.shape[0] > 150, err.shape  # of ~600 over 8.6 periods; 271 beside two CI runs
    assert np.percentile(err, 95) < 0.04, np.percentile(err, 95)
    tempo_hz = float(probe.diag["follower.tempo_hz"])
    assert abs(tempo_hz / (factor * F_HZ) - 1.0) < 0.02, tempo_hz
    assert probe.diag["follower.state"] == "following", probe.diag


def test_while_learning_a_target_is_commanded_as_it_arrives_not_at_the_next_tick(
    ros_graph, rclpy_node
):
    """The pass-through sends each target as it comes (docs/layer2_cpg.md, *The pass-through
    while learning*). Targets on a slow ramp, every 13 ms (so they arrive at every phase of
    cpg's 10 ms tick): a command sent at once is the target itself; one sent at the next tick
    is the target extrapolated by the wait (0-13 ms), off by the ramp's slope times it. The
    figures asked are load-free: what each command is, not when it came."""
    from sensor_msgs.msg import JointState

    proc = ros_graph.start(
        "nao_imitation_cpg",
        "cpg",
        params={"learn_seconds": 600.0, "early_stop_periods": 0.0, "rate_hz": 100.0},
    )
    probe = Probe(rclpy_node)
    lim = _limits()
    mid, slope_rad_s = (lim.lower_rad + lim.upper_rad) / 2, 0.5
    start = {"s": None}
    sent = []

    def ramp(t_s):
        return mid + slope_rad_s * (t_s - start["s"]) * np.where(np.arange(8) % 2, 1.0, -1.0)

    def publish_ramp():
        now = rclpy_node.get_clock().now()
        t_s = now.nanoseconds * 1e-9
        start["s"] = start["s"] or t_s
        if t_s - start["s"] > 1.2:
            return
        msg = JointState(name=probe.names, position=ramp(t_s).tolist())
        msg.header.stamp = now.to_msg()
        probe.pub.publish(msg)
        sent.append((t_s, ramp(t_s)))

    assert spin_until(rclpy_node, lambda: probe.pub.get_subscription_count() > 0, 20)
    rclpy_node.create_timer(0.013, publish_ramp)
    assert spin_until(rclpy_node, lambda: start["s"] and len(sent) >= 92, 20), ros_graph.log(proc)
    probe.spin(0.5)
    assert probe.diag.get("state") == "learning", ros_graph.log(proc)
    t, q = probe.arrays()
    during = (t > sent[5][0]) & (t <= sent[-1][0])  # the ramp under way, before it stops
    targets = np.array([x for _, x in sent])
    # a command is a target when it equals one within the ramp's motion over 1.5 ms
    off = np.abs(q[during][:, None, :] - targets[None]).max(axis=2).min(axis=1)
    share = np.mean(off < slope_rad_s * 1.5e-3)
    # sent at the next tick, a command equals its target only where the wait was under 1.5 ms:
    # about 0.15 of them. A loaded machine delays the test's 13 ms timer past cpg's 1.5-period
    # fill-in, whose ticks are no targets (0.63 in a loaded CI run, 0.8-0.9 on a quiet one)
    assert share > 0.45, f"{share:.2f} of the commands were targets as they came"
    # one command per target (not the loop's 100 Hz beside them), each inside NAO's limits
    assert during.sum() < 1.2 * np.sum([(s > sent[5][0]) for s, _ in sent])
    rates = np.abs(np.diff(q, axis=0)) / np.maximum(np.diff(t), 0.01)[:, None]
    assert np.all(rates <= 1.05 * lim.velocity_rad_s)
    # the ramp stopped: the loop's ticks carry the commands on, every period
    after = t > sent[-1][0] + 0.1
    assert after.sum() >= 20 and np.median(np.diff(t[after])) == pytest.approx(0.01, abs=2e-3)
