"""The paper's fitter: Particle Swarm Optimisation of the network parameters.

The cost is the error between the network output on its limit cycle (a truncated Fourier series
in the shared master phase, see :mod:`nao_imitation_cpg.fit_model`) and the demonstration over
the learning window, per joint in units of its range of motion:

.. math:: J_j(f, o_j, a_j, b_j) = \\frac{1}{N}\\sum_n \\Big(\\frac{q_j(t_n) - \\hat
   q_j(t_n)}{\\Delta_j}\\Big)^2

Stage 1 searches, for every joint at once (independent swarms, one batched PSO), its own
(f, o, a_1..K, b_1..K), first over the first 6 periods and then (for longer windows) over the
whole window in a narrowed frequency bracket. The shared frequency is the precision-weighted
mean of the moving joints' frequencies (weight 1/J_j; a joint that does not move has none).
Stage 2 searches, again for every joint at once, (o, a, b) with the shared frequency fixed,
starting from stage 1's best. Bounds: f within the bracket around the autocorrelation period (as
for the other fitters), offsets within each joint's [min, max], each weight within +-range.
Everything the swarm does is seeded by ``seed``.
"""

from __future__ import annotations

import time

import numpy as np

from .demonstration import Demonstration, relative_rmse_pct
from .fit_ls import frequency_bracket_hz
from .fit_model import CpgFit, harmonic_basis
from .pso import pso_minimize

__all__ = ["fit_pso"]


def _stage1_cost(t_s, q_scaled, n_harmonics):
    """Cost of positions (J, P, 2+2K) = [f, o, a_1..K, b_1..K] per joint (scaled units).

    cos kθ and sin kθ come from the angle-addition recurrence (one cos/sin call per position and
    sample) and are summed into the output harmonic by harmonic, never stacked into a
    (J, P, N, K) array: stacking them took 60 % of a fit (karate, 6 s window: 13 ms per
    iteration with the stack, 3.1 s of CPU per fit)."""
    target = q_scaled.T[:, None, :]  # (J, 1, N)

    def cost(x):
        theta = 2 * np.pi * x[..., 0:1] * t_s  # (J, P, N)
        c1, s1 = np.cos(theta), np.sin(theta)
        c, s = c1, s1
        q_hat = x[..., 1:2] + x[..., 2:3] * c + x[..., 2 + n_harmonics : 3 + n_harmonics] * s
        for k in range(1, n_harmonics):
            c, s = c * c1 - s * s1, s * c1 + c * s1
            q_hat += (
                x[..., 2 + k : 3 + k] * c + x[..., 2 + n_harmonics + k : 3 + n_harmonics + k] * s
            )
        q_hat -= target
        return np.mean(q_hat * q_hat, axis=-1)

    return cost


def _stage2_cost(basis, q_scaled):
    """Cost of positions (J, P, 1+2K) = weights with the basis B (N, 1+2K) fixed.

    The same mean squared error, expanded so that it costs O(D^2) per particle instead of O(N D):
    mean((B w - y)^2) = (w^T G w - 2 w^T r + y^T y) / N with G = B^T B, r = B^T y.
    """
    n = basis.shape[0]
    gram, rhs = basis.T @ basis, (basis.T @ q_scaled).T  # (D, D), (J, D)
    yy = np.sum(q_scaled**2, axis=0)  # (J,)

    def cost(w):
        quad = np.einsum("jpd,de,jpe->jp", w, gram, w)
        return (quad - 2 * np.einsum("jpd,jd->jp", w, rhs) + yy[:, None]) / n

    return cost


def _strided(demo, t_s, q_scaled, max_samples):
    """Every n-th sample: at most ``max_samples``, but at least 16 per period (no aliasing of K <=
    7)."""
    per_period = demo.period_s / demo.dt_s
    stride = max(1, min(int(np.ceil(t_s.size / max_samples)), int(per_period // 16)))
    return t_s[::stride], q_scaled[::stride]


def _stage1(
    demo, q_scaled, lower, upper, k, rng, n_particles, max_iter, stall_iter, max_samples, callback
):
    """Per-joint swarms over (f, o, a, b); first on the first 6 periods (a wide, smooth basin in f),
    then, for longer windows, on the whole window with the f bracket narrowed to +-1/(4 K T_6) and
    the swarms seeded with the first pass's best. Returns (result, shared f)."""
    moving = np.var(q_scaled, axis=0) > 1e-6
    if not moving.any():
        moving[:] = True
    windows = [min(demo.duration_s, 6 * demo.period_s)]
    if demo.duration_s > windows[0] * 1.05:
        windows.append(demo.duration_s)
    init, res, n_iter, n_eval = None, None, 0, 0
    for i, window_s in enumerate(windows):
        keep = demo.t_s < demo.t_s[0] + window_s
        t_s, q = _strided(demo, demo.t_s[keep], q_scaled[keep], max_samples)
        # the second pass refines around a seeded optimum: half the swarm and patience suffice
        shrink = 1 if i == 0 else 2
        res = pso_minimize(
            _stage1_cost(t_s, q, k),
            lower,
            upper,
            rng=rng,
            n_particles=n_particles // shrink,
            max_iter=max_iter // shrink,
            stall_iter=stall_iter // shrink,
            init=init,
            callback=callback,
        )
        # a joint that does not move fits any f at no cost: it has no say in the shared f
        # (measured: 7 still joints beside one moving one pulled f 8 % off, fit error 20 %)
        weight = np.where(moving, 1.0 / np.maximum(res.cost, 1e-10), 0.0)
        f = float(np.sum(weight * res.x[:, 0]) / np.sum(weight))
        half = 1.0 / (4 * k * window_s)
        lower, upper = lower.copy(), upper.copy()
        lower[:, 0], upper[:, 0] = max(f - half, lower[0, 0]), min(f + half, upper[0, 0])
        init = res.x.copy()
        init[:, 0] = f
        n_iter, n_eval = n_iter + res.n_iter, n_eval + res.n_evaluations
    res.n_iter, res.n_evaluations = n_iter, n_eval  # totals over the passes
    return res, f


def fit_pso(
    demo: Demonstration,
    n_harmonics: int = 4,
    seed: int = 0,
    n_particles: int = 40,
    max_iter: int = 400,
    stall_iter: int = 60,
    bracket_hz=None,
    stage1_samples: int = 128,
    progress=None,
) -> CpgFit:
    """Fit the network to ``demo`` by PSO (two batched stages); figures in ``fit.figures``."""
    start = time.perf_counter()
    rng1, rng2 = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    scale = demo.range_rad
    q_scaled = demo.q_rad / scale
    n_joints, k = q_scaled.shape[1], n_harmonics
    bracket = bracket_hz or frequency_bracket_hz(demo)
    q_lo, q_hi = q_scaled.min(axis=0), q_scaled.max(axis=0)
    w_lim = np.ones((n_joints, 2 * k))
    lower = np.column_stack([np.full(n_joints, bracket[0]), q_lo, -w_lim])
    upper = np.column_stack([np.full(n_joints, bracket[1]), q_hi, w_lim])

    def report(stage):
        return (
            (
                lambda it, best: progress(
                    f"pso stage {stage}: iteration {it}, worst joint cost {np.max(best):.3e}"
                )
            )
            if progress
            else None
        )

    res1, f = _stage1(
        demo,
        q_scaled,
        lower,
        upper,
        k,
        rng1,
        n_particles,
        max_iter,
        stall_iter,
        stage1_samples,
        report(1),
    )
    if progress:
        progress(f"pso stage 1: {res1.n_iter} iterations ({res1.stopped_by}), shared f={f:.5f} Hz")
    basis = harmonic_basis(2 * np.pi * f * demo.t_s, k)
    res2 = pso_minimize(
        _stage2_cost(basis, q_scaled),
        lower[:, 1:],
        upper[:, 1:],
        rng=rng2,
        n_particles=n_particles,
        max_iter=max_iter,
        stall_iter=stall_iter,
        init=res1.x[:, 1:],
        callback=report(2),
    )
    w = res2.x * scale[:, None]
    fit = CpgFit(demo.joint_names, f, w[:, 0], w[:, 1 : 1 + k], w[:, 1 + k :], 0.0)
    err = relative_rmse_pct(fit.position(demo.t_s), demo.q_rad, scale)
    fit.figures = {
        "fitter": "pso",
        "seed": int(seed),
        "compute_s": time.perf_counter() - start,
        "n_harmonics": k,
        "fit_rmse_pct": err.tolist(),
        "fit_rmse_pct_max": float(err.max()),
        "learn_seconds": demo.duration_s,
        "n_samples": int(demo.t_s.size),
        "n_particles": n_particles,
        "iterations": [res1.n_iter, res2.n_iter],
        "stopped_by": [res1.stopped_by, res2.stopped_by],
        "evaluations": res1.n_evaluations + res2.n_evaluations,
        "frequency_bracket_hz": [float(bracket[0]), float(bracket[1])],
    }
    if progress:
        progress(
            f"pso: f={f:.5f} Hz, fit error max {err.max():.3f} % of range "
            f"({fit.figures['compute_s']:.2f} s)"
        )
    return fit
