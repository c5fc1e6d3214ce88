"""The shape-keeping fit of a live arm path, computed in a worker process (no ROS).

:func:`.shape_fit.fit_scale_offset` takes 50-300 ms of CPU (SLSQP from three starts, the
workspace field at 150 frames per step); in the thread that receives frames it would hold the
interpreter lock for that long, a stall of every frame behind it. It runs in one worker process
(``spawn``: the parent has DDS threads), which builds the arms' kinematics and workspace fields
once (the field's grid from its disk cache); :meth:`LiveFitter.submit` returns at once and
:meth:`LiveFitter.poll` hands the result over when it is there.
"""

from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

_FIELDS: dict = {}
_REACHABLE: dict = {}


def _field(side: str):
    if side not in _FIELDS:
        from nao_description.arm_kinematics import ArmKinematics

        from .workspace import workspace_distance

        _FIELDS[side] = workspace_distance(ArmKinematics(side))
    return _FIELDS[side]


def _reachable(side: str):
    if side not in _REACHABLE:
        from nao_description.arm_kinematics import ArmKinematics

        from .reachability import ReachableSet

        _REACHABLE[side] = ReachableSet(ArmKinematics(side))
    return _REACHABLE[side]


def _ignore_sigint() -> None:
    """The worker leaves stopping to its node (a Ctrl-C reaches the whole process group)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _warm_up(sides) -> bool:
    for side in sides:
        _field(side)
        _reachable(side)
    return True


@dataclass(frozen=True)
class FitRequest:
    """One arm's path so far to choose a fit for (:meth:`.live_retarget.LiveArm.wants_fit`).

    ``samples`` (N, 4): ``t_s`` and the shoulder-to-wrist vector ``v`` (torso, m), oldest
    first; ``judged_to_s``: the choice judges the path up to here; ``nominal_scale``: the
    arm-length ratio ``k``; ``shoulder``: NAO's shoulder (torso, m); ``margin_m``: the fit's
    margin inside the workspace field."""

    samples: np.ndarray
    judged_to_s: float
    nominal_scale: float
    shoulder: np.ndarray
    margin_m: float

    def path_to_judge(self) -> np.ndarray:
        """(M, 3): ``v`` low-passed as the file path's recording (its Butterworth at
        :data:`.preprocess.DEFAULT_CUTOFF_HZ`, forward-backward: the path so far is the past)
        up to ``judged_to_s``, where the filter has frames on both sides of each one.

        Why: the choice is the movement's, not the noise's. A karate punch with 1 mm of marker
        noise: its unfiltered path so far left NAO's reach by 1.09 mm, over the 1 mm
        tolerance, and was shrunk to 0.976; filtered to its newest frame, to 0.977; judged so,
        it lies within 0.62 mm and keeps its size, as the file path keeps it (24 Dec 2026)."""
        from .lowpass import lowpass_samples
        from .preprocess import DEFAULT_CUTOFF_HZ

        times, vectors = self.samples[:, 0], self.samples[:, 1:]
        smooth = lowpass_samples(times, vectors, DEFAULT_CUTOFF_HZ)
        judged = times <= self.judged_to_s
        return smooth[judged] if judged.any() else smooth


def fit_arm(side: str, request: FitRequest):
    """(scale, offset (3,), feasible) of ``request``'s path inside ``side``'s workspace.

    The file path's rule (:func:`.retarget.reachable_as_it_is`): the arm-length mapping
    (``nominal_scale``, no offset) where the exact check finds the path so far reachable as it
    is, within the same tolerance; otherwise the shape-keeping fit, ``margin_m`` inside the
    field. The field alone cannot tell: a third of dumbbell_press's path lies within its 4 mm
    error of its boundary, and the fit's margin shrank it to 0.973 where the file path keeps it
    whole (24 Dec 2026)."""
    from .retarget import reachable_as_it_is
    from .shape_fit import fit_scale_offset

    field, k = _field(side), float(request.nominal_scale)
    vectors, shoulder = request.path_to_judge(), np.asarray(request.shoulder, float)
    nominal = shoulder + k * vectors
    if len(vectors) and reachable_as_it_is(_reachable(side), nominal, field) is not None:
        return k, np.zeros(3), True
    fit = fit_scale_offset(vectors, k, shoulder, field, request.margin_m)
    return float(fit.scale), np.asarray(fit.offset_m, float), bool(fit.feasible)


class LiveFitter:
    """At most one fit per arm in flight; :meth:`poll` returns the finished ones."""

    def __init__(self, sides=("L", "R")):
        self._pool = ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn"), initializer=_ignore_sigint
        )
        self._warm = self._pool.submit(_warm_up, tuple(sides))
        self._pending: dict[str, Future] = {}

    def busy(self, side: str) -> bool:
        return side in self._pending

    def submit(self, side: str, request: FitRequest) -> None:
        self._pending[side] = self._pool.submit(fit_arm, side, request)

    def poll(self) -> dict:
        """{side: (scale, offset, feasible)} of the fits finished since the last call."""
        done = {}
        for side, future in list(self._pending.items()):
            if future.done():
                del self._pending[side]
                done[side] = future.result()
        return done

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
