"""Retargeting: the subject's wrist and elbow, relative to their shoulder, onto NAO's arm.

Per arm and frame, with ``R`` the subject's torso rotation (:mod:`.body_frame`), ``s, e, w`` the
subject's shoulder, elbow and wrist (lab, m) and ``S`` NAO's shoulder in ``torso``:

.. math::

    k = \\frac{r^{NAO}_{max}}
             {\\operatorname{median}_t \\lVert e - s \\rVert + \\operatorname{median}_t \\lVert w -
                e \\rVert}
    \\qquad
    W = S + k\\, R^T (w - s)
    \\qquad
    E = S + L^{NAO}_{upper} \\frac{R^T (e - s)}{\\lVert e - s \\rVert}

The wrist vector is scaled uniformly by the ratio of arm lengths — NAO's is its reach
``r_max`` (``ArmKinematics.reach_m``, the largest shoulder-wrist distance within the joint
limits: NAO's elbow offset keeps it just under the sum of its segments), the subject's is
measured from the markers, robust to noise and gaps by the medians — so the hand's path keeps
its shape and a straight human arm maps onto a straight NAO arm. The
elbow target keeps the direction of the subject's upper arm at NAO's upper-arm length (the
sphere NAO's elbow moves on): NAO's forearm is half its upper arm while a human's are about
equal, so the uniformly scaled elbow would lie inside that sphere. Elbow targets only help
an IK choose among solutions; they are not projected.

Reach modes (``reach_mode``). ``keep_shape`` (the default): per arm, the scale and offset of the
whole wrist path that keep it inside NAO's workspace, as near the arm-length targets as that
allows (:mod:`.shape_fit`): ``W = S + b + a R^T (w - s)`` with ``a <= k``. ``arm_length``: the
scale ``k`` alone. In both, a wrist target NAO still cannot reach is moved to the nearest
reachable point (:mod:`.reachability`) and counted; the shape distortion (the residual of the
best similar copy of the demonstrated path, :func:`.shape_fit.shape_distortion`) says how far
the targets are from the demonstrated movement's shape.

An arm the marker set does not capture is held or mirrored (:mod:`.absent_arm`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from nao_description.joint_table import SIDES

from .absent_arm import (
    ABSENT_ARM_MODES,
    DEFAULT_ABSENT_ARM,
    checked_posture,
    held_targets,
    mirrored,
    other_side,
)
from .body_frame import point_in_lab, to_torso, torso_rotation
from .errors import BadFieldError, MocapError
from .marker_set import MarkerSet
from .reachability import ReachableSet
from .recording import MarkerRecording
from .shape_fit import Distortion, ScaleOffset, fit_scale_offset, shape_distortion
from .workspace import workspace_distance

REACH_MODES = ("keep_shape", "arm_length")
SMALL_SCALE_RATIO = 0.5  # below: the fit shrank the movement so much the marker set is suspect
DEFAULT_REACH_MODE = "keep_shape"


@dataclass
class ArmFit:
    """How one arm's targets were made: ``source`` ``captured``, ``hold`` or ``mirror``; the
    scale and offset applied (``fit``); the shape distortion of the targets passed on
    (captured and mirrored arms); the posture held (``hold``) and whether it was clamped."""

    source: str
    reach_mode: str
    fit: ScaleOffset | None = None
    distortion: Distortion | None = None
    posture_rad: tuple | None = None
    posture_clamped: bool = False

    def warning(self) -> str:
        """Why these targets deserve a look ('' when they do not)."""
        if self.fit is None:
            return "the posture was clamped to the joint limits" if self.posture_clamped else ""
        if not self.fit.feasible:
            return "no scaled copy of the path fits NAO's workspace; the nearest was kept"
        if self.fit.scale_ratio < SMALL_SCALE_RATIO:
            return (
                f"the movement had to shrink to {100 * self.fit.scale_ratio:.0f} % of the "
                "arm-length size to fit NAO's reach: check the marker set's torso frame"
            )
        return ""

    def figures(self) -> dict:
        """Plain figures (for diagnostics and the run report)."""
        out = {"source": self.source}
        if self.fit is not None:
            out.update(
                reach_mode=self.reach_mode,
                scale_ratio=round(self.fit.scale_ratio, 4),
                offset_mm=round(float(np.linalg.norm(self.fit.offset_m)) * 1e3, 1),
                fit_feasible=self.fit.feasible,
            )
        if self.distortion is not None:
            out.update(
                distortion_rms_mm=round(self.distortion.rms_m * 1e3, 2),
                distortion_max_mm=round(self.distortion.max_m * 1e3, 2),
            )
        if self.posture_rad is not None:
            out.update(posture_rad=[round(float(x), 4) for x in self.posture_rad])
            out.update(posture_clamped=self.posture_clamped)
        return out


@dataclass
class ArmTargets:
    """Wrist and elbow targets of both NAO arms in ``torso`` [m], one row per capture frame.

    ``valid[side]`` is False where the frame has no target (markers missing after gap
    filling; rows are NaN there); ``unreachable[side]`` marks targets that were moved onto the
    reachable set. ``counts`` sums these up per side. ``markers_in_torso`` (T, M, 3) holds every
    marker in ``torso``, scaled and placed like the targets (see :func:`markers_in_nao_torso`).
    ``arm_fit[side]`` says how each arm's targets were made (:class:`ArmFit`); ``scale`` and
    ``subject_arm_length_m`` are the arm-length mapping's, for the captured arms.
    """

    times_s: np.ndarray
    wrist_in_torso: dict
    elbow_in_torso: dict
    valid: dict
    unreachable: dict
    scale: dict
    subject_arm_length_m: dict
    labels: list = field(default_factory=list)
    markers_in_torso: np.ndarray | None = None
    arm_fit: dict = field(default_factory=dict)
    reach_mode: str = DEFAULT_REACH_MODE

    @property
    def counts(self) -> dict:
        return {
            side: {
                "frames": int(len(self.times_s)),
                "valid": int(self.valid[side].sum()),
                "missing": int((~self.valid[side]).sum()),
                "unreachable": int(self.unreachable[side].sum()),
            }
            for side in SIDES
        }

    def figures(self) -> dict:
        """Per arm: the counts and :meth:`ArmFit.figures` (for diagnostics and the report)."""
        return {
            side: {**self.counts[side], **self.arm_fit[side].figures()} for side in self.arm_fit
        }

    def diagnostics(self) -> dict:
        """Flat ``{key: value}`` for ``marker_replay``'s diagnostics (and the run report, which
        reads them back from the recording): ``reach_mode``, and per arm ``arm.<side>.source``
        (captured / hold / mirror), ``.targets``, ``.projected``, ``.scale_ratio``,
        ``.offset_mm``, ``.distortion_rms_mm``, ``.distortion_max_mm``, ``.posture_rad``,
        ``.warning``."""
        out = {"reach_mode": self.reach_mode}
        for side, figures in self.figures().items():
            fit = self.arm_fit[side]
            out[f"arm.{side}.source"] = figures["source"]
            out[f"arm.{side}.targets"] = figures["valid"]
            out[f"arm.{side}.projected"] = figures["unreachable"]
            for key in ("scale_ratio", "offset_mm", "distortion_rms_mm", "distortion_max_mm"):
                if key in figures:
                    out[f"arm.{side}.{key}"] = figures[key]
            if fit.posture_rad is not None:
                out[f"arm.{side}.posture_rad"] = " ".join(f"{x:.4f}" for x in fit.posture_rad)
            if fit.warning():
                out[f"arm.{side}.warning"] = fit.warning()
        return out


def default_arms() -> dict:
    from nao_description.arm_kinematics import ArmKinematics

    return {side: ArmKinematics(side) for side in SIDES}


def retarget(
    recording: MarkerRecording,
    marker_set: MarkerSet,
    arms: dict | None = None,
    reachable: dict | None = None,
    reach_mode: str = DEFAULT_REACH_MODE,
    absent_arm: str = DEFAULT_ABSENT_ARM,
    absent_posture_rad=None,
    subject: str = "",
) -> ArmTargets:
    """:class:`ArmTargets` for ``recording`` (preprocessed already) through ``marker_set``.

    ``arms``: ``{"L": ArmKinematics("L"), "R": ...}`` (built when None); ``reachable``: a
    :class:`ReachableSet` per side (built from ``arms`` when None; building one takes ~0.2 s).
    ``reach_mode``: ``keep_shape`` or ``arm_length`` (module docstring). For a one-arm marker
    set, ``absent_arm`` ``hold`` (``absent_posture_rad``: 4 joint angles, None = the resting
    posture) or ``mirror``. ``subject``: the subject prefix to use where labels of several
    subjects match (:meth:`MarkerSet.resolve`).
    """
    if reach_mode not in REACH_MODES:
        raise BadFieldError(None, "reach_mode", reach_mode, f"one of {', '.join(REACH_MODES)}")
    if absent_arm not in ABSENT_ARM_MODES:
        raise BadFieldError(None, "absent_arm", absent_arm, f"one of {', '.join(ABSENT_ARM_MODES)}")
    marker_set = marker_set.resolve(recording, subject)
    captured = marker_set.captured_sides
    arms = arms or default_arms()
    projected_sides = SIDES if absent_arm == "mirror" else captured
    reachable = dict(reachable or {})
    for side in projected_sides:
        if side not in reachable:  # (setdefault would build one even where it is given)
            reachable[side] = ReachableSet(arms[side])
    rotation = torso_rotation(recording, marker_set)
    points = {
        side: {
            joint: point_in_lab(recording, spec, rotation)
            for joint, spec in marker_set.arms[side].items()
        }
        for side in captured
    }
    out = {
        name: {}
        for name in ("wrist", "elbow", "valid", "unreachable", "scale", "length", "vectors")
    }
    fits = {}
    for side in captured:
        fits[side] = _retarget_arm(
            recording, rotation, points[side], arms[side], reachable[side], side, out, reach_mode
        )
    for side in (s for s in SIDES if s not in captured):
        fits[side] = _absent_arm(
            side, absent_arm, absent_posture_rad, arms[side], reachable, recording, out, fits
        )
    scale_mean = float(np.mean([out["scale"][s] for s in captured]))
    markers = markers_in_nao_torso(recording, rotation, points, arms, scale_mean)
    return ArmTargets(
        recording.times_s,
        out["wrist"],
        out["elbow"],
        out["valid"],
        out["unreachable"],
        out["scale"],
        out["length"],
        list(recording.labels),
        markers,
        fits,
        reach_mode,
    )


def _retarget_arm(recording, rotation, p, arm, reachable_set, side, out, reach_mode) -> ArmFit:
    length_m = subject_arm_length_m(p["shoulder"], p["elbow"], p["wrist"])
    if not np.isfinite(length_m) or length_m <= 0:
        raise MocapError(
            f"arm {side}: shoulder, elbow and wrist are never present together, "
            "so the subject's arm length cannot be measured",
            recording.source,
        )
    k = arm.reach_m / length_m
    shoulder = np.asarray(arm.shoulder_in_torso)
    vectors = to_torso(rotation, p["wrist"] - p["shoulder"])
    upper = to_torso(rotation, p["elbow"] - p["shoulder"])
    with np.errstate(invalid="ignore", divide="ignore"):
        elbow = shoulder + arm.upper_arm_length_m * upper / np.linalg.norm(
            upper, axis=1, keepdims=True
        )
    valid = np.isfinite(vectors).all(axis=1) & np.isfinite(elbow).all(axis=1)
    fit = ScaleOffset(k, np.zeros(3), k)
    nominal = fit.apply(shoulder, vectors[valid])
    if reach_mode == "keep_shape":
        projection = reachable_as_it_is(reachable_set, nominal)
    else:
        projection = _project(reachable_set, nominal)
    if projection is None:
        field = workspace_distance(arm)
        fit = fit_scale_offset(vectors[valid], k, shoulder, field)
        projection = _project(reachable_set, fit.apply(shoulder, vectors[valid]), field)
    moved, points = projection
    wrist = fit.apply(shoulder, vectors)
    wrist[~valid], elbow[~valid] = np.nan, np.nan
    unreachable = np.zeros(len(wrist), dtype=bool)
    wrist[valid] = points
    unreachable[valid] = moved
    out["wrist"][side], out["elbow"][side], out["valid"][side] = wrist, elbow, valid
    out["unreachable"][side], out["scale"][side], out["length"][side] = unreachable, k, length_m
    out["vectors"][side] = vectors
    return ArmFit("captured", reach_mode, fit, shape_distortion(wrist, vectors))


SURELY_INSIDE_M = 0.01  # this deep inside the workspace field: reachable (its error is ~4 mm)
PROBE_FRAMES = 100  # frames of the arm-length path projected first, to see whether it fits


def reachable_as_it_is(reachable_set, points: np.ndarray, field=None):
    """(moved (N,), points (N, 3)) of the exact projection of ``points`` (an arm-length path in
    ``torso``) where it moves none of them, so the path keeps its size; None where NAO cannot
    reach some point (the shape-keeping fit is due). The rule of both paths: the file path's
    whole recording, and the live path's path so far (:func:`.live_fit.fit_arm`), with the same
    :data:`.reachability.DEFAULT_TOLERANCE_M`. ``field``: as :func:`_project`."""
    # a path that leaves the workspace mostly does so at many frames: a sample of it tells
    # before the whole of it is projected (a target outside costs the projection's every step)
    probe = points[:: max(1, len(points) // PROBE_FRAMES)]
    if len(probe) and reachable_set.project(probe).moved.any():
        return None
    moved, projected = _project(reachable_set, points, field)
    return None if moved.any() else (moved, projected)


def _project(reachable_set, points: np.ndarray, field=None):
    """(moved (N,), points (N, 3)) of the exact projection (:class:`ReachableSet`); with a
    workspace ``field`` the points lying surely inside it are passed on as they are, unprojected
    (the projection's cost, ~0.2 ms a point, is then paid near the boundary only). Without one
    (the path as the arm-length mapping puts it, checked before any field is built) every point
    is projected: the field is built only for a path that needs the fit."""
    points = np.array(points, dtype=float)
    moved = np.zeros(len(points), dtype=bool)
    near = (
        np.ones(len(points), bool)
        if field is None
        else field.signed_distance_m(points) > -SURELY_INSIDE_M
    )
    projection = reachable_set.project(points[near])
    points[near] = projection.points_in_torso
    moved[near] = projection.moved
    return moved, points


def _absent_arm(side, mode, posture_rad, arm, reachable, recording, out, fits) -> ArmFit:
    """Targets of the arm the marker set does not capture (module :mod:`.absent_arm`)."""
    n = recording.n_frames
    if mode == "hold":
        posture, clamped = checked_posture(side, posture_rad)
        wrist, elbow = held_targets(arm, posture, n)
        out["wrist"][side], out["elbow"][side] = wrist, elbow
        out["valid"][side], out["unreachable"][side] = np.ones(n, bool), np.zeros(n, bool)
        return ArmFit(
            "hold", fits[other_side(side)].reach_mode, None, None, tuple(posture), clamped
        )
    source = other_side(side)
    wrist, elbow = mirrored(out["wrist"][source]), mirrored(out["elbow"][source])
    valid = out["valid"][source].copy()
    unreachable = np.zeros(n, dtype=bool)
    projection = reachable[side].project(wrist[valid])
    wrist[valid] = projection.points_in_torso
    unreachable[valid] = projection.moved
    out["wrist"][side], out["elbow"][side] = wrist, elbow
    out["valid"][side], out["unreachable"][side] = valid, unreachable
    captured = fits[source]
    fit = None
    if captured.fit is not None:
        fit = ScaleOffset(
            captured.fit.scale,
            mirrored(captured.fit.offset_m),
            captured.fit.nominal_scale,
            captured.fit.feasible,
        )
    distortion = shape_distortion(wrist, mirrored(out["vectors"][source]))
    return ArmFit("mirror", captured.reach_mode, fit, distortion)


def subject_arm_length_m(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> float:
    """Median shoulder-elbow plus median elbow-wrist distance [m] over the frames with both."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        upper = np.nanmedian(np.linalg.norm(elbow - shoulder, axis=1))
        fore = np.nanmedian(np.linalg.norm(wrist - elbow, axis=1))
    return float(upper + fore)


def markers_in_nao_torso(recording, rotation, points, arms, scale: float) -> np.ndarray:
    """(T, M, 3) every marker in ``torso``: ``C + k R^T (p - c)``, with ``c`` the midpoint of
    the subject's shoulders, ``C`` that of NAO's, ``k`` the mean of the arms' scales — the
    subject shrunk to NAO's size and standing where NAO stands. For a one-arm capture ``c`` and
    ``C`` are the captured arm's shoulders."""
    sides = list(points)
    centre = np.mean([points[s]["shoulder"] for s in sides], axis=0)
    nao_centre = np.mean([np.asarray(arms[s].shoulder_in_torso) for s in sides], axis=0)
    relative = recording.positions_m - centre[:, None, :]
    return nao_centre + scale * to_torso(rotation, relative)
