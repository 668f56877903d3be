"""Carry key poses from a reference take to other takes of the same movement (DESIGN §5).

Both takes are resampled to `ANALYSIS_FPS` and described per frame by body-size-normalised,
heading-aligned poses, their velocities and the pelvis's vertical velocity (`features`), so
performers of other sizes, rigs and frame rates compare. Dynamic time warping aligns the two
(`warp_path`), coarse to fine in a band, so a long take needs linear memory. Each reference key
pose is carried along the path; one whose phase lies outside the target has no counterpart (see
`Alignment.has_counterpart`). The mean cost along the path says how alike the takes are: above
`SAME_MOVEMENT_COST` they are probably not the same movement.
"""

from dataclasses import dataclass

import numpy as np

from .errors import KeyposeError, MotionError
from .skeleton import BODY_POINTS, body_size, map_motion

ANALYSIS_FPS = 30.0  # a phase needs no more; chosen on the HDM05 bd->bk direction (30 > 60 > 15)
VELOCITY_WEIGHT = 0.3  # seconds: pose velocities count as the displacement over this time
LIFT_WEIGHT = 2.0  # seconds: the pelvis's vertical velocity (hops, jumps, crouches)
RADIUS = 8  # analysis frames either side of the coarse path searched at the finer level
FULL_CELLS = 40_000  # below this many cells, one full DTW without a coarser level
SAME_MOVEMENT_COST = 1.0  # alignment cost above which a warning says "not the same movement"
# (the equal-error point on half the HDM05 classes, checked on the other: bench/bench_propagate.py)
LOST_COST = 2.5  # a key pose carried at more than this many times the path's mean cost is lost
# (HDM05 bd -> bk hits reach 1.9, cut noisy synthetic takes' lost key poses 3.2 and up; bk -> bd
# is the held-out check, bench/bench_propagate.py)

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


def resample(values, fps, rate=ANALYSIS_FPS):
    """Rows of `values` (sampled at `fps`) linearly interpolated at `rate`, from time 0."""
    n = len(values)
    at = np.arange(int(np.floor((n - 1) * rate / fps + 1e-9)) + 1) * (fps / rate)
    lo = np.minimum(at.astype(np.int64), n - 1)
    hi = np.minimum(lo + 1, n - 1)
    w = (at - lo)[:, None]
    return values[lo] * (1.0 - w) + values[hi] * w


def features(motion, mapping=None, rate=ANALYSIS_FPS):
    """(T', D) per analysis frame: normalised pose, its velocity, and the pelvis's lift rate."""
    if motion.n_frames == 0:
        raise MotionError(f"{motion.label}: cannot align a motion without frames")
    mapping = mapping or map_motion(motion).points
    poses = resample(normalised_poses(motion, mapping), motion.fps, rate)
    lift = motion.joint(mapping["pelvis"])[:, 2:3] / body_size(motion, mapping)
    lift = resample(lift, motion.fps, rate)
    if len(poses) < 2:
        return np.concatenate([poses, np.zeros_like(poses), np.zeros_like(lift)], axis=1)
    return np.concatenate([poses, VELOCITY_WEIGHT * rate * np.gradient(poses, axis=0),
                           LIFT_WEIGHT * rate * np.gradient(lift, axis=0)], axis=1)


def spread(values):
    """RMS distance of a take's feature rows from their mean: the unit of the alignment cost.

    Energetic takes (hops) align at a higher raw cost than quiet ones; in this unit one
    threshold separates same from different movements for both.
    """
    return float(np.sqrt(((values - values.mean(axis=0)) ** 2).sum(axis=1).mean()))


def _halve(x):
    """Means of consecutive pairs of rows (an odd last row kept): the next coarser level."""
    h = len(x) // 2
    pairs = 0.5 * (x[0:2 * h:2] + x[1:2 * h:2])
    return np.concatenate([pairs, x[2 * h:]]) if len(x) % 2 else pairs


def _band(coarse, n, m, radius):
    """Per fine row, the columns [lo, hi) within `radius` of the coarse path projected up."""
    rows, cols = coarse[:, 0], coarse[:, 1]
    lo = np.full((n + 1) // 2 + 1, m)
    hi = np.zeros_like(lo)
    np.minimum.at(lo, rows, 2 * cols)
    np.maximum.at(hi, rows, np.minimum(2 * cols + 2, m))
    lo, hi = np.repeat(lo, 2)[:n], np.repeat(hi, 2)[:n]
    pad_lo = np.concatenate([np.full(radius, lo[0]), lo, np.full(radius, lo[-1])])
    pad_hi = np.concatenate([np.full(radius, hi[0]), hi, np.full(radius, hi[-1])])
    window = np.lib.stride_tricks.sliding_window_view
    lo = np.maximum(window(pad_lo, 2 * radius + 1).min(axis=1) - radius, 0)
    hi = np.minimum(window(pad_hi, 2 * radius + 1).max(axis=1) + radius, m)
    lo[0], hi[-1] = 0, m
    return lo, hi


def _band_costs(a, b, lo, width, block=64):
    """(n, width) Euclidean costs of the cells lo[i] .. lo[i] + width - 1 of each row i."""
    a2, b2 = (a * a).sum(axis=1), (b * b).sum(axis=1)
    out = np.empty((len(a), width))
    for r in range(0, len(a), block):
        rows = slice(r, min(r + block, len(a)))
        c0, c1 = lo[rows][0], min(lo[rows][-1] + width, len(b))
        dense = a2[rows, None] + b2[None, c0:c1] - 2.0 * (a[rows] @ b[c0:c1].T)
        cols = np.minimum(lo[rows, None] + np.arange(width) - c0, c1 - c0 - 1)
        out[rows] = np.sqrt(np.maximum(np.take_along_axis(dense, cols, axis=1), 0.0))
    return out


def _banded_dtw(a, b, lo, hi):
    """(path, mean cost) of DTW restricted to columns [lo[i], hi[i]) of each row i.

    Steps (1,1), (1,0), (0,1), each adding the Euclidean cost of the cell it enters. Row by
    row: the horizontal recurrence acc[j] = min(from_above[j], acc[j-1] + c[j]) is a running
    minimum of from_above - cumsum(c), so each row is a few vector operations. Row i is stored
    from column lo[i] - 1 (an infinite pad), wide enough to read the row below it shifted.
    """
    n, width = len(a), int((hi - lo).max())
    cost = _band_costs(a, b, lo, width)
    shift = np.diff(lo, prepend=0)
    acc = np.full((n + 1, width + 1 + int(shift.max())), np.inf)
    acc[0, 0] = 0.0  # a virtual row above row 0, at column -1: the path starts at (0, 0)
    for i in range(n):
        s, w = shift[i], hi[i] - lo[i]
        c = cost[i, :w]
        row = np.minimum(acc[i, s:s + w], acc[i, s + 1:s + 1 + w])
        run = c.cumsum()
        row += c
        row -= run
        np.minimum.accumulate(row, out=row)
        row += run
        acc[i + 1, 1:1 + w] = row
    lo_, hi_ = lo.tolist(), hi.tolist()

    def at(i, j):  # accumulated cost of cell (i, j), infinite outside the band
        return acc[i + 1, j - lo_[i] + 1] if i >= 0 and lo_[i] <= j < hi_[i] else np.inf

    i, j = n - 1, len(b) - 1
    if not np.isfinite(at(i, j)):
        raise MotionError("the alignment band does not reach the end of both takes")
    path = [(i, j)]
    while i > 0 or j > 0:
        d, v, h = at(i - 1, j - 1), at(i - 1, j), at(i, j - 1)
        if d <= v and d <= h:
            i, j = i - 1, j - 1
        elif v <= h:
            i -= 1
        else:
            j -= 1
        path.append((i, j))
    path = np.array(path[::-1])
    return path, float(cost[path[:, 0], path[:, 1] - lo[path[:, 0]]].mean())


def warp_path(a, b, radius=None, full_cells=None):
    """(path [(i, j)], mean cost) aligning sequences a (n, d) and b (m, d).

    Small problems get one full DTW; larger ones align both halved first and search only
    within `radius` of that path (coarse to fine), so time and memory grow linearly.
    """
    radius = RADIUS if radius is None else radius
    full_cells = FULL_CELLS if full_cells is None else full_cells
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        raise MotionError("cannot align an empty motion")
    if n * m <= full_cells or min(n, m) <= 2 * radius + 2:
        return _banded_dtw(a, b, np.zeros(n, dtype=np.int64), np.full(n, m))
    coarse, _ = warp_path(_halve(a), _halve(b), radius, full_cells)
    return _banded_dtw(a, b, *_band(coarse, n, m, radius))


@dataclass
class Alignment:
    """The warping path between a reference take A and a target take B, at the analysis rate."""

    path: np.ndarray  # (L, 2) analysis frames (i of A, j of B)
    cost: float  # mean cost along the path, in units of the takes' spread (see `spread`)
    local: np.ndarray  # (L,) the cost of each cell of the path, in the same unit
    fps_a: float
    fps_b: float
    n_a: int
    n_b: int
    rate: float = ANALYSIS_FPS

    @classmethod
    def of(cls, motion_a, motion_b, rate=ANALYSIS_FPS):
        fa, fb = features(motion_a, rate=rate), features(motion_b, rate=rate)
        path, _ = warp_path(fa, fb)
        local = np.linalg.norm(fa[path[:, 0]] - fb[path[:, 1]], axis=1)
        scale = np.sqrt(spread(fa) * spread(fb))
        local = local / scale if scale > 0 else np.where(local == 0, 0.0, np.inf)  # still takes
        return cls(path, float(local.mean()), local, motion_a.fps, motion_b.fps, motion_a.n_frames,
                   motion_b.n_frames, rate)

    def reversed(self):
        return Alignment(self.path[:, ::-1], self.cost, self.local, self.fps_b, self.fps_a, self.n_b, self.n_a,
                         self.rate)

    def carry(self, frames):
        """Frames of A (0-based) mapped onto B, through the mean B frame of each A analysis frame."""
        at = np.asarray(frames, dtype=np.float64) * (self.rate / self.fps_a)
        keys, first = np.unique(self.path[:, 0], return_index=True)
        means = np.add.reduceat(self.path[:, 1], first) / np.diff(np.append(first, len(self.path)))
        # the last frames of a take can lie past its last analysis frame: their ends meet too
        keys = np.append(keys, max(keys[-1], (self.n_a - 1) * self.rate / self.fps_a))
        means = np.append(means, max(means[-1], (self.n_b - 1) * self.rate / self.fps_b))
        mapped = np.interp(at, keys, means) * (self.fps_b / self.rate)
        return np.clip(np.round(mapped), 0, self.n_b - 1).astype(np.int64)

    def has_counterpart(self, frames):
        """For frames of A: False where that phase lies outside B (B starts later or ends earlier).

        The path must put such a phase somewhere: it piles it, with others, onto B's first or last
        frame, or, where B stands still there, spreads it over still frames unlike it. So a frame
        is lost when its row is piled onto B's first or last frame, or when its best cell on the
        path costs more than `LOST_COST` times the path's mean cost.
        """
        rows = np.clip(np.round(np.asarray(frames, dtype=np.float64) * (self.rate / self.fps_a)),
                       0, self.path[-1, 0]).astype(np.int64)
        lost = np.zeros(self.path[-1, 0] + 1, dtype=bool)
        for column in (0, self.path[-1, 1]):
            on = self.path[self.path[:, 1] == column, 0]
            if len(on) > 1:
                lost[on] = True
        best = np.full(len(lost), np.inf)
        np.minimum.at(best, self.path[:, 0], self.local)
        return ~(lost[rows] | (best[rows] > LOST_COST * self.cost))


@dataclass
class Propagation:
    frames: np.ndarray  # target frames of the reference key poses that have a counterpart
    sources: np.ndarray  # the reference frame each of `frames` was carried from
    unmatched: np.ndarray  # reference frames whose phase lies outside the target
    cost: float
    warnings: list


def parse_frames(text):
    """`--frames 12,40,97` as a list of ints, or a KeyposeError naming the parameter."""
    try:
        frames = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        frames = None
    if not frames or any(f < 0 for f in frames):
        raise KeyposeError(f"--frames: expected comma-separated frame indices >= 0, not {text!r}")
    return frames


def check_frames(frames, n_frames, label):
    """Reference key-pose frames as sorted int64, or a MotionError naming the first bad one."""
    frames = np.asarray(frames)
    if frames.ndim != 1 or frames.size == 0:
        raise MotionError(f"{label}: no key-pose frames given")
    bad = [f for f in frames.tolist() if not (float(f).is_integer() and 0 <= f < n_frames)]
    if bad:
        raise MotionError(f"{label}: key-pose frame {bad[0]} is not a frame of 0..{n_frames - 1}")
    return np.unique(frames.astype(np.int64))


def propagate(reference, frames, target, alignment=None):
    """The reference's key poses (0-based `frames`) carried onto `target`, as a Propagation."""
    frames = check_frames(frames, reference.n_frames, reference.label)
    alignment = alignment or Alignment.of(reference, target)
    keep = alignment.has_counterpart(frames)
    carried, first = np.unique(alignment.carry(frames[keep]), return_index=True)  # two may meet
    warnings = []
    if alignment.cost > SAME_MOVEMENT_COST:
        warnings.append(f"{target.label}: alignment cost {alignment.cost:.2f} > {SAME_MOVEMENT_COST:g}; "
                        f"probably not the same movement as {reference.label}")
    if not keep.all():
        warnings.append(f"{target.label}: {int((~keep).sum())} key pose(s) of {reference.label} fall "
                        "outside this take (it starts later or ends earlier)")
    return Propagation(carried, frames[keep][first], frames[~keep], alignment.cost, warnings)
