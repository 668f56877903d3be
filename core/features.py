"""Per-frame features of a Motion that several detectors share.

Everything here is vectorised numpy and O(T) in time and memory. Bones are pairs of canonical
body points (`skeleton.BODY_POINTS`), read through a body-point mapping, so the same feature
works on any rig the mapping understands: a bone (a, b) runs from the head of a to the head of b.
Distances between body points live in `detectors.energy.pair_distances`.

Long takes are worked through in blocks of `BLOCK` frames (`frame_blocks`): the temporaries of
a block are small enough to be reused from the heap, where whole-take temporaries are fresh
memory every time, and touching fresh memory costs more than the arithmetic on it.
"""

import numpy as np

from .errors import MotionError
from .skeleton import SIDES

BLOCK = 8192  # frames per block of a long take

# limb segments of one side, as (from, to) limb body points
LIMB_SEGMENTS = {
    "upper_arm": ("shoulder", "elbow"),
    "forearm": ("elbow", "hand"),
    "thigh": ("hip", "knee"),
    "shin": ("knee", "foot"),
    "foot": ("foot", "toe"),
}


def limb_bones(*segments):
    """Bones (body point pairs) of the named `LIMB_SEGMENTS`, left side first, then right."""
    return tuple((f"{LIMB_SEGMENTS[s][0]}_{side}", f"{LIMB_SEGMENTS[s][1]}_{side}")
                 for side in SIDES for s in segments)


def bone_points(bones):
    """The body points a tuple of bones reads, sorted (a detector's `body_points`)."""
    return tuple(sorted({p for bone in bones for p in bone}))


def frame_blocks(n_frames, size=BLOCK):
    """Slices of at most `size` frames that cover [0, n_frames) in order."""
    return [slice(start, min(start + size, n_frames)) for start in range(0, n_frames, size)]


def bone_vectors(motion, mapping, bones, frames=slice(None)):
    """(t, B, 3) vectors from the first to the second body point of each bone, over `frames`."""
    head = [motion.index(mapping[a]) for a, _ in bones]
    tail = [motion.index(mapping[b]) for _, b in bones]
    pos = motion.positions[frames]
    return np.take(pos, tail, axis=1) - np.take(pos, head, axis=1)


def bone_directions(motion, mapping, bones, frames=slice(None)):
    """(t, B, 3) unit vectors of `bones` over the slice `frames`.

    A bone of zero length has no direction: MotionError naming the bone and the frame.
    """
    vectors = bone_vectors(motion, mapping, bones, frames)
    length = np.sqrt(np.einsum("tbi,tbi->tb", vectors, vectors))[..., None]
    flat = length[..., 0] <= 0.0
    if flat.any():
        frame, b = (int(i[0]) for i in np.nonzero(flat))
        a, c = bones[b]
        frame += frames.indices(motion.n_frames)[0] + motion.frame_start
        raise MotionError(f"{motion.label}: bone {a}→{c} ({mapping[a]}→{mapping[c]}) has zero length "
                          f"at frame {frame}; map {c} to another bone")
    return vectors / length


def direction_cosines(directions):
    """(T, B*3): the cosines of each bone's angles to the x, y and z axes, bone by bone.

    For a unit vector these are its components; the layout is (b0x, b0y, b0z, b1x, ...).
    """
    return directions.reshape(directions.shape[0], -1)


def angles_between(u, v):
    """Angle in radians between vectors `u` and `v` along the last axis (broadcasting).

    Kahan's 2·atan2(| |v|u - |u|v |, | |v|u + |u|v |): accurate near 0 and π, where arccos of
    the dot product is not, cheaper than a cross product, and 0 (not NaN) for a zero vector.
    """
    nu = np.sqrt(np.einsum("...i,...i->...", u, u))[..., None]
    nv = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    a, b = u * nv, v * nu
    diff, total = a - b, a + b
    return 2.0 * np.arctan2(np.sqrt(np.einsum("...i,...i->...", diff, diff)),
                            np.sqrt(np.einsum("...i,...i->...", total, total)))


def velocities(signal, fps):
    """Time derivative per second of `signal` (T, ...): central differences, one-sided at the ends."""
    return np.gradient(np.asarray(signal, dtype=np.float64), axis=0) * fps


def root_relative_positions(motion, root, size):
    """(T, J*3) joint positions minus the `root` joint's, divided by `size` (body heights)."""
    pos = motion.positions - motion.positions[:, motion.index(root)][:, None]
    pos /= size
    return pos.reshape(motion.n_frames, -1)


def parent_bone_angles(motion):
    """(T, K) the angle (radians) between each bone and its parent bone, for every joint that has one.

    The bone of joint j runs from its parent's head to its own head, so a joint two levels below
    a root bends its parent bone against its grandparent bone: these are the rig's joint angles,
    read from positions alone (no twist), whatever the rig's rotation channels were.
    """
    parents = motion.parents
    joints = [j for j, p in enumerate(parents) if p >= 0 and parents[p] >= 0]
    out = np.empty((motion.n_frames, len(joints)))
    pos = motion.positions
    for k, j in enumerate(joints):  # one joint at a time keeps the temporaries at (T, 3)
        p = parents[j]
        out[:, k] = angles_between(pos[:, p] - pos[:, parents[p]], pos[:, j] - pos[:, p])
    return out


def moving_average(signal, width):
    """Centred moving average of `signal` (T, ...) over `width` frames; shorter at the ends."""
    x = np.asarray(signal, dtype=np.float64)
    if width <= 1:
        return x
    t = x.shape[0]
    csum = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    start = np.arange(t) - width // 2
    lo, hi = np.clip(start, 0, t), np.clip(start + width, 0, t)
    count = (hi - lo).reshape((t,) + (1,) * (x.ndim - 1))
    return (csum[hi] - csum[lo]) / count


def assa_aspects(motion, root, size):
    """Assa et al.'s four aspects of every joint, (T, F) each, one at a time to bound memory.

    Positions relative to the `root` joint, in body heights (÷ `size`); joint speeds (the
    length of each joint's world velocity: moving the whole body is motion too) in body heights
    per second; joint angles (`parent_bone_angles`) in radians; angular speeds in radians per
    second. Nothing changes with the rig's unit or the frame rate. Speeds rather than velocity
    vectors make each joint's velocity one curve, as its angle is, and put a sharp low at every
    turning point, where a key pose is; signed velocities peak between the turning points.
    """
    yield root_relative_positions(motion, root, size)
    yield np.linalg.norm(velocities(motion.positions, motion.fps), axis=2) / size
    angles = parent_bone_angles(motion)
    yield angles
    yield np.abs(velocities(angles, motion.fps))


def running_extreme(signal, width, op):
    """op (np.minimum or np.maximum) of each column over [t-width, t].

    Van Herk / Gil-Werman: blocks of width+1 frames with prefix and suffix accumulations, so
    the cost is O(T) whatever the width. Windows are cut at the ends.
    """
    x = np.asarray(signal, dtype=np.float64)
    t, size = x.shape[0], width + 1
    fill = np.inf if op is np.minimum else -np.inf
    blocks = -(-(t + width) // size)
    padded = np.full((blocks * size,) + x.shape[1:], fill)
    padded[width:width + t] = x
    grid = padded.reshape((blocks, size) + x.shape[1:])
    prefix = op.accumulate(grid, axis=1).reshape(padded.shape)
    suffix = op.accumulate(grid[:, ::-1], axis=1)[:, ::-1].reshape(padded.shape)
    # window [t-width, t] in padded coordinates is [t, t+width]: suffix at its start, prefix at its end
    return op(suffix[:t], prefix[width:width + t])


def running_extremes(signal, width, op):
    """(op over [t-width, t], op over [t, t+width]), both cut at the ends, from one running pass:
    the window after t is the window before t + width, on the signal padded past its end."""
    x = np.asarray(signal, dtype=np.float64)
    fill = np.inf if op is np.minimum else -np.inf
    before = running_extreme(np.concatenate([x, np.full((width,) + x.shape[1:], fill)]), width, op)
    return before[:len(x)], before[width:]


def extremality(signal, width, strict=False):
    """How far each value stands out as a local extremum within ±width frames, per column.

    For a maximum: the smaller of its rises over the lowest value in the window before and in
    the window after; likewise for a minimum. Zero on any monotone stretch, the topographic
    prominence of the extremum at its own frame, so a broad extreme counts as well as a sharp one.
    """
    x = np.asarray(signal, dtype=np.float64)
    lo_l, lo_r = running_extremes(x, width, np.minimum)
    hi_l, hi_r = running_extremes(x, width, np.maximum)
    over_min = np.minimum(x - lo_l, x - lo_r)
    under_max = np.minimum(hi_l - x, hi_r - x)
    if strict:
        over_min, under_max = (over_min - np.maximum(hi_l - x, hi_r - x),
                               under_max - np.maximum(x - lo_l, x - lo_r))
    return np.maximum(np.maximum(over_min, under_max), 0.0)
