"""Blender's F-curve evaluation in numpy: the values of keyframed curves at any frames.

What Blender's fcurve_eval_keyframes gives: constant, linear and Bézier segments (the handles
limited to the segment as BKE_fcurve_correct_bezpart does), keys taken within KEY_THRESHOLD of
a frame, constant or linear extrapolation. Curves keyed at the same times share the solving of
the Bézier's time (`TimeMaps`), so the channels of a mocap take or of a reduced action cost
little more than one.

    keys = FCurveKeys(co, extrapolation='CONSTANT', handle_left=None, handle_right=None,
                      interpolation=None)
        co, handles (K, 2) [frame, value] sorted by frame; interpolation (K,) Keyframe enum values
        (CONSTANT 0, LINEAR 1, BEZIER 2; the easing modes are `keys.unsupported()`). Handles and
        interpolation are needed only where `keys.needs_details(frames)`.
    evaluate_fcurve(keys, frames) -> (T,)
    evaluate_fcurves([keys, ...], frames) -> [(T,), ...]
    TimeMaps(frames).values(keys) -> (T,)                  # the same, one curve at a time
"""

from dataclasses import dataclass

import numpy as np

from .errors import MotionError

# Keyframe.interpolation enum values (Blender's BEZT_IPO_*); the easing modes fall back
CONSTANT, LINEAR, BEZIER = 0, 1, 2
SUPPORTED_INTERPOLATIONS = {CONSTANT: "CONSTANT", LINEAR: "LINEAR", BEZIER: "BEZIER"}
KEY_THRESHOLD = 1e-4  # BEZT_BINARYSEARCH_THRESH: a frame this near a key takes its value
FLT_EPSILON = float(np.finfo(np.float32).eps)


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
