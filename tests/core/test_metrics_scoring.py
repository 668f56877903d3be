"""The scores behind every README table: tolerance edges, one-to-one matching, pooling, errors in cm.

Each case is chosen so that a plausible slip (an edge moved by one, a detection used twice, a
component dropped from a distance) changes the number.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from core.errors import MotionError
from core.metrics import Match, joint_errors_cm, match, reconstruction_error_cm


def test_a_detection_exactly_at_either_tolerance_edge_is_a_hit():
    assert match([20], [10], tolerance=10).hits == 1
    assert match([0], [10], tolerance=10).hits == 1
    assert match([21], [10], tolerance=10).hits == 0
    assert match([-1], [10], tolerance=10).hits == 0


def test_two_truths_near_one_detection_take_it_once():
    one = match([5], [4, 6], tolerance=10)
    assert (one.hits, one.precision, one.recall) == (1, 1.0, 0.5)
    # the shared detection is not the first one: a sweep that rewinds would use it twice
    later = match([0, 50, 100], [50, 52], tolerance=5)
    assert later.hits == 1 and later.precision == pytest.approx(1 / 3)


def test_frames_are_whole_frame_indices():
    # a fractional frame counts as the frame it lies in: 10.9 is frame 10, within 10 of 0
    assert match([10.9], [0.0], tolerance=10).hits == 1
    assert match([0.0], [10.9], tolerance=10).hits == 1


def test_pooled_counts_add_each_field():
    pooled = Match(1, 2, 3) + Match(4, 6, 9)
    assert (pooled.hits, pooled.n_detected, pooled.n_truth) == (5, 8, 12)
    assert pooled.precision == pytest.approx(5 / 8) and pooled.ratio == pytest.approx(8 / 12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_joint_error_counts_each_axis(axis):
    offset = np.zeros(3)
    offset[axis] = 0.05
    original = np.zeros((2, 1, 3))
    assert joint_errors_cm(original, original + offset) == pytest.approx(np.full((2, 1), 5.0))


def test_joint_error_is_the_euclidean_distance_in_cm():
    reduced = np.array([[[0.03, 0.04, 0.12]]])
    assert joint_errors_cm(np.zeros((1, 1, 3)), reduced)[0, 0] == pytest.approx(13.0)


def test_empty_motions_have_no_error():
    empty = SimpleNamespace(positions=np.zeros((0, 2, 3)))
    assert reconstruction_error_cm(empty, empty) == (0.0, 0.0)


def test_motions_of_different_shapes_are_refused_naming_both():
    with pytest.raises(MotionError, match=r"\(2, 1, 3\) and \(3, 1, 3\)"):
        reconstruction_error_cm(SimpleNamespace(positions=np.zeros((2, 1, 3))),
                                SimpleNamespace(positions=np.zeros((3, 1, 3))))
