"""Xiao's two layers against slow definitions: limb-trunk angles, their extrema, and Douglas-Peucker."""

import numpy as np
import pytest

from core import features, synth
from core.detectors import detect, xiao
from core.detectors.base import local_maxima
from core.skeleton import map_body_points


def segment_distance(p, a, b):
    ab = b - a
    t = 0.0 if not ab @ ab else np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t * ab))


def slow_simplify(points, tolerance):
    """Recursive Douglas-Peucker: {inner index: the distance at which it split its segment}."""
    kept = {}

    def split(i, j):
        if j - i < 2:
            return
        d = [segment_distance(points[k], points[i], points[j]) for k in range(i + 1, j)]
        k = int(np.argmax(d))
        if d[k] > tolerance:
            kept[i + 1 + k] = d[k]
            split(i, i + 1 + k)
            split(i + 1 + k, j)

    split(0, len(points) - 1)
    return kept


@pytest.mark.parametrize("seed, dims, tolerance", [(0, 2, 0.5), (1, 8, 2.0), (2, 3, 0.0), (3, 2, 50.0)])
def test_simplify_is_douglas_peucker(seed, dims, tolerance):
    points = np.cumsum(np.random.default_rng(seed).normal(size=(60, dims)), axis=0)
    inside, distance = xiao.simplify(points, tolerance)
    expected = slow_simplify(points, tolerance)
    assert list(inside) == sorted(expected)
    np.testing.assert_allclose(distance, [expected[k] for k in sorted(expected)], rtol=1e-7)


def test_a_point_exactly_at_the_tolerance_is_not_kept():
    points = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]])
    assert list(xiao.simplify(points, 2.0)[0]) == []
    assert list(xiao.simplify(points, 1.999)[0]) == [1]


def test_a_point_past_the_end_of_its_segment_is_measured_to_the_end():
    points = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 0.0]])  # beyond b, on the line
    inside, distance = xiao.simplify(points, 0.5)
    assert list(inside) == [1] and distance[0] == pytest.approx(2.0)
    points = np.array([[0.0, 0.0], [-2.0, 0.0], [1.0, 0.0]])  # before a, on the line
    assert xiao.simplify(points, 0.5)[1][0] == pytest.approx(2.0)


def test_equally_far_points_split_at_the_first():
    points = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 1.0], [3.0, 0.0]])
    assert list(xiao.simplify(points, 0.1)[0]) == [1, 2]
    assert xiao.simplify(points, 0.1)[1][0] == pytest.approx(1.0)


@pytest.mark.parametrize("block", [5, 100000])
def test_segment_distances_in_blocks_of_any_size(monkeypatch, block):
    points = np.random.default_rng(4).normal(size=(30, 3))
    ends = np.array([0, 7, 8, 20, 29])
    inner = np.setdiff1d(np.arange(30), ends)
    monkeypatch.setattr(xiao, "frame_blocks", lambda n: features.frame_blocks(n, block))
    d2, owner = xiao.squared_segment_distances(points, np.sum(points ** 2, axis=1), inner, ends)
    assert list(owner) == list(np.searchsorted(ends, inner) - 1)
    slow = [segment_distance(points[k], points[ends[s]], points[ends[s + 1]]) ** 2 for k, s in zip(inner, owner)]
    np.testing.assert_allclose(d2, slow, rtol=1e-9, atol=1e-12)


def test_extremal_frames_are_every_minimum_and_maximum_of_any_column():
    curves = np.random.default_rng(5).normal(size=(40, 3))
    marked = set()
    for column in curves.T:
        marked |= set(local_maxima(column)) | set(local_maxima(-column))
    assert list(xiao.extremal_frames(curves)) == sorted(marked)


@pytest.mark.parametrize("block", [7, 100000])
def test_limb_angles_are_the_degrees_between_each_limb_and_the_trunk(monkeypatch, block):
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=6, fps=30)
    mapping = map_body_points(motion.names, motion.parents)
    trunk = motion.joint(mapping["neck"]) - motion.joint(mapping["pelvis"])
    expected = []
    for a, b in xiao.LIMBS:
        limb = motion.joint(mapping[b]) - motion.joint(mapping[a])
        cos = np.sum(limb * trunk, axis=1) / np.linalg.norm(limb, axis=1) / np.linalg.norm(trunk, axis=1)
        expected.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    monkeypatch.setattr(xiao, "frame_blocks", lambda n: features.frame_blocks(n, block))
    theta = xiao.limb_angles(motion, mapping)
    np.testing.assert_allclose(theta, np.stack(expected, axis=1), atol=2e-6)
    assert np.all(theta == np.round(theta, 6))


@pytest.mark.parametrize("cut", [False, True])
def test_key_poses_split_the_angle_path_from_first_to_last_frame(cut):
    motion, truth = synth.keypose_motion(n_keyposes=3, seed=6, fps=30)
    if cut:  # a take that starts and ends mid-swing: its first and last frames are no rest poses
        motion = motion.frames(truth[0] - 7, truth[-1] + 8)
    mapping = map_body_points(motion.names, motion.parents)
    theta = xiao.limb_angles(motion, mapping)
    last = motion.n_frames - 1
    path = [0] + [f for f in xiao.extremal_frames(theta) if 0 < f < last] + [last]
    kp = detect(motion, "xiao", tolerance=20.0)
    expected = slow_simplify(theta[path], 20.0)
    assert list(kp.frames) == [path[k] for k in sorted(expected)] and len(expected) >= 3
    np.testing.assert_allclose(kp.scores, [expected[k] for k in sorted(expected)], rtol=1e-7)
    np.testing.assert_allclose(kp.curve, np.abs(theta - np.median(theta, axis=0)).max(axis=1))
