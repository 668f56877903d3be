"""Every rotation mode a bone or object can have, as the fast sampler and the importer use them:
the mode dispatch, the precision asked for, zero quaternions and axes, quaternion signs."""

import warnings

import numpy as np
import pytest

from core.errors import MotionError
from core.rotations import (
    ROTATION_MODES,
    axis_angle_matrix,
    axis_rotation,
    euler_matrix,
    quaternion_continuity,
    quaternion_matrix,
    rotation_matrix,
    rotation_prop,
)

RNG = np.random.default_rng(20)
EULERS = RNG.uniform(-3, 3, (6, 3))
QUATERNIONS = RNG.normal(size=(6, 4))
AXIS_ANGLES = np.concatenate([RNG.uniform(-3, 3, (6, 1)), RNG.normal(size=(6, 3))], axis=1)


def turn_of_quaternion(q):
    """The rotation of a unit quaternion (w, x, y, z), from Rodrigues' formula of its half-angle."""
    q = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    w, v = q[0], q[1:]
    cross = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + 2 * w * cross + 2 * cross @ cross


def test_each_mode_gives_the_rotation_its_values_mean():
    for q, m in zip(QUATERNIONS, rotation_matrix("QUATERNION", QUATERNIONS), strict=True):
        np.testing.assert_allclose(m, turn_of_quaternion(q), atol=1e-12)
    for aa, m in zip(AXIS_ANGLES, rotation_matrix("AXIS_ANGLE", AXIS_ANGLES), strict=True):
        half, axis = aa[0] / 2, aa[1:] / np.linalg.norm(aa[1:])
        np.testing.assert_allclose(m, turn_of_quaternion(np.r_[np.cos(half), np.sin(half) * axis]), atol=1e-12)
    for order in ("XYZ", "ZXY"):
        for e, m in zip(EULERS, rotation_matrix(order, EULERS), strict=True):
            first, second, third = (axis_rotation(a, e["XYZ".index(a)]) for a in order)
            np.testing.assert_allclose(m, third @ second @ first, atol=1e-12)


def test_an_unknown_rotation_mode_is_refused_by_name():
    with pytest.raises(MotionError, match="unknown rotation mode 'XYZW'"):
        rotation_matrix("XYZW", EULERS)
    with pytest.raises(MotionError, match="'axis_angle'"):  # Blender's enum is upper case
        rotation_matrix("axis_angle", AXIS_ANGLES)


def test_each_mode_reads_the_blender_property_that_holds_it():
    assert rotation_prop("QUATERNION") == "rotation_quaternion"
    assert rotation_prop("AXIS_ANGLE") == "rotation_axis_angle"
    assert {rotation_prop(mode) for mode in ROTATION_MODES[:6]} == {"rotation_euler"}


@pytest.mark.parametrize("mode, values", [("QUATERNION", QUATERNIONS), ("AXIS_ANGLE", AXIS_ANGLES),
                                          ("YZX", EULERS)])
def test_matrices_come_in_the_precision_asked_for(mode, values):
    single = rotation_matrix(mode, values, np.float32)
    double = rotation_matrix(mode, values)
    assert single.dtype == np.float32 and double.dtype == np.float64
    np.testing.assert_allclose(single, double, atol=1e-6)


def test_euler_angles_asked_in_float32_are_the_float32_angles_blender_stores():
    # Blender keeps rotation_euler in float32: double angles are rounded before they are turned
    stored = EULERS.astype(np.float32)
    assert np.array_equal(euler_matrix(EULERS, "XZY", np.float32), euler_matrix(stored, "XZY", np.float32))


def test_float32_quaternions_and_axis_angles_give_double_matrices():
    # Blender hands out float32 values: converted to float64 before any arithmetic
    for convert, values in ((quaternion_matrix, QUATERNIONS), (axis_angle_matrix, AXIS_ANGLES)):
        single = values.astype(np.float32)
        assert np.array_equal(convert(single), convert(single.astype(np.float64)))


def test_default_euler_order_is_xyz_as_bvh_channels_read():
    x, y, z = EULERS[0]
    expected = axis_rotation("Z", z) @ axis_rotation("Y", y) @ axis_rotation("X", x)
    np.testing.assert_allclose(euler_matrix(EULERS[0]), expected, atol=1e-12)


def test_euler_angles_of_any_leading_shape():
    frames_by_bones = EULERS.reshape(2, 3, 3)  # (frames, bones, XYZ)
    m = euler_matrix(frames_by_bones, "ZYX")
    assert m.shape == (2, 3, 3, 3)
    for t in range(2):
        for j in range(3):
            np.testing.assert_allclose(m[t, j], euler_matrix(frames_by_bones[t, j], "ZYX"), atol=1e-15)


def test_zero_quaternions_and_axes_convert_without_a_numpy_warning():
    # Blender's defaults after a user zeroes a field: no 'invalid value' noise in the console
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q = quaternion_matrix([[0.0, 0, 0, 0], [2.0, 0, 0, 0]])
        aa = axis_angle_matrix([[0.7, 0, 0, 0], [0.0, 0, 0, 3]])
    np.testing.assert_array_equal(q, [np.diag([1.0, -1, -1]), np.eye(3)])
    np.testing.assert_array_equal(aa, [np.eye(3), np.eye(3)])


def turning_quaternions(n):
    """Unit quaternions of a steady turn about a tilted axis through two full turns."""
    half = np.linspace(0, 2 * np.pi, n)  # the quaternion's half-angle: it passes -q at a full turn
    axis = np.array([1.0, 2.0, 2.0]) / 3
    return np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1)


def test_quaternion_continuity_undoes_any_sign_flips():
    smooth = turning_quaternions(40)
    signs = RNG.choice([-1.0, 1.0], size=40)
    signs[0] = 1.0
    fixed = quaternion_continuity(smooth * signs[:, None])
    np.testing.assert_array_equal(fixed, smooth)
    flipped_start = quaternion_continuity(-smooth * signs[:, None])  # the first keeps its sign
    np.testing.assert_array_equal(flipped_start, -smooth)


def test_quaternion_continuity_keeps_each_rotation_and_its_neighbours_near():
    q = RNG.normal(size=(30, 4))
    fixed = quaternion_continuity(q)
    assert np.array_equal(np.abs(fixed), np.abs(q))  # q or -q: the same rotation
    assert (np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) >= 0).all()


def test_quaternion_continuity_flips_only_what_is_strictly_nearer_flipped():
    # half a turn apart (dot 0) q and -q are equally near: the key stays as it was written
    q = np.array([[1.0, 0, 0, 0], [0.0, 1, 0, 0], [0.0, 0.6, 0.8, 0]])
    np.testing.assert_array_equal(quaternion_continuity(q), q)
    assert quaternion_continuity(q[:1]).tolist() == q[:1].tolist()
