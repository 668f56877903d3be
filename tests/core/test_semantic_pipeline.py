"""The default detector step by step, against its docstring: heading, the 15 features, the
multi-scale curve and the relative, separated peaks."""

import numpy as np
import pytest

from core import synth
from core.detectors import detect, semantic
from core.detectors.energy import pair_distances
from core.features import extremality, running_extremes
from core.motion import Motion
from core.peaks import find_peaks, separate
from core.skeleton import body_size, map_body_points


def test_heading_is_the_unit_forward_vector_left_of_the_hip_line():
    hips = np.array([[[1, 0, 0], [-1, 0, 0]], [[0, 3, 0], [0, -3, 0]], [[0, 0, 1], [0, 0, 1]]], dtype=float)
    motion = Motion(hips, ("L", "R"), (-1, -1), 30.0)
    forward = semantic.heading(motion, {"hip_l": "L", "hip_r": "R"})
    np.testing.assert_allclose(forward, [[0, 1], [-1, 0], [0, 0]])


def test_the_fifteen_features_in_body_heights():
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=8, fps=30)
    mapping = map_body_points(motion.names, motion.parents)
    z = {p: motion.joint(j)[:, 2] for p, j in mapping.items()}
    floor = np.percentile(np.min([z[p] for p in ("foot_l", "foot_r", "toe_l", "toe_r")], axis=0), 2.0)
    forward = semantic.heading(motion, mapping)
    pelvis = motion.joint(mapping["pelvis"])
    expected = list(pair_distances(motion, mapping).T) + [z["pelvis"] - floor, z["head"] - z["pelvis"]]
    for s in "lr":
        expected += [z[f"hand_{s}"] - z["pelvis"], z[f"foot_{s}"] - floor]
        for limb in ("hand", "foot"):
            expected.append(np.sum((motion.joint(mapping[f"{limb}_{s}"]) - pelvis)[:, :2] * forward, axis=1))
    size = body_size(motion, mapping)
    np.testing.assert_allclose(semantic.whole_body_features(motion, mapping),
                               np.stack(expected, axis=1) / size, rtol=1e-12, atol=1e-12)


def spec_curve(motion, epsilon, scales, falloff):
    """Weights that fall off as the window doubles; the mean over features of the weighted sum."""
    features = semantic.whole_body_features(motion, map_body_points(motion.names, motion.parents))
    total = sum(falloff ** k * extremality(features, max(1, round(epsilon * 2 ** k * motion.fps)), strict=True)
                for k in range(scales))
    return total.sum(axis=1) / (sum(falloff ** k for k in range(scales)) * features.shape[1])


@pytest.mark.parametrize("scales, falloff", [(3, 0.5), (2, 1.0), (1, 0.0)])
def test_the_curve_is_the_weighted_mean_extremality_over_scales_and_features(scales, falloff):
    motion, _ = synth.keypose_motion(n_keyposes=3, seed=9, fps=30)
    kp = detect(motion, "semantic", epsilon=0.1, scales=scales, falloff=falloff)
    np.testing.assert_allclose(kp.curve, spec_curve(motion, 0.1, scales, falloff), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("prominence, separation, context", [(0.3, 0.25, 2.0), (0.05, 0.5, 0.5), (0.0, 0.0, 5.0)])
def test_key_poses_are_the_separated_peaks_prominent_against_their_local_top(prominence, separation, context):
    motion, _ = synth.keypose_motion(n_keyposes=4, seed=10, fps=30)
    kp = detect(motion, "semantic", prominence=prominence, separation=separation, context=context)
    peaks, prom = find_peaks(kp.curve, min_height=semantic.STILL)
    top = np.maximum(*running_extremes(kp.curve, max(1, round(context * 30)), np.maximum))[peaks]
    relative = prom / top
    keep = relative >= prominence
    frames = separate(peaks[keep], relative[keep], max(1, round(separation * 30)))
    assert list(kp.frames) == list(frames) and frames.size >= 4
    np.testing.assert_allclose(kp.scores, np.clip(relative[keep][np.searchsorted(peaks[keep], frames)], 0, 1))
    assert kp.warnings == [] and kp.threshold is None


def test_key_poses_at_least_the_separation_apart_and_the_stronger_kept():
    motion, _ = synth.keypose_motion(n_keyposes=6, seed=11, fps=30)
    loose = detect(motion, "semantic", separation=0.0, prominence=0.0)
    tight = detect(motion, "semantic", separation=1.0, prominence=0.0)
    assert np.all(np.diff(tight.frames) >= 30) and tight.frames.size < loose.frames.size
    assert set(tight.frames) <= set(loose.frames)


def test_a_still_motion_has_no_key_pose_and_says_so():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=0, fps=30)
    still = Motion(np.repeat(motion.positions[:1], 60, axis=0), motion.names, motion.parents, 30.0, "still.bvh")
    kp = detect(still, "semantic")
    assert kp.frames.size == 0 and kp.warnings == ["still.bvh: no pose stands out; the motion may be still"]


def test_the_features_do_not_change_where_the_performer_stands():
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=8, fps=30)
    moved = Motion(motion.positions + [3.0, 5.0, 0.0], motion.names, motion.parents, motion.fps)
    mapping = map_body_points(motion.names, motion.parents)
    np.testing.assert_allclose(semantic.whole_body_features(moved, mapping),
                               semantic.whole_body_features(motion, mapping), atol=1e-9)


def test_a_rig_without_toes_stands_on_its_feet():
    motion, _ = synth.keypose_motion(n_keyposes=3, seed=12, fps=30)
    keep = [j for j, name in enumerate(motion.names) if not name.endswith("Toe")]
    parents = tuple(keep.index(motion.parents[j]) if motion.parents[j] >= 0 else -1 for j in keep)
    toeless = Motion(motion.positions[:, keep], [motion.names[j] for j in keep], parents, motion.fps)
    mapping = map_body_points(toeless.names, toeless.parents, required=semantic.SemanticDetector.body_points)
    feet = np.min([toeless.joint(mapping[p])[:, 2] for p in ("foot_l", "foot_r")], axis=0)
    pelvis_height = semantic.whole_body_features(toeless, mapping)[:, 5] * body_size(toeless, mapping)
    np.testing.assert_allclose(pelvis_height, toeless.joint(mapping["pelvis"])[:, 2] - np.percentile(feet, 2.0))
    assert detect(toeless, "semantic").frames.size >= 3


def test_a_peak_whose_relative_prominence_equals_the_threshold_is_kept():
    motion, _ = synth.keypose_motion(n_keyposes=4, seed=10, fps=30)
    every = detect(motion, "semantic", prominence=0.0, separation=0.0)
    k = int(np.argsort(every.scores)[len(every.scores) // 2])
    at = detect(motion, "semantic", prominence=float(every.scores[k]), separation=0.0)
    assert every.frames[k] in set(at.frames)
    assert list(at.frames) == [f for f, s in zip(every.frames, every.scores) if s >= every.scores[k]]
