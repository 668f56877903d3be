"""Semantic consistency (DESIGN §5): do key poses land on the same phases across performers?

Two clips of one class by different actors are aligned in time (`propagate.Alignment`: DTW on
body-size-normalised, heading-aligned poses and their velocities). Each key pose of one clip is
carried along the warping path onto the other, and counts as consistent when it lands within
±tolerance frames of a key pose there. The same count for randomly placed key poses (same
numbers, averaged over seeded draws) is chance; the lift is the difference in points.
"""

import numpy as np

from .propagate import Alignment

__all__ = ["Alignment", "hits_within", "pair_consistency"]


def hits_within(frames, targets, tolerance):
    """How many of `frames` lie within ±tolerance of some target (not one-to-one)."""
    targets = np.sort(np.asarray(targets))
    if targets.size == 0 or len(frames) == 0:
        return 0
    idx = np.clip(np.searchsorted(targets, frames), 1, targets.size - 1) if targets.size > 1 else 0
    near = np.minimum(np.abs(targets[idx] - frames), np.abs(targets[np.maximum(idx - 1, 0)] - frames))
    return int((near <= tolerance).sum())


def pair_consistency(alignment, keys_a, keys_b, tolerance=10, n_random=50, seed=0):
    """(consistent, chance, carried) for A's key poses carried onto B's."""
    consistent = hits_within(alignment.carry(keys_a), keys_b, tolerance)
    rng = np.random.default_rng(seed)
    chance = 0.0
    for _ in range(n_random):
        ra = rng.choice(alignment.n_a, size=len(keys_a), replace=False) if len(keys_a) else []
        rb = rng.choice(alignment.n_b, size=len(keys_b), replace=False) if len(keys_b) else []
        chance += hits_within(alignment.carry(ra), rb, tolerance)
    return consistent, chance / n_random, len(keys_a)
