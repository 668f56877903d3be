"""Forward kinematics of a mocap file's joints over frames, for both readers: a joint chain
posed from each frame's numbers, vectorised over frames (a loop over joints only) and run on
chunks of frames, so that an hour of mocap needs seconds and well under 2 GB.
"""

from dataclasses import dataclass

import numpy as np

from ..rotations import Y_UP_TO_Z_UP

CHUNK_FRAMES = 4096  # frames per forward-kinematics step: keeps its temporaries in the cache
CHUNK_JOINT_FRAMES = 1 << 18  # at most this many joints x frames per step: memory bounded for any rig
AXES = "xyz"
# right-multiplying by a rotation about axis a mixes the columns (p, q) of the plane it turns
_PLANES = ((1, 2), (2, 0), (0, 1))


def lengthen_zero_bones(heads, tails):
    """Give bones without length a tail 0.1 file units up (+Y), as Blender's BVH importer does."""
    tails = tails.copy()
    short = np.linalg.norm(tails - heads, axis=1) <= 1e-3
    tails[short, 1] += 0.1
    return tails


@dataclass(frozen=True)
class ChainJoint:
    """One joint of a kinematic chain, in the file's axes and units; columns index a frame's numbers.

    head = parent_head + parent_world @ (offset + the translation columns on their axes) and
    world = parent_world @ pre @ R(axis_1, angle column_1) @ R(axis_2, ...) ... @ post.
    """

    parent: int
    offset: tuple = (0.0, 0.0, 0.0)
    translation: tuple = ()  # ((axis 0..2, column), ...)
    rotation: tuple = ()  # ((axis 0..2, column), ...), right-multiplied in this order
    pre: np.ndarray = None  # constant (3, 3) or None
    post: np.ndarray = None


class Chain:
    """Forward kinematics of ChainJoints over frames; results in metres, Z up (Blender's axes).

    Everything is laid out frames-last: a frame's numbers are a column of `columns` (C, frames)
    and a rotation is kept as its three matrix columns world[k] (3, frames), so right-multiplying
    by a rotation about one axis mixes two of them with the frames' cos/sin, and by a constant
    matrix is one small matrix product. Each chunk of frames is posed in the arrays of one
    `_Work`, with no temporaries, so that no chunk asks the memory system for fresh pages.
    """

    def __init__(self, joints, angle_scale, units):
        self.joints = tuple(joints)
        self.angle_scale, self.units = float(angle_scale), float(units)
        self.chunk = max(1, min(CHUNK_FRAMES, CHUNK_JOINT_FRAMES // max(1, len(self.joints))))
        parents = sorted({j.parent for j in self.joints if j.parent >= 0})
        self._world_slot = {joint: slot for slot, joint in enumerate(parents)}

    def write_positions(self, values, out):
        """Joint heads into `out` (frames, joints, 3) for the frames' numbers `values` (frames, C)."""
        for start, work in self._chunks(values):
            n = work.n
            out[start:start + n].reshape(n, -1)[:] = self._heads(work).reshape(-1, n).T

    def write_rig(self, values, rotations, roots):
        """Local rotations (frames, joints, 3, 3) and root heads (frames, 3) into the two arrays."""
        for start, work in self._chunks(values):
            stop = start + work.n
            identity = _columns_of(np.eye(3), work.n)
            local = np.empty((3, 3, work.n))
            for j, joint in enumerate(self.joints):
                _turn(identity, joint, work, local)
                rotations[start:stop, j] = np.einsum("ai,kin,bk->nab", Y_UP_TO_Z_UP, local, Y_UP_TO_Z_UP)
            root = np.empty((3, work.n))
            _displace(_columns_of(self.units * Y_UP_TO_Z_UP, work.n), self.joints[0], work, root)
            roots[start:stop] = root.T

    def _chunks(self, values):
        """(first frame, _Work holding the chunk's columns, cos and sin) for each chunk of frames."""
        works = {}
        for start in range(0, len(values), self.chunk):
            rows = values[start:start + self.chunk]
            if len(rows) not in works:
                works[len(rows)] = _Work(values.shape[1], len(self.joints), len(self._world_slot), len(rows))
            work = works[len(rows)]
            work.columns[...] = rows.T
            np.any(work.columns, axis=1, out=work.turning)
            self._cos_sin(work)
            yield start, work

    def _heads(self, work):
        """The joints' heads (joints, 3, frames) of the chunk in `work`."""
        base = _columns_of(self.units * Y_UP_TO_Z_UP, work.n)  # the roots' parent: file axes to Blender's
        heads = work.heads
        for j, joint in enumerate(self.joints):
            parent = work.worlds[self._world_slot[joint.parent]] if joint.parent >= 0 else base
            _displace(parent, joint, work, heads[j])
            if joint.parent >= 0:
                heads[j] += heads[joint.parent]
            if j in self._world_slot:
                _turn(parent, joint, work, work.worlds[self._world_slot[j]])
        return heads

    def _cos_sin(self, work):
        """cos and sin of all the frames' numbers as angles (the few positions among them do no harm).

        They are computed in float32 from angles in [-2 pi, 2 pi], those beyond first reduced
        there in float64, each on its own so that its result does not depend on its chunk; off
        by < 5e-7 rad, a fraction of a micrometre per metre of limb (Blender itself poses in
        float32). The matrices are built in float64.
        """
        columns, angles = work.columns, work.angles
        np.multiply(columns, self.angle_scale, out=angles, casting="same_kind")
        limit = 2.0 * np.pi / self.angle_scale
        if columns.max(initial=0.0) > limit or columns.min(initial=0.0) < -limit:
            outside = np.abs(columns) > limit
            radians = columns[outside] * self.angle_scale
            radians -= np.rint(radians * (0.5 / np.pi)) * (2.0 * np.pi)
            angles[outside] = radians
        for function, result in ((np.cos, work.cos), (np.sin, work.sin)):
            function(angles, out=work.trig)
            result[...] = work.trig


class _Work:
    """The arrays that one chunk of n frames is posed in (see Chain)."""

    def __init__(self, n_columns, n_joints, n_worlds, n):
        self.n = n
        self.columns, self.cos, self.sin = (np.empty((n_columns, n)) for _ in range(3))
        self.angles, self.trig = (np.empty((n_columns, n), np.float32) for _ in range(2))
        self.turning = np.empty(n_columns, bool)  # which columns are not 0 on every frame
        self.heads = np.empty((n_joints, 3, n))
        self.worlds = np.empty((n_worlds, 3, 3, n))
        self.turned, self.product = np.empty((3, n)), np.empty((3, n))
        self.unturned = np.empty((3, 3, n))


def _columns_of(matrix, n):
    """A constant matrix for n frames in the column layout: (column k, row i, frame)."""
    return np.broadcast_to(matrix.T[:, :, None], (3, 3, n))


def _times(world, matrix, work, out):
    """out = world @ matrix for a constant matrix, in the column layout."""
    for k in range(3):
        _weighted_sum(matrix[:, k], world, work, out[k])


def _displace(world, joint, work, out):
    """out = world @ (offset + translation columns), (3, frames)."""
    _weighted_sum(joint.offset, world, work, out)
    for axis, column in joint.translation:
        np.multiply(world[axis], work.columns[column], out=work.product)
        out += work.product


def _weighted_sum(weights, vectors, work, out):
    """out = sum of weights[i] * vectors[i], leaving out the zero weights (exactly: they add nothing).

    Element by element, so that a frame's result does not depend on where its chunk starts, as
    the blocked kernels of a matrix product's library may.
    """
    terms = [(float(weight), vector) for weight, vector in zip(weights, vectors) if weight]
    if not terms:
        out[...] = 0.0
        return
    np.multiply(terms[0][1], terms[0][0], out=out)
    for weight, vector in terms[1:]:
        np.multiply(vector, weight, out=work.product)
        out += work.product


def _turn(world, joint, work, out):
    """out = world @ pre @ R(axis_1) @ R(axis_2) ... @ post, in the column layout.

    The first turn reads `world` itself: only the column it leaves alone is copied. Columns
    that are 0 on every frame of the chunk (unused channels: a quarter of a CMU BVH) turn nothing.
    """
    if joint.pre is not None:
        _times(world, joint.pre, work, out)
        world = out
    turned, product = work.turned, work.product
    for axis, column in joint.rotation:
        if not work.turning[column]:
            continue  # all its angles are 0: the turn changes nothing, exactly
        p, q = _PLANES[axis]
        a, b, c, s = world[p], world[q], work.cos[column], work.sin[column]
        np.multiply(c, a, out=turned)
        np.multiply(s, b, out=product)
        turned += product
        np.multiply(b, c, out=out[q])
        np.multiply(s, a, out=product)
        out[q] -= product
        out[p] = turned
        if world is not out:
            out[axis] = world[axis]
            world = out
    if world is not out:
        out[...] = world
    if joint.post is not None:
        work.unturned[...] = out
        _times(work.unturned, joint.post, work, out)


def to_z_up(points, units):
    """Points (..., 3) in file axes and units to metres, Z up."""
    return units * np.asarray(points, dtype=float) @ Y_UP_TO_Z_UP.T
