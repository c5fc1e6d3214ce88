"""``mocap_stream``: live motion capture as NAO arm targets, frame by frame.

Sources (``url``): ``qtm://HOST[:PORT]`` (Qualisys QTM through ``qtm-rt``),
``natnet://HOST[:PORT]`` (OptiTrack Motive through ``natnet``), ``topic:NAME`` (a
``mocap4r2_msgs/Markers`` topic: Vicon's ROS 2 route, VRPN, any mocap4r2 driver). Publishes
exactly what ``marker_replay`` publishes, per frame: ``left_wrist/target``,
``right_wrist/target``, ``left_elbow/target``, ``right_elbow/target`` (PoseStamped in
``torso``) and ``mocap/markers``, with the marker set applied the same way (presets, subject
prefixes, one arm) and the retargeting made causal (:mod:`nao_mocap.live_retarget`).

Stamps: the capture system's clock mapped onto this node's (:mod:`nao_mocap.capture_clock`;
offset and latency in the diagnostics); frame numbers checked, dropped frames counted and
logged, a restarted server's new measurement recognised; labels from the server. A lost server
is retried every ``retry_s`` with a log line; the graph keeps running. The source is opened
once the listeners named in ``wait_for_nodes`` and the links of ``wait_for_links`` are there
(the launch scripts' gate), so the first mirrored frames reach the robot. The service
``~/end_demonstration`` (std_srvs/Trigger) ends the demonstration: no more targets are published
(``mocap/markers`` go on), so cpg carries on alone and the director's schedule starts, as when
the stream goes idle. Frames are processed and published in the source's thread, as they come.
"""

from __future__ import annotations

import threading

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_srvs.srv import Trigger

from nao_common.diagnostics import NodeDiagnostics
from nao_common.node_main import run_node
from nao_common.parameters import (
    WAIT_FOR_LINKS,
    WAIT_FOR_NODES,
    WAIT_TIMEOUT_S,
    Param,
    declare_parameters,
    non_empty,
)
from nao_common.readiness import ListenersMissing
from nao_common.scheduling import requested_scheduling, take_precedence

from . import MocapError, load_marker_set
from .absent_arm import ABSENT_ARM_MODES, posture_problem
from .capture_clock import DEFAULT_DRIFT_PPM, CaptureClock, FrameNumbers
from .live_fit import LiveFitter
from .live_retarget import DEFAULT_CALIBRATION_S, LiveRetargeter
from .live_sources import open_source, parse_source_url
from .retarget import DEFAULT_ABSENT_ARM, DEFAULT_REACH_MODE, REACH_MODES, default_arms
from .ros_arm_targets import ArmTargetPublishers
from .ros_mocap_messages import MarkerArraySerializer


def _url_problem(value) -> str | None:
    try:
        parse_source_url(str(value))
    except ValueError as err:
        return str(err)
    return None


PARAMS = (
    Param(
        "url",
        "",
        "The live source: qtm://HOST[:PORT], natnet://HOST[:PORT] or topic:NAME "
        "(mocap4r2_msgs/Markers).",
        read_only=True,
        check=_url_problem,
        required=True,
    ),
    Param(
        "marker_set",
        "nao_demo",
        "Marker-set YAML path, or the name of a bundled preset.",
        read_only=True,
        check=non_empty,
    ),
    Param("frame_id", "torso", "Frame of the published targets.", read_only=True, check=non_empty),
    Param(
        "reach_mode",
        DEFAULT_REACH_MODE,
        "keep_shape (a scale and offset per arm that widen as the path grows, blended without "
        "jumps) or arm_length (targets out of reach moved to the nearest reachable point).",
        read_only=True,
        choices=REACH_MODES,
    ),
    Param(
        "absent_arm",
        DEFAULT_ABSENT_ARM,
        "For a one-arm marker set, the other arm: hold or mirror.",
        read_only=True,
        choices=ABSENT_ARM_MODES,
    ),
    Param(
        "absent_arm_posture_rad",
        Parameter.Type.DOUBLE_ARRAY,
        "The held arm's ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll [rad]; empty: resting.",
        read_only=True,
        check=posture_problem,
    ),
    Param("subject", "", "Subject prefix to use where labels of several match.", read_only=True),
    Param(
        "calibration_s",
        DEFAULT_CALIBRATION_S,
        "Frames gathered per arm before its first target: its arm length and first fit [s].",
        read_only=True,
        range=(0.1, 60.0),
    ),
    Param(
        "calibration",
        "",
        "A calibration recording of the subject (any file marker_replay reads): the arm "
        "lengths and first fits from it, no calibration phase (empty: calibrate live).",
        read_only=True,
    ),
    Param(
        "retry_s", 0.5, "Retry a lost source this often [s].", read_only=True, range=(0.05, 60.0)
    ),
    Param(
        "stall_s",
        1.0,
        "NatNet: no frame for this long is a lost server [s].",
        read_only=True,
        range=(0.2, 60.0),
    ),
    Param(
        "drift_ppm",
        DEFAULT_DRIFT_PPM,
        "How fast the clock offset may rise [ppm].",
        read_only=True,
        range=(0.0, 100000.0),
    ),
    WAIT_FOR_NODES,
    WAIT_FOR_LINKS,
    WAIT_TIMEOUT_S,
)


class MocapStreamNode(Node):
    def __init__(self):
        super().__init__("mocap_stream")
        p = self.p = declare_parameters(self, PARAMS)
        self.url = parse_source_url(p["url"])
        self.frame_id = p["frame_id"]
        marker_set = load_marker_set(p["marker_set"])
        posture = list(p["absent_arm_posture_rad"] or []) or None
        self.retarget = LiveRetargeter(
            marker_set,
            default_arms(),
            p["reach_mode"],
            p["absent_arm"],
            posture,
            p["subject"],
            p["calibration_s"],
        )
        if p["calibration"]:
            self.retarget.calibrate_from_file(p["calibration"])
        # frames come on the source's threads, fits on the executor's: a fit is taken between
        # two frames, never while one is retargeted (a frame that read a fit half replaced
        # would jump; a path read while a frame grows it would fail)
        self._retarget_lock = threading.Lock()
        self.fitter = (
            LiveFitter(self.retarget.captured) if p["reach_mode"] == "keep_shape" else None
        )
        self.clock_map, self.numbers = CaptureClock(p["drift_ppm"]), FrameNumbers()
        self.outputs = ArmTargetPublishers(
            self, self.frame_id, p["wait_for_nodes"], p["wait_for_links"], p["wait_timeout_s"]
        )
        self.markers_cdr = None
        self.demonstrating = True
        self.create_service(Trigger, "~/end_demonstration", self._end_demonstration)
        self.diag = NodeDiagnostics(self)
        self.diag.state = "waiting"
        self.diag.set("source", str(self.url))
        self.diag.add_figures(self._figures)
        self.source, self._waited = None, 0
        self.gate_timer = self.create_timer(0.1, self._open_when_ready)
        self.create_timer(0.05, self._poll_fits)
        self.get_logger().info(f"mocap_stream: {self.url}, marker set {marker_set.name}")

    # --- start -----------------------------------------------------------------------------
    def _open_when_ready(self) -> None:
        try:
            if not self.outputs.gate.check():
                self._waited += 1
                if self._waited % 100 == 0:  # every 10 s
                    missing = ", ".join(self.outputs.gate.missing())
                    self.get_logger().info(f"waiting to open {self.url} for: {missing}")
                return
        except ListenersMissing as err:
            self.diag.state, self.diag.error = "gave_up", str(err)
            self.get_logger().error(f"not streaming {self.url}: {err}")
            self.gate_timer.cancel()
            return
        self.gate_timer.cancel()
        self.diag.state = "connecting"
        if self.url.scheme == "topic":
            from .ros_mocap4r2 import subscribe_markers

            self.source = subscribe_markers(self, self.url.topic, self._on_frame, self._on_labels)
        else:
            self.source = open_source(
                self.url,
                self._on_frame,
                self._on_labels,
                self._on_log,
                self._now_s,
                retry_s=self.p["retry_s"],
                stall_s=self.p["stall_s"],
            )
            self.source.start()

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_log(self, level: str, text: str) -> None:
        if level == "warn":  # (rclpy keeps one severity per call site)
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
            # the client's threads started since the node took its scheduling (reset-on-fork
            # leaves new threads at the normal priority): they take it too
            spec = requested_scheduling("mocap_stream")
            if spec is not None:
                self.get_logger().info(f"its source's threads at {take_precedence(spec)}")
        self.diag.state = "streaming" if self.source and self.source.connected else "reconnecting"

    def _on_labels(self, labels) -> None:
        try:
            self.retarget.set_labels(labels)
        except MocapError as err:
            self.diag.state, self.diag.error = "bad_labels", str(err)
            self.get_logger().error(f"{self.url}: {err}")
            return
        self.diag.error = None
        self.markers_cdr = MarkerArraySerializer(labels, self.frame_id)
        self.get_logger().info(f"{self.url}: {len(labels)} labels, the marker set resolved")

    def _end_demonstration(self, _request, response):
        self.demonstrating = False
        response.success, response.message = True, "demonstration ended: no more targets"
        self.get_logger().info("demonstration ended on request: the robot carries on alone")
        return response

    # --- frames ----------------------------------------------------------------------------
    def _on_frame(self, frame) -> None:
        verdict = self.numbers.check(frame.number, frame.capture_time_s)
        if verdict == "refused":
            self.diag.count(
                "frames_out_of_order",
                f"{self.url}: frame {frame.number} refused (not after the last)",
            )
            return
        if verdict == "new_epoch":
            self.clock_map.reset()
            self.get_logger().warning(
                f"{self.url}: a new measurement (frame numbers and clock started again): the "
                "clock offset is estimated afresh"
            )
        elif verdict.startswith("dropped:"):
            n = int(verdict.split(":")[1])
            self.diag.count(
                "dropped_frames",
                f"{self.url}: {n} frame(s) missing before frame "
                f"{frame.number} (dropped by the source)",
                n,
            )
        if self.markers_cdr is None:
            return
        problem = self.clock_map.check(frame.capture_time_s, frame.arrival_s)
        if problem is not None:
            self.diag.count(
                "bad_capture_time", f"{self.url}: frame {frame.number}: {problem}; frame ignored"
            )
            return
        self.diag.state = "streaming"
        stamp_s = self.clock_map.stamp_s(frame.capture_time_s, frame.arrival_s)
        stamp = Time(nanoseconds=int(round(stamp_s * 1e9))).to_msg()
        with self._retarget_lock:
            out = self.retarget.frame(stamp_s, frame.positions_m)
        if self.demonstrating:
            for side in ("L", "R"):
                self.outputs.publish_arm(
                    side, out.wrist[side], out.elbow[side], out.unreachable[side], stamp
                )
        if out.markers_in_torso is not None:
            self.outputs.publish_markers(self.markers_cdr, out.markers_in_torso, stamp)
        self.outputs.count_frame()

    def _poll_fits(self) -> None:
        if self.fitter is None:
            return
        now, done = self._now_s(), self.fitter.poll()
        with self._retarget_lock:
            changed = {
                side: self.retarget.live[side].new_fit(now, scale, offset, feasible)
                for side, (scale, offset, feasible) in done.items()
            }
            requests = {
                side: arm.wants_fit()
                for side, arm in self.retarget.live.items()
                if not self.fitter.busy(side)
            }
        for side, (scale, offset, feasible) in done.items():
            if not changed[side]:
                continue
            arm = self.retarget.live[side]
            self.get_logger().info(
                f"arm {side}: fit {arm.refits}: scale {scale / arm.k:.3f} of the arm-length "
                f"mapping, offset {1e3 * float((offset**2).sum()) ** 0.5:.1f} mm"
                f"{'' if feasible else ' (no copy fits: the nearest is used)'}"
            )
        for side, request in requests.items():
            if request is not None:
                self.fitter.submit(side, request)

    def _figures(self) -> dict:
        out = self.outputs.figures()
        out.update(self.numbers.figures())
        out.update(self.clock_map.figures())
        out.update(self.retarget.figures())
        out["demonstrating"] = self.demonstrating
        if self.source is not None:
            out.update(self.source.figures())
            if getattr(self.source, "rate_hz", None):
                out["rate_hz"] = self.source.rate_hz
        return out

    def destroy_node(self):
        if getattr(self, "source", None) is not None:
            self.source.stop()
        if getattr(self, "fitter", None) is not None:
            self.fitter.close()
        return super().destroy_node()


def main(args=None):
    return run_node(MocapStreamNode, "mocap_stream", args, startup_errors=(MocapError,))


if __name__ == "__main__":
    raise SystemExit(main())
