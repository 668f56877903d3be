"""core.posefk's armature object and frame handling: the object's own transform with its deltas
in every rotation mode, a parent moving alone, frame counts without channels, chunks, and the
refusals of bad models, each naming what is wrong."""

import numpy as np
import pytest

from core import posefk, posesolver
from core.errors import MotionError
from core.posefk import ArmatureModel
from core.rotations import axis_angle_matrix, euler_matrix, quaternion_matrix

NAMES = ("hips", "spine", "hand")
PARENTS = (-1, 0, 1)
HEADS = np.array([[0.0, 0.0, 1.0], [0.0, 0.1, 1.4], [0.3, 0.1, 1.5]])
RNG = np.random.default_rng(21)


def rest(dtype=np.float64):
    out = np.tile(np.eye(4), (3, 1, 1))
    for j in range(3):
        out[j, :3, :3] = quaternion_matrix(RNG.normal(size=4))
        out[j, :3, 3] = HEADS[j]
    return out.astype(dtype)


REST = rest()


FLAGS = dict(rotation_modes=["XYZ"] * 3, use_connect=[False] * 3, inherit_rotation=[True, True, False],
             inherit_scale=["FULL"] * 3, use_local_location=[True] * 3)  # the hand keeps its rest turn


def model(rest=REST, **options):
    return ArmatureModel(NAMES, PARENTS, rest, **{**FLAGS, **options})


def channels_of(prop, values):
    """{(None, prop, i): values[:, i]}: the armature object's animated property."""
    values = np.asarray(values, dtype=np.float64)
    return {(None, prop, i): values[:, i] for i in range(values.shape[1])}


def affine(rot, loc):
    m = np.tile(np.eye(4), (len(rot), 1, 1))
    m[:, :3, :3], m[:, :3, 3] = rot, loc
    return m


def bones_posed(n):
    """A pose of the bones (every frame different), so an object transform has heads to move."""
    return {(name, "rotation_euler", i): RNG.uniform(-1, 1, n) for name in NAMES for i in range(3)}


def world_heads(world, arm, bones):
    """matrix_world @ pose_bone.head, written out per frame."""
    heads = arm.pose_matrices(bones)[:, :, :3, 3]
    return np.einsum("tab,tjb->tja", world[:, :3, :3], heads) + world[:, None, :3, 3]


@pytest.mark.parametrize("mode", ["QUATERNION", "ZXY"])
def test_an_object_transform_is_location_rotation_scale_with_the_deltas(mode):
    # Blender's object matrix: T(location + delta) @ R(delta) @ R(rotation) @ S(scale * delta)
    n = 5
    size = 4 if mode == "QUATERNION" else 3
    prop = "rotation_quaternion" if mode == "QUATERNION" else "rotation_euler"
    turn = quaternion_matrix if mode == "QUATERNION" else (lambda v: euler_matrix(v, mode))
    loc, dloc = RNG.normal(size=(n, 3)), RNG.normal(size=(n, 3))
    rot, drot = RNG.normal(size=(n, size)), RNG.normal(size=(n, size))
    scale, dscale = RNG.uniform(0.5, 2, (n, 3)), RNG.uniform(0.5, 2, (n, 3))
    channels = {**channels_of("location", loc), **channels_of("delta_location", dloc),
                **channels_of(prop, rot), **channels_of("delta_" + prop, drot),
                **channels_of("scale", scale), **channels_of("delta_scale", dscale)}
    arm = model(object_rotation_mode=mode)
    expected = affine(turn(drot) @ turn(rot) * (scale * dscale)[:, None, :], loc + dloc)
    np.testing.assert_allclose(arm.object_matrices(channels), expected, atol=1e-12)
    bones = bones_posed(n)
    np.testing.assert_allclose(arm.positions({**bones, **channels}), world_heads(expected, arm, bones), atol=1e-6)


def test_an_axis_angle_object_has_no_delta_rotation():
    n = 4
    aa = np.concatenate([RNG.uniform(-3, 3, (n, 1)), RNG.normal(size=(n, 3))], axis=1)
    loc = RNG.normal(size=(n, 3))
    arm = model(object_rotation_mode="AXIS_ANGLE")
    world = arm.object_matrices({**channels_of("rotation_axis_angle", aa), **channels_of("location", loc)})
    np.testing.assert_allclose(world, affine(axis_angle_matrix(aa), loc), atol=1e-12)


def test_a_static_object_transform_moves_every_head_alike():
    n = 6
    bones = bones_posed(n)
    static = {(None, "location", 0): 0.5, (None, "rotation_euler", 2): 0.3, (None, "scale", 1): 2.0}
    arm = model(static=static)
    world = affine(euler_matrix([[0.0, 0.0, 0.3]]) * [1.0, 2.0, 1.0], [[0.5, 0.0, 0.0]])
    np.testing.assert_allclose(arm.object_matrices({}, n_frames=n), np.repeat(world, n, axis=0), atol=1e-12)
    np.testing.assert_allclose(arm.positions(bones), world_heads(np.repeat(world, n, axis=0), arm, bones),
                               atol=1e-6)


def test_a_moving_parent_alone_moves_every_head_on_each_frame(monkeypatch):
    n = 20
    monkeypatch.setattr(posefk, "FRAME_CHUNK", 7)  # frames past the first chunk take their own parent
    parent = np.tile(np.eye(4), (n, 1, 1))
    parent[:, :3, :3] = euler_matrix(np.stack([np.linspace(0, 2, n)] * 3, axis=1), "XYZ")
    parent[:, :3, 3] = np.stack([np.arange(n), -np.arange(n), np.ones(n)], axis=1)
    arm = model(object_parent=parent)
    expected = np.einsum("tab,jb->tja", parent[:, :3, :3], HEADS) + parent[:, None, :3, 3]
    np.testing.assert_allclose(arm.positions({}), expected, atol=1e-6)  # no channel: the parent sets T
    np.testing.assert_allclose(arm.object_matrices({}), parent, atol=1e-12)
    with pytest.raises(MotionError, match=r"different lengths \[19, 20\]"):
        arm.positions({("hips", "location", 0): np.zeros(n - 1)})


def test_without_channels_a_model_poses_one_frame_or_the_frames_asked_for():
    arm = model()
    assert arm.positions({}).shape == (1, 3, 3)
    np.testing.assert_allclose(arm.positions({})[0], HEADS, atol=1e-6)  # the rest pose
    assert arm.positions({}, n_frames=4).shape == (4, 3, 3)
    assert arm.pose_matrices({}, n_frames=4).shape == (4, 3, 4, 4)
    assert arm.object_matrices({}, n_frames=4).shape == (4, 4, 4)
    with pytest.raises(MotionError, match=r"different lengths \[3, 4\]"):
        arm.positions({("hips", "location", 0): np.zeros(3)}, n_frames=4)


def test_each_frame_is_solved_once_however_the_frames_are_chunked(monkeypatch):
    solved, pose = [], posesolver.Solver.pose

    def recording(solver, channels, n, **options):
        solved.append(n)
        return pose(solver, channels, n, **options)

    monkeypatch.setattr(posesolver.Solver, "pose", recording)
    monkeypatch.setattr(posefk, "FRAME_CHUNK", 7)
    arm = model()
    positions = arm.positions(bones_posed(50))
    assert positions.shape == (50, 3, 3) and sorted(solved) == [1] + [7] * 7


def test_matrices_read_from_blender_as_float32_or_as_rows_are_taken_at_their_value():
    # mathutils matrices come to numpy as float32, and a Matrix is a sequence of rows
    single, bones = rest(np.float32), bones_posed(3)
    parent = np.eye(4, dtype=np.float32)
    parent[:3, 3] = (0.1, 0.2, 0.3)
    exact = model(single.astype(np.float64), object_parent=parent.astype(np.float64)).positions(bones)
    assert np.array_equal(model(single, object_parent=parent).positions(bones), exact)
    as_rows = model(single.tolist(), object_parent=parent.tolist())
    assert np.array_equal(as_rows.positions(bones), exact)
    assert as_rows.rest.dtype == np.float64 and as_rows.object_parent.shape == (4, 4)


def test_bad_models_are_refused_naming_what_is_wrong():
    cases = [
        (dict(names=NAMES[:2]), r"^armature model: 3 parents for 2 bones$"),
        (dict(rest=REST[:2]), r"^armature model: rest matrices must be \(3, 4, 4\), got \(2, 4, 4\)$"),
        (dict(parents=(-1, 1, 1)), r"^armature model: every parent must come before its child$"),  # its own
        (dict(parents=(-2, 0, 1)), r"^armature model: every parent must come before its child$"),
        (dict(inherit_scale=["FULL", "FULL", "HALF"]), r"^bone 'hand': unknown inherit_scale 'HALF'$"),
        (dict(rotation_modes=["XYZ", "QUAT", "XYZ"]), r"^bone 'spine': unknown rotation mode 'QUAT'$"),
        (dict(object_rotation_mode="xyz"), r"^armature object: unknown rotation mode 'xyz'$"),
    ]
    for change, message in cases:
        with pytest.raises(MotionError, match=message):
            ArmatureModel(**{"names": NAMES, "parents": PARENTS, "rest": REST, **FLAGS, **change})
