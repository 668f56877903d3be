"""Xiao, Zhuang, Yang, Wu (CGI 2006): bone-angle extrema refined by layered curve simplification.

Feature: θ_t^l, the angle between each of 8 limb bones (upper arms, forearms, thighs, shins)
and the central bone, in degrees. Two layers:
1. candidates: every frame where some θ^l has a local minimum or maximum (a limb turns back
   relative to the trunk there);
2. simplification: the polyline through the candidate poses, in θ space (8-D, degrees), from
   the first to the last frame, is simplified Douglas-Peucker style: a segment is split at the
   candidate farthest from it while that distance exceeds `tolerance`; the split points are the
   key poses.

Choices where the paper leaves a detail open:
- The central bone is pelvis→neck, the trunk as a whole.
- Distance of a pose to a segment: Euclidean in θ space to the nearest point of the segment
  (the classic curve-simplification distance; time plays no part, the polyline is ordered by it).
- The first and last frame anchor the polyline and are not reported: they are fixed, not
  found, and a clip's borders are rest poses.
- Score: the distance (degrees) at which the key pose split its segment.
- θ is rounded to 1e-6°: a held pose is then one flat stretch (one candidate, at its middle),
  not a run of extrema in floating-point noise that would change with the rig's unit.
- Default tolerance 60°, chosen on the HDM05 clips of ../shared/mocap (±10 frames).
The curve reported is the largest deviation of any θ^l from its clip median, for display.
The simplification runs level by level (no recursion limit), vectorised over all segments.
"""

import numpy as np

from ..features import angles_between, bone_directions, bone_points, frame_blocks, limb_bones
from .base import Detector, Param, local_maxima, register, usable_bones

LIMBS = limb_bones("upper_arm", "forearm", "thigh", "shin")
CENTRAL = ("pelvis", "neck")
ANGLE_DECIMALS = 6  # a held pose is then one flat stretch, not extrema in rounding noise


def limb_angles(motion, mapping):
    """(T, 8) angles in degrees between each limb bone and the central bone, to 1e-6°."""
    theta = np.empty((motion.n_frames, len(LIMBS)))
    for block in frame_blocks(motion.n_frames):
        theta[block] = angles_between(bone_directions(motion, mapping, LIMBS, block),
                                      bone_directions(motion, mapping, usable_bones((CENTRAL,), mapping), block))
    return np.round(np.degrees(theta, out=theta), ANGLE_DECIMALS, out=theta)


def extremal_frames(curves):
    """Sorted frames where any column of `curves` (T, K) has a local minimum or maximum."""
    marked = np.zeros(curves.shape[0], dtype=bool)
    for column in curves.T:
        for sign in (1.0, -1.0):
            marked[local_maxima(sign * column)] = True
    return np.flatnonzero(marked)


def squared_segment_distances(points, norm2, inner, ends):
    """Squared distance of each point `inner` to the segment between the kept `ends` around it.

    `points` (N, D) with `norm2` its rows' squared lengths; `inner` and `ends` sorted indices.
    Expanded as |p|² - 2p·a + |a|² - t(2(p-a)·(b-a) - t|b-a|²), t the clamped position along
    the segment, so that per point only two D-long products are formed (block by block).
    Returns (squared distances, segment number of each point).
    """
    a = points[ends[:-1]]
    ab = points[ends[1:]] - a
    span = np.einsum("ij,ij->i", ab, ab)
    a_ab = np.einsum("ij,ij->i", a, ab)
    a2 = np.einsum("ij,ij->i", a, a)
    owner = np.searchsorted(ends, inner) - 1
    d2 = np.empty(inner.size)
    for block in frame_blocks(inner.size):
        p, seg = points[inner[block]], owner[block]
        along = np.einsum("ij,ij->i", p, ab[seg]) - a_ab[seg]
        s = span[seg]
        t = np.clip(along / np.where(s > 0, s, 1.0), 0.0, 1.0)
        p_a = np.einsum("ij,ij->i", p, a[seg])
        d2[block] = norm2[inner[block]] - 2.0 * p_a + a2[seg] - t * (2.0 * along - t * s)
    return d2, owner


def simplify(points, tolerance):
    """Douglas-Peucker on the polyline `points` (N, D): (indices kept inside, their split distances).

    Every open segment is split at once, one level of the recursion per pass, so the work is
    numpy over the points still in open segments, not one Python call per segment. The two
    ends are always kept and not returned.
    """
    n = len(points)
    kept = np.zeros(n, dtype=bool)
    kept[[0, n - 1]] = True
    split_distance = np.zeros(n)
    norm2 = np.einsum("ij,ij->i", points, points)
    limit = tolerance ** 2
    inner = np.arange(1, n - 1)  # points inside segments not yet within tolerance
    while inner.size:
        d2, owner = squared_segment_distances(points, norm2, inner, np.flatnonzero(kept))
        starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        worst = np.maximum.reduceat(d2, starts)
        segment = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, inner.size]))
        at_worst = np.flatnonzero(d2 == worst[segment])
        first = at_worst[np.r_[True, segment[at_worst[1:]] != segment[at_worst[:-1]]]]
        split = first[worst[segment[first]] > limit]
        kept[inner[split]] = True
        split_distance[inner[split]] = np.sqrt(d2[split])
        inner = inner[(worst > limit)[segment] & ~kept[inner]]
    inside = np.flatnonzero(kept[1:-1]) + 1
    return inside, split_distance[inside]


@register
class XiaoDetector(Detector):
    name = "xiao"
    label = "Bone-angle simplification (Xiao 2006)"
    description = "Xiao et al. 2006: limb-trunk angle extrema kept by layered curve simplification"
    params = (
        Param("tolerance", 60.0, 0.1, 180.0, "deg", "distance in bone-angle space (degrees) a key pose must "
              "stand off the simplified curve"),
    )
    body_points = bone_points(LIMBS + (CENTRAL,))

    def _detect(self, motion, mapping):
        theta = limb_angles(motion, mapping)
        last = motion.n_frames - 1
        candidates = extremal_frames(theta)
        path = np.concatenate([[0], candidates[(candidates > 0) & (candidates < last)], [last]])
        kept, distance = simplify(theta[path], self.values["tolerance"])
        curve = np.abs(theta - np.median(theta, axis=0)).max(axis=1)
        return self.result(motion, path[kept], distance, curve, None)
