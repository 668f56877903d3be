"""Bézier segments fitted to samples: the curves a reduction keys, as Blender plays them.

Between keys at frames a < b a curve is Blender's cubic Bézier with its inner handles at
a + (b-a)/3 and b - (b-a)/3 in time. Time is then linear in the curve parameter, so the two
handle values that bring the curve closest to the samples between the keys are a linear least-
squares fit (`segment_operators`). Each segment has its own handles (FREE handles): they follow
the original more closely than automatic handles, which set both sides of a key from its
neighbouring keys alone (`auto_clamped_handles`, Blender's rule, is kept as the baseline).
"""

from functools import lru_cache

import numpy as np

from .errors import ParameterError

CACHED_SEGMENT = 2048  # segments up to this many frames keep their operators (at most 1024 of them)
STRAIGHT = np.array([[2 / 3, 1 / 3], [1 / 3, 2 / 3]])  # the inner handles of a straight line, from its keys


def segment_operators(n):
    """(basis (n+1, 4), controls (4, n+1)) of a segment n frames long.

    `controls @ samples` gives the four control values: the two keys, then the inner handle
    values fitted by least squares to the samples between the keys (where fewer than two
    samples cannot decide them, the fit nearest the straight line), and `basis @ controls`
    the curve on the segment's frames. Short segments' operators are cached (long ones are
    rare, and big).
    """
    if n < 1:
        raise ParameterError(f"a segment must span at least one frame, not {n}")
    return _segment_operators(n) if n <= CACHED_SEGMENT else _build_segment_operators(n)


@lru_cache(maxsize=1024)
def _segment_operators(n):
    return _build_segment_operators(n)


def bernstein(n, frames=None):
    """(n+1, 4) the cubic Bernstein basis on the n+1 frames of a segment (or on `frames` of it)."""
    return _bernstein_rows(n, np.arange(n + 1) if frames is None else frames).T


def _bernstein_rows(n, frames):
    """(4, len(frames)) the cubic Bernstein basis on `frames` of a segment n frames long, by rows."""
    s = np.asarray(frames) / n
    u = 1.0 - s
    rows = np.empty((4, len(s)))
    np.multiply(u * u, u, out=rows[0])
    np.multiply(3 * s * u, u, out=rows[1])
    np.multiply(3 * s * s, u, out=rows[2])
    np.multiply(s * s, s, out=rows[3])
    return rows


def _inverse_2x2(m):
    """The inverse of a 2x2 matrix (np.linalg.inv costs more than the rest of a short fit)."""
    (p, q), (r, t) = m
    return np.array([[t, -q], [-r, p]]) / (p * t - q * r)


def _build_segment_operators(n):
    basis = bernstein(n)
    ends = np.zeros((2, n + 1))
    ends[0, 0] = ends[1, n] = 1.0
    straight = STRAIGHT @ ends
    inner = basis[1:n, 1:3]
    # least squares; the least change from the straight line where it is not unique (n <= 2)
    solve = _inverse_2x2(inner.T @ inner) @ inner.T if n > 2 else np.linalg.pinv(inner)
    handles = straight - (solve @ basis[1:n][:, [0, 3]]) @ ends - (solve @ inner) @ straight  # keys' share
    handles[:, 1:n] += solve  # and the samples'
    controls = np.concatenate([ends[:1], handles, ends[1:]])
    basis.flags.writeable = controls.flags.writeable = False
    return basis, controls


def fit_segment(samples):
    """The curve (n+1,) or (n+1, C) fitted to `samples` of that shape between its first and
    last, and its four control values (4,) or (4, C)."""
    n = len(samples) - 1
    ctrl = segment_controls(samples)
    return (segment_operators(n)[0] if n <= CACHED_SEGMENT else bernstein(n)) @ ctrl, ctrl


def segment_controls(samples):
    """The four control values (4,) or (4, C) of the curve `fit_segment` fits to `samples`."""
    n = len(samples) - 1
    if n <= CACHED_SEGMENT:
        return segment_operators(n)[1] @ samples
    # a long segment: the same least squares, the normal equations of the inner handles
    # (what the samples between the keys ask of them, less the keys' share) in one pass
    long_fit = long_segment_fit(n)
    return long_controls(long_fit, long_fit[0] @ samples[1:n], np.asarray(samples[[0, n]], dtype=np.float64))


def long_segment_fit(n):
    """What the fit of a segment n frames long needs, without an (n+1)-wide operator: the inner
    handles' basis on the frames between the keys (2, n-1), the inverse of its Gram matrix and
    its products with the keys' basis (2, 2)."""
    basis = _bernstein_rows(n, np.arange(1, n))
    inner = np.ascontiguousarray(basis[1:3])
    return inner, _inverse_2x2(inner @ inner.T), inner @ basis[[0, 3]].T


def long_controls(long_fit, moments, ends):
    """The control values (4, C) of a long segment from the samples between its keys seen
    through the inner handles' basis, `moments` (2, C), and its keys `ends` (2, C)."""
    _, inverse_gram, keys = long_fit
    return np.concatenate([ends[:1], inverse_gram @ (moments - keys @ ends), ends[1:]])


def fit_all(values, frames):
    """Curves (T, C) with keys on every channel at `frames` (sorted, with both ends)."""
    fitted = np.empty_like(values, dtype=np.float64)
    for a, b in zip(frames[:-1], frames[1:], strict=True):
        fitted[a:b + 1] = fit_segment(values[a:b + 1])[0]
    return fitted


def bezier_handles(frames, values, inner):
    """Handles (left, right), each (K, 2) [frame, value], of keys at `frames` with `values`,
    where `inner` (K-1, 2) holds each segment's two inner handle values. The outer handles of
    the end keys mirror the inner ones, so the curve would go on smoothly past them."""
    frames = np.asarray(frames, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    third = np.diff(frames) / 3
    left, right = np.empty((len(frames), 2)), np.empty((len(frames), 2))
    right[:-1] = np.stack([frames[:-1] + third, inner[:, 0]], axis=1)
    left[1:] = np.stack([frames[1:] - third, inner[:, 1]], axis=1)
    key0, key1 = np.stack([frames[[0, -1]], values[[0, -1]]], axis=1)
    left[0] = 2 * key0 - right[0]
    right[-1] = 2 * key1 - left[-1]
    return left, right


def auto_clamped_handles(frames, values):
    """Blender's AUTO_CLAMPED handles (left, right), each (K, 2), of keys on an F-curve with
    constant extrapolation and auto_smoothing 'NONE' (BKE_nurb_handle_calc for F-curves): the
    baseline fitted handles beat.

    A key's handles lie along the mean of the slopes to its neighbours, 1/2.5614 of the way to
    them in time (neither more than 5 times the other); a key that is a local extreme gets flat
    handles, and no handle passes the value of the neighbouring key. The end keys' handles are
    flat.
    """
    x = np.asarray(frames, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    k = len(x)
    left = np.stack([x, y], axis=1)
    right = left.copy()
    if k < 2:
        return left, right
    for i in range(k):
        prev_x, prev_y = (x[i - 1], y[i - 1]) if i > 0 else (2 * x[i] - x[i + 1], 2 * y[i] - y[i + 1])
        next_x, next_y = (x[i + 1], y[i + 1]) if i < k - 1 else (2 * x[i] - x[i - 1], 2 * y[i] - y[i - 1])
        len_a, len_b = (x[i] - prev_x) or 1.0, (next_x - x[i]) or 1.0
        tangent = np.array([(x[i] - prev_x) / len_a + (next_x - x[i]) / len_b,
                            (y[i] - prev_y) / len_a + (next_y - y[i]) / len_b])
        scale = 2.5614 * tangent[0]
        if scale == 0:
            continue
        len_a = min(len_a, 5 * len_b)  # neither handle more than 5 times the other
        len_b = min(len_b, 5 * len_a)
        left[i] = (x[i], y[i]) - tangent * (len_a / scale)
        right[i] = (x[i], y[i]) + tangent * (len_b / scale)
        if 0 < i < k - 1:
            _clamp(left[i], right[i], x[i], y[i], prev_y, next_y)
    left[[0, -1], 1] = y[[0, -1]]
    right[[0, -1], 1] = y[[0, -1]]
    return left, right


def _clamp(left, right, x, y, prev_y, next_y):
    """AUTO_CLAMPED at a key (x, y): flat at an extreme, else no handle beyond the neighbouring
    key's value, and then the other handle realigned through the key."""
    before, after = prev_y - y, next_y - y
    if (before <= 0 and after <= 0) or (before >= 0 and after >= 0):
        left[1] = right[1] = y
        return
    rising = before <= 0
    left_violates = prev_y > left[1] if rising else prev_y < left[1]
    right_violates = next_y < right[1] if rising else next_y > right[1]
    if left_violates:
        left[1] = prev_y
        right[1] = y + (y - left[1]) / (x - left[0]) * (right[0] - x)
    elif right_violates:
        right[1] = next_y
        left[1] = y - (right[1] - y) / (right[0] - x) * (x - left[0])
