"""Assa et al.'s action synopsis (core/detectors/assa.py) on small inputs, each well under a second.

The embedding is checked against classical MDS written out here from the full distance matrix,
the pose selection against a plain search over every frame, and the detector against short
synthetic motions (core/synth.py) whose key poses are known.
"""

import numpy as np
import pytest

from core import synth
from core.detectors import assa, detect, get_detector
from core.detectors.assa import landmark_mds, raised_cosine, select_poses, unit_radius
from core.errors import MotionError
from core.features import moving_average
from core.metrics import match
from core.motion import Motion
from core.skeleton import map_motion

FPS = 30.0


def short_motion(n_keyposes=4, seed=1, fps=FPS):
    return synth.keypose_motion(n_keyposes=n_keyposes, seed=seed, fps=fps)


def distances(points):
    return np.linalg.norm(points[:, None] - points[None], axis=2)


def classical_mds(points, dims):
    """Torgerson's MDS from every pairwise distance: the top `dims` coordinates."""
    d2 = distances(points) ** 2
    n = len(points)
    centring = np.eye(n) - 1.0 / n
    values, vectors = np.linalg.eigh(-0.5 * centring @ d2 @ centring)
    top = np.argsort(values)[::-1][:dims]
    return vectors[:, top] * np.sqrt(np.maximum(values[top], 0.0))


def landmark_reference(points, n_landmarks, dims):
    """De Silva & Tenenbaum's triangulation from the squared distances to evenly spaced landmarks."""
    marks = np.unique(np.linspace(0, len(points) - 1, n_landmarks).round().astype(int))
    d2 = distances(points[marks]) ** 2
    n = len(marks)
    centring = np.eye(n) - 1.0 / n
    values, vectors = np.linalg.eigh(-0.5 * centring @ d2 @ centring)
    top = np.argsort(values)[::-1][:dims]
    pseudo = vectors[:, top].T / np.sqrt(values[top])[:, None]
    delta = np.linalg.norm(points[:, None] - points[marks][None], axis=2) ** 2
    return -0.5 * (delta - d2.mean(axis=0)) @ pseudo.T


def same_up_to_sign(a, b, atol=1e-8):
    """Columns equal up to their sign (an eigenvector's sign is arbitrary)."""
    signs = np.sign(np.sum(a * b, axis=0))
    np.testing.assert_allclose(a * signs, b, atol=atol)


def test_landmark_mds_with_every_frame_a_landmark_is_classical_mds():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(60, 7)) * np.arange(7, 0, -1) + 3.0  # full rank, distinct spreads
    same_up_to_sign(landmark_mds(points, 60, 3), classical_mds(points, 3))
    same_up_to_sign(landmark_mds(points, 500, 3), classical_mds(points, 3))  # more asked than frames


def test_landmark_mds_triangulates_from_evenly_spaced_landmarks():
    rng = np.random.default_rng(5)
    points = np.cumsum(rng.normal(size=(90, 6)), axis=0) * np.array([4.0, 3.0, 2.0, 1.0, 0.5, 0.2])
    for n_landmarks in (10, 23):
        same_up_to_sign(landmark_mds(points, n_landmarks, 3), landmark_reference(points, n_landmarks, 3))


@pytest.mark.filterwarnings("error::DeprecationWarning")
@pytest.mark.parametrize("spread", [1.0, 1e-3])  # the second direction as wide, or far narrower
def test_landmark_mds_of_low_rank_points_keeps_distances_and_zeroes_the_rest(spread):
    """Rank 2: two directions kept; the others are rounding noise, zero rather than amplified."""
    rng = np.random.default_rng(0)
    points = rng.normal(size=(80, 2)) * [1.0, spread] @ rng.normal(size=(2, 9)) + rng.normal(size=9)
    for n_landmarks in (80, 12):
        embedded = landmark_mds(points, n_landmarks, 4)
        assert embedded.shape == (80, 4)
        np.testing.assert_allclose(distances(embedded), distances(points), atol=1e-8)
        np.testing.assert_allclose(embedded[:, 2:], 0.0, atol=1e-8)


def test_landmark_mds_of_one_repeated_point_is_zero():
    embedded = landmark_mds(np.tile([1.0, -2.0, 3.0], (30, 1)), 10, 3)
    assert embedded.shape == (30, 3) and np.all(embedded == 0.0)


def test_unit_radius_centres_and_scales():
    rng = np.random.default_rng(6)
    for size in (7.0, 0.01):  # spread wider and narrower than 1
        points = rng.normal(size=(50, 3)) * size + 5.0
        scaled = unit_radius(points)
        np.testing.assert_allclose(scaled.mean(axis=0), 0.0, atol=1e-12)
        assert np.sqrt(np.mean(np.sum(scaled ** 2, axis=1))) == pytest.approx(1.0)
        radius = np.sqrt(np.mean(np.sum((points - points.mean(0)) ** 2, 1)))
        np.testing.assert_allclose(scaled * radius, points - points.mean(axis=0), atol=1e-12)
    assert np.all(unit_radius(np.tile([2.0, 3.0], (5, 1))) == 0.0)  # one point stays put, centred


def test_raised_cosine_is_a_squared_cosine_bump():
    for half in (1, 4, 9):
        k = np.arange(-half, half + 1)
        bump = raised_cosine(half)
        np.testing.assert_allclose(bump, np.cos(np.pi * k / (2 * (half + 1))) ** 2, atol=1e-15)
        assert bump[half] == 1.0 and 0.0 < bump[0] == bump[-1] <= 0.5


def plain_select(curve, average, width, gap, threshold, max_keys=0):
    """The iteration of the paper with a search over every frame each time."""
    t = len(curve)
    distance = np.linalg.norm(curve - average, axis=1)
    taken = np.zeros(t, dtype=bool)
    frames, scores = [], []
    while not max_keys or len(frames) < max_keys:
        free = np.where(taken, -np.inf, distance)
        key = int(np.argmax(free))
        if free[key] <= threshold:
            break
        frames.append(key)
        scores.append(distance[key])
        gap_to_curve = curve[key] - average[key]
        for f in range(max(0, key - width), min(t, key + width + 1)):
            average[f] += gap_to_curve * np.cos(np.pi * (f - key) / (2 * (width + 1))) ** 2
        distance = np.linalg.norm(curve - average, axis=1)
        taken[max(0, key - gap):key + gap + 1] = True
    return frames, scores


@pytest.mark.parametrize("width, gap, block", [(5, 2, 16), (3, 12, 7), (40, 0, 16), (2, 30, 1024), (3, 5, 1)])
def test_select_poses_is_the_plain_iteration(monkeypatch, width, gap, block):
    monkeypatch.setattr(assa, "PICK_BLOCK", block)  # block borders inside and outside each bump
    rng = np.random.default_rng(width + gap)
    curve = np.cumsum(rng.normal(size=(300, 3)), axis=0)
    average = curve + rng.normal(scale=0.5, size=curve.shape)
    expected, expected_scores = plain_select(curve, average.copy(), width, gap, 0.3)
    # room for one pick more than expected: a wrong search fails here rather than never ending
    frames, scores = select_poses(curve, average.copy(), width, gap, 0.3, len(expected) + 1)
    assert frames == expected and len(frames) > 5
    np.testing.assert_allclose(scores, expected_scores, rtol=1e-12)
    assert select_poses(curve, average.copy(), width, gap, 0.3, 7)[0] == expected[:7]


def test_select_poses_bends_the_average_to_touch_each_pick():
    rng = np.random.default_rng(8)
    curve = np.cumsum(rng.normal(size=(120, 2)), axis=0)
    average = moving_average(curve, 15)
    frames, _ = select_poses(curve, average, 6, 3, 0.0, 5)
    for key in frames[-1:]:
        np.testing.assert_allclose(average[key], curve[key], atol=1e-12)


def test_select_poses_stops_at_the_threshold_and_picks_above_it():
    curve = np.zeros((40, 1))
    curve[[5, 20, 33], 0] = [3.0, 2.0, 1.0]  # spikes the average does not follow
    average = np.zeros((40, 1))
    frames, scores = select_poses(curve, average.copy(), 1, 1, 1.0, 0)
    assert frames == [5, 20] and scores == [3.0, 2.0]  # 1.0 is not above the threshold 1.0
    assert select_poses(curve, average.copy(), 1, 1, 0.99, 0)[0] == [5, 20, 33]
    assert select_poses(curve, average.copy(), 1, 1, 0.5, 2)[0] == [5, 20]
    # no gap: the frames beside a pick, bent away from the average, are picked in turn
    frames, scores = select_poses(curve, average.copy(), 1, 0, 0.9, 0)
    expected, expected_scores = plain_select(curve, average.copy(), 1, 0, 0.9)
    assert frames == expected and len(frames) > 3
    np.testing.assert_allclose(scores, expected_scores)
    near = np.zeros((40, 1))
    near[[10, 13], 0] = [2.0, 1.5]
    assert select_poses(near, average.copy(), 1, 3, 0.0, 0)[0] == [10]  # 13 is within the gap
    assert select_poses(near, average.copy(), 1, 2, 0.0, 0)[0] == [10, 13]


def test_the_detector_finds_the_key_poses_of_a_short_motion():
    motion, truth = short_motion(n_keyposes=5, seed=2)
    result = detect(motion, "assa")
    assert result.method == "assa" and result.n_frames == motion.n_frames
    m = match(result.frames, truth, int(round(10 * FPS / 120)) + 1)
    assert m.recall == 1.0  # the baseline over-detects: its precision is low
    assert np.all(np.diff(result.frames) > 0.2 * FPS)


def test_the_reported_curve_is_the_distance_to_the_smoothed_curve():
    """The curve is |C - A| with A three passes of a `window` moving average of C; the threshold
    is `stop` of its largest value; every score is above it, and the first pick, the frame of
    largest distance, is scored with that distance."""
    motion, _ = short_motion()  # standing along +Z: detect does not turn it
    detector = get_detector("assa", window=0.4, stop=0.5)
    result = detector.detect(motion)
    curve = detector.motion_curve(motion, map_motion(motion).points)
    average = curve
    for _ in range(3):
        average = moving_average(average, int(round(0.4 * FPS)))
    first = np.linalg.norm(curve - average, axis=1)
    np.testing.assert_allclose(result.curve, first, atol=1e-9)
    assert result.threshold == pytest.approx(0.5 * first.max())
    assert np.all(result.scores > result.threshold)
    top = int(np.argmax(first))  # picked first, at its distance
    assert result.scores[list(result.frames).index(top)] == pytest.approx(first.max())


def test_max_keys_stop_and_min_gap():
    motion, _ = short_motion(n_keyposes=4, seed=3)
    assert detect(motion, "assa", max_keys=2).frames.size == 2
    everything = detect(motion, "assa", stop=0.0, min_gap=0.0).frames
    fewer = detect(motion, "assa", stop=0.9).frames
    assert everything.size > detect(motion, "assa").frames.size >= fewer.size >= 1
    spaced = detect(motion, "assa", stop=0.0, min_gap=0.5).frames
    assert np.all(np.diff(spaced) > 0.5 * FPS) and spaced.size >= 3


def test_the_motion_curve_has_the_dimensions_asked():
    motion, _ = short_motion(n_keyposes=2, seed=4)
    mapping = map_motion(motion).points
    for dims in (2, 5):
        curve = get_detector("assa", dimensions=dims).motion_curve(motion, mapping)
        assert curve.shape == (motion.n_frames, dims)
        spread = curve.std(axis=0)
        assert np.all(spread[:-1] >= spread[1:] - 1e-12) and spread[-1] > 0


def test_the_same_motion_bigger_or_moved_gives_the_same_synopsis():
    motion, _ = short_motion(n_keyposes=3, seed=5)
    base = detect(motion, "assa")
    moved = detect(Motion(motion.positions * 100.0 + np.array([2.0, -8.0, 0.5]), motion.names,
                          motion.parents, motion.fps), "assa")
    np.testing.assert_array_equal(base.frames, moved.frames)
    np.testing.assert_allclose(base.scores, moved.scores, rtol=1e-6)


def test_the_same_motion_at_another_frame_rate_gives_the_same_poses_in_seconds():
    slow, _ = short_motion(n_keyposes=3, seed=6, fps=30.0)
    fast, _ = short_motion(n_keyposes=3, seed=6, fps=60.0)
    at_slow, at_fast = detect(slow, "assa").frames / 30.0, detect(fast, "assa").frames / 60.0
    same = match(np.round(at_slow * 60).astype(int), np.round(at_fast * 60).astype(int), 3)
    assert same.hits == same.n_detected == same.n_truth >= 6


def test_a_still_motion_has_no_key_poses():
    motion, _ = short_motion(n_keyposes=1, seed=0)
    still = Motion(np.repeat(motion.positions[:1], 60, axis=0), motion.names, motion.parents, motion.fps)
    assert detect(still, "assa").frames.size == 0


def test_a_nan_on_any_joint_is_refused():
    motion, _ = short_motion(n_keyposes=1, seed=0)
    positions = motion.positions.copy()
    positions[7, motion.index("LeftToe")] = np.nan
    with pytest.raises(MotionError, match=r"'LeftToe'.*frame 7"):
        detect(Motion(positions, motion.names, motion.parents, motion.fps), "assa")
