"""core.posefk, core.fcurves, core.rotations: Blender's F-curve evaluation, rotation modes and
pose solver in numpy.

The Blender tests (tests/blender/test_fastsample.py) hold it against frame_set; these hold it
against the definitions: cubic Béziers, rotation compositions, and FK written out by hand.
"""

import numpy as np
import pytest

from core import fcurves, posefk, rotations, threads
from core.errors import MotionError
from core.fcurves import FCurveKeys, evaluate_fcurve, evaluate_fcurves
from core.posefk import ArmatureModel
from core.rotations import axis_rotation

BEZIER, LINEAR, CONSTANT = fcurves.BEZIER, fcurves.LINEAR, fcurves.CONSTANT


def keys(co, ipo=BEZIER, extrapolation="CONSTANT", left=None, right=None):
    co = np.asarray(co, dtype=np.float64)
    k = len(co)
    third = np.diff(co[:, 0], prepend=co[0, 0] - 3, append=co[-1, 0] + 3) / 3
    left = co - np.stack([third[:-1], np.zeros(k)], 1) if left is None else np.asarray(left, float)
    right = co + np.stack([third[1:], np.zeros(k)], 1) if right is None else np.asarray(right, float)
    return FCurveKeys(co, extrapolation, left, right, np.full(k, ipo))


def bernstein(p, s):
    u = 1 - s
    return u ** 3 * p[0] + 3 * u * u * s * p[1] + 3 * u * s * s * p[2] + s ** 3 * p[3]


# -- F-curves


def test_frames_on_every_key_take_the_keys_values_without_handles():
    co = np.stack([np.arange(1.0, 11.0), np.random.default_rng(0).normal(size=10)], axis=1)
    only_co = FCurveKeys(co)
    frames = np.arange(1, 11)
    assert not only_co.needs_details(frames)
    assert np.array_equal(evaluate_fcurve(only_co, frames), co[:, 1])
    assert only_co.needs_details([1.5]) and not only_co.needs_details([1 + 5e-5, 0.0, 10.0, 11.0])
    assert only_co.needs_details(np.arange(1.0, 10.5, 0.5))  # more frames inside than keys
    assert not only_co.needs_details(np.repeat(frames, 3))  # more frames, but all on keys
    extended = FCurveKeys(co, "LINEAR")
    assert extended.needs_details([0.0]) and extended.needs_details([10 + 5e-5])
    assert not extended.needs_details([1.0, 10.0, 4 + 5e-5])


def test_linear_constant_segments_and_the_key_threshold():
    co = [(0, 0.0), (10, 10.0), (20, -4.0)]
    frames = [2.5, 10 - 5e-5, 10 + 2e-4, 15.0]
    assert np.allclose(evaluate_fcurve(keys(co, LINEAR), frames), [2.5, 10.0, 10 - 14 * 2e-4 / 10, 3.0])
    assert np.allclose(evaluate_fcurve(keys(co, CONSTANT), frames), [0.0, 10.0, 10.0, 10.0])


def test_bezier_with_handles_a_third_along_is_the_cubic_in_value():
    co = np.array([(0.0, 1.0), (9.0, -2.0)])
    left = np.array([(-3.0, 0.5), (6.0, 3.0)])
    right = np.array([(3.0, 4.0), (12.0, 0.0)])  # x(s) = 9 s: the time is s itself
    t = np.linspace(0.3, 8.7, 29)
    expected = bernstein((1.0, 4.0, 3.0, -2.0), t / 9)
    assert np.allclose(evaluate_fcurve(keys(co, left=left, right=right), t), expected, atol=1e-12)


def test_a_handle_past_its_segment_is_shortened_along_itself():
    co = np.array([(0.0, 0.0), (4.0, 1.0)])
    long_right = np.array([(-1.0, 0.0), (8.0, 3.0)])  # reaches 8 frames into a 4-frame segment
    short_right = np.array([(-1.0, 0.0), (4.0, 1.5)])  # the same handle scaled by 4 / 8
    left = np.array([(-1.0, 0.0), (3.0, 1.0)])
    t = np.linspace(0.2, 3.8, 19)
    assert np.allclose(evaluate_fcurve(keys(co, left=left, right=long_right), t),
                       evaluate_fcurve(keys(co, left=left, right=short_right), t), atol=1e-12)


def test_the_cubic_is_solved_for_time_even_where_it_is_flat():
    rng = np.random.default_rng(2)
    n = 5000
    start, span = rng.uniform(-50, 50, n), rng.uniform(0.5, 30, n)
    a, b = rng.uniform(0, 1, n) * span, rng.uniform(0, 1, n) * span
    a[:100] = b[:100] = span[:100]  # x'(1/2) = 0: the hardest case Blender's correction allows
    x = (start, start + a, start + span - b, start + span)
    s = rng.uniform(0, 1, n)
    found = fcurves.solve_monotonic_cubic(fcurves._power_basis(x), bernstein(x, s))
    assert np.abs(bernstein(x, found) - bernstein(x, s)).max() < 1e-9 * 80
    assert np.abs(found - s)[100:].max() < 1e-8


@pytest.mark.parametrize("ipo", (LINEAR, BEZIER, CONSTANT))
def test_extrapolation(ipo):
    co = [(0, 1.0), (10, 3.0), (20, 2.0)]
    left = [(-2.0, 2.0), (7, 3.0), (17, 2.5)]
    right = [(3.0, 1.0), (13, 3.0), (24, 0.0)]
    frames = [-10.0, 30.0]
    flat = evaluate_fcurve(keys(co, ipo, "CONSTANT", left, right), frames)
    assert np.array_equal(flat, [1.0, 2.0])
    extended = evaluate_fcurve(keys(co, ipo, "LINEAR", left, right), frames)
    expected = {LINEAR: [1.0 - 0.2 * 10, 2.0 - 0.1 * 10],  # the lines through the end keys
                BEZIER: [1.0 + 0.5 * 10, 2.0 - 0.5 * 10],  # the end keys' outer handles
                CONSTANT: [1.0, 2.0]}[ipo]
    assert np.allclose(extended, expected)
    single = evaluate_fcurve(keys([(5, 4.0)], LINEAR, "LINEAR"), frames)
    assert np.array_equal(single, [4.0, 4.0])


def test_curves_keyed_alike_share_one_time_map():
    rng = np.random.default_rng(3)
    x = np.array([0.0, 7, 12, 30])
    curves = [keys(np.stack([x, rng.normal(size=4)], 1)) for _ in range(3)]
    frames = np.arange(-2, 33) + 0.25
    together = evaluate_fcurves(curves, frames)
    for curve, values in zip(curves, together, strict=True):
        assert np.array_equal(values, evaluate_fcurve(curve, frames))
    maps = fcurves.TimeMaps(frames)
    for curve in curves:
        maps.values(curve)
    assert sum(len(m) for m in maps.maps.values()) == 1


def test_easing_is_reported_as_not_modelled():
    eased = FCurveKeys(np.array([(0, 0.0), (5, 1.0)]), interpolation=np.array([12, BEZIER]))
    assert "easing" in eased.unsupported()
    assert keys([(0, 0.0), (5, 1.0)]).unsupported() is None


# -- rotations


def test_quaternions_are_normalised_and_zero_is_a_half_turn_about_x():
    q = np.random.default_rng(4).normal(size=(20, 4))
    m = rotations.quaternion_matrix(q)
    assert np.allclose(m, rotations.quaternion_matrix(q * 3.7))
    assert np.allclose(m @ m.transpose(0, 2, 1), np.eye(3)) and np.allclose(np.linalg.det(m), 1)
    assert np.allclose(rotations.quaternion_matrix([0.0, 0, 0, 0]), np.diag([1.0, -1, -1]))


def test_axis_angle_is_the_quaternion_of_the_same_turn():
    rng = np.random.default_rng(5)
    angle, axis = rng.uniform(-3, 3, 10), rng.normal(size=(10, 3))
    unit = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    q = np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * unit], axis=1)
    aa = np.concatenate([angle[:, None], axis * 2.5], axis=1)
    assert np.allclose(rotations.axis_angle_matrix(aa), rotations.quaternion_matrix(q))
    assert np.array_equal(rotations.axis_angle_matrix([1.0, 0, 0, 0]), np.eye(3))


@pytest.mark.parametrize("order", rotations.EULER_ORDERS)
def test_euler_orders_apply_their_axes_first_to_last(order):
    angles = np.random.default_rng(6).uniform(-3, 3, (8, 3))
    first, second, third = (axis_rotation(a, angles[:, "XYZ".index(a)]) for a in order)
    assert np.allclose(rotations.euler_matrix(angles, order), third @ second @ first, atol=1e-6)


# -- the armature

# a chain with a branch; rolled rest frames (as bone.matrix_local has them)
REST_HEADS = np.array([[0.0, 0, 1], [0.1, 0.0, 1.5], [0.1, 0.1, 2.0], [0.4, 0.0, 1.6], [0.0, 0.1, 0.5]])
PARENTS = (-1, 0, 1, 1, 0)
NAMES = ("root", "spine", "head", "arm", "leg")
FLOAT32_ATOL = 1e-6  # metres: the pose is solved in float32 (as Blender solves it) on a 2 m rig


def rest_matrices():
    rng = np.random.default_rng(7)
    rest = np.tile(np.eye(4), (5, 1, 1))
    for j in range(5):
        rest[j, :3, :3] = rotations.quaternion_matrix(rng.normal(size=4))
        rest[j, :3, 3] = REST_HEADS[j]
    return rest


def model(**overrides):
    flags = {"rotation_modes": ["QUATERNION"] * 5, "use_connect": [False] * 5, "inherit_rotation": [True] * 5,
             "inherit_scale": ["FULL"] * 5, "use_local_location": [True] * 5}
    flags.update(overrides)
    return ArmatureModel(NAMES, PARENTS, rest_matrices(), **flags)


def random_channels(n, seed, props=("rotation_quaternion", "location", "scale")):
    rng = np.random.default_rng(seed)
    base = {"rotation_quaternion": (1, 0, 0, 0), "location": (0, 0, 0), "scale": (1, 1, 1)}
    return {(name, prop, i): base[prop][i] + 0.3 * rng.normal(size=n)
            for name in NAMES for prop in props for i in range(len(base[prop]))}


def hand_fk(rest, channels, n, frame):
    """pose = parent pose @ rest(parent)⁻¹ @ rest @ (location · rotation · scale), one frame."""
    poses = []
    for j, name in enumerate(NAMES):
        q = [channels[(name, "rotation_quaternion", i)][frame] for i in range(4)]
        basis = np.eye(4)
        scale = [channels[(name, "scale", i)][frame] for i in range(3)]
        basis[:3, :3] = rotations.quaternion_matrix(q) @ np.diag(scale)
        basis[:3, 3] = [channels[(name, "location", i)][frame] for i in range(3)]
        parent = np.eye(4) if PARENTS[j] < 0 else poses[PARENTS[j]] @ np.linalg.inv(rest[PARENTS[j]])
        poses.append(parent @ rest[j] @ basis)
    return np.array(poses)


def test_rest_pose_puts_every_head_at_its_rest_head():
    shift = np.eye(4)
    shift[:3, 3] = (1.0, -2.0, 0.5)
    rested = ArmatureModel(NAMES, PARENTS, rest_matrices(), ["XYZ"] * 5, [False] * 5, [True] * 5,
                           ["FULL"] * 5, [True] * 5, object_parent=shift)
    assert np.allclose(rested.positions({}, n_frames=3), REST_HEADS + (1.0, -2.0, 0.5))


def test_an_object_without_bones_has_its_own_transform_only():
    empty = ArmatureModel((), (), np.zeros((0, 4, 4)), (), (), (), (), ())
    moved = {(None, "location", 0): np.array([0.0, 2.0])}
    assert empty.positions(moved).shape == (2, 0, 3)
    assert np.allclose(empty.object_matrices(moved)[:, 0, 3], [0.0, 2.0])


def test_usual_bones_follow_forward_kinematics_written_out():
    arm, channels = model(), random_channels(6, 8)
    poses = arm.pose_matrices(channels)
    for frame in range(6):  # posed in float32, as Blender does
        assert np.allclose(poses[frame], hand_fk(arm.rest, channels, 6, frame), atol=FLOAT32_ATOL)
    assert np.allclose(arm.positions(channels), poses[:, :, :3, 3], atol=FLOAT32_ATOL)


def test_frames_are_solved_in_chunks_alike(monkeypatch):
    arm, channels = model(), random_channels(50, 9)
    whole = arm.positions(channels)
    monkeypatch.setattr(posefk, "FRAME_CHUNK", 7)
    assert np.allclose(arm.positions(channels), whole)


@pytest.mark.parametrize("cpus", [1, 2, 5])
def test_forward_kinematics_in_threads_is_one_threads(monkeypatch, cpus):
    arm, channels = model(), random_channels(300, 11)
    monkeypatch.setattr(posefk, "FRAME_CHUNK", 17)
    monkeypatch.setattr(threads, "cpu_count", lambda: 1)
    alone = arm.positions(channels)
    monkeypatch.setattr(threads, "cpu_count", lambda: cpus)
    assert np.array_equal(arm.positions(channels), alone)


def test_a_connected_bone_ignores_its_location():
    channels = random_channels(4, 10)
    connected = model(use_connect=[False, False, True, False, False])
    moved = dict(channels)
    moved[("head", "location", 0)] = channels[("head", "location", 0)] + 5.0
    assert np.allclose(connected.positions(channels), connected.positions(moved))
    assert not np.allclose(model().positions(channels), model().positions(moved))


def test_without_inherit_rotation_a_bone_keeps_its_rest_orientation():
    arm = model(inherit_rotation=[True, True, False, True, True])
    channels = random_channels(5, 11, props=("rotation_quaternion",))
    for i in range(4):
        channels[("head", "rotation_quaternion", i)] = np.full(5, (1.0, 0, 0, 0)[i])
    poses = arm.pose_matrices(channels)
    assert np.allclose(poses[:, 2, :3, :3], arm.rest[2, :3, :3])
    usual = model().pose_matrices(channels)  # the head still sits where the spine puts it
    assert np.allclose(poses[:, 2, :3, 3], usual[:, 2, :3, 3])


def test_location_in_the_parents_orientation_without_local_location():
    channels = random_channels(5, 12, props=("rotation_quaternion",))
    channels[("arm", "location", 0)] = np.full(5, 0.25)
    free = model(use_local_location=[True, True, True, False, True])
    still = dict(channels)
    still[("arm", "location", 0)] = np.zeros(5)
    spine = model().pose_matrices(channels)[:, 1]
    moved = free.positions(channels)[:, 3] - free.positions(still)[:, 3]
    assert np.allclose(moved, 0.25 * spine[:, :3, 0])


@pytest.mark.parametrize("mode", posefk.INHERIT_SCALE_MODES)
def test_inherit_scale_modes_under_a_scaled_parent(mode):
    channels = random_channels(4, 13, props=("rotation_quaternion",))
    for i in range(3):  # the spine scaled 2× uniformly: every mode but NONE* passes it on
        channels[("spine", "scale", i)] = np.full(4, 2.0)
    arm = model(inherit_scale=["FULL", "FULL", mode, "FULL", "FULL"])
    head = arm.pose_matrices(channels)[:, 2, :3, :3]
    expected = 1.0 if mode in ("NONE", "NONE_LEGACY") else 2.0
    assert np.allclose(np.linalg.norm(head, axis=1), expected)
    sheared = dict(channels)  # the spine's non-uniform scale, seen from the rolled head, is a shear
    sheared[("spine", "scale", 1)] = np.full(4, 0.5)
    for i in range(4):
        sheared[("head", "rotation_quaternion", i)] = np.full(4, (1.0, 0, 0, 0)[i])
    head = arm.pose_matrices(sheared)[:, 2, :3, :3]
    gram = head.transpose(0, 2, 1) @ head
    off_diagonal = np.abs(gram - gram * np.eye(3)).max()
    assert (off_diagonal > 1e-3) == (mode == "FULL")  # every other mode takes the shear out


def test_the_object_transform_and_its_parent_move_every_head():
    arm, channels = model(), random_channels(3, 14)
    channels.update({(None, "location", 0): np.array([0.0, 1.0, 2.0]),
                     (None, "rotation_euler", 2): np.array([0.0, 0.5, 1.0])})
    parent = np.tile(np.eye(4), (3, 1, 1))
    parent[:, 2, 3] = (0.0, 10.0, 20.0)
    moved = ArmatureModel(NAMES, PARENTS, arm.rest, *(getattr(arm, f) for f in (
        "rotation_modes", "use_connect", "inherit_rotation", "inherit_scale", "use_local_location")),
        static={(None, "scale", i): 2.0 for i in range(3)}, object_parent=parent)
    world = moved.object_matrices(channels)
    heads = arm.pose_matrices(channels)[:, :, :3, 3]
    expected = np.einsum("tab,tjb->tja", world[:, :3, :3], heads) + world[:, None, :3, 3]
    assert np.allclose(moved.positions(channels), expected)
    assert np.allclose(world[:, :3, :3], 2 * np.array([axis_rotation("Z", a) for a in (0.0, 0.5, 1.0)]))
    assert np.allclose(world[:, :3, 3], [[0, 0, 0], [1, 0, 10], [2, 0, 20]])


def test_bad_models_and_channels_are_motion_errors():
    with pytest.raises(MotionError, match="parent must come before"):
        ArmatureModel(("a", "b"), (1, -1), np.tile(np.eye(4), (2, 1, 1)), ["XYZ"] * 2, [False] * 2,
                      [True] * 2, ["FULL"] * 2, [True] * 2)
    with pytest.raises(MotionError, match="rotation mode"):
        model(rotation_modes=["QUATERNION"] * 4 + ["XYZW"])
    with pytest.raises(MotionError, match="different lengths"):
        model().positions({("root", "location", 0): np.zeros(3), ("leg", "location", 0): np.zeros(4)})
