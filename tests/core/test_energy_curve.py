"""The seed method's curve to the unit: the paper's sum, cut at the ends, per neighbour and body height."""

import numpy as np
import pytest

from core import synth
from core.detectors import detect
from core.detectors.energy import DISTANCE_PAIRS, pair_distances, window_deviation
from core.skeleton import body_size, map_body_points


def slow_deviation(x, w):
    """Σ_{t'} (x_t - x_t') over the frames t' within w of t that exist, the slow way."""
    return np.array([sum(x[t] - x[u] for u in range(max(0, t - w), min(len(x), t + w + 1)))
                     for t in range(len(x))])


@pytest.mark.parametrize("w", [1, 3, 7])
def test_window_deviation_is_the_sum_over_the_window_cut_at_both_ends(w):
    x = np.random.default_rng(w).normal(size=(20, 2))
    np.testing.assert_allclose(window_deviation(x, w), slow_deviation(x, w), atol=1e-12)
    np.testing.assert_allclose(window_deviation(x[:, 0], w), slow_deviation(x[:, 0], w), atol=1e-12)


def test_pair_distances_are_the_five_point_distances():
    motion, _ = synth.keypose_motion(n_keyposes=1, seed=2)
    mapping = map_body_points(motion.names, motion.parents)
    expected = np.stack([np.linalg.norm(motion.joint(mapping[a]) - motion.joint(mapping[b]), axis=1)
                         for a, b in DISTANCE_PAIRS], axis=1)
    np.testing.assert_allclose(pair_distances(motion, mapping), expected, rtol=1e-12)


def test_the_curve_is_the_paper_energy_per_neighbour_and_body_height():
    motion, _ = synth.keypose_motion(n_keyposes=2, seed=5)
    mapping = map_body_points(motion.names, motion.parents)
    kp = detect(motion, "energy", epsilon=0.1)
    w = 12  # 0.1 s at 120 fps
    paper = np.abs(slow_deviation(pair_distances(motion, mapping), w)).sum(axis=1)
    np.testing.assert_allclose(kp.curve, paper / (2 * w * body_size(motion, mapping)), rtol=1e-9, atol=1e-12)


def test_only_maxima_strictly_above_tau_are_key_poses_scored_by_the_curve():
    motion, _ = synth.keypose_motion(n_keyposes=4, seed=1)
    everything = detect(motion, "energy", tau=0.0)
    heights = np.sort(everything.curve[everything.frames])
    tau = float(heights[len(heights) // 2])
    kp = detect(motion, "energy", tau=tau)
    assert list(kp.frames) == [f for f in everything.frames if everything.curve[f] > tau]
    assert kp.frames.size == len(heights) - len(heights) // 2 - 1
    np.testing.assert_array_equal(kp.scores, kp.curve[kp.frames])
    assert kp.threshold == tau


def test_a_float32_signal_is_summed_in_float64():
    # Blender hands out float32 positions: cumulative sums in float32 lose the small differences
    x = (1000.0 + np.random.default_rng(0).normal(scale=1e-3, size=5000)).astype(np.float32)
    got = window_deviation(x, 3)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, slow_deviation(x.astype(np.float64), 3), atol=1e-9)
