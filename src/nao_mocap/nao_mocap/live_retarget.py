"""Retargeting without the future: a live stream's frames to NAO wrist and elbow targets, one
frame at a time (no ROS).

The file path (:mod:`.retarget`) sees the whole recording: the subject's arm length is a median
over it, gaps are filled by splines through both sides, and ``keep_shape`` fits one scale and
offset to the whole wrist path. Live, only the frames so far exist. Per arm:

1. **Calibration** (``calibration_s`` of frames with shoulder, elbow and wrist present, 1 s by
   default, or a calibration recording given with ``calibration``): the arm-length ratio
   ``k = r_max / (median |e - s| + median |w - e|)`` over those frames, then frozen; the first
   fit (step 3) on the calibration frames' path. No target is published for any captured arm
   until every captured arm has both (about 1.3 s: the robot stays where it is): the IK pairs
   the two arms' targets by stamp, and a frame with one arm's target alone never becomes joint
   targets. The arms' first fits come from the worker one after the other, each when the node
   polls it: a frame between them had the left wrist's target alone (``bench_live.py`` at
   200 Hz lost one frame of 3,000 so, 24 Dec 2026: the node took the two fits 0.3-0.7 ms
   apart, about a tenth of a 200 Hz frame's 5 ms).
2. **Targets**, each frame (``v = R^T (w - s)``, ``R`` the torso frame of that frame):
   ``W = S + b(t) + a(t) v``; a target more than the field's error (``margin_m``, 4 mm)
   outside NAO's workspace field is moved onto that band's edge along the field's gradient
   (:func:`field_project`) and counted; ``E`` as in the file path.
3. **A fit that widens as the path grows** (``keep_shape``). ``(a, b)`` is the file path's
   choice over the path seen so far (a sample of it, one frame in ``HISTORY_STEP_S``, the last
   ``HISTORY_S``, low-passed as the file path's recording: :class:`.live_fit.FitRequest`): the
   arm-length mapping ``(k, 0)`` where the exact check finds that path reachable as it is,
   within 1 mm (:func:`.retarget.reachable_as_it_is`), else its shape-keeping fit
   (:func:`.shape_fit.fit_scale_offset`). Whenever a target lies outside the field (the path
   left what the current fit keeps inside, or came within the field's error of NAO's reach),
   the choice is made again (at most once in ``RECHECK_S``) in a worker process
   (:mod:`.live_fit`), and the new ``(a', b')`` replaces the old one gradually, linearly over
   ``BLEND_S``:

   .. math:: (a, b)(t) = (a_0, b_0) + \\min(1, (t - t_r) / T_b)\\,\\big((a', b') - (a_0, b_0)\\big)

   so the targets never jump: the extra wrist speed of the blend is at most
   ``(|\\Delta b| + |\\Delta a| |v|) / T_b``. Since every refit keeps all the frames the last
   one kept plus the new ones, the movement only shrinks and moves as far as the path so far
   demands, as in the file path's fit of a path of that extent. ``arm_length``: ``a = k``,
   ``b = 0``, never refitted.

What the file path fills and the live path cannot: a joint point made of several markers with
some missing is corrected by each present marker's last offset from the point (held, where the
file path interpolates it between the complete frames on both sides); a point with none of its
markers present has no target that frame (no spline through the future). No low-pass: the
file path's is zero-lag (forward-backward), a causal one delays the movement (``cutoff_hz`` of
``mocap_stream``: a 2nd-order Butterworth, about ``0.23 / f_c`` s at low frequencies).

Reported per arm (the keys of :meth:`.ArmTargets.diagnostics`, for the run report): the targets,
the share projected, the current scale ratio and offset, the refits, and the shape distortion of
everything published so far against one similar copy of the demonstrated path (the closed-form
residual of :func:`.shape_fit.shape_distortion`, from running sums), RMS; its max is the largest
projection (the rest of the residual comes from the refits, which change the copy over time).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nao_description.joint_table import SIDES

from .absent_arm import checked_posture, held_targets, mirrored, other_side
from .live_fit import FitRequest
from .marker_set import AXES, MarkerSet, PointSpec, match_label
from .retarget import DEFAULT_REACH_MODE
from .shape_fit import DEFAULT_MARGIN_M
from .workspace import workspace_distance

DEFAULT_CALIBRATION_S = 1.0
BLEND_S = 0.5
HISTORY_STEP_S = 0.02
HISTORY_S = 60.0
RECHECK_S = 0.5  # the fit's choice is made again at most this often (each costs the worker)
SETTLE_S = 0.25  # a frame is judged once the low-pass has this much of the path after it


PROJECTION_STEPS = 4


def field_project(field_, point: np.ndarray, band_m: float) -> tuple[np.ndarray, float, float]:
    """(point, how far it was moved [m], its field distance ``d`` [m]): a point more than
    ``band_m`` outside the workspace field (``d > band_m``) moved along the field's gradient
    onto its ``band_m`` level set (Newton steps on ``d``, at most ``PROJECTION_STEPS``); any
    other passed on as it is (moved 0).

    Why not the exact projection (:class:`.ReachableSet`, the file path's final check): one point
    at a time it took 5-100 ms on this 2-core machine (60 damped-least-squares steps from 10
    starts, the Jacobian by batched forward kinematics; measured on karate_punch, 24 Dec 2026),
    where a frame has 5-10 ms. Why a band outside the field: the field's error is about a voxel
    (4 mm), so a point that near its boundary may be reachable, and the file path passes such a
    point on unchanged; the worker's exact check (:func:`.live_fit.fit_arm`) decides, and the
    IK reaches as near as it can meanwhile. Onto the band's edge, not inside it: the move is
    continuous in the point (a point just past the edge moves just as far)."""
    d0 = float(field_.signed_distance_m(point[None])[0])
    if d0 <= band_m:
        return point, 0.0, d0
    d, start, p = d0, point.copy(), point.copy()
    for _ in range(PROJECTION_STEPS):
        g = field_.gradient(p[None])[0]
        g2 = float(g @ g)
        if g2 < 1e-12:
            break
        p = p - (d - band_m) * g / g2
        d = float(field_.signed_distance_m(p[None])[0])
        if d <= band_m + 1e-4:
            break
    return p, float(np.linalg.norm(p - start)), d0


class CausalPoint:
    """A body point from the markers present in one frame (the mean of its labels + offset)."""

    def __init__(self, spec: PointSpec, index: dict):
        self.spec = spec
        self.indices = np.array([index[label] for label in spec.labels])
        self.offsets: np.ndarray | None = None  # each label's last offset from the mean (lab)

    def value(self, positions: np.ndarray, rotation: np.ndarray | None) -> np.ndarray | None:
        p = positions[self.indices]
        present = np.isfinite(p).all(axis=1)
        if not present.any():
            return None
        if present.all():
            mean = p.mean(axis=0)
            self.offsets = p - mean
        elif self.offsets is not None:
            mean = (p[present] - self.offsets[present]).mean(axis=0)
        else:
            mean = p[present].mean(axis=0)
        if self.spec.has_offset:
            if rotation is None:
                return None
            mean = mean + rotation @ np.asarray(self.spec.offset_in_torso_m)
        return mean


def _unit(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


class CausalTorso:
    """The torso rotation ``R_lab_torso`` of one frame (:func:`.body_frame.torso_rotation`)."""

    def __init__(self, marker_set: MarkerSet, index: dict):
        ms = marker_set
        self.primary = (
            ms.primary.axis,
            CausalPoint(ms.primary.start, index),
            CausalPoint(ms.primary.end, index),
        )
        s = ms.secondary
        self.secondary_axis, self.lab = s.axis, None if s.lab is None else np.asarray(s.lab, float)
        self.secondary = (
            None if s.lab is not None else (CausalPoint(s.start, index), CausalPoint(s.end, index))
        )

    def rotation(self, positions: np.ndarray) -> np.ndarray | None:
        axis_p, start, end = self.primary
        a, b = start.value(positions, None), end.value(positions, None)
        if a is None or b is None:
            return None
        e_p = _unit(b - a)
        if self.lab is not None:
            d = self.lab
        else:
            c, e = (p.value(positions, None) for p in self.secondary)
            if c is None or e is None:
                return None
            d = e - c
        if e_p is None:
            return None
        e_s = _unit(d - (d @ e_p) * e_p)
        if e_s is None:
            return None
        axes = {axis_p: e_p, self.secondary_axis: e_s}
        third = next(x for x in AXES if x not in axes)
        i, j = AXES.index(axis_p), AXES.index(self.secondary_axis)
        axes[third] = (1.0 if (j - i) % 3 == 1 else -1.0) * np.cross(e_p, e_s)
        return np.column_stack([axes["x"], axes["y"], axes["z"]])


@dataclass
class _Sums:
    """Running sums for the closed-form distortion of :func:`.shape_fit.shape_distortion`."""

    n: int = 0
    ref_p: np.ndarray | None = None
    ref_v: np.ndarray | None = None
    sp: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sv: np.ndarray = field(default_factory=lambda: np.zeros(3))
    spp: float = 0.0
    svv: float = 0.0
    spv: float = 0.0

    def add(self, p, v) -> None:
        if self.ref_p is None:
            self.ref_p, self.ref_v = p.copy(), v.copy()
        p, v = p - self.ref_p, v - self.ref_v  # shifted: no cancellation in the sums
        self.n += 1
        self.sp += p
        self.sv += v
        self.spp += float(p @ p)
        self.svv += float(v @ v)
        self.spv += float(p @ v)

    def rms_m(self) -> float:
        if self.n < 2:
            return 0.0
        pbar, vbar = self.sp / self.n, self.sv / self.n
        cpp = self.spp - self.n * float(pbar @ pbar)
        cvv = self.svv - self.n * float(vbar @ vbar)
        cpv = self.spv - self.n * float(pbar @ vbar)
        rss = cpp - (cpv * cpv / cvv if cvv > 1e-18 else 0.0)
        return float(np.sqrt(max(rss, 0.0) / self.n))


class LiveArm:
    """One captured arm's calibration, fit and targets (module docstring)."""

    def __init__(self, side, arm, field_, reach_mode, calibration_s, margin_m):
        self.side, self.arm, self.field = side, arm, field_
        self.shoulder = np.asarray(arm.shoulder_in_torso, float)
        self.reach_mode, self.calibration_s, self.margin_m = reach_mode, calibration_s, margin_m
        self.k: float | None = None
        self.fit_from = self.fit_to = None  # (a, b)
        self.blend_start_s = -np.inf
        self._lengths: list = []
        self._calibration_start_s: float | None = None
        self._path = np.zeros((int(HISTORY_S / HISTORY_STEP_S), 4))  # a ring of (t_s, v)
        self._path_count = 0
        self._last_history_s = -np.inf
        self._outside_s = np.inf  # the first target outside the field no choice has judged
        self._last_outside_s = -np.inf
        self._submitted_s = -np.inf
        self.targets = self.projected = self.refits = 0
        self.projected_max_m = 0.0
        self.sums = _Sums()
        self.feasible = True

    @property
    def state(self) -> str:
        if self.k is None:
            return "calibrating"
        return "fitting" if self.fit_to is None else "tracking"

    def calibrate_from(self, k: float, scale: float, offset_m) -> None:
        """Calibrated from a recording: ``k`` and its fit's ``(a, b)``."""
        self.k, self.fit_to = float(k), (float(scale), np.asarray(offset_m, float))
        self.fit_from = self.fit_to

    def fit_at(self, t_s: float):
        a1, b1 = self.fit_to
        a0, b0 = self.fit_from
        x = min(1.0, max(0.0, (t_s - self.blend_start_s) / BLEND_S))
        return a0 + x * (a1 - a0), b0 + x * (b1 - b0)

    def new_fit(self, t_s: float, scale: float, offset_m, feasible: bool) -> bool:
        """The worker's choice for the path so far; whether it changed the fit. The same as the
        one in force (the exact check kept the arm-length mapping again) is no refit."""
        if self.fit_to is not None and scale == self.fit_to[0]:
            if np.array_equal(np.asarray(offset_m, float), self.fit_to[1]):
                self.feasible = feasible
                return False
        self.fit_from = self.fit_to if self.fit_to is None else self.fit_at(t_s)
        if self.fit_from is None:
            self.fit_from = (float(scale), np.asarray(offset_m, float))
        self.fit_to = (float(scale), np.asarray(offset_m, float))
        self.blend_start_s, self.feasible = t_s, feasible
        self.refits += 1
        return True

    def path_so_far(self) -> np.ndarray:
        """(N, 4): the sampled path's ``t_s`` and ``v`` (torso, m), oldest first."""
        n = len(self._path)
        if self._path_count <= n:
            return self._path[: self._path_count].copy()
        i = self._path_count % n
        return np.concatenate([self._path[i:], self._path[:i]])

    def wants_fit(self) -> FitRequest | None:
        """The path so far to choose a fit for (:class:`.live_fit.FitRequest`: low-passed and
        judged up to ``SETTLE_S`` before its newest frame, in the worker), when a choice is
        due: the first, or a target outside the field that no choice has judged, once
        ``SETTLE_S`` of the path after it is in; at most one in ``RECHECK_S``. The caller
        submits it. A copy of the ring, so it holds a frame up by microseconds."""
        if self.k is None or self.reach_mode != "keep_shape" or not self._path_count:
            return None
        latest = self._last_history_s
        if self.fit_to is not None:
            if latest - self._outside_s < SETTLE_S or latest - self._submitted_s < RECHECK_S:
                return None
        self._submitted_s, judged_to_s = latest, latest - SETTLE_S
        # a target outside since then is judged by the next choice
        self._outside_s = judged_to_s if self._last_outside_s > judged_to_s else np.inf
        return FitRequest(
            self.path_so_far(), judged_to_s, self.k, self.shoulder.copy(), self.margin_m
        )

    def _calibrate(self, t_s, upper_m, fore_m, v) -> None:
        if self._calibration_start_s is None:
            self._calibration_start_s = t_s
        self._lengths.append((upper_m, fore_m))
        if t_s - self._calibration_start_s >= self.calibration_s and len(self._lengths) >= 8:
            upper, fore = np.median(np.asarray(self._lengths), axis=0)
            self.k = self.arm.reach_m / float(upper + fore)
            if self.reach_mode == "arm_length":
                self.fit_from = self.fit_to = (self.k, np.zeros(3))

    def frame(self, t_s, s, e, w, rotation, publish: bool = True):
        """(wrist, elbow, projected) in ``torso`` for one frame, or None (no target yet);
        ``publish`` False: the frame calibrates and joins the path, and gives no target."""
        v = rotation.T @ (w - s)
        upper = rotation.T @ (e - s)
        if t_s - self._last_history_s >= HISTORY_STEP_S - 1e-6:  # every n-th frame, evenly
            self._path[self._path_count % len(self._path)] = (t_s, *v)
            self._path_count += 1
            self._last_history_s = t_s
        if self.k is None:
            self._calibrate(t_s, np.linalg.norm(e - s), np.linalg.norm(w - e), v)
            return None
        if self.fit_to is None or not publish:
            return None
        a, b = self.fit_at(t_s)
        wrist, moved_m, d_m = field_project(self.field, self.shoulder + b + a * v, self.margin_m)
        moved = moved_m > 0.0
        if moved:
            self.projected += 1
            self.projected_max_m = max(self.projected_max_m, moved_m)
        if d_m > 0.0:  # outside the field: the exact check (and a refit) is due
            self._outside_s = min(self._outside_s, t_s)
            self._last_outside_s = t_s
        norm = float(np.linalg.norm(upper))
        if norm < 1e-9:
            return None
        elbow = self.shoulder + self.arm.upper_arm_length_m * upper / norm
        self.targets += 1
        self.sums.add(wrist, v)
        return wrist, elbow, moved

    def figures(self) -> dict:
        out = {
            "source": "captured",
            "state": self.state,
            "targets": self.targets,
            "projected": self.projected,
            "refits": self.refits,
        }
        if self.fit_to is not None and self.k:
            a, b = self.fit_to
            out.update(
                scale_ratio=round(a / self.k, 4),
                offset_mm=round(float(np.linalg.norm(b)) * 1e3, 1),
                fit_feasible=self.feasible,
            )
            out.update(
                distortion_rms_mm=round(self.sums.rms_m() * 1e3, 2),
                distortion_max_mm=round(self.projected_max_m * 1e3, 2),
            )
        return out


@dataclass
class LiveTargets:
    """One frame's targets: per side ``wrist``/``elbow`` (3,) in ``torso`` or None."""

    wrist: dict
    elbow: dict
    unreachable: dict
    markers_in_torso: np.ndarray | None


class LiveRetargeter:
    """Frames of the server's ``labels`` to :class:`LiveTargets`, through ``marker_set``."""

    def __init__(
        self,
        marker_set: MarkerSet,
        arms: dict,
        reach_mode: str = DEFAULT_REACH_MODE,
        absent_arm: str = "hold",
        absent_posture_rad=None,
        subject: str = "",
        calibration_s: float = DEFAULT_CALIBRATION_S,
        margin_m: float = DEFAULT_MARGIN_M,
    ):
        self.marker_set, self.arms_kin, self.subject = marker_set, arms, subject
        self.reach_mode, self.absent_arm = reach_mode, absent_arm
        self.captured = marker_set.captured_sides
        projected = SIDES if absent_arm == "mirror" else self.captured
        self.fields = {side: workspace_distance(arms[side]) for side in projected}
        self.live = {
            side: LiveArm(side, arms[side], self.fields[side], reach_mode, calibration_s, margin_m)
            for side in self.captured
        }
        self.held = {}
        for side in (s for s in SIDES if s not in self.captured):
            if absent_arm == "hold":
                posture, self.posture_clamped = checked_posture(side, absent_posture_rad)
                wrist, elbow = held_targets(arms[side], posture, 1)
                self.held[side] = (wrist[0], elbow[0], tuple(posture))
        self.labels: list[str] = []
        self._torso = None

    def set_labels(self, labels) -> None:
        """Resolve the marker set against the server's labels (prefixes, ``subject``); raises
        :class:`.UnknownLabelError` / :class:`.AmbiguousLabelError` naming the label."""
        view = _Labels(list(labels))
        mapping = {}
        for point in self.marker_set.points():
            for label in point.labels:
                mapping[label] = match_label(
                    label, view, self.subject, point.field, self.marker_set.source
                )
        index = {label: view.labels.index(target) for label, target in mapping.items()}
        self.labels = view.labels
        self._torso = CausalTorso(self.marker_set, index)
        self._points = {
            side: {j: CausalPoint(spec, index) for j, spec in self.marker_set.arms[side].items()}
            for side in self.captured
        }

    def calibrate_from_file(self, path) -> None:
        """Arm lengths and first fits from a calibration recording (the file path's
        :func:`.targets_from_file`, same marker set and reach mode): no calibration phase."""
        from .files import resolve_recording_path
        from .targets import targets_from_file

        targets, _, _ = targets_from_file(
            resolve_recording_path(path),
            self.marker_set,
            reach_mode=self.reach_mode,
            subject=self.subject,
        )
        for side, arm in self.live.items():
            fit = targets.arm_fit[side].fit
            k = targets.scale[side]
            arm.calibrate_from(k, fit.scale if fit else k, fit.offset_m if fit else (0, 0, 0))

    def k_mean(self) -> float:
        ks = [arm.k for arm in self.live.values() if arm.k]
        return float(np.mean(ks)) if ks else 0.27

    def frame(self, t_s: float, positions_m: np.ndarray) -> LiveTargets:
        wrist, elbow, moved = (
            dict.fromkeys(SIDES),
            dict.fromkeys(SIDES),
            dict.fromkeys(SIDES, False),
        )
        rotation = self._torso.rotation(positions_m)
        shoulders = []
        # the captured arms' targets start together (module docstring, step 1)
        ready = all(arm.fit_to is not None for arm in self.live.values())
        for side, arm in self.live.items():
            if rotation is None:
                continue
            p = {j: pt.value(positions_m, rotation) for j, pt in self._points[side].items()}
            if p["shoulder"] is not None:
                shoulders.append((side, p["shoulder"]))
            if any(x is None for x in p.values()):
                continue
            out = arm.frame(t_s, p["shoulder"], p["elbow"], p["wrist"], rotation, ready)
            if out is not None:
                wrist[side], elbow[side], moved[side] = out
        for side in (s for s in SIDES if s not in self.captured):
            if side in self.held:
                wrist[side], elbow[side] = self.held[side][0], self.held[side][1]
            elif wrist[other_side(side)] is not None:
                w, moved_m, _ = field_project(
                    self.fields[side], mirrored(wrist[other_side(side)]), DEFAULT_MARGIN_M
                )
                moved[side] = moved_m > 0.0
                wrist[side], elbow[side] = w, mirrored(elbow[other_side(side)])
        markers = None
        if rotation is not None and shoulders:
            centre = np.mean([p for _, p in shoulders], axis=0)
            nao_centre = np.mean([self.arms_kin[s].shoulder_in_torso for s, _ in shoulders], axis=0)
            markers = nao_centre + self.k_mean() * (positions_m - centre) @ rotation
        return LiveTargets(wrist, elbow, moved, markers)

    def figures(self) -> dict:
        """Flat keys as :meth:`.ArmTargets.diagnostics` (``reach_mode``, ``arm.<side>.*``)."""
        out = {"reach_mode": self.reach_mode}
        for side, arm in self.live.items():
            for key, value in arm.figures().items():
                out[f"arm.{side}.{key}"] = value
        for side in SIDES:
            if side in self.held:
                out[f"arm.{side}.source"] = "hold"
                out[f"arm.{side}.posture_rad"] = " ".join(f"{x:.4f}" for x in self.held[side][2])
            elif side not in self.live:
                out[f"arm.{side}.source"] = "mirror"
        return out


class _Labels:
    """The label view :func:`.marker_set.match_label` needs of a recording."""

    def __init__(self, labels):
        self.labels, self.source = labels, "the server's labels"
        self._set = set(labels)

    def has(self, label: str) -> bool:
        return label in self._set
