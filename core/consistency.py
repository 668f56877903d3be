"""Semantic consistency (DESIGN §5): do key poses land on the same phases across performers?

Two clips of one class by different actors are aligned in time by DTW on body-size-normalised,
heading-aligned poses (at about 30 fps, as a phase needs no more). Each key pose of one clip is
carried along the warping path onto the other, and counts as consistent when it lands within
±tolerance frames of a key pose there. The same count for randomly placed key poses (same
numbers, averaged over seeded draws) is chance; the lift is the difference in points.
"""

from dataclasses import dataclass

import numpy as np

from .errors import MotionError
from .skeleton import BODY_POINTS, body_size, map_motion

POSE_POINTS = tuple(p for p in BODY_POINTS if p != "pelvis")


def normalised_poses(motion, mapping=None, step=1):
    """(T', P*3) body points relative to the pelvis, turned to face +Y, in body heights.

    The heading is the direction perpendicular to the hip line in the ground plane, so the
    same movement performed facing another way gives the same poses.
    """
    mapping = mapping or map_motion(motion).points
    points = [p for p in POSE_POINTS if p in mapping]
    pos = motion.positions[::step]
    pelvis = pos[:, motion.index(mapping["pelvis"])]
    across = pos[:, motion.index(mapping["hip_l"])] - pos[:, motion.index(mapping["hip_r"])]
    angle = np.arctan2(across[:, 1], across[:, 0])  # hip line along +X when facing +Y
    c, s = np.cos(-angle), np.sin(-angle)
    rel = np.stack([pos[:, motion.index(mapping[p])] for p in points], axis=1) - pelvis[:, None]
    turned = np.stack([c[:, None] * rel[..., 0] - s[:, None] * rel[..., 1],
                       s[:, None] * rel[..., 0] + c[:, None] * rel[..., 1], rel[..., 2]], axis=-1)
    return turned.reshape(len(pos), -1) / body_size(motion, mapping)


def dtw_path(a, b):
    """Optimal warping path [(i, j)] between sequences a (n, d) and b (m, d), Euclidean cost.

    Filled along anti-diagonals so each step is one vector operation: O(n·m) time and memory,
    fine for clips of a few hundred frames at 30 fps.
    """
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        raise MotionError("cannot align an empty motion")
    cost = np.sqrt(np.maximum(((a * a).sum(1)[:, None] + (b * b).sum(1)[None] - 2 * a @ b.T), 0.0))
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for d in range(2, n + m + 1):
        i = np.arange(max(1, d - m), min(n, d - 1) + 1)
        j = d - i
        best = np.minimum(np.minimum(acc[i - 1, j - 1], acc[i - 1, j]), acc[i, j - 1])
        acc[i, j] = cost[i - 1, j - 1] + best
    path, i, j = [], n, m
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        step = np.argmin([acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1]])
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return np.array(path[::-1])


def carry(frames, path, step, n_target):
    """Frames of clip A carried onto clip B along a path computed every `step` frames."""
    frames = np.asarray(frames, dtype=np.float64)
    src = path[:, 0] * step
    dst = path[:, 1] * step
    # several b frames may align with one a frame: interpolate through their means
    keys, first = np.unique(src, return_index=True)
    means = np.add.reduceat(dst, first) / np.diff(np.append(first, len(dst)))
    return np.clip(np.round(np.interp(frames, keys, means)), 0, n_target - 1).astype(np.int64)


def hits_within(frames, targets, tolerance):
    """How many of `frames` lie within ±tolerance of some target (not one-to-one)."""
    targets = np.sort(np.asarray(targets))
    if targets.size == 0 or len(frames) == 0:
        return 0
    idx = np.clip(np.searchsorted(targets, frames), 1, targets.size - 1) if targets.size > 1 else 0
    near = np.minimum(np.abs(targets[idx] - frames), np.abs(targets[np.maximum(idx - 1, 0)] - frames))
    return int((near <= tolerance).sum())


@dataclass
class Alignment:
    """The warping path between two clips, computed once and reused for every method."""

    path: np.ndarray
    step: int
    n_a: int
    n_b: int

    @classmethod
    def of(cls, motion_a, motion_b, analysis_fps=30.0):
        step = max(1, int(round(motion_a.fps / analysis_fps)))
        return cls(dtw_path(normalised_poses(motion_a, step=step), normalised_poses(motion_b, step=step)),
                   step, motion_a.n_frames, motion_b.n_frames)

    def reversed(self):
        return Alignment(self.path[:, ::-1], self.step, self.n_b, self.n_a)


def pair_consistency(alignment, keys_a, keys_b, tolerance=10, n_random=50, seed=0):
    """(consistent, chance, carried) for A's key poses carried onto B's."""
    carried = carry(keys_a, alignment.path, alignment.step, alignment.n_b)
    consistent = hits_within(carried, keys_b, tolerance)
    rng = np.random.default_rng(seed)
    chance = 0.0
    for _ in range(n_random):
        ra = rng.choice(alignment.n_a, size=len(keys_a), replace=False) if len(keys_a) else []
        rb = rng.choice(alignment.n_b, size=len(keys_b), replace=False) if len(keys_b) else []
        chance += hits_within(carry(ra, alignment.path, alignment.step, alignment.n_b), rb, tolerance)
    return consistent, chance / n_random, len(keys_a)
