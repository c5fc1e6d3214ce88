"""NAO's reachable wrist set and the projection of targets onto it.

NAO's wrist workspace is not a ball: the joint limits cut it (e.g. ShoulderRoll allows the
left arm only 18 deg inwards, ElbowRoll bends one way only). Membership and the nearest
reachable point are found in two steps:

1. a dense sample of the workspace: ``n_samples`` configurations drawn uniformly within the
   joint limits (seeded), their wrists by forward kinematics, indexed by ``scipy.spatial.cKDTree``;
2. from the configurations of the ``k`` nearest samples, a few projected damped-least-squares
   steps on the wrist error (Wampler 1986; Buss, *Introduction to inverse kinematics with
   Jacobian transpose, pseudoinverse and damped least squares methods*, 2004)

   .. math:: \\Delta q = J^T (J J^T + \\lambda^2 I)^{-1} (p^* - p(q)), \\quad
             q \\leftarrow \\mathrm{clip}(q + \\Delta q, q_{lo}, q_{hi})

   (joints at a limit the step pushes against are frozen and the step recomputed without them)

   with the Jacobian by central differences of the batched forward kinematics (one vectorised
   call per joint and sign for every target at once; Pinocchio's Jacobian is one configuration
   per call). The best of the ``k`` starts is kept.

A target whose remaining error is below ``tolerance_m`` counts as reachable; any other is
replaced by the wrist of the refined configuration — a reachable point, the nearest one found
(locally nearest: the steps descend the distance from the nearest samples) — and counted as
moved. Reachable targets the steps reach within ``tolerance_m / 100`` are passed on unchanged;
the others (at most ``tolerance_m`` outside the exact workspace) are snapped to the refined
wrist as well, without being counted, so that every point passed on is exactly reachable and
the IK downstream is not left to converge toward a point off its workspace.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

DEFAULT_SAMPLES = 100_000
# within 1 mm is reachable: the capture's noise, not the movement (an unfiltered live dumbbell
# press lay up to 0.63 mm outside, its file path's low-passed copy under 0.1 mm, 24 Dec 2026)
DEFAULT_TOLERANCE_M = 1e-3


@dataclass
class Projection:
    points_in_torso: np.ndarray  # (N, 3) reachable points [m]
    moved: np.ndarray  # (N,) True where the target was not reachable and was moved
    distance_m: np.ndarray  # (N,) how far each target was moved (0 when reachable)
    q_rad: np.ndarray  # (N, 4) a configuration reaching each returned point


class ReachableSet:
    """Wrist positions one NAO arm can reach (``arm``: a ``kinematics.ArmKinematics``)."""

    def __init__(
        self,
        arm,
        n_samples: int = DEFAULT_SAMPLES,
        seed: int = 0,
        tolerance_m: float = DEFAULT_TOLERANCE_M,
        iterations: int = 60,
        damping_m: float = 3e-3,
        starts: int = 10,
    ):
        rng = np.random.default_rng(seed)
        self.arm = arm
        self.lower_rad = np.asarray(arm.lower_rad, dtype=float)
        self.upper_rad = np.asarray(arm.upper_rad, dtype=float)
        self.q_samples = rng.uniform(self.lower_rad, self.upper_rad, size=(n_samples, 4))
        self.wrist_samples = arm.wrist_in_torso(self.q_samples)
        self.tree = cKDTree(self.wrist_samples)
        self.tolerance_m = tolerance_m
        self.iterations = iterations
        self.damping_m = damping_m
        self.starts = starts

    def project(self, targets_in_torso: np.ndarray) -> Projection:
        """Project (N, 3) finite targets [m] onto the reachable set."""
        targets = np.asarray(targets_in_torso, dtype=float).reshape(-1, 3)
        n = len(targets)
        if n == 0:
            return Projection(targets.copy(), np.zeros(0, bool), np.zeros(0), np.zeros((0, 4)))
        _, nearest = self.tree.query(targets, k=self.starts)
        nearest = np.asarray(nearest).reshape(n, -1)
        q = self.q_samples[nearest.reshape(-1)]
        goal = np.repeat(targets, nearest.shape[1], axis=0)
        q = self._refine(q, goal)
        error = np.linalg.norm(self.arm.wrist_in_torso(q) - goal, axis=1).reshape(n, -1)
        best = np.argmin(error, axis=1)
        q_best = q.reshape(n, -1, 4)[np.arange(n), best]
        residual_m = error[np.arange(n), best]
        moved = residual_m > self.tolerance_m
        # targets within the tolerance but not reached exactly (just outside the workspace) are
        # snapped too, so every returned point is the wrist of a configuration within limits
        snapped = residual_m > self.tolerance_m * 1e-2
        points = np.where(snapped[:, None], self.arm.wrist_in_torso(q_best), targets)
        return Projection(points, moved, np.where(moved, residual_m, 0.0), q_best)

    def contains(self, targets_in_torso: np.ndarray) -> np.ndarray:
        return ~self.project(targets_in_torso).moved

    def _refine(self, q: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Projected DLS steps from ``q`` (N, 4) towards ``goal`` (N, 3); the best ``q`` seen per
        row.

        Rows stop once within a hundredth of the tolerance or once stalled, so the cost follows
        the hard rows.
        """
        eye = np.eye(3) * self.damping_m**2
        q = q.copy()
        best_q = q.copy()
        best_error = np.full(len(q), np.inf)
        previous = np.full(len(q), np.inf)
        active = np.arange(len(q))
        for _ in range(self.iterations + 1):
            qa = q[active]
            error = goal[active] - self.arm.wrist_in_torso(qa)
            norm = np.linalg.norm(error, axis=1)
            better = norm < best_error[active]
            best_q[active[better]], best_error[active[better]] = qa[better], norm[better]
            # a row stops once converged or stalled (improving by less than 0.1 um a step)
            keep = (norm >= self.tolerance_m * 1e-2) & (previous[active] - norm > 1e-7)
            previous[active] = norm
            active, qa, error = active[keep], qa[keep], error[keep]
            if len(active) == 0:
                break
            jac = self._jacobian(qa)  # (n, 3, 4)
            step = _dls_step(jac, error, eye)
            # joints at a limit that the step pushes further out are frozen and the step
            # recomputed without them (an active set), so the others still move
            blocked = ((qa <= self.lower_rad + 1e-12) & (step < 0)) | (
                (qa >= self.upper_rad - 1e-12) & (step > 0)
            )
            if blocked.any():
                step = np.where(blocked, 0.0, _dls_step(jac * ~blocked[:, None, :], error, eye))
            q[active] = np.clip(qa + step, self.lower_rad, self.upper_rad)
        return best_q

    def _jacobian(self, q: np.ndarray, eps_rad: float = 1e-6) -> np.ndarray:
        columns = []
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = eps_rad
            columns.append(
                (self.arm.wrist_in_torso(q + dq) - self.arm.wrist_in_torso(q - dq)) / (2 * eps_rad)
            )
        return np.stack(columns, axis=2)


def _dls_step(jac: np.ndarray, error: np.ndarray, damping_eye: np.ndarray) -> np.ndarray:
    """Batched damped least squares: ``J^T (J J^T + lambda^2 I)^-1 e`` for (n, 3, 4) ``J``."""
    jjt = jac @ np.transpose(jac, (0, 2, 1)) + damping_eye
    return np.einsum("nji,nj->ni", jac, np.linalg.solve(jjt, error[:, :, None])[:, :, 0])
