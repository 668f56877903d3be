"""An armature posed as Blender poses it on `frame_set`, in numpy: bone heads from channels.

What Blender computes for an armature moved by its action alone (no constraints, drivers or
NLA), vectorised over frames, so a long take is sampled in one pass. keypose_addon/fastsample.py
reads the arrays from Blender and decides when this is exact; `fcurves` evaluates the curves,
`posesolver` solves the pose, `rotations` builds the rotations.

    A channel key is (bone_name, prop, index); bone_name None is the armature object itself.
    Bone props: BONE_PROPS; the object also has the 'delta_*' ones (OBJECT_PROPS).

    model = ArmatureModel(names, parents, rest, rotation_modes, use_connect, inherit_rotation,
                          inherit_scale, use_local_location, static={}, object_rotation_mode='XYZ',
                          object_parent=np.eye(4))
        names (J,), parents (J,) (-1 root, parent before child), rest (J, 4, 4) bone.matrix_local,
        rotation_modes (J,) ROTATION_MODES, use_connect / inherit_rotation / use_local_location
        (J,) bools, inherit_scale (J,) INHERIT_SCALE_MODES (all six modelled), static {channel
        key: value} for every channel not animated, object_parent (4, 4) or (T, 4, 4) = parent's
        matrix_world @ matrix_parent_inverse (identity without a parent).
    model.positions(channels, n_frames=None) -> (T, J, 3)  # world bone heads, float64
    model.pose_matrices(channels) -> (T, J, 4, 4)          # pose_bone.matrix (armature space)
    model.object_matrices(channels) -> (T, 4, 4)           # the armature's matrix_world
        channels {channel key: (T,) array}; a missing channel takes `static`. Frames are solved
        FRAME_CHUNK at a time, in a thread per CPU, so memory beyond the result stays small.
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import MotionError
from .posesolver import BONE_PROPS, DEFAULTS, PROP_SIZES, Solver, affine
from .rotations import ROTATION_MODES, rotation_matrix, rotation_prop
from .threads import thread_map

OBJECT_PROPS = BONE_PROPS + ("delta_location", "delta_rotation_quaternion", "delta_rotation_euler",
                             "delta_scale")
INHERIT_SCALE_MODES = ("FULL", "FIX_SHEAR", "ALIGNED", "AVERAGE", "NONE", "NONE_LEGACY")
FRAME_CHUNK = 4096  # FK runs over this many frames at a time (a thread each), so memory stays bounded


@dataclass(frozen=True)
class ArmatureModel:
    """What Blender's pose solver needs of an armature and its object (see the module docstring)."""

    names: tuple
    parents: tuple
    rest: np.ndarray  # (J, 4, 4) bone.matrix_local
    rotation_modes: tuple
    use_connect: tuple
    inherit_rotation: tuple
    inherit_scale: tuple
    use_local_location: tuple
    static: dict = field(default_factory=dict)
    object_rotation_mode: str = "XYZ"
    object_parent: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self):
        n = len(self.names)
        rest = np.asarray(self.rest, dtype=np.float64)
        object.__setattr__(self, "rest", rest)
        object.__setattr__(self, "object_parent", np.asarray(self.object_parent, dtype=np.float64))
        for name in ("names", "parents", "rotation_modes", "use_connect", "inherit_rotation",
                     "inherit_scale", "use_local_location"):
            value = tuple(getattr(self, name))
            object.__setattr__(self, name, value)
            if len(value) != n:
                raise MotionError(f"armature model: {len(value)} {name} for {n} bones")
        if rest.shape != (n, 4, 4):
            raise MotionError(f"armature model: rest matrices must be ({n}, 4, 4), got {rest.shape}")
        if any(p >= j or p < -1 for j, p in enumerate(self.parents)):
            raise MotionError("armature model: every parent must come before its child")
        for j, (mode, scale) in enumerate(zip(self.rotation_modes, self.inherit_scale, strict=True)):
            if mode not in ROTATION_MODES:
                raise MotionError(f"bone {self.names[j]!r}: unknown rotation mode {mode!r}")
            if scale not in INHERIT_SCALE_MODES:
                raise MotionError(f"bone {self.names[j]!r}: unknown inherit_scale {scale!r}")
        if self.object_rotation_mode not in ROTATION_MODES:
            raise MotionError(f"armature object: unknown rotation mode {self.object_rotation_mode!r}")
        object.__setattr__(self, "_solver", Solver(self))

    # -- channels

    def n_frames(self, channels, n_frames=None):
        lengths = {len(v) for v in channels.values()}
        if self.object_parent.ndim == 3:
            lengths.add(len(self.object_parent))
        if n_frames is not None:
            lengths.add(int(n_frames))
        if len(lengths) > 1:
            raise MotionError(f"armature model: channels of different lengths {sorted(lengths)}")
        return lengths.pop() if lengths else 1

    def values(self, channels, bone, prop, n):
        """(n, size) values of a property: animated channels, else the static value."""
        size = PROP_SIZES[prop]
        out = np.empty((n, size))
        for i in range(size):
            key = (bone, prop, i)
            out[:, i] = channels[key] if key in channels else self.static.get(key, DEFAULTS[prop][i])
        return out

    # -- kinematics

    def positions(self, channels, n_frames=None):
        """World positions (T, J, 3) of the bone heads: obj.matrix_world @ pose_bone.head."""
        n = self.n_frames(channels, n_frames)
        out = np.empty((n, len(self.names), 3))
        thread_map(lambda start: self._heads_into(out, channels, start, min(n, start + FRAME_CHUNK)),
                   range(0, n, FRAME_CHUNK))
        return out

    def _heads_into(self, out, channels, start, stop):
        """out[start:stop] = the world bone heads on those frames (a chunk: the chunks run in threads)."""
        part = {k: np.asarray(v)[start:stop] for k, v in channels.items()}
        _, heads = self._solver.pose(part, stop - start, heads_only=True)  # (J, n, 3), solver's order
        heads = heads[self._solver.place]  # bone by bone: a block each, where scattering into `out` is slow
        moving = self.object_parent.ndim == 3 or any(key[0] is None for key in part)
        world = self._object_matrices(part, start, stop - start if moving else 1)  # (n or 1, 4, 4)
        if not moving:  # one BLAS product (none for an object at the origin), then frame-major
            posed = heads if np.array_equal(world[0], np.eye(4)) else (
                heads.reshape(-1, 3) @ world[0, :3, :3].T.astype(np.float32) + world[0, :3, 3])
            out[start:stop] = posed.reshape(heads.shape).transpose(1, 0, 2)
            return
        for k in range(3):  # world @ head, bone-major to frame-major in the same pass
            out[start:stop, :, k] = (heads[..., 0] * world[:, k, 0] + heads[..., 1] * world[:, k, 1]
                                     + heads[..., 2] * world[:, k, 2] + world[:, k, 3]).T

    def pose_matrices(self, channels, n_frames=None):
        """(T, J, 4, 4) pose_bone.matrix (armature space), for all frames at once."""
        n = self.n_frames(channels, n_frames)
        rot, loc = self._solver.pose(channels, n)
        place = self._solver.place
        return affine(rot[place], loc[place]).transpose(1, 0, 2, 3)

    def object_matrices(self, channels, n_frames=None):
        """(T, 4, 4) the armature object's matrix_world."""
        return self._object_matrices(channels, 0, self.n_frames(channels, n_frames))

    def _object_matrices(self, channels, start, n):
        parent = self.object_parent[start:start + n] if self.object_parent.ndim == 3 else self.object_parent
        mode = self.object_rotation_mode
        rot = rotation_matrix(mode, self.values(channels, None, rotation_prop(mode), n))
        if mode != "AXIS_ANGLE":  # the delta rotation (Blender has no delta axis-angle in RNA)
            rot = rotation_matrix(mode, self.values(channels, None, "delta_" + rotation_prop(mode), n)) @ rot
        scale = self.values(channels, None, "scale", n) * self.values(channels, None, "delta_scale", n)
        location = (self.values(channels, None, "location", n)
                    + self.values(channels, None, "delta_location", n))
        return np.broadcast_to(parent, (n, 4, 4)) @ affine(rot * scale[:, None, :], location)
