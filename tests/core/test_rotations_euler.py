"""Euler angles to matrices, as the readers turn BVH and AMC rotation channels into bones' turns."""

import numpy as np
import pytest

from core.rotations import axis_rotation, euler_matrix

QUARTER = np.pi / 2


@pytest.mark.parametrize("axis, turned", [
    ("X", {(0, 0, 1): (0, -1, 0), (0, 1, 0): (0, 0, 1)}),  # right-handed: y turns to z
    ("Y", {(1, 0, 0): (0, 0, -1), (0, 0, 1): (1, 0, 0)}),  # z turns to x
    ("Z", {(1, 0, 0): (0, 1, 0), (0, 1, 0): (-1, 0, 0)}),  # x turns to y
])
def test_a_quarter_turn_about_each_axis_is_right_handed(axis, turned):
    for lower in (axis, axis.lower()):
        r = axis_rotation(lower, QUARTER)
        for before, after in turned.items():
            np.testing.assert_allclose(r @ np.array(before, dtype=float), after, atol=1e-12)
        np.testing.assert_allclose(r @ np.eye(3)["XYZ".index(axis)], np.eye(3)["XYZ".index(axis)], atol=1e-12)


def test_axis_rotations_broadcast_over_frames_and_are_orthonormal():
    angles = np.linspace(-3, 3, 12).reshape(3, 4)
    for axis in "XYZ":
        r = axis_rotation(axis, angles)
        assert r.shape == (3, 4, 3, 3)
        np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(r), 1.0)
        np.testing.assert_allclose(r[1, 2], axis_rotation(axis, angles[1, 2]))


def test_euler_order_is_the_channel_order_first_outermost():
    angles = np.array([[0.3, -0.7, 1.1], [2.0, 0.1, -0.4]])
    for order in ("ZYX", "XYZ", "YXZ", "zxy"):
        expected = [axis_rotation(order[0], a[0]) @ axis_rotation(order[1], a[1]) @ axis_rotation(order[2], a[2])
                    for a in angles]
        np.testing.assert_allclose(euler_matrix(angles, order), expected, atol=1e-12)


def test_fewer_channels_and_no_channels():
    angles = np.array([[0.5, -0.2]])
    np.testing.assert_allclose(euler_matrix(angles, "XZ")[0], axis_rotation("X", 0.5) @ axis_rotation("Z", -0.2))
    np.testing.assert_allclose(euler_matrix(angles[:, :1], "Y")[0], axis_rotation("Y", 0.5))
    none = euler_matrix(np.zeros((4, 0)), "")
    assert none.shape == (4, 3, 3) and none.flags.writeable
    none[0, 0, 0] = 5.0  # a copy per frame, not a view of one identity
    np.testing.assert_array_equal(none[1], np.eye(3))


def test_float32_angles_give_float64_matrices():
    # Blender hands out float32: the matrices are built in float64 all the same
    angle = np.float32(0.3)
    r = axis_rotation("Z", angle)
    assert r.dtype == np.float64
    np.testing.assert_array_equal(r, axis_rotation("Z", float(angle)))


def test_no_channels_over_frames_and_joints_is_one_identity_each():
    none = euler_matrix(np.zeros((2, 5, 0)), "")
    np.testing.assert_array_equal(none, np.broadcast_to(np.eye(3), (2, 5, 3, 3)))
