"""The default detector on real mocap: the targets of its issue, measured, not assumed."""

import numpy as np
import pytest

from core import synth
from core.detectors import detect, local_maxima
from core.detectors.semantic import SemanticDetector, whole_body_features
from core.evaluate import align_pairs, consistency, detections, load_clips, score
from core.features import extremality, running_extremes
from core.io import read_motion
from core.motion import Motion
from core.peaks import find_peaks
from core.skeleton import map_body_points


@pytest.fixture(scope="module")
def hdm05(mocap):
    return load_clips(mocap / "hdm05", mocap / "hdm05" / "keyposes.json")


@pytest.mark.parametrize("n_frames, width", [(1, 3), (9, 3), (100, 7), (5, 10), (50, 0)])
def test_running_extremes_are_the_windows_before_and_after_each_frame(n_frames, width):
    x = np.random.default_rng(n_frames).normal(size=(n_frames, 2))
    for op, reduce in ((np.minimum, np.min), (np.maximum, np.max)):
        before, after = running_extremes(x, width, op)
        for t in range(n_frames):
            assert np.array_equal(before[t], reduce(x[max(0, t - width):t + 1], axis=0))
            assert np.array_equal(after[t], reduce(x[t:t + width + 1], axis=0))


def test_extremality_sees_broad_and_sharp_extremes_not_slopes():
    t = np.linspace(0, 1, 121)
    broad = -((t - 0.5) ** 2)  # one wide maximum
    e = extremality(broad[:, None], 40, strict=True)[:, 0]
    assert np.argmax(e) == 60 and e[10] == 0.0
    periodic = np.sin(2 * np.pi * 4 * t)[:, None]  # a crest or trough every 15 frames; windows of ±45
    e = extremality(periodic, 45, strict=True)[:, 0]
    inner = slice(46, 75)  # away from the clip's borders, which are extremes of their own
    extremes = np.flatnonzero(np.abs(np.sin(2 * np.pi * 4 * t)) > 0.99)
    crossings = np.flatnonzero(np.abs(np.sin(2 * np.pi * 4 * t)) < 0.01)
    assert set(local_maxima(e[inner]) + 46) <= set(extremes) | set(extremes + 1)
    assert e[crossings[(crossings > 46) & (crossings < 75)]].max() < 0.05 * e.max()


def test_hdm05_targets(hdm05):
    clips, tolerance = hdm05
    keys = detections(clips, "semantic")
    total, by_actor = score(clips, tolerance, keys)
    assert total.f_measure >= 0.65
    assert 0.70 <= total.ratio <= 1.50
    assert min(m.f_measure for m in by_actor.values()) >= 0.6
    lift = consistency(clips, align_pairs(clips), keys, tolerance)["all"]["lift"]
    assert lift >= 45


def test_beats_the_seed_method(hdm05):
    clips, tolerance = hdm05
    ours, _ = score(clips, tolerance, detections(clips, "semantic"))
    seed, _ = score(clips, tolerance, detections(clips, "energy"))
    assert ours.f_measure > seed.f_measure + 0.1


def test_a_key_pose_at_most_steps_of_a_walk(mocap):
    motion = read_motion(mocap / "cmu_bvh" / "cgspeed_max_131_01.bvh")
    mapping = map_body_points(motion.names, motion.parents)
    features = whole_body_features(motion, mapping)
    left_ahead = features[:, 9 + 1] - features[:, 13 + 1]  # forward reach of the left foot minus the right
    steps = np.sort(np.concatenate([find_peaks(s, 0.15, int(0.3 * motion.fps))[0] for s in (left_ahead, -left_ahead)]))
    assert len(steps) >= 8
    keys = detect(motion, "semantic").frames
    near = [np.min(np.abs(keys - s)) <= 0.25 * motion.fps for s in steps]
    assert np.mean(near) >= 0.6


@pytest.mark.parametrize("clip", ["cmu_bvh/cgspeed_max_131_01.bvh", "cmu_bvh/cgspeed_max_131_03.bvh",
                                  "cmu_mocap6/amc/13_29_first600.amc"])
def test_never_more_than_one_key_pose_per_quarter_second(mocap, clip):
    asf = mocap / "cmu_mocap6" / "asf" / "13.asf" if clip.endswith(".amc") else None
    motion = read_motion(mocap / clip, asf=asf)
    keys = detect(motion, "semantic")
    assert len(keys.frames) >= motion.n_frames / motion.fps / 4  # something in every few seconds
    assert np.diff(keys.frames).min() >= 0.25 * motion.fps
    assert np.all((keys.scores > 0) & (keys.scores <= 1))


def raised_hands(centres, heights, fps=120.0, n_frames=720):
    """The synthetic performer standing still, raising both hands in narrow bumps at `centres`."""
    still, _ = synth.keypose_motion(n_keyposes=0, rest_s=n_frames / fps)
    positions = np.repeat(still.positions[:1], n_frames, axis=0)
    t = np.arange(n_frames)[:, None]
    lift = np.sum(np.asarray(heights) * np.exp(-0.5 * ((t - np.asarray(centres)) / 5.0) ** 2), axis=1)
    for name, share in (("LeftWrist", 1.0), ("RightWrist", 1.0), ("LeftElbow", 0.5), ("RightElbow", 0.5)):
        positions[:, still.names.index(name), 2] += share * lift
    return Motion(positions, still.names, still.parents, fps, "raised hands")


def test_key_poses_a_frame_closer_than_the_default_separation_are_one():
    """Default 0.25 s = 30 frames at 120 fps: of two raises 29 frames apart the higher is kept,
    of two raises 30 frames apart both are."""
    assert {p.name: p.default for p in SemanticDetector.params}["separation"] == 0.25
    motion = raised_hands([150, 179, 450, 480], [0.5, 0.45, 0.5, 0.45])
    candidates = set(detect(motion, "semantic", separation=0.0).frames.tolist())
    assert {150, 179, 450, 480} <= candidates  # each raise is a key pose when nothing is separated
    keys = set(detect(motion, "semantic").frames.tolist())
    assert keys & {150, 179} == {150}
    assert keys & {450, 480} == {450, 480}
