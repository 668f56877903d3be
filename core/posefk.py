"""Blender's pose evaluation in numpy: F-curves, rotation modes and armature forward kinematics.

What Blender computes on `frame_set` for an armature moved by its action alone (no constraints,
drivers or NLA), vectorised over frames, so a long take is sampled in one pass. numpy only;
keypose_addon/fastsample.py reads the arrays from Blender and decides when this is exact.

API
---
    keys = FCurveKeys(co, extrapolation='CONSTANT', handle_left=None, handle_right=None,
                      interpolation=None)
        co, handles (K, 2) [frame, value] sorted by frame; interpolation (K,) Keyframe enum values
        (CONSTANT 0, LINEAR 1, BEZIER 2; the easing modes are `keys.unsupported()`); extrapolation
        'CONSTANT' | 'LINEAR'. Handles and interpolation are needed only where
        `keys.needs_details(frames)` (frames between keys, or beyond them extrapolated linearly).
    evaluate_fcurve(keys, frames) -> (T,)                  # Blender's fcurve_eval_keyframes
    evaluate_fcurves([keys, ...], frames) -> [(T,), ...]   # curves keyed alike share the work
    TimeMaps(frames).values(keys) -> (T,)                  # the same, one curve at a time

    A channel key is (bone_name, prop, index); bone_name None is the armature object itself.
    Bone props: BONE_PROPS ('location', 'rotation_quaternion', 'rotation_euler',
    'rotation_axis_angle', 'scale'); the object also has the 'delta_*' ones (OBJECT_PROPS).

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

    Rotations (vectorised over leading axes, as Blender converts them): quaternion_matrix
    (normalised first; zero is (0, 1, 0, 0)), euler_matrix_blender(angles, order),
    axis_angle_matrix (angle, x, y, z), rotation_matrix(mode, values), rotation_prop(mode).
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import MotionError
from .threads import thread_map

# Keyframe.interpolation enum values (Blender's BEZT_IPO_*); the easing modes fall back
CONSTANT, LINEAR, BEZIER = 0, 1, 2
SUPPORTED_INTERPOLATIONS = {CONSTANT: "CONSTANT", LINEAR: "LINEAR", BEZIER: "BEZIER"}
KEY_THRESHOLD = 1e-4  # BEZT_BINARYSEARCH_THRESH: a frame this near a key takes its value
FLT_EPSILON = float(np.finfo(np.float32).eps)

BONE_PROPS = ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale")
OBJECT_PROPS = BONE_PROPS + ("delta_location", "delta_rotation_quaternion", "delta_rotation_euler",
                             "delta_scale")
CHANNEL_PROPS = OBJECT_PROPS
PROP_SIZES = {"location": 3, "rotation_quaternion": 4, "rotation_euler": 3, "rotation_axis_angle": 4,
              "scale": 3, "delta_location": 3, "delta_rotation_quaternion": 4, "delta_rotation_euler": 3,
              "delta_scale": 3}
DEFAULTS = {"location": (0, 0, 0), "rotation_quaternion": (1, 0, 0, 0), "rotation_euler": (0, 0, 0),
            "rotation_axis_angle": (0, 0, 1, 0), "scale": (1, 1, 1), "delta_location": (0, 0, 0),
            "delta_rotation_quaternion": (1, 0, 0, 0), "delta_rotation_euler": (0, 0, 0),
            "delta_scale": (1, 1, 1)}
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
ROTATION_MODES = EULER_ORDERS + ("QUATERNION", "AXIS_ANGLE")
INHERIT_SCALE_MODES = ("FULL", "FIX_SHEAR", "ALIGNED", "AVERAGE", "NONE", "NONE_LEGACY")
FRAME_CHUNK = 4096  # FK runs over this many frames at a time (a thread each), so memory stays bounded


# ---------------------------------------------------------------------------------------------
# F-curves


@dataclass(frozen=True)
class FCurveKeys:
    """An F-curve's keyframes. Only `co` is needed where every frame sits on a key (mocap keys
    every frame); the handles and interpolation are needed between keys and to extrapolate."""

    co: np.ndarray  # (K, 2) [frame, value], sorted by frame
    extrapolation: str = "CONSTANT"
    handle_left: np.ndarray | None = None  # (K, 2)
    handle_right: np.ndarray | None = None  # (K, 2)
    interpolation: np.ndarray | None = None  # (K,) Keyframe.interpolation enum values

    def needs_details(self, frames):
        """Whether evaluating at `frames` needs more than `co` (handles, interpolation)."""
        x = np.asarray(self.co)[:, 0].astype(np.float64)
        t = np.asarray(frames, dtype=np.float64)
        if len(x) == 0 or on_every_key(x, t):
            return False
        beyond = (t <= x[0]) | (t >= x[-1])
        if np.count_nonzero(~beyond) > len(x) and np.diff(t).min(initial=np.inf) >= 2 * KEY_THRESHOLD:
            return True  # frames apart, more of them inside than keys: one falls between keys
        between = ~beyond & (_nearest_key_distance(x, t) >= KEY_THRESHOLD)
        extended = beyond & (t != x[0]) & (t != x[-1])  # an end key's own frame takes its value
        return bool(np.any(between) or (self.extrapolation != "CONSTANT" and np.any(extended)))

    def unsupported(self):
        """Why Blender's evaluation of these keys is not modelled here (None if it is)."""
        if self.interpolation is None or len(self.interpolation) < 2:
            return None
        modes = np.unique(np.asarray(self.interpolation)[:-1])  # the last key starts no segment
        other = [int(m) for m in modes if int(m) not in SUPPORTED_INTERPOLATIONS]
        return f"keys with easing interpolation (enum value {other[0]})" if other else None


def on_every_key(x, t):
    """Whether the frames t are exactly the key times x (mocap keys every frame): then the values
    are the keys', whatever the interpolation."""
    return len(x) == len(t) and np.array_equal(x, t)


def _nearest_key_distance(x, t):
    i = np.clip(np.searchsorted(x, t), 1, max(1, len(x) - 1))
    left = np.abs(t - x[np.minimum(i - 1, len(x) - 1)])
    right = np.abs(t - x[np.minimum(i, len(x) - 1)])
    return np.minimum(left, right)


def evaluate_fcurve(keys, frames):
    """The curve's values (T,) at `frames`, as Blender's fcurve_eval_keyframes computes them."""
    return TimeMap(keys, frames).values(keys)


def evaluate_fcurves(keys_list, frames):
    """Each curve's values (T,) at `frames` (a list), sharing TimeMaps between curves keyed alike."""
    maps = TimeMaps(frames)
    return [maps.values(keys) for keys in keys_list]


class TimeMaps:
    """The TimeMaps of the curves evaluated at `frames`. Curves keyed at the same times with the
    same handle times and interpolation (mocap: every frame; a reduced action: the same frames
    on every channel) share one, so the Bézier's time is solved once for all of them; one curve
    at a time can be passed, so their keys need not all be in memory at once."""

    def __init__(self, frames):
        self.frames = np.asarray(frames, dtype=np.float64)
        self.maps = {}  # a cheap signature -> the maps with it

    def values(self, keys):
        """The curve's values (T,) at the frames."""
        x = np.asarray(keys.co)[:, 0]
        signature = (len(x), keys.extrapolation, keys.interpolation is None) + (
            (float(x[0]), float(x[len(x) // 2]), float(x[-1])) if len(x) else ())
        candidates = self.maps.setdefault(signature, [])
        found = next((m for m in candidates if m.fits(keys)), None)
        if found is None:
            found = TimeMap(keys, self.frames)
            candidates.append(found)
        return found.values(keys)


def _x_structure(keys):
    """What Blender's evaluation depends on besides the values: times, handle times, modes."""
    parts = [np.asarray(keys.co)[:, 0]]
    for handle in (keys.handle_left, keys.handle_right):
        parts.append(None if handle is None else np.asarray(handle)[:, 0])
    parts.append(None if keys.interpolation is None else np.asarray(keys.interpolation))
    return keys.extrapolation, parts


class TimeMap:
    """What Blender's evaluation does at each frame for F-curves with given key times, handle
    times, interpolations and extrapolation: which key's value a frame takes, or which segment
    it falls in and where (the Bézier's x(s) = t solved), or how far beyond the end it is.
    `values(keys)` then applies it to one curve's values, cheaply."""

    def __init__(self, keys, frames):
        self.structure = _x_structure(keys)
        co = np.asarray(keys.co, dtype=np.float64)
        t = np.asarray(frames, dtype=np.float64)
        self.n, x = len(t), co[:, 0]
        self.take = np.full(self.n, -1, dtype=np.int64)  # the key whose value the frame takes
        self.ends = []  # (frames, end key, neighbour key or None, handle or None, run)
        self.linear = self.bezier = None
        if len(x) == 0:
            return
        if on_every_key(x, t):
            self.take = None  # every frame takes its own key's value
            return
        before = t <= x[0]
        after = ~before & (t >= x[-1])
        for mask, end, toward in ((before, 0, 1), (after, len(x) - 1, -1)):
            if np.any(mask):
                self._extrapolation(keys, np.flatnonzero(mask), t[mask], x, end, toward)
        middle = np.flatnonzero(~before & ~after)
        if middle.size:
            self._segments(keys, x, middle, t[middle])

    def fits(self, keys):
        """Whether this map is the one for `keys` (same x-structure)."""
        extrapolation, parts = _x_structure(keys)
        mine_extrapolation, mine = self.structure
        return extrapolation == mine_extrapolation and all(
            (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))
            for a, b in zip(parts, mine, strict=True))

    def _extrapolation(self, keys, where, t, x, end, toward):
        """Blender extends a curve flat, or along the line to the neighbour key (linear end key),
        or along the end key's outer handle (Bézier end key)."""
        ipo = CONSTANT if keys.extrapolation == "CONSTANT" else int(_require(keys.interpolation,
                                                                              "interpolation")[end])
        if ipo == LINEAR and len(x) > 1 and x[end + toward] != x[end]:
            self.ends.append((where, x[end] - t, end, end + toward, None, x[end + toward] - x[end]))
            return
        if ipo not in (CONSTANT, LINEAR):
            handle = _require(keys.handle_left if toward > 0 else keys.handle_right, "handles")
            run = x[end] - float(handle[end][0])
            if run != 0.0:
                self.ends.append((where, x[end] - t, end, None, handle is keys.handle_left, run))
                return
        self.take[where] = end

    def _segments(self, keys, x, where, t):
        nxt = np.clip(np.searchsorted(x, t, side="left"), 1, len(x) - 1)
        prev = nxt - 1
        on_next = np.abs(t - x[nxt]) < KEY_THRESHOLD
        on_prev = ~on_next & (np.abs(t - x[prev]) < KEY_THRESHOLD)
        self.take[where[on_next]] = nxt[on_next]
        self.take[where[on_prev]] = prev[on_prev]
        between = ~on_next & ~on_prev
        if not np.any(between):
            return
        where, p, t = where[between], prev[between], t[between]
        ipo = _require(keys.interpolation, "interpolation")[p]
        duration = x[p + 1] - x[p]
        linear = (ipo == LINEAR) & (duration != 0)
        bezier = (ipo == BEZIER) & (duration != 0)
        constant = ~linear & ~bezier  # CONSTANT, and keys on the same frame
        self.take[where[constant]] = p[constant]
        if np.any(linear):
            self.linear = (where[linear], p[linear], (t[linear] - x[p[linear]]) / duration[linear])
        if np.any(bezier):
            left, right = _require(keys.handle_left, "handles"), _require(keys.handle_right, "handles")
            fac_right, fac_left = _handle_corrections(x[:-1], x[1:], right[:-1, 0], left[1:, 0])
            xc = _power_basis(_bezier_controls(x[:-1], right[:-1, 0], left[1:, 0], x[1:],
                                               fac_right, fac_left))
            pb = p[bezier]
            s = solve_monotonic_cubic([c[pb] for c in xc], t[bezier])
            self.bezier = (where[bezier], pb, s, fac_right, fac_left)

    def values(self, keys):
        """The curve's values (T,) at the frames (`keys` must fit this map)."""
        y = np.asarray(keys.co)[:, 1].astype(np.float64)  # a copy (keys may be float32, as Blender's)
        if self.take is None:
            return y
        out = np.zeros(self.n)
        taken = self.take >= 0
        out[taken] = y[self.take[taken]]
        for where, dx, end, neighbour, left_handle, run in self.ends:
            if neighbour is not None:
                slope = (y[neighbour] - y[end]) / run
            else:
                handle = keys.handle_left if left_handle else keys.handle_right
                slope = (y[end] - float(handle[end][1])) / run
            out[where] = y[end] - slope * dx
        if self.linear is not None:
            where, p, w = self.linear
            out[where] = y[p] + (y[p + 1] - y[p]) * w
        if self.bezier is not None:
            where, p, s, fac_right, fac_left = self.bezier
            right_y, left_y = np.asarray(keys.handle_right)[:-1, 1], np.asarray(keys.handle_left)[1:, 1]
            flat = ((np.abs(y[:-1] - y[1:]) < FLT_EPSILON) & (np.abs(right_y - left_y) < FLT_EPSILON)
                    & (np.abs(left_y - y[1:]) < FLT_EPSILON))
            c0, c1, c2, c3 = (c[p] for c in _power_basis(_bezier_controls(y[:-1], right_y, left_y, y[1:],
                                                                          fac_right, fac_left)))
            out[where] = np.where(flat[p], y[p], ((c3 * s + c2) * s + c1) * s + c0)
        return out


def _handle_corrections(start, end, right_x, left_x):
    """BKE_fcurve_correct_bezpart's factors for segments start..end: a handle reaching past the
    segment is shortened to it (the same factor scales its value offset)."""
    span = end - start
    factors = []
    for reach in (np.abs(start - right_x), np.abs(end - left_x)):
        too_long = reach > span
        factors.append(np.where(too_long, span / np.where(too_long, reach, 1.0), 1.0))
    return factors


def _bezier_controls(start, right, left, end, fac_right, fac_left):
    """The four control values of corrected segments (x or y alike)."""
    return start, start - fac_right * (start - right), end - fac_left * (end - left), end


def _require(array, what):
    if array is None:
        raise MotionError(f"this F-curve evaluation needs the keys' {what}")
    return np.asarray(array)


def bezier_segment(v1, v2, v3, v4, t):
    """Blender's value at frames t (S,) of Bézier segments from keys v1 (right handles v2) to keys
    v4 (left handles v3), each (S, 2): the handles limited to the segment (as
    BKE_fcurve_correct_bezpart), x(s) = t solved for s (monotonic after that), y(s) returned."""
    v1, v2, v3, v4 = (np.array(v, dtype=np.float64).reshape(-1, 2) for v in (v1, v2, v3, v4))
    factors = _handle_corrections(v1[:, 0], v4[:, 0], v2[:, 0], v3[:, 0])
    x, y = (_power_basis(_bezier_controls(v1[:, i], v2[:, i], v3[:, i], v4[:, i], *factors)) for i in (0, 1))
    s = solve_monotonic_cubic(x, np.asarray(t, dtype=np.float64))
    return ((y[3] * s + y[2]) * s + y[1]) * s + y[0]


def _power_basis(p):
    """Coefficients c0..c3 of the Bézier with control values p0..p3 (as Blender's berekeny)."""
    return p[0], 3 * (p[1] - p[0]), 3 * (p[0] - 2 * p[1] + p[2]), p[3] - p[0] + 3 * (p[1] - p[2])


def solve_monotonic_cubic(c, t, iterations=60):
    """s in [0, 1] with c0 + c1 s + c2 s² + c3 s³ = t, for cubics increasing on [0, 1] with t
    between their ends. A few plain Newton steps from the linear guess settle nearly every s
    (mocap curves are close to linear in x); the rest get Newton kept inside a shrinking bracket
    (bisection where a step would leave it), to float64 resolution."""
    c0, c1, c2, c3 = (np.asarray(v, dtype=np.float64) for v in c)
    t = np.asarray(t, dtype=np.float64)
    total = c1 + c2 + c3  # x(1) - x(0)
    s = np.clip((t - c0) / np.where(total > 0, total, 1.0), 0.0, 1.0)
    for _ in range(4):
        f = ((c3 * s + c2) * s + c1) * s + c0 - t
        slope = (3 * c3 * s + 2 * c2) * s + c1
        s = np.clip(s - f / np.where(slope > 0, slope, np.inf), 0.0, 1.0)
    f = ((c3 * s + c2) * s + c1) * s + c0 - t
    unsettled = np.flatnonzero(np.abs(f) > 1e-12 * np.maximum(np.abs(t), 1.0))
    if unsettled.size:
        s[unsettled] = _bracketed_newton([np.broadcast_to(v, t.shape)[unsettled] for v in (c0, c1, c2, c3)],
                                         t[unsettled], iterations)
    return s


def _bracketed_newton(c, t, iterations):
    c0, c1, c2, c3 = c
    lo, hi = np.zeros(t.shape), np.ones(t.shape)
    s = 0.5 * (lo + hi)
    for _ in range(iterations):
        f = ((c3 * s + c2) * s + c1) * s + c0 - t
        lo, hi = np.where(f < 0, s, lo), np.where(f > 0, s, hi)
        slope = (3 * c3 * s + 2 * c2) * s + c1
        newton = s - f / np.where(slope > 0, slope, np.inf)
        step = np.where((slope > 0) & (newton > lo) & (newton < hi), newton, 0.5 * (lo + hi))
        s = np.where(f == 0, s, step)
        if np.all(hi - lo <= 1e-15):
            break
    return s


# ---------------------------------------------------------------------------------------------
# Rotations, vectorised over leading axes, exactly as Blender converts them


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


def euler_matrix_blender(angles, order="XYZ", dtype=np.float64):
    """(..., 3, 3) of Blender Euler angles (..., 3) indexed X, Y, Z; `order` is the order the axes
    apply in, so 'XYZ' is Rz @ Ry @ Rx. Blender's eulO_to_mat3, with sine and cosine in float32
    (numpy's are vectorised there; Blender keeps the matrix in float32 anyway)."""
    (i, j, k), parity = EULER_AXES[order]
    a = np.moveaxis(np.asarray(angles, dtype=np.float32), -1, 0)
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
        return euler_matrix_blender(values, mode, dtype)
    raise MotionError(f"unknown rotation mode {mode!r}")


def rotation_prop(mode):
    """The pose bone / object property that holds a rotation mode's values."""
    named = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}
    return named.get(mode, "rotation_euler")


# ---------------------------------------------------------------------------------------------
# Blender's matrix helpers (BLI_math_matrix), on the axis columns of (..., 4, 4) matrices


def _axis_lengths(m):
    return np.linalg.norm(m[..., :3, :3], axis=-2)


def _normalized(v):
    """Unit vectors (..., 3) and lengths; zero where shorter than Blender's 1e-35 squared."""
    length = np.linalg.norm(v, axis=-1)
    ok = length * length > 1e-35
    return np.where(ok[..., None], v / np.where(ok, length, 1.0)[..., None], 0.0), np.where(ok, length, 0.0)


def _rescale_axes(m, scale):
    out = m.copy()
    out[..., :3, :3] *= scale[..., None, :]
    return out


def _normalize_axes(m):
    """normalize_m4_ex: unit axis columns, and the lengths they had."""
    out, lengths = m.copy(), np.empty(m.shape[:-2] + (3,))
    for i in range(3):
        out[..., :3, i], lengths[..., i] = _normalized(m[..., :3, i])
    return out, lengths


def _volume_scale(m):
    return np.linalg.det(m[..., :3, :3])


def _size_fix_shear(m):
    """mat4_to_size_fix_shear: axis lengths scaled so their product is the volume scale."""
    size = _axis_lengths(m)
    volume = np.prod(size, axis=-1)
    safe = np.where(volume != 0, volume, 1.0)
    factor = np.where(volume != 0, np.cbrt(np.abs(_volume_scale(m) / safe)), 1.0)
    return size * factor[..., None]


def _orthogonalize_stable(m, normalize):
    """orthogonalize_m4_stable(m, 1, normalize): Y kept, X and Z made orthogonal to it by plane
    projection and to each other symmetrically; without `normalize` the volume is kept."""
    m = m.copy()
    v1, v2, v3 = m[..., :3, 1].copy(), m[..., :3, 0].copy(), m[..., :3, 2].copy()
    len_sq = np.sum(v1 * v1, axis=-1)
    ok = len_sq > 0
    safe = np.where(ok, len_sq, 1.0)[..., None]
    v2 = np.where(ok[..., None], v2 - v1 * (np.sum(v2 * v1, axis=-1)[..., None] / safe), v2)
    v3 = np.where(ok[..., None], v3 - v1 * (np.sum(v3 * v1, axis=-1)[..., None] / safe), v3)
    if normalize:
        v1 = np.where(ok[..., None], v1 / np.sqrt(safe), v1)
    n2, length2 = _normalized(v2)
    n3, length3 = _normalized(v3)
    cos_angle = np.sum(n2 * n3, axis=-1)
    sheared = (np.abs(cos_angle) > 1e-4) & (np.abs(cos_angle) < 1.0 - FLT_EPSILON)
    if np.any(sheared):
        angle = np.arccos(np.clip(cos_angle, -1, 1))
        target = angle + (np.pi / 2 - angle) / 2
        fixed2 = n2 - n3 * cos_angle[..., None]
        fixed2 = fixed2 * (np.sin(target) / np.maximum(np.linalg.norm(fixed2, axis=-1), 1e-300))[..., None]
        fixed2 = fixed2 + n3 * np.cos(target)[..., None]
        fixed3, _ = _normalized(np.cross(np.cross(fixed2, n3), fixed2))
        n2 = np.where(sheared[..., None], fixed2, n2)
        n3 = np.where(sheared[..., None], fixed3, n3)
        if not normalize:
            keep = np.sqrt(np.sin(angle))
            v2 = np.where(sheared[..., None], n2 * (length2 * keep)[..., None], v2)
            v3 = np.where(sheared[..., None], n3 * (length3 * keep)[..., None], v3)
    if normalize:
        v2, v3 = n2, n3
    m[..., :3, 1], m[..., :3, 0], m[..., :3, 2] = v1, v2, v3
    return m


# ---------------------------------------------------------------------------------------------
# The armature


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
        object.__setattr__(self, "_solver", _Solver(self))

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
        return _affine(rot[place], loc[place]).transpose(1, 0, 2, 3)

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
        return np.broadcast_to(parent, (n, 4, 4)) @ _affine(rot * scale[:, None, :], location)


def _transform(matrices, vectors):
    """matrices (..., 3, 3) @ vectors (..., 3), broadcast: numpy's matmul takes a slow, unblocked
    path for stacks of matrix-vector products, ten to fifty times slower than this."""
    return (matrices[..., 0] * vectors[..., None, 0] + matrices[..., 1] * vectors[..., None, 1]
            + matrices[..., 2] * vectors[..., None, 2])


def _affine(rot, loc):
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3], out[..., :3, 3], out[..., 3, 3] = rot, loc, 1.0
    return out


class _Solver:
    """Blender's pose solver for an ArmatureModel, with what does not change between calls
    precomputed: offset matrices, static values, and the bones in levels of the hierarchy, where
    the usual bones (inheriting rotation and full scale, local location) are solved together.
    Arrays are bone-major, (J, n, ...), in an order of its own (`order`: the model's bone at each
    place): by depth, and in a level the usual bones with children, the usual leaves, the others,
    so that a level's usual bones are one contiguous block."""

    def __init__(self, model):
        given = np.array(model.parents, dtype=np.int64)
        depth = np.zeros(len(given), dtype=np.int64)
        for j, p in enumerate(given):
            depth[j] = depth[p] + 1 if p >= 0 else 0
        usual = ((given >= 0) & np.array(model.inherit_rotation, dtype=bool)
                 & (np.array(model.inherit_scale) == "FULL") & np.array(model.use_local_location, dtype=bool))
        has_children = np.zeros(len(given), dtype=bool)
        has_children[given[given >= 0]] = True
        self.order = np.lexsort((~has_children, ~usual, depth))
        self.place = np.argsort(self.order)  # the model's bone -> its place here
        parents = np.where(given[self.order] >= 0, self.place[np.maximum(given[self.order], 0)], -1)
        self.parents, depth = parents, depth[self.order]
        self.usual, self.has_children = usual[self.order], has_children[self.order]
        names = [model.names[j] for j in self.order]
        for flag in ("rotation_modes", "use_connect", "inherit_rotation", "inherit_scale", "use_local_location"):
            setattr(self, flag, [getattr(model, flag)[j] for j in self.order])
        self.rest = rest = model.rest[self.order]
        child = np.flatnonzero(parents >= 0)
        offsets = rest.copy()  # rest matrices are rigid: the inverse is the transpose
        parent_rot = rest[parents[child], :3, :3].transpose(0, 2, 1)
        offsets[child, :3, :3] = parent_rot @ rest[child, :3, :3]
        offset = rest[child, :3, 3] - rest[parents[child], :3, 3]
        offsets[child, :3, 3] = _transform(parent_rot, offset)
        self.offsets, self.offsets32 = offsets, offsets.astype(np.float32)
        self.static = {prop: np.array([[model.static.get((name, prop, i), DEFAULTS[prop][i])
                                        for i in range(PROP_SIZES[prop])] for name in names],
                                      dtype=np.float64).reshape(-1, PROP_SIZES[prop])
                       for prop in BONE_PROPS}
        self.groups = {}  # rotation mode -> its bones
        for j, mode in enumerate(self.rotation_modes):
            self.groups.setdefault(mode, []).append(j)
        self.groups = {mode: np.array(bones) for mode, bones in self.groups.items()}
        self.slot = {}  # bone name -> (rotation mode, position in its group, bone index)
        for mode, bones in self.groups.items():
            for position, j in enumerate(bones):
                self.slot[names[j]] = (mode, position, int(j))
        self.connected = np.array(self.use_connect, dtype=bool)
        self.levels = []  # ((first usual bone, first usual leaf, end of the usual bones), other bones)
        for d in range(int(depth.max(initial=-1)) + 1):
            at = np.flatnonzero(depth == d)
            first = int(at[0])
            end = first + int(np.count_nonzero(self.usual[at]))
            leaves = first + int(np.count_nonzero(self.usual[at] & self.has_children[at]))
            self.levels.append(((first, leaves, end), at[~self.usual[at]]))

    def local(self, channels, n):
        """The pose bones' own matrices, bone-major: rotation @ scale (J, n, 3, 3), and
        (bones, their locations (len(bones), n, 3)) for the bones with a location (connected
        bones have none: Blender ignores it). float32, as Blender keeps them."""
        by_prop = {}  # prop -> [(bone index or group position, component, values)]
        for (bone, prop, i), values in channels.items():
            slot = self.slot.get(bone)
            if slot is not None and prop in BONE_PROPS:
                by_prop.setdefault(prop, []).append((slot, i, values))
        n_bones = len(self.parents)
        rot = np.empty((n_bones, n, 3, 3), np.float32)
        for mode, bones in self.groups.items():
            prop = rotation_prop(mode)
            values = self._filled(prop, bones, n, [(pos, i, v) for (m, pos, _), i, v in by_prop.get(prop, ())
                                                   if m == mode])
            rot[bones if len(bones) < n_bones else slice(None)] = rotation_matrix(mode, values, np.float32)
        everyone = np.arange(n_bones)
        if "scale" in by_prop or np.any(self.static["scale"] != 1.0):
            scale = self._filled("scale", everyone, n,
                                 [(j, i, v) for (_, _, j), i, v in by_prop.get("scale", ())])
            rot *= scale[:, :, None, :]
        moved = {j for (_, _, j), _, _ in by_prop.get("location", ())}
        moved |= set(np.flatnonzero(np.any(self.static["location"] != 0.0, axis=1)).tolist())
        loc_bones = np.array(sorted(j for j in moved if not self.connected[j]), dtype=np.int64)
        position = {j: k for k, j in enumerate(loc_bones)}
        loc = self._filled("location", loc_bones, n, [(position[j], i, v) for (_, _, j), i, v in
                                                      by_prop.get("location", ()) if j in position])
        return rot, (loc_bones, loc)

    def _filled(self, prop, bones, n, animated):
        """(len(bones), n, size) float32 of a property: the static values, then the animated
        channels. Laid out components first, so that each component is one contiguous row."""
        values = np.empty((PROP_SIZES[prop], len(bones), n), np.float32)
        values[:] = self.static[prop][bones].T[:, :, None]
        for position, i, curve in animated:
            values[i, position] = curve
        return np.moveaxis(values, 0, -1)

    def pose(self, channels, n, heads_only=False):
        """(pose rotation-scale (J, n, 3, 3), heads (J, n, 3)) in armature space, bone-major,
        float32 (as Blender poses). With `heads_only` the rotation of bones without children is
        left uncomputed.

        A usual bone's pose is its parent's pose @ offset @ its own matrix, solved one level of
        the hierarchy at a time, the level's usual bones in one product."""
        chan_rot, (loc_bones, chan_loc) = self.local(channels, n)
        offsets, parents = self.offsets32, self.parents
        own_loc = dict(zip(loc_bones.tolist(), range(len(loc_bones)), strict=True))
        rot, loc = np.empty(chan_rot.shape, np.float32), np.empty((len(parents), n, 3), np.float32)
        for (first, leaves, end), other in self.levels:
            if end > first:
                # parent rotation @ a constant vector: broadcast products; @ a constant matrix: a
                # BLAS product; then @ the bones' own matrices, the level's bones in one product
                parent = parents[first:end]
                loc[first:end] = _transform(rot[parent], offsets[first:end, None, :3, 3]) + loc[parent]
                turned = leaves if heads_only else end  # the bones whose rotation is needed
                moved = [j for j in own_loc if first <= j < end]  # and those with a location of their own
                last = max([turned] + [j + 1 for j in moved])
                if last > first:
                    flat = rot[parent[:last - first]].reshape(last - first, 3 * n, 3)
                    rotscale = (flat @ offsets[first:last, :3, :3]).reshape(-1, n, 3, 3)
                    np.matmul(rotscale[:turned - first], chan_rot[first:turned], out=rot[first:turned])
                    for j in moved:
                        loc[j] += _transform(rotscale[j - first], chan_loc[own_loc[j]])
            for j in other:
                own = chan_loc[own_loc[j]] if j in own_loc else np.zeros((n, 3))
                parent = None if parents[j] < 0 else _affine(rot[parents[j]], loc[parents[j]])
                out = self.bone_to_pose(j, _affine(chan_rot[j], own), parent)
                rot[j], loc[j] = out[:, :3, :3], out[:, :3, 3]
        return rot, loc

    def bone_to_pose(self, j, chan, parent_pose):
        """BKE_armature_mat_bone_to_pose of one bone (n, 4, 4), with every inherit option."""
        rotscale, loc_mat, post_scale = self.parent_transform(j, parent_pose)
        out = rotscale @ chan
        out[:, :3, 3] = _transform(loc_mat[..., :3, :3], chan[:, :3, 3]) + loc_mat[..., :3, 3]
        return out if post_scale is None else _rescale_axes(out, post_scale)

    def parent_transform(self, j, parent_pose):
        """BKE_bone_parent_transform_calc_from_matrices: (rotscale, loc_mat, post_scale or None)."""
        offs = self.offsets[j]
        local_location = self.use_local_location[j]
        if parent_pose is None:
            if local_location:
                return offs, offs, None
            loc_mat = np.eye(4)
            loc_mat[:3, 3] = offs[:3, 3]
            return offs, loc_mat, None
        mode, use_rotation = self.inherit_scale[j], self.inherit_rotation[j]
        full = use_rotation and mode == "FULL"
        post_scale = None
        if full:
            rotscale = parent_pose @ offs
        else:
            if use_rotation:
                tmat = parent_pose
                if mode in ("NONE", "AVERAGE"):
                    tmat = _orthogonalize_stable(tmat, True)
                elif mode == "ALIGNED":
                    tmat, post_scale = _normalize_axes(_orthogonalize_stable(tmat, False))
                elif mode == "NONE_LEGACY":
                    tmat, _ = _normalize_axes(tmat)
            else:
                tmat = np.broadcast_to(self.rest[self.parents[j]], parent_pose.shape)
                if mode == "FULL":
                    tmat = _rescale_axes(tmat, _axis_lengths(parent_pose))
                elif mode == "FIX_SHEAR":
                    tmat = _rescale_axes(tmat, _size_fix_shear(parent_pose))
                elif mode == "ALIGNED":
                    post_scale = _size_fix_shear(parent_pose)
            if mode == "AVERAGE":
                tmat = tmat.copy()
                tmat[..., :3, :3] *= np.cbrt(np.abs(_volume_scale(parent_pose)))[..., None, None]
            rotscale = tmat @ offs
            if mode == "FIX_SHEAR":
                rotscale = _orthogonalize_stable(rotscale, False)
        if not local_location:
            loc_mat = _affine(parent_pose[..., :3, :3], (parent_pose @ offs[:, 3])[..., :3])
        elif not full:
            loc_mat = parent_pose @ offs
        else:
            loc_mat = rotscale
        return rotscale, loc_mat, post_scale

