"""Scores: tolerance matching against ground truth, and reconstruction error in centimetres."""

from dataclasses import dataclass

import numpy as np

from .errors import MotionError


@dataclass(frozen=True)
class Match:
    hits: int  # ground-truth key poses matched one-to-one by a detection within tolerance
    n_detected: int
    n_truth: int

    @property
    def recall(self):
        return self.hits / self.n_truth if self.n_truth else float("nan")

    @property
    def precision(self):
        return self.hits / self.n_detected if self.n_detected else float("nan")

    @property
    def f_measure(self):
        r, p = self.recall, self.precision
        return 2 * r * p / (r + p) if r + p > 0 else 0.0

    @property
    def ratio(self):
        return self.n_detected / self.n_truth if self.n_truth else float("nan")

    def __add__(self, other):
        """Pooled counts, as the seed's table sums over all clips."""
        return Match(self.hits + other.hits, self.n_detected + other.n_detected,
                     self.n_truth + other.n_truth)


def match(detected, truth, tolerance):
    """One-to-one matching of detections to truth within ±tolerance frames (maximum matching).

    Both sorted: a greedy sweep that pairs each truth with the earliest unused detection
    within reach is optimal for interval matching on a line.
    """
    det = np.sort(np.asarray(detected, dtype=np.int64))
    tru = np.sort(np.asarray(truth, dtype=np.int64))
    hits, i = 0, 0
    for t in tru:
        while i < det.size and det[i] < t - tolerance:
            i += 1
        if i < det.size and det[i] <= t + tolerance:
            hits += 1
            i += 1
    return Match(hits, int(det.size), int(tru.size))


def reconstruction_error_cm(original, reduced):
    """(mean, max) joint-position error in cm between two Motions of the same rig and length."""
    a, b = np.asarray(original.positions), np.asarray(reduced.positions)
    if a.shape != b.shape:
        raise MotionError(f"cannot compare motions of shapes {a.shape} and {b.shape}")
    if a.size == 0:
        return 0.0, 0.0
    d = joint_errors_cm(a, b)
    return float(d.mean()), float(d.max())


def joint_errors_cm(original, reduced):
    """(T, J) distance in cm between two (T, J, 3) position arrays in metres (the squares summed
    component by component: norm's reduction over an axis of three is three times slower)."""
    d = np.asarray(reduced) - np.asarray(original)
    squares = d[..., 0] * d[..., 0]
    squares += d[..., 1] * d[..., 1]
    squares += d[..., 2] * d[..., 2]
    return np.sqrt(squares) * 100.0
