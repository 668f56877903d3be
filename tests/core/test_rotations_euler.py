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


def test_euler_order_is_the_order_the_axes_apply_in():
    angles = np.array([[0.3, -0.7, 1.1], [2.0, 0.1, -0.4]])  # indexed X, Y, Z
    for order in ("ZYX", "XYZ", "YXZ", "ZXY", "XZY", "YZX"):
        expected = []
        for a in angles:
            turn = np.eye(3)
            for axis in order:  # the first axis applies first, so it is innermost
                turn = axis_rotation(axis, a["XYZ".index(axis)]) @ turn
            expected.append(turn)
        np.testing.assert_allclose(euler_matrix(angles, order), expected, atol=1e-12)


def test_an_axis_without_a_channel_turns_nothing():
    angles = np.array([[0.5, 0.0, -0.2]])  # an X and a Z channel only
    np.testing.assert_allclose(euler_matrix(angles, "XYZ")[0], axis_rotation("Z", -0.2) @ axis_rotation("X", 0.5),
                               atol=1e-12)
    np.testing.assert_allclose(euler_matrix(np.zeros((4, 3)), "ZXY"), np.broadcast_to(np.eye(3), (4, 3, 3)),
                               atol=1e-15)


def test_float32_angles_give_float64_matrices():
    # Blender hands out float32: the matrices are built in float64 all the same
    angle = np.float32(0.3)
    r = axis_rotation("Z", angle)
    assert r.dtype == np.float64
    np.testing.assert_array_equal(r, axis_rotation("Z", float(angle)))
