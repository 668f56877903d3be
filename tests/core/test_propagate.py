"""Carrying key poses to other takes: warped copies, cropped takes, other movements, the CLI."""

import json

import numpy as np
import pytest

from core import synth
from core.__main__ import main
from core.errors import KeyposeError, MotionError
from core.motion import Motion
from core.propagate import (
    SAME_MOVEMENT_COST,
    Alignment,
    _band,
    _halve,
    features,
    parse_frames,
    propagate,
    resample,
    warp_path,
)

HDM = "hdm05"
SQUAT_BD, SQUAT_BK = "HDM_bd_squat1Reps_001_120.amc", "HDM_bk_squat1Reps_013_120.amc"
KICK_BK = "HDM_bk_kickLFront1Reps_007_120.amc"
TURN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about Z


def other_performer(fps=60.0, seed=11, n_keyposes=6):
    """The moves of `synth.keypose_motion(...)`: other timing, size, place, heading, frame rate."""
    b, keys = synth.keypose_motion(n_keyposes=n_keyposes, seed=seed, fps=fps, swing_s=1.2, rest_s=0.6)
    return Motion(1.15 * b.positions @ TURN.T + [2.0, -1.0, 0.0], b.names, b.parents, b.fps, "b"), keys


def test_key_poses_land_on_a_time_warped_copy_at_another_frame_rate():
    a, keys_a = synth.keypose_motion(n_keyposes=6, seed=11)
    b, keys_b = other_performer()
    result = propagate(a, keys_a, b)
    assert len(result.frames) == 6 and np.abs(result.frames - keys_b).max() <= 2
    assert result.unmatched.size == 0 and result.warnings == []
    np.testing.assert_array_equal(result.sources, keys_a)
    # and back: 60 fps frames onto 120 fps ones
    back = propagate(b, keys_b, a)
    assert np.abs(back.frames - keys_a).max() <= 4


def test_a_copy_aligns_to_itself_frame_for_frame_with_zero_cost():
    a, keys = synth.keypose_motion(n_keyposes=4, seed=3)
    frames = np.concatenate([[0], keys, [a.n_frames - 1]])  # the borders too: a copy has them
    result = propagate(a, frames, a)
    np.testing.assert_array_equal(result.frames, frames)
    assert result.cost < 1e-6 and result.unmatched.size == 0


def noisy(motion, sigma, seed):
    """`motion` with seeded Gaussian noise of `sigma` metres on every position, as capture has."""
    noise = np.random.default_rng(seed).normal(0.0, sigma, motion.positions.shape)
    return Motion(motion.positions + noise, motion.names, motion.parents, motion.fps, motion.label)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("sigma", [1e-4, 2e-3])
@pytest.mark.parametrize("cut", ["starts later", "ends earlier"])
def test_a_cut_noisy_take_has_no_counterpart_for_the_key_pose_outside_it(cut, sigma, seed):
    clean, keys = synth.keypose_motion(n_keyposes=6, seed=11)
    a, b = noisy(clean, sigma, seed), noisy(clean, sigma, seed + 100)
    if cut == "starts later":  # cut 60 frames (half a second) after the first key pose
        start, outside = int(keys[0]) + 60, keys[:1]
        b = b.frames(start, b.n_frames)
    else:  # cut 60 frames before the last key pose
        start, outside = 0, keys[-1:]
        b = b.frames(0, int(keys[-1]) - 60)
    result = propagate(a, keys, b)
    np.testing.assert_array_equal(result.unmatched, outside)
    inside = np.setdiff1d(keys, outside)
    np.testing.assert_array_equal(result.sources, inside)
    assert np.abs(result.frames - (inside - start)).max() <= 3
    assert any("1 key pose(s)" in w and "outside this take" in w for w in result.warnings)


def test_a_phase_piled_onto_the_targets_first_or_last_frame_has_no_counterpart_however_alike():
    path = np.array([(0, 0), (1, 0), (2, 0), (3, 1), (4, 2), (5, 3), (6, 3)])  # rows 0-2 on B's first
    alignment = Alignment(path, 0.1, np.full(len(path), 0.1), 30.0, 30.0, 7, 4)  # frame, 5-6 on its last
    np.testing.assert_array_equal(alignment.has_counterpart(range(7)), [0, 0, 0, 1, 1, 0, 0])


def test_another_movement_costs_far_more_than_a_warped_copy():
    a, _ = synth.keypose_motion(n_keyposes=6, seed=11)
    other, _ = synth.keypose_motion(n_keyposes=6, seed=12)
    same = Alignment.of(a, other_performer()[0]).cost
    assert Alignment.of(a, other).cost > 3 * same


def test_size_place_and_heading_do_not_change_the_features():
    a, _ = synth.keypose_motion(n_keyposes=3, seed=2)
    moved = Motion(2.0 * a.positions @ TURN.T + [5.0, 3.0, 0.0], a.names, a.parents, a.fps)
    np.testing.assert_allclose(features(moved), features(a), atol=1e-9)
    assert features(a).shape[0] == int((a.n_frames - 1) / 4) + 1  # 120 fps resampled to 30


def test_resample_interpolates_between_frames():
    x = np.arange(10.0)[:, None]  # frame k holds k, at 20 fps
    np.testing.assert_allclose(resample(x, 20.0, 30.0)[:, 0], np.arange(14) * 2 / 3)
    np.testing.assert_allclose(resample(x, 120.0, 30.0)[:, 0], [0, 4, 8])


def test_coarse_to_fine_finds_the_full_dtw_path_in_a_narrow_band():
    a, _ = synth.keypose_motion(n_keyposes=10, seed=5)
    b, _ = other_performer(fps=120.0, seed=5, n_keyposes=10)
    fa, fb = features(a), features(b)
    assert len(fa) * len(fb) > 40_000  # big enough to go through two levels
    full, full_cost = warp_path(fa, fb, full_cells=10 ** 9)
    fast, fast_cost = warp_path(fa, fb, full_cells=0)
    assert abs(fast_cost - full_cost) < 1e-9 * full_cost  # as good a path (rests allow several)
    assert tuple(fast[-1]) == tuple(full[-1]) == (len(fa) - 1, len(fb) - 1)
    coarse, _ = warp_path(_halve(fa), _halve(fb))
    lo, hi = _band(coarse, len(fa), len(fb), 8)
    assert lo[0] == 0 and hi[-1] == len(fb) and np.all(np.diff(lo) >= 0)
    assert (hi - lo).max() < 60 < len(fb)  # linear memory: the band stays narrow


def test_the_path_is_monotone_and_spans_both_takes():
    t = np.linspace(0, 1, 80)
    path, cost = warp_path(np.sin(2 * np.pi * t)[:, None], np.sin(2 * np.pi * t ** 1.5)[:, None])
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (79, 79) and cost > 0
    steps = np.diff(path, axis=0)
    assert np.all(steps >= 0) and np.all(steps.sum(axis=1) >= 1) and np.all(steps <= 1)


@pytest.mark.parametrize("frames, words", [([], "no key-pose frames"), ([5, 10_000], "frame 10000 is not a frame of 0"),
                                           ([2.5], "frame 2.5 is not a frame of 0")])
def test_bad_reference_frames_are_named(frames, words):
    a, _ = synth.keypose_motion(n_keyposes=2, seed=1)
    with pytest.raises(MotionError, match=words):
        propagate(a, frames, a)


def test_cli_json_one_object_per_target_and_a_warning_for_another_movement(mocap, capsys):
    hdm = mocap / HDM
    assert main(["propagate", str(hdm / SQUAT_BD), str(hdm / SQUAT_BK), str(hdm / KICK_BK),
                 "--frames", "74", "--json"]) == 0
    captured = capsys.readouterr()
    squat, kick = (json.loads(line) for line in captured.out.splitlines())
    assert {"file", "frames", "n_frames", "fps", "cost"} <= set(squat)
    assert squat["file"] == str(hdm / SQUAT_BK) and (squat["n_frames"], squat["fps"]) == (181, 120.0)
    assert len(squat["frames"]) == 1 and abs(squat["frames"][0] - 97) <= 10  # bk's squat bottom
    assert squat["cost"] < SAME_MOVEMENT_COST < kick["cost"] and squat["warnings"] == []
    assert "probably not the same movement" in kick["warnings"][0]
    assert captured.err.count("not the same movement") == 1 and KICK_BK in captured.err


@pytest.mark.parametrize("argv, words", [
    (["{ref}", "{ref}", "--frames", "3,x"], "--frames: expected comma-separated frame indices"),
    (["{ref}", "{ref}", "--frames", "-4"], "--frames: expected"),
    (["{ref}", "{ref}", "--frames", "500"], f"{SQUAT_BD}: key-pose frame 500 is not a frame of 0..139"),
    (["{ref}", "{ref}", "{tmp}/gone.bvh", "--frames", "74"], "gone.bvh"),
])
def test_cli_bad_input_is_status_2_and_one_line_before_any_output(mocap, tmp_path, capsys, argv, words):
    ref = mocap / HDM / SQUAT_BD
    assert main(["propagate"] + [a.format(ref=ref, tmp=tmp_path) for a in argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and words in captured.err


def test_parse_frames_keeps_the_order_free_and_skips_empty_items():
    assert parse_frames("40, 12,,97") == [40, 12, 97]
    with pytest.raises(KeyposeError, match="--frames"):
        parse_frames(",")
