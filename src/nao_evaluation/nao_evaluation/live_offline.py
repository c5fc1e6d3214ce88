"""The live path's causal retargeting run over a recording frame by frame, its fits computed
inline (as ``mocap_stream``'s worker computes them, without the worker's delay): what the live
path would publish for that recording, to compare with the file path (tests, benchmarks)."""

from __future__ import annotations

import numpy as np

from nao_mocap import load_marker_set, load_recording
from nao_mocap.live_fit import fit_arm
from nao_mocap.live_retarget import LiveRetargeter
from nao_mocap.retarget import default_arms


def live_targets(path, marker_set: str, reach_mode: str = "keep_shape"):
    """(times (T,), {side: wrist (T, 3), NaN where none was published}, the retargeter)."""
    recording = load_recording(path)
    retargeter = LiveRetargeter(load_marker_set(marker_set), default_arms(), reach_mode)
    retargeter.set_labels(recording.labels)
    wrist = {s: np.full((recording.n_frames, 3), np.nan) for s in "LR"}
    for i, t in enumerate(recording.times_s):
        out = retargeter.frame(t, recording.positions_m[i])
        for side in "LR":
            if out.wrist[side] is not None:
                wrist[side][i] = out.wrist[side]
        for side, arm in retargeter.live.items():
            request = arm.wants_fit()
            if request is not None:
                arm.new_fit(t, *fit_arm(side, request))
    return recording.times_s, wrist, retargeter
