"""Rotation matrices from every rotation Blender and mocap files use, vectorised over leading
axes (numpy only): one axis, Euler angles in any order, quaternions, axis-angle, as Blender
converts them (so that the fast sampler poses a rig exactly as Blender does).
"""

import numpy as np

from .errors import MotionError

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
ROTATION_MODES = EULER_ORDERS + ("QUATERNION", "AXIS_ANGLE")
# Y-up (BVH, ASF/AMC) to Blender's Z-up, as Blender's BVH importer does with its defaults
# (forward -Z, up Y): (x, y, z) -> (x, -z, y).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def axis_rotation(axis, angles_rad):
    """Rotation matrices (..., 3, 3) about 'X', 'Y' or 'Z' by `angles_rad` (...): the definition
    that the compositions below are tested against."""
    a = np.asarray(angles_rad, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    rows = {
        "X": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "Y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "Z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis.upper()]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quaternion_matrix(q, dtype=np.float64):
    """(..., 3, 3) of quaternions (..., 4) = (w, x, y, z), normalised first as Blender does (a
    zero quaternion becomes (0, 1, 0, 0), as normalize_qt makes it)."""
    q = np.asarray(q, dtype=np.float64)
    length = np.linalg.norm(q, axis=-1, keepdims=True)
    zero = length[..., 0] == 0
    q = q / np.where(length == 0, 1.0, length)
    q = np.where(zero[..., None], np.array([0.0, 1.0, 0.0, 0.0]), q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    m = np.empty((3, 3) + q.shape[:-1], dtype)
    m[0, 0], m[0, 1], m[0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    m[1, 0], m[1, 1], m[1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    m[2, 0], m[2, 1], m[2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)
    return _matrix_axes_last(m)


def _matrix_axes_last(m):
    """(3, 3, ...) entries-first (each entry a contiguous array, cheap to fill) as (..., 3, 3)."""
    return np.moveaxis(m, (0, 1), (-2, -1))


# Blender's RotOrderInfo: the axes (i, j, k) of each order and its parity
EULER_AXES = {"XYZ": ((0, 1, 2), False), "XZY": ((0, 2, 1), True), "YXZ": ((1, 0, 2), True),
              "YZX": ((1, 2, 0), False), "ZXY": ((2, 0, 1), False), "ZYX": ((2, 1, 0), True)}


def euler_matrix(angles, order="XYZ", dtype=np.float64):
    """(..., 3, 3) of Euler angles (..., 3) indexed X, Y, Z; `order` is the order the axes apply
    in, so 'XYZ' is Rz @ Ry @ Rx (a BVH's `Zrotation Yrotation Xrotation` channels are 'XYZ').
    Blender's eulO_to_mat3, computed in `dtype`: float32 where the fast sampler poses as
    Blender keeps its matrices (numpy's float32 sine and cosine are vectorised)."""
    (i, j, k), parity = EULER_AXES[order]
    a = np.moveaxis(np.asarray(angles, dtype=dtype), -1, 0)
    if parity:
        a = -a
    cos, sin = np.cos(a), np.sin(a)
    ci, cj, ch = cos[i], cos[j], cos[k]
    si, sj, sh = sin[i], sin[j], sin[k]
    cc, cs, sc, ss = ci * ch, ci * sh, si * ch, si * sh
    m = np.empty((3, 3) + a.shape[1:], dtype)
    m[i, i], m[i, j], m[i, k] = cj * ch, sj * sc - cs, sj * cc + ss
    m[j, i], m[j, j], m[j, k] = cj * sh, sj * ss + cc, sj * cs - sc
    m[k, i], m[k, j], m[k, k] = -sj, cj * si, cj * ci
    return _matrix_axes_last(m)


def axis_angle_matrix(values):
    """(..., 3, 3) of (..., 4) = (angle, x, y, z); a zero axis is no rotation, as in Blender."""
    values = np.asarray(values, dtype=np.float64)
    angle, axis = values[..., 0], values[..., 1:]
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    zero = length[..., 0] == 0
    x, y, z = np.moveaxis(axis / np.where(length == 0, 1.0, length), -1, 0)
    c, s = np.cos(angle), np.sin(angle)
    ic = 1 - c
    m = np.stack([
        np.stack([x * x * ic + c, x * y * ic - z * s, x * z * ic + y * s], axis=-1),
        np.stack([x * y * ic + z * s, y * y * ic + c, y * z * ic - x * s], axis=-1),
        np.stack([x * z * ic - y * s, y * z * ic + x * s, z * z * ic + c], axis=-1),
    ], axis=-2)
    return np.where(zero[..., None, None], np.eye(3), m)


def rotation_matrix(mode, values, dtype=np.float64):
    """(..., 3, 3) of a rotation mode's values: (..., 4) quaternion or axis-angle, (..., 3) Euler."""
    if mode == "QUATERNION":
        return quaternion_matrix(values, dtype)
    if mode == "AXIS_ANGLE":
        return axis_angle_matrix(values).astype(dtype, copy=False)
    if mode in EULER_ORDERS:
        return euler_matrix(values, mode, dtype)
    raise MotionError(f"unknown rotation mode {mode!r}")


def rotation_prop(mode):
    """The pose bone / object property that holds a rotation mode's values."""
    named = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}
    return named.get(mode, "rotation_euler")


def quaternion_continuity(q):
    """`q` (T, 4) with each quaternion's sign flipped to be nearest the one before it."""
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    signs = np.cumprod(np.concatenate([[1.0], np.where(dots < 0, -1.0, 1.0)]))
    return q * signs[:, None]
