"""Peak picking at its edges: thresholds met exactly, a lone peak, two close peaks, ties, index types."""

import numpy as np
import pytest

import core.detectors  # noqa: F401  (core.peaks is imported through the detectors it serves)
from core.peaks import find_peaks, prominences, separate


def test_a_peak_exactly_at_the_height_or_prominence_threshold_is_kept():
    curve = [0, 2, 1, 3, 0]  # peak 1 rises 2 above the start, 1 above the dip to peak 3
    assert list(find_peaks(curve, min_height=2)[0]) == [1, 3]
    peaks, prom = find_peaks(curve, min_prominence=1)
    assert list(peaks) == [1, 3] and list(prom) == [1, 3]


def test_by_default_every_local_maximum_is_a_peak():
    peaks, prom = find_peaks([-5, -4.9, -5, -4.8, -5])
    assert list(peaks) == [1, 3] and prom == pytest.approx([0.1, 0.2])


def test_a_lone_peak_has_its_height_above_the_higher_base():
    assert list(prominences([0, 3, 1], [1])) == [2]


def test_two_close_peaks_keep_the_higher():
    assert list(separate([10, 12], [1, 2], 5)) == [12]
    assert list(separate([10, 12], [2, 1], 5)) == [10]


def test_peaks_one_frame_apart_are_too_close_for_a_separation_of_two():
    assert list(separate([1, 2], [1, 2], 2)) == [2]
    assert list(separate([1, 3], [1, 2], 2)) == [1, 3]


def test_equal_priorities_go_to_the_earlier_peak():
    peaks = np.arange(0, 120, 3)
    assert list(separate(peaks, np.ones(peaks.size), 5)) == list(peaks[::2])


def test_peak_indices_given_as_whole_floats_come_back_as_integers():
    # frames read back from JSON are floats; they index the curve and return as int64
    assert list(prominences([0.0, 3.0, 1.0], [1.0])) == [2.0]
    kept = separate([1.0, 9.0], [1, 2], 3)
    assert kept.dtype == np.int64 and list(kept) == [1, 9]
    assert separate([4.0], [1], 3).dtype == np.int64
