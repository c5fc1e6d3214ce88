"""The live path's cores without ROS: the capture clock's mapping, frame-number checks, the
source URLs and QTM's parameters XML, the field projection, and the causal retargeting against
the file path (same targets once calibrated, no jump when the fit widens)."""

import numpy as np
import pytest

from nao_evaluation.live_offline import live_targets
from nao_mocap import load_marker_set, targets_from_file
from nao_mocap.capture_clock import CaptureClock, FrameNumbers
from nao_mocap.files import resolve_recording_path
from nao_mocap.live_retarget import BLEND_S, LiveRetargeter, field_project
from nao_mocap.live_sources import parse_source_url, qtm_labels_and_rate
from nao_mocap.retarget import default_arms


def test_stamps_keep_the_capture_spacing_whatever_the_arrival_jitter():
    rng = np.random.default_rng(3)
    capture = np.arange(2000) / 200.0
    # latency: 1 ms at best, exponential jitter (mean 2 ms), and a 300 ms stall of the receiver
    latency = 0.001 + rng.exponential(0.002, capture.size)
    latency[800:860] += np.linspace(0.3, 0.0, 60)
    arrival = capture + 1234.5 + latency
    clock = CaptureClock()
    stamps = np.array([clock.stamp_s(c, a) for c, a in zip(capture, arrival)])
    true = capture + 1234.5 + 0.001  # the capture on our clock, plus the fastest delivery
    settled = capture > 0.5
    assert np.max(np.abs(stamps[settled] - true[settled])) < 0.0005
    spacing = np.diff(stamps[settled])
    # the capture's own spacing, but for the estimate's rise (at most 500 ppm of a period) and
    # a downward step where a frame came faster than any before
    assert np.percentile(np.abs(spacing - 0.005), 95) <= 0.005 * 500e-6 + 1e-9
    assert np.all(np.abs(spacing - 0.005) < 0.0005)
    assert np.all(arrival - stamps >= -1e-12)  # never stamped after it arrived
    figures = clock.figures()
    assert figures["clock.latency_p99_ms"] > figures["clock.latency_p50_ms"] > 0


def test_a_capture_clock_running_slow_is_followed_and_a_new_epoch_starts_afresh():
    clock = CaptureClock(drift_ppm=500)
    capture = np.arange(6000) / 100.0  # 60 s
    arrival = capture * (1 + 200e-6) + 10.0 + 0.002  # our clock runs 200 ppm faster
    stamps = np.array([clock.stamp_s(c, a) for c, a in zip(capture, arrival)])
    assert np.max(np.abs(arrival[100:] - stamps[100:])) < 0.001  # followed within 1 ms
    clock.reset()
    assert abs(clock.stamp_s(0.0, 500.0) - 500.0) < 1e-9
    assert clock.figures()["clock.epochs"] == 2


def test_frame_numbers_count_drops_refuse_repeats_and_see_a_new_measurement():
    numbers = FrameNumbers()
    frames = [(1, 0.0), (2, 0.01), (5, 0.04), (5, 0.04), (4, 0.03), (6, 0.05), (600, 5.99)]
    frames += [(1, 0.0), (2, 0.01)]  # a restarted server, 6 s on
    # and again at once: its first frames are refused until the numbers pass the last one
    frames += [(1, 0.0), (2, 0.01), (3, 0.02)]
    verdicts = [numbers.check(n, t) for n, t in frames]
    assert verdicts == ["ok", "ok", "dropped:2", "refused", "refused", "ok", "dropped:593"] + [
        "new_epoch",
        "ok",
        "refused",
        "refused",
        "ok",
    ]
    assert numbers.figures() == {
        "frames.received": 8,
        "frames.dropped": 595,
        "frames.refused": 4,
        "frames.new_epochs": 1,
        "frames.first_number": 1,
        "frames.last_number": 3,  # the new measurement numbers from 1 again
    }


def test_a_frame_number_far_ahead_is_a_renumbered_stream_not_frames_dropped():
    """Issue 23's flood: one mocap4r2 message numbered 2**63 - 1 counted 5e10 dropped frames."""
    numbers = FrameNumbers()
    frames = [(1, 0.0), (2, 0.01), (2**63 - 1, 0.02), (4, 0.03), (5, 0.04), (1005, 0.2)]
    verdicts = [numbers.check(n, t) for n, t in frames]
    assert verdicts == ["ok", "ok", "new_epoch", "new_epoch", "ok", "dropped:999"]
    assert numbers.figures()["frames.dropped"] == 999


def test_a_capture_time_off_the_capture_clock_is_refused_and_a_clock_that_jumps_followed():
    """Issue 23's flood: a mocap4r2 stamp of negative seconds ended mocap_stream (a negative
    ROS time), one stamped in 2038 set the offset 11 years back for good."""
    clock = CaptureClock()
    for k in range(100):
        clock.stamp_s(100.0 + 0.01 * k, 5000.0 + 0.01 * k + 0.002)
    assert "not a time" in clock.check(-2147483648.0, 5001.0)
    assert "not a time" in clock.check(float("nan"), 5001.0)
    assert "before its capture time" in clock.check(2147483647.0, 5001.0)
    assert "after its capture time" in clock.check(1.0, 5001.0)
    assert clock.check(101.0, 5001.2) is None  # 0.2 s late: a stalled receiver, stamped
    assert abs(clock.stamp_s(101.0, 5001.2) - 5001.002) < 1e-4
    # the capture clock itself jumps 1000 s ahead: refused twice, then a new epoch
    verdicts = [clock.check(1101.0 + 0.01 * k, 5001.21 + 0.01 * k) for k in range(3)]
    assert [v is None for v in verdicts] == [False, False, True]
    assert clock.figures()["clock.jumps"] == 1
    assert abs(clock.stamp_s(1101.02, 5001.232) - 5001.232) < 1e-9


def test_source_urls_and_their_errors():
    assert str(parse_source_url("qtm://10.0.0.5")) == "qtm://10.0.0.5:22223"
    assert parse_source_url("natnet://mocap-pc:1600").port == 1600
    assert parse_source_url("natnet://h").port == 1510
    assert parse_source_url("topic:/vicon/markers").topic == "/vicon/markers"
    for bad, says in (("vicon://x", "qtm://HOST"), ("qtm://", "no host"), ("topic:", "topic")):
        with pytest.raises(ValueError, match=says):
            parse_source_url(bad)


def test_qtm_parameters_xml_gives_labels_and_rate():
    from nao_mocap_standin.qtm_server import parameters_xml

    labels, rate = qtm_labels_and_rate(parameters_xml(["Anna:LSHO", "C7"], 200.0, {"all"}))
    assert labels == ["Anna:LSHO", "C7"] and rate == 200.0


def test_field_projection_moves_far_points_onto_the_band_and_leaves_near_ones():
    """Beyond the band (the field's error outside it) a point is moved onto the band's edge;
    within the band or inside, passed on as it is; the move grows from 0 at the edge (no jump
    between a point passed on and one moved)."""
    arms = default_arms()
    retargeter = LiveRetargeter(load_marker_set("nao_demo"), arms)
    field = retargeter.fields["L"]
    band = 0.004
    shoulder = np.asarray(arms["L"].shoulder_in_torso)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(40, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for point in shoulder + 0.2 * directions:  # beyond NAO's reach (0.162 m)
        moved, distance, d0 = field_project(field, point, band)
        assert d0 > band and distance > 0.03
        assert field.signed_distance_m(moved[None])[0] <= band + 2e-4
    inside = arms["L"].wrist_in_torso(np.array([0.5, 0.3, -0.5, -1.0]))
    assert field.signed_distance_m(inside[None])[0] <= 0.0
    same, distance, _ = field_project(field, inside, band)
    assert distance == 0.0 and np.array_equal(same, inside)
    # along one outward ray: passed on within the band, moved by about the excess past it
    g = field.gradient(inside[None])[0]
    ray = g / np.linalg.norm(g)
    for step_m in np.linspace(0.0, 0.03, 121):
        point = inside + step_m * ray
        out, distance, d0 = field_project(field, point, band)
        if d0 <= band:
            assert distance == 0.0 and np.array_equal(out, point)
        else:
            assert distance <= 1.5 * (d0 - band) + 5e-4


def test_live_targets_equal_the_file_paths_once_calibrated():
    """karate_punch: after the 1 s calibration the live wrist targets are the file path's
    (its low-pass and gap filling aside) within a few mm, and nothing is projected."""
    path = resolve_recording_path("karate_punch.tsv")
    times, live, retargeter = live_targets(path, "nao_demo")
    expected, _, _ = targets_from_file(path, "nao_demo")
    for side in "LR":
        both = np.isfinite(live[side]).all(axis=1) & expected.valid[side]
        assert both.sum() > 0.8 * len(times)
        assert not np.isfinite(live[side][times < 1.0]).any()  # the calibration phase
        error = np.linalg.norm(live[side][both] - expected.wrist_in_torso[side][both], axis=1)
        assert np.median(error) < 0.002 and np.percentile(error, 99) < 0.006
        figures = retargeter.live[side].figures()
        assert figures["projected"] == 0
        assert abs(figures["scale_ratio"] - expected.arm_fit[side].fit.scale_ratio) < 0.02


def _live_and_file_keep_the_full_size(path):
    """(live wrists, file targets) of ``path``, both arms kept at the arm-length mapping by
    the file path and by the live choice, nothing projected live."""
    _, live, retargeter = live_targets(path, "nao_demo")
    expected, _, _ = targets_from_file(path, "nao_demo")
    for side in "LR":
        assert expected.arm_fit[side].fit.scale_ratio == pytest.approx(1.0)
        figures = retargeter.live[side].figures()
        assert figures["scale_ratio"] == 1.0 and figures["offset_mm"] == 0.0
        assert figures["projected"] == 0
    return live, expected


@pytest.mark.parametrize("name", ["dumbbell_press.tsv", "karate_punch.tsv", "arm_exercise.tsv"])
def test_a_path_reachable_as_it_is_keeps_its_size_live_as_from_the_file(name):
    """The bundled demonstrations lie within the 1 mm tolerance of NAO's reach at the arm-length
    mapping (a third of dumbbell_press's path within the field's 4 mm error of its boundary, the
    unfiltered live path up to 0.63 mm outside): the file path keeps their size, and so does the
    live choice (with the field's margin alone it had shrunk dumbbell_press to 0.973), so the
    live targets are the file path's within its low-pass."""
    live, expected = _live_and_file_keep_the_full_size(resolve_recording_path(name))
    for side in "LR":
        both = np.isfinite(live[side]).all(axis=1) & expected.valid[side]
        error = np.linalg.norm(live[side][both] - expected.wrist_in_torso[side][both], axis=1)
        assert np.median(error) < 0.002 and np.percentile(error, 99) < 0.006


def test_marker_noise_does_not_shrink_the_live_path(tmp_path):
    """A karate punch with 1 mm of marker noise (the generated tempo step of the live runs):
    unfiltered, its path so far left NAO's reach by 1.09 mm and the live choice shrank it to
    0.976; judged low-passed, as the file path judges it, it keeps its size on both arms."""
    from nao_evaluation.tempo_demos import tempo_marker_recording
    from nao_mocap import save_recording

    _live_and_file_keep_the_full_size(
        save_recording(tempo_marker_recording(noise_m=0.001), tmp_path / "noisy.c3d")
    )


def test_the_fit_widens_without_a_jump_on_a_path_that_leaves_the_workspace(racing_c3d):
    """racing_full (the file path shrinks it to ~0.6 of its arm-length size): frame by frame,
    the fit widens as the path grows; no step between consecutive targets exceeds the
    movement's own step plus the blend's bound, and few targets are projected."""
    times, live, retargeter = live_targets(racing_c3d, "racing_full")
    expected, _, _ = targets_from_file(racing_c3d, "racing_full")
    dt = float(np.median(np.diff(times)))
    for side in "LR":
        arm = retargeter.live[side]
        w = live[side]
        ok = np.isfinite(w).all(axis=1)
        steps = np.linalg.norm(np.diff(w, axis=0), axis=1)[ok[1:] & ok[:-1]]
        demonstrated = np.linalg.norm(np.diff(expected.wrist_in_torso[side], axis=0), axis=1)
        # the blend adds at most (|db| + |da| |v|) dt / BLEND_S: |v| < 0.7 m, |db| < 0.1 m
        bound = np.nanmax(demonstrated) / expected.arm_fit[side].fit.scale_ratio
        assert np.max(steps) < bound + (0.1 + 0.7 * arm.k) * dt / BLEND_S + 0.004
        figures = arm.figures()
        assert figures["refits"] >= 1 and figures["projected"] <= 0.15 * ok.sum()
        assert abs(figures["scale_ratio"] - expected.arm_fit[side].fit.scale_ratio) < 0.15


def test_the_captured_arms_targets_start_together_whichever_fit_comes_first():
    """The arms' first fits come one after the other: between them no frame has one arm's
    target alone (the IK pairs the arms by stamp: such a frame never becomes joint targets)."""
    from nao_mocap.files import load_recording
    from nao_mocap.live_fit import fit_arm

    recording = load_recording(resolve_recording_path("karate_punch.tsv"))
    retargeter = LiveRetargeter(load_marker_set("nao_demo"), default_arms())
    retargeter.set_labels(recording.labels)
    fits = {}
    published = []
    for i, t in enumerate(recording.times_s[:300]):
        out = retargeter.frame(t, recording.positions_m[i])
        published.append(tuple(out.wrist[s] is not None for s in "LR"))
        for side, arm in retargeter.live.items():
            request = arm.wants_fit()
            if side not in fits and request is not None:
                fits[side] = (t, fit_arm(side, request))
        if "L" in fits and retargeter.live["L"].fit_to is None:
            retargeter.live["L"].new_fit(t, *fits["L"][1])  # the left arm's fit at once
            left_at = i
        if "R" in fits and t - fits["R"][0] >= 0.05 and retargeter.live["R"].fit_to is None:
            retargeter.live["R"].new_fit(t, *fits["R"][1])  # the right one a poll later
            right_at = i
    assert 0 < left_at < right_at < 250
    assert published[left_at + 1 : right_at + 1] == [(False, False)] * (right_at - left_at)
    assert published[right_at + 1 :] == [(True, True)] * (len(published) - right_at - 1)
    assert not any(left != right for left, right in published)
