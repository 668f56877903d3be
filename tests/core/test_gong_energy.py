"""Gong's curve and extrema to the unit: the squared change of 36 direction cosines per second²."""

import numpy as np
import pytest

from core import features, synth
from core.detectors import detect, gong
from core.detectors.base import local_maxima
from core.features import bone_directions, direction_cosines, moving_average
from core.skeleton import map_body_points


def slow_energy(motion):
    mapping = map_body_points(motion.names, motion.parents)
    cosines = direction_cosines(bone_directions(motion, mapping, gong.BONES))
    energy = np.sum(np.diff(cosines, axis=0) ** 2, axis=1) * motion.fps ** 2
    return np.concatenate([energy[:1], energy]), mapping


def rounded(curve):
    step = 1e-9 * curve.max()
    return np.round(curve / step) * step


@pytest.mark.parametrize("block", [7, 100000])
def test_pose_energy_is_the_squared_cosine_change_per_second_in_blocks_of_any_size(monkeypatch, block):
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=3, fps=30)
    expected, mapping = slow_energy(motion)
    monkeypatch.setattr(gong, "frame_blocks", lambda n: features.frame_blocks(n, block))
    np.testing.assert_allclose(gong.pose_energy(motion, mapping), expected, rtol=1e-9, atol=1e-12)


def test_key_poses_are_every_extremum_of_the_rounded_curve_scored_by_their_distance_from_its_mean():
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=3, fps=30)
    kp = detect(motion, "gong")
    curve = rounded(slow_energy(motion)[0])
    np.testing.assert_allclose(kp.curve, curve, rtol=1e-9)
    expected = np.sort(np.concatenate([local_maxima(kp.curve), local_maxima(-kp.curve)]))
    assert list(kp.frames) == list(expected) and len(expected) > 4
    level = kp.curve.mean()
    np.testing.assert_allclose(kp.scores, np.abs(kp.curve[kp.frames] - level) / level)


def test_smoothing_is_a_moving_average_of_its_width_before_the_extrema():
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=3, fps=30)
    kp = detect(motion, "gong", smoothing=0.2)  # 6 frames
    np.testing.assert_allclose(kp.curve, rounded(moving_average(slow_energy(motion)[0], 6)), rtol=1e-9)


def test_rounding_merges_floating_point_noise_into_one_flat_extremum():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=30)
    noisy = motion.positions + np.random.default_rng(0).normal(scale=1e-13, size=motion.positions.shape)
    quiet = type(motion)(noisy, motion.names, motion.parents, motion.fps)
    assert list(detect(quiet, "gong").frames) == list(detect(motion, "gong").frames)


def test_a_still_motion_has_no_key_pose_and_no_nan():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=30)
    still = type(motion)(np.repeat(motion.positions[:1], 40, axis=0), motion.names, motion.parents, 30)
    kp = detect(still, "gong")
    assert kp.frames.size == 0 and np.all(kp.curve == 0)


def test_a_slow_motion_is_scored_like_a_fast_one():
    # at 1 fps the curve's level falls under 1 (cosine change per second²); scores are still relative
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=3, fps=30)
    slow = type(motion)(motion.positions, motion.names, motion.parents, 1.0)
    kp = detect(slow, "gong")
    level = kp.curve.mean()
    assert 0 < level < 1 and kp.frames.size > 4
    np.testing.assert_allclose(kp.scores, np.abs(kp.curve[kp.frames] - level) / level)
    np.testing.assert_allclose(kp.scores, detect(motion, "gong").scores, rtol=1e-6)
