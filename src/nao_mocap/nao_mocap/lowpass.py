"""Zero-lag low-pass filtering of marker trajectories (Butterworth, forward-backward).

``scipy.signal.butter`` designs an ``order``-th order low-pass at ``cutoff_hz``;
``scipy.signal.sosfiltfilt`` runs it forwards then backwards, which cancels the phase lag
(zero lag) and squares the magnitude response (effective order ``2 * order``, -6 dB at the
cut-off) — the usual treatment of marker data (Winter, *Biomechanics and Motor Control of
Human Movement*, 4th ed., ch. 3). NaN samples split a trajectory into segments, each filtered
on its own; segments too short for the filter's edge padding are left unfiltered and counted.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from .errors import BadFieldError
from .gaps import missing_runs
from .recording import MarkerRecording


def lowpass(recording: MarkerRecording, cutoff_hz: float, order: int = 2):
    """(filtered copy of ``recording``, number of segments left unfiltered as too short)."""
    nyquist_hz = recording.rate_hz / 2.0
    if not (np.isfinite(cutoff_hz) and 0 < cutoff_hz < nyquist_hz):
        raise BadFieldError(
            recording.source,
            "cutoff_hz",
            cutoff_hz,
            f"must be in (0, {nyquist_hz:g}) Hz (half the capture rate)",
        )
    if int(order) < 1:
        raise BadFieldError(recording.source, "order", order, "must be >= 1")
    sos = butter(int(order), cutoff_hz, btype="low", fs=recording.rate_hz, output="sos")
    positions = recording.positions_m.copy()
    too_short = 0
    for m in range(len(recording.labels)):
        too_short += _filter_marker(sos, positions[:, m, :])
    return recording.replace(positions_m=positions), too_short


def _filter_marker(sos, xyz: np.ndarray) -> int:
    """Filter the valid segments of one (T, 3) trajectory in place; returns segments skipped."""
    valid = ~np.isnan(xyz).any(axis=1)
    padlen = 3 * (2 * len(sos) + 1)  # scipy's default edge padding for sosfiltfilt
    skipped = 0
    for start, stop in missing_runs(valid):
        if stop - start <= padlen:
            skipped += 1
            continue
        xyz[start:stop] = sosfiltfilt(sos, xyz[start:stop], axis=0)
    return skipped


def lowpass_samples(times_s: np.ndarray, values: np.ndarray, cutoff_hz: float, order: int = 2):
    """``values`` (N, D) at ``times_s`` (N,) low-passed as :func:`lowpass` filters a marker: the
    rate is the median step, a step over 1.5 times it starts a new segment, each segment is
    filtered forward-backward on its own and one too short for the edge padding is left as it
    is. A rate at or below twice ``cutoff_hz`` leaves every value as it is. For a path of the
    past (the live retargeting's path so far), which a zero-lag filter can treat as a file."""
    times_s, out = np.asarray(times_s, float), np.array(values, dtype=float)
    if len(times_s) < 2:
        return out
    steps = np.diff(times_s)
    step_s = float(np.median(steps))
    if not (step_s > 0 and 0 < cutoff_hz < 0.5 / step_s):
        return out
    sos = butter(int(order), cutoff_hz, btype="low", fs=1.0 / step_s, output="sos")
    bounds = [0, *(np.flatnonzero(steps > 1.5 * step_s) + 1), len(times_s)]
    for start, stop in zip(bounds[:-1], bounds[1:]):
        _filter_marker(sos, out[start:stop])  # a slice: filtered in place
    return out
