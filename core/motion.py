"""The motion the detectors see, and the rig it comes from.

`Motion` holds world positions of joints (bone heads) in metres, Z up, as Blender has them.
`Rig` holds a skeleton's rest pose and per-frame local rotations; `Rig.motion()` runs the
forward kinematics. Readers build a `Rig`; Blender's sampler builds a `Motion` directly.
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import MotionError


@dataclass(frozen=True)
class Motion:
    positions: np.ndarray  # (T, J, 3) float, metres, Z up
    names: tuple  # J joint (bone) names
    parents: tuple  # J parent indices, -1 for a root
    fps: float
    source: str = ""  # where it came from, for messages
    rest: np.ndarray | None = None  # (J, 3) the rest pose in the same space, where known (`upright`)
    frame_start: int = 0  # the frame number of index 0 (a scene frame from Blender), for messages

    def __post_init__(self):
        pos = np.asarray(self.positions, dtype=np.float64)
        object.__setattr__(self, "positions", pos)
        if self.rest is not None:
            object.__setattr__(self, "rest", np.asarray(self.rest, dtype=np.float64).reshape(-1, 3))
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "parents", tuple(int(p) for p in self.parents))
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise MotionError(f"{self.label}: positions must be (frames, joints, 3), got {pos.shape}")
        if pos.shape[1] != len(self.names) or len(self.parents) != len(self.names):
            raise MotionError(
                f"{self.label}: {pos.shape[1]} joints in positions, {len(self.names)} names, "
                f"{len(self.parents)} parents"
            )
        if len(set(self.names)) != len(self.names):
            raise MotionError(f"{self.label}: joint names are not unique")
        if any(p >= j or p < -1 for j, p in enumerate(self.parents)):
            raise MotionError(f"{self.label}: every parent must come before its child")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise MotionError(f"{self.label}: frame rate must be positive, got {self.fps}")

    @property
    def label(self):
        return self.source or "motion"

    @property
    def n_frames(self):
        return self.positions.shape[0]

    @property
    def n_joints(self):
        return self.positions.shape[1]

    def index(self, name):
        try:
            return self.names.index(name)
        except ValueError:
            raise MotionError(f"{self.label}: no joint named {name!r}") from None

    def joint(self, name):
        """Positions (T, 3) of one joint."""
        return self.positions[:, self.index(name)]

    def frames(self, start, stop):
        """The frames [start, stop) as a new Motion."""
        return Motion(self.positions[start:stop], self.names, self.parents, self.fps, self.source, self.rest,
                      self.frame_start + (start or 0))

    def require_finite(self, joints=None):
        """Raise a MotionError naming the first joint and frame that is NaN or infinite."""
        if np.isfinite(np.sum(self.positions)):  # the usual case: one pass, no copy
            return
        for j in range(self.n_joints) if joints is None else joints:
            bad = ~np.isfinite(self.positions[:, j]).all(axis=1)
            if bad.any():
                frame = int(np.argmax(bad))
                raise MotionError(
                    f"{self.label}: joint {self.names[j]!r} is not finite at frame {self.frame_start + frame}"
                )

    def body_height(self):
        """A size of the performer in metres that does not depend on the pose.

        The length of the longest root-to-leaf chain of the median bone lengths, plus the
        second longest that shares only the root (leg + spine-to-head ≈ standing height).
        Parameters given relative to body size divide by this.
        """
        if self.n_frames == 0:
            raise MotionError(f"{self.label}: no frames")
        bone = np.zeros(self.n_joints)
        for j, p in enumerate(self.parents):
            if p >= 0:
                d = np.linalg.norm(self.positions[:, j] - self.positions[:, p], axis=1)
                d = d[np.isfinite(d)]
                bone[j] = np.median(d) if d.size else 0.0
        depth = bone.copy()
        for j, p in enumerate(self.parents):
            if p >= 0:
                depth[j] += depth[p]
        # branch of each joint below the root it hangs from
        branch = list(range(self.n_joints))
        for j, p in enumerate(self.parents):
            if p >= 0 and self.parents[p] >= 0:
                branch[j] = branch[p]
        best = {}
        for j in range(self.n_joints):
            best[branch[j]] = max(best.get(branch[j], 0.0), depth[j])
        chains = sorted(best.values(), reverse=True)
        height = sum(chains[:2])
        if not height > 0:
            raise MotionError(f"{self.label}: the skeleton has no size (all joints coincide)")
        return float(height)


@dataclass
class Rig:
    """A skeleton in its rest pose and its animation, ready for forward kinematics.

    Every bone's rest frame is the world frame at rest (as in BVH and ASF after their axis
    matrices are folded into the rotations). A bone's world rotation is
    W_j = W_parent @ local_rotations[:, j], and its head is
    head_j = head_parent + W_parent @ (rest_heads[j] - rest_heads[parent]).
    """

    names: tuple
    parents: tuple
    rest_heads: np.ndarray  # (J, 3) metres, Z up
    rest_tails: np.ndarray  # (J, 3) metres, Z up: where a bone drawn in Blender ends
    root_positions: np.ndarray  # (T, 3) metres, Z up: the head of joint 0 per frame
    local_rotations: np.ndarray  # (T, J, 3, 3), relative to the rest pose
    fps: float
    source: str = ""
    warnings: list = field(default_factory=list)

    @property
    def n_frames(self):
        return self.root_positions.shape[0]

    def world_rotations(self):
        """(T, J, 3, 3) world rotation of every bone relative to its rest orientation."""
        world = np.empty_like(self.local_rotations)
        for j, p in enumerate(self.parents):
            world[:, j] = self.local_rotations[:, j] if p < 0 else world[:, p] @ self.local_rotations[:, j]
        return world

    def motion(self):
        return Motion(
            forward_kinematics(self.parents, self.rest_heads, self.root_positions, self.local_rotations),
            self.names, self.parents, self.fps, self.source, self.rest_heads,
        )


def forward_kinematics(parents, rest_heads, root_positions, local_rotations):
    """World head positions (T, J, 3) of a rig; see `Rig` for the convention."""
    t, j = local_rotations.shape[:2]
    world = np.empty((t, j, 3, 3))
    pos = np.empty((t, j, 3))
    for k, p in enumerate(parents):
        if p < 0:
            world[:, k] = local_rotations[:, k]
            pos[:, k] = root_positions + (rest_heads[k] - rest_heads[0])
        else:
            world[:, k] = world[:, p] @ local_rotations[:, k]
            pos[:, k] = pos[:, p] + world[:, p] @ (rest_heads[k] - rest_heads[p])
    return pos


UPRIGHT_DEGREES = 45.0  # a rest pose leaning further from world Z is lying, not leaning


def upright(motion, pelvis, head):
    """(motion, note): `motion` turned so that its character stands along +Z, where its rest pose
    says that world Z is not its up, with a note saying so; else `motion` itself and None.

    Heights are measured along Z. A rig lying in the world (its object turned 90° about X, or
    imported in another axis convention) would have its heights measured across the body. The
    character's up is its rest pose's head over its pelvis (joint names `pelvis`, `head`): a
    take may lie down, its rest pose stands. Without a rest pose the world's Z is taken."""
    if motion.rest is None:
        return motion, None
    up = motion.rest[motion.index(head)] - motion.rest[motion.index(pelvis)]
    length = np.linalg.norm(up)
    if not length > 0:
        return motion, None
    up /= length
    angle = float(np.degrees(np.arccos(np.clip(up[2], -1.0, 1.0))))
    if angle <= UPRIGHT_DEGREES:
        return motion, None
    turn = _rotation_onto_z(up)
    note = (f"{motion.label}: the character's up (head over pelvis at rest) is {angle:.0f}° from world Z; "
            "heights were measured along the character's up")
    return Motion(motion.positions @ turn.T, motion.names, motion.parents, motion.fps, motion.source,
                  motion.rest @ turn.T, motion.frame_start), note


def _rotation_onto_z(up):
    """The 3×3 rotation of least angle that turns the unit vector `up` onto +Z (about X if it is -Z)."""
    axis = np.cross(up, (0.0, 0.0, 1.0))
    sin, cos = np.linalg.norm(axis), up[2]
    if sin < 1e-12:
        return np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / sin
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + sin * cross + (1.0 - cos) * cross @ cross
