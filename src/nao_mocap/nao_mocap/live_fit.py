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


def fit_arm(side: str, vectors: np.ndarray, nominal_scale: float, shoulder, margin_m: float):
    """(scale, offset (3,), feasible) of ``vectors`` (N, 3) inside ``side``'s workspace.

    The file path's rule (:func:`.retarget.reachable_as_it_is`): the arm-length mapping
    (``nominal_scale``, no offset) where the exact check finds the path so far reachable as it
    is, within the same tolerance; otherwise the shape-keeping fit, ``margin_m`` inside the
    field. The field alone cannot tell: a third of dumbbell_press's path lies within its 4 mm
    error of its boundary, and the fit's margin shrank it to 0.973 where the file path keeps it
    whole (24 Dec 2026)."""
    from .retarget import reachable_as_it_is
    from .shape_fit import fit_scale_offset

    field, k = _field(side), float(nominal_scale)
    vectors, shoulder = np.asarray(vectors, float), np.asarray(shoulder, float)
    nominal = shoulder + k * vectors
    if len(vectors) and reachable_as_it_is(_reachable(side), nominal, field) is not None:
        return k, np.zeros(3), True
    fit = fit_scale_offset(vectors, k, shoulder, field, margin_m)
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

    def submit(self, side: str, vectors, nominal_scale, shoulder, margin_m) -> None:
        self._pending[side] = self._pool.submit(
            fit_arm,
            side,
            np.asarray(vectors, float),
            float(nominal_scale),
            np.asarray(shoulder, float),
            float(margin_m),
        )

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
