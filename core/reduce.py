"""Compression of a motion to keyframes: which frames to keep, which channels to key on them, and
the Bézier handles between the keys.

A reduction works on channels. `values` (T, C) holds every animated F-curve sampled on every
frame of the range (Euler angles unwrapped and quaternions sign-continuous, so a curve between
two keys can follow them), and `positions(values, rows)` poses the rig: it turns channel values
(N, C) on the frames `rows` into joint positions (N, J, 3) in metres, as Blender does
(`core.posefk.ArmatureModel` for an armature). The error of a reduction is the distance in cm
between the joints posed by the original values and by the reduced curves, on every frame and
joint: its mean and max are what the user is told.

Curves. Between keys at frames a < b a curve is Blender's cubic Bézier with its inner handles at
a + (b-a)/3 and b - (b-a)/3 in time. Time is then linear in the curve parameter, so the two
handle values that bring the curve closest to the samples between the keys are a linear least-
squares fit (`segment_operators`). Each segment has its own handles (FREE handles): they follow
the original more closely than automatic handles, which set both sides of a key from its
neighbouring keys alone (`auto_clamped_handles`, Blender's rule, is kept as the baseline).

Frames, with every channel keyed on them. The kept frames start as the key poses and the
range's ends. `refine` keeps more frames until the error is within a bound, `grow_to` until
there are n: each round keeps, in every stretch between two kept frames where the error
exceeds the bound, the frame of largest error. Greedy insertion keeps frames that later ones
make redundant, and leaves frames where the error was rather than where they serve best, so
`refine` then prunes the frames it added that the bound does not need and slides the others
to better places (`prune`, `slide`); the key poses stay.

Channels. `thin` then gives each channel keys on a subset of the kept frames only: its curve is
built top down, a segment split at the kept frame nearest its largest deviation until it
deviates by less than the channel's tolerance (a share of the bound, in joint motion, divided by
how far a unit of the channel moves a joint, `sensitivity`). Where the joint error then exceeds
the bound, the channels that move that joint most get a key back on the kept frames around it
(`Reduction._force`); no frame is added. So a static or smooth channel keeps few keys, and no
channel has a key off the kept frames.

`OptimalReference` finds the best k frames (keys on every channel, the same curves) by dynamic
programming over frames, as Salient Poses does (Roberts et al., 2018), for benchmarks on short
clips. `find_contacts` finds where a foot rests on the ground, whose start and end a reduction
can pin so that feet do not slide.
"""

import bisect
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import MappingError, ParameterError
from .metrics import joint_errors_cm
from .skeleton import body_size, map_motion

DEFAULT_TOLERANCE_CM = 0.25  # joint motion a channel may skip a kept frame for, without a bound
CHANNEL_SHARE = 0.75  # of an error bound, what one channel may spend by skipping a kept frame
CONTACT_ERROR_CM = 1.0  # how far a planted foot may drift when only key poses are asked for
RELATIVE_TOLERANCE = 1e-3  # channels that move no joint (custom properties): of their range
FORCE_SHARE = 0.5  # forcing keys on a frame stops when the rest could add this much of the bound
ROWS_PER_BATCH = 8192  # frames posed at once (memory stays bounded on an hour of mocap)
FIT_ELEMENTS = 1 << 21  # samples fitted at once (frames x channels), so long takes stay in memory
SLIDE_PASSES = 2  # rounds of moving kept frames to better places, then pruning, after refinement
SLIDE_CANDIDATES = 8  # places tried for a kept frame between its neighbours
BALANCED_SPLIT = 4  # a segment with more kept frames inside is split at the middle one
CACHED_SEGMENT = 2048  # segments up to this many frames keep their operators (at most 1024 of them)
POWER_BLOCK = 1024  # frames a block of the power sums that long segments are fitted from
BINOMIAL = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 2, 1, 0], [1, 3, 3, 1]], dtype=np.float64)  # C(k, m)
POWER_SHIFT = np.maximum(np.arange(4)[:, None] - np.arange(4), 0)  # k - m
STRAIGHT = np.array([[2 / 3, 1 / 3], [1 / 3, 2 / 3]])  # the inner handles of a straight line, from its keys


# ---------------------------------------------------------------------------------------------
# Bézier segments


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


def _bernstein(n, frames=None):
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
    basis = _bernstein(n)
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
    return (segment_operators(n)[0] if n <= CACHED_SEGMENT else _bernstein(n)) @ ctrl, ctrl


def segment_controls(samples):
    """The four control values (4,) or (4, C) of the curve `fit_segment` fits to `samples`."""
    n = len(samples) - 1
    if n <= CACHED_SEGMENT:
        return segment_operators(n)[1] @ samples
    # a long segment: the same least squares, the normal equations of the inner handles
    # (what the samples between the keys ask of them, less the keys' share) in one pass
    long_fit = long_segment_fit(n)
    return _long_controls(long_fit, long_fit[0] @ samples[1:n], np.asarray(samples[[0, n]], dtype=np.float64))


def long_segment_fit(n):
    """What the fit of a segment n frames long needs, without an (n+1)-wide operator: the inner
    handles' basis on the frames between the keys (2, n-1), the inverse of its Gram matrix and
    its products with the keys' basis (2, 2)."""
    basis = _bernstein_rows(n, np.arange(1, n))
    inner = np.ascontiguousarray(basis[1:3])
    return inner, _inverse_2x2(inner @ inner.T), inner @ basis[[0, 3]].T


def _long_controls(long_fit, moments, ends):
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


# ---------------------------------------------------------------------------------------------
# Greedy, error-bounded reduction


def channel_tolerances(values, sensitivity, tolerance_cm):
    """How far (channel units) each channel may deviate: `tolerance_cm` of joint motion through
    its sensitivity (metres per unit), or a small part of its range where it moves no joint."""
    sensitivity = np.asarray(sensitivity, dtype=np.float64)
    spread = np.ptp(values, axis=0) if len(values) else np.zeros(values.shape[1])
    moving = sensitivity > 0
    return np.where(moving, tolerance_cm / 100.0 / np.where(moving, sensitivity, 1.0),
                    RELATIVE_TOLERANCE * spread)


class Reduction:
    """A reduction of channels to keys on kept frames, with its error (see the module docstring).

    values (T, C) and positions(values, rows) -> (N, J, 3) metres: the channels and the rig.
    With `positions=None` (no model of the rig) the error is estimated to first order from the
    channels: the sum of each moving channel's deviation times its sensitivity, which bounds
    the joint's error for small deviations (the caller then measures the real one).
    frames: frames to keep from the start (key poses); the first and last always are.
    sensitivity (C,): metres a joint moves per unit of the channel at most (0: moves none).
    influence (J, C) bool: the channels that move each joint (its own and its ancestors').
    pins: (frame, joint) pairs that get a key on every channel moving the joint (contacts).
    original: the positions that `positions(values)` gives, where the caller has them already
    (without them they are posed again wherever an error is measured).

    `values` laid out channel-major (a transposed (C, T) array, as Blender's channels are read)
    are fitted faster: a segment of a channel is then contiguous. `fitted` takes their layout.

    It starts with every channel keyed on every kept frame (where it deviates at all there):
    `refine` or `grow_to` choose the frames so, then `thin` takes each channel's keys off the
    kept frames where it does not need them, and `fix` answers errors measured after writing.
    """

    def __init__(self, values, positions, frames=(), sensitivity=None, influence=None, pins=(),
                 original=None):
        values = np.asarray(values)
        self.values = values.astype(np.result_type(values.dtype, np.float32), copy=False)  # float32 stays
        if self.values.ndim != 2 or len(self.values) < 2:
            raise ParameterError(f"a reduction needs channels of shape (frames >= 2, channels), got "
                                 f"{self.values.shape}")
        n_frames, n_channels = self.values.shape
        self._positions = positions
        if positions is None:
            if influence is None:
                raise ParameterError("a reduction without a rig model needs the channels' influence")
            self.original = None
            n_joints = len(influence)
        else:
            # without `original` the original poses are posed again where they are needed: an
            # hour's of them would be as big as the channels
            self.original = None if original is None else np.asarray(original, dtype=self.values.dtype)
            n_joints = (self.original if original is not None else positions(self.values[:1], np.arange(1))).shape[1]
        self.sensitivity = (np.ones(n_channels) if sensitivity is None
                            else np.asarray(sensitivity, dtype=np.float64))
        self.influence = (np.ones((n_joints, n_channels), dtype=bool) if influence is None
                          else np.asarray(influence, dtype=bool))
        if self.sensitivity.shape != (n_channels,) or self.influence.shape != (n_joints, n_channels):
            raise ParameterError(f"sensitivity must be ({n_channels},) and influence ({n_joints}, "
                                 f"{n_channels}), got {self.sensitivity.shape} and {self.influence.shape}")
        self._pins = [(self._frame(f), int(j)) for f, j in pins]
        if any(not 0 <= j < n_joints for _, j in self._pins):
            raise ParameterError(f"a pinned joint must be one of the {n_joints} joints")
        self._kept = sorted({0, n_frames - 1, *(self._frame(f) for f in frames), *(f for f, _ in self._pins)})
        self._kept_set = set(self._kept)
        self._protected = set(self._kept)  # the key poses, ends and pins: never pruned
        self.tolerance = np.zeros(n_channels)
        self.fitted = np.empty_like(self.values)
        self.errors_cm = np.empty((n_frames, n_joints), dtype=self.values.dtype)
        self._dirty = np.zeros(n_frames, dtype=bool)
        self._block_powers = None  # see _moments
        self._rebuild(every_frame=True)

    def _frame(self, f):
        f = int(f)
        if not 0 <= f < len(self.values):
            raise ParameterError(f"frame {f} is outside the range 0..{len(self.values) - 1}")
        return f

    def _rebuild(self, every_frame=False):
        """Every channel's curve anew over the kept frames: keyed on all of them (`every_frame`),
        else on its pinned ones and then top down."""
        last = len(self.values) - 1
        self.keys = [list(self._kept) if every_frame else [0, last] for _ in range(self.values.shape[1])]
        for f, j in self._pins:
            for c in np.flatnonzero(self.influence[j]):
                _insort(self.keys[c], f)
        self._segments = [{} for _ in self.keys]  # start -> (end, inner1, inner2, deviation, worst)
        alike = {}  # channels with the same keys are fitted together
        for c, keys in enumerate(self.keys):
            alike.setdefault(tuple(keys), []).append(c)
        self._settle([(a, b, np.array(channels), False) for keys, channels in alike.items()
                      for a, b in zip(keys[:-1], keys[1:], strict=True)])
        self._update_errors()

    # -- results

    @property
    def frames(self):
        """The kept frames (sorted): every key of every channel is on one of them."""
        return list(self._kept)

    @property
    def n_keys(self):
        return sum(len(k) for k in self.keys)

    @property
    def mean_cm(self):
        return float(self.errors_cm.mean())

    @property
    def max_cm(self):
        return float(self.errors_cm.max())

    def channel_keys(self, c):
        """(frames (K,), values (K,), handle_left (K, 2), handle_right (K, 2)) of channel c."""
        frames = np.array(self.keys[c])
        segments = self._segments[c]
        inner = np.array([segments[a][1:3] for a in frames[:-1]]).reshape(-1, 2)
        values = self.values[frames, c]
        return (frames, values, *bezier_handles(frames, values, inner))

    # -- choosing the frames

    def refine(self, max_error_cm):
        """Keep frames until every error is within `max_error_cm` (a number, or an array that
        broadcasts to (T, J), inf where unbounded), then prune. True if the bound holds."""
        bound = self._bound(max_error_cm)
        while (self.errors_cm > bound).any():
            if not self._round(self.errors_cm, bound, add_frames=True):
                return False
        self.prune(bound)
        for _ in range(SLIDE_PASSES):
            self.slide(bound)
            self.prune(bound)
        return True

    def grow_to(self, n_frames):
        """Keep frames of largest error until `n_frames` are kept (or no frame has any error)."""
        n_frames = min(int(n_frames), len(self.values))
        while len(self._kept) < n_frames:
            if not self._round(self.errors_cm, self._bound(0.0), add_frames=True,
                               limit=n_frames - len(self._kept), force=False):
                break

    def prune(self, max_error_cm):
        """Drop kept frames that refinement added but no longer needs: each in turn (those amid
        the smallest errors first) goes if every error stays within `max_error_cm` without it.
        Greedy insertion keeps early frames that later ones made redundant; this takes them out.
        Frames whose curves do not overlap are tried together, in one posing of the rig."""
        bound = self._bound(max_error_cm)
        frame_error = self.errors_cm.max(axis=1)
        pending = [f for f in self._kept if f not in self._protected]
        pending.sort(key=lambda f: frame_error[slice(*self._span(f))].max(initial=0.0))
        while pending:
            batch, spans, later = [], [], []
            for f in pending:
                lo, hi = self._span(f)
                if any(lo < other_hi and other_lo < hi for other_lo, other_hi in spans):
                    later.append(f)
                else:
                    batch.append(f)
                    spans.append((lo, hi))
            self._try_remove(batch, bound)
            pending = later

    def _span(self, f):
        """(first, last + 1) of the frames whose curves change when kept frame f goes."""
        lo = hi = f
        for keys in self.keys:
            i = bisect.bisect_left(keys, f)
            if i < len(keys) and keys[i] == f:
                lo, hi = min(lo, keys[i - 1]), max(hi, keys[i + 1])
        return lo, hi + 1

    def slide(self, max_error_cm):
        """Move each kept frame that refinement added, between its neighbours, to where the two
        stretches around it err least, if every error there stays within `max_error_cm`.

        Greedy insertion leaves a frame where the error was largest, not where it serves best
        (and pruning can then free others). Candidate places are ranked by the first-order
        estimate (deviations times sensitivities); a move stays only if the rig's error over
        its stretches is lower. Every other frame moves at once: their stretches do not overlap.
        """
        bound = self._bound(max_error_cm)
        movable = [f for f in self._kept if f not in self._protected]
        for batch in (movable[0::2], movable[1::2]):
            moves = [self._move(f, g) for f, g in filter(None, (self._best_move(f) for f in batch))]
            rows = np.flatnonzero(self._dirty)
            self._dirty[:] = False
            errors = self.errors_cm.copy()
            errors[rows] = self._errors(rows)
            for move in moves:
                span = slice(move[2], move[3] + 1)
                if errors[span].max() < self.errors_cm[span].max() and (errors[span] <= bound[span]).all():
                    self.errors_cm[span] = errors[span]
                else:
                    self._unmove(move)

    def _best_move(self, f):
        """(f, g): where kept frame f would err least between its neighbours, by the estimate;
        None if it is best where it is, or some channel keyed on f skips a neighbour."""
        i = bisect.bisect_left(self._kept, f)
        a, b = self._kept[i - 1], self._kept[i + 1]
        channels = [c for c, keys in enumerate(self.keys) if _has(keys, f)]
        if b - a < 3 or not channels or any(self._segments[c].get(a, (None,))[0] != f
                                            or self._segments[c][f][0] != b for c in channels):
            return None
        channels = np.array(channels)
        others = np.ones(self.values.shape[1], dtype=bool)
        others[channels] = False
        weight = self.sensitivity[:, None] * self.influence.T  # (C, J): metres per unit
        base = np.abs(self.fitted[a:b + 1, others] - self.values[a:b + 1, others]) @ weight[others]
        samples = self.values[a:b + 1, channels]
        best, where = None, f
        for g in np.unique(np.linspace(a + 1, b - 1, min(SLIDE_CANDIDATES, b - a - 1)).round().astype(int)):
            left, right = fit_segment(samples[:g - a + 1])[0], fit_segment(samples[g - a:])[0]
            deviation = np.abs(np.concatenate([left, right[1:]]) - samples)
            estimate = (base + deviation @ weight[channels]).max()
            if best is None or estimate < best:
                best, where = estimate, int(g)
        return None if where == f else (f, where)

    def _move(self, f, g):
        """Move kept frame f (and every channel's key there) to g; what `_unmove` needs."""
        i = bisect.bisect_left(self._kept, f)
        a, b = self._kept[i - 1], self._kept[i + 1]
        channels = np.array([c for c, keys in enumerate(self.keys) if _has(keys, f)])
        saved = [(self._segments[c][a], self._segments[c].pop(f)) for c in channels]
        move = (f, g, a, b, channels, self.fitted[a:b + 1].copy(), saved)
        for c in channels:
            self.keys[c].remove(f)
            bisect.insort(self.keys[c], g)
        self._replace_kept(f, g)
        self._fit(channels, a, g)
        self._fit(channels, g, b)
        return move

    def _unmove(self, move):
        f, g, a, b, channels, fitted, saved = move
        self.fitted[a:b + 1] = fitted
        for c, (left, right) in zip(channels, saved, strict=True):
            self.keys[c].remove(g)
            bisect.insort(self.keys[c], f)
            del self._segments[c][g]
            self._segments[c][a], self._segments[c][f] = left, right
        self._replace_kept(g, f)

    def _replace_kept(self, old, new):
        self._kept.remove(old)
        bisect.insort(self._kept, new)
        self._kept_set.discard(old)
        self._kept_set.add(new)

    # -- keys per channel

    def thin(self, tolerance_cm, max_error_cm=None):
        """Key each channel only on the kept frames it needs: rebuilt top down with a tolerance of
        `tolerance_cm` of joint motion, then keyed back where the error exceeds `max_error_cm`
        (where that is None or inf: the error before thinning plus `tolerance_cm`), on the
        channels that move the joint most. The kept frames stay. True if the bound holds."""
        if not np.isfinite(tolerance_cm) or tolerance_cm < 0:
            raise ParameterError(f"the channel tolerance must be a length >= 0 cm, not {tolerance_cm}")
        bound = self.errors_cm + tolerance_cm  # unbounded: the error before thinning, and the tolerance
        if max_error_cm is not None:
            bound = np.where(np.isinf(given := self._bound(max_error_cm)), bound, given)
        self.tolerance = channel_tolerances(self.values, self.sensitivity, tolerance_cm)
        self._rebuild()
        while (self.errors_cm > bound).any():
            if not self._round(self.errors_cm, bound, add_frames=False):
                return False
        return True

    def fix(self, errors_cm, max_error_cm):
        """One round against `errors_cm` (T, J) measured after writing: key the channels that
        move the worst joints on the kept frames around each error above `max_error_cm`, or keep
        the frame where none can take a key. False if nothing could change."""
        return self._round(errors_cm, self._bound(max_error_cm), add_frames=False, new_frames=True)

    def _round(self, errors_cm, bound, add_frames, limit=None, force=True, new_frames=False):
        """In each stretch between kept frames, the frame of largest error above the bound is
        kept (`add_frames`, at most `limit`, the worst first) or gets keys on the kept frames
        around it (else: then, with `new_frames`, kept where no channel can take a key); kept
        frames above it get keys (`force`). False if nothing changed."""
        excess = np.asarray(errors_cm, dtype=np.float64) - bound
        worst_joint = excess.argmax(axis=1)
        frame_excess = excess[np.arange(len(excess)), worst_joint]
        kept = np.zeros(len(excess), dtype=bool)
        kept[self._kept] = True
        candidates = np.flatnonzero(~kept & (frame_excess > 0))
        stretch = np.searchsorted(self._kept, candidates)
        order = np.lexsort((-frame_excess[candidates], stretch))
        first = np.ones(len(order), dtype=bool)
        first[1:] = stretch[order][1:] != stretch[order][:-1]
        worst = candidates[order][first]
        worst = worst[np.argsort(-frame_excess[worst], kind="stable")][:limit]
        changed = self._keep(worst) if add_frames else False
        # keys change the curves around them: errors there are stale until the next round
        for t in (() if add_frames else worst):
            if not self._dirty[t]:
                keyed = self._force(t, worst_joint[t], bound[t, worst_joint[t]])
                changed |= keyed or (new_frames and self._keep([t]))
        for f in np.flatnonzero(kept & (frame_excess > 0)) if force else ():
            if not self._dirty[f]:
                changed |= self._force(f, worst_joint[f], bound[f, worst_joint[f]])
        self._update_errors()
        return changed

    def _bound(self, max_error_cm):
        bound = np.asarray(max_error_cm, dtype=np.float64)
        if (bound < 0).any() or np.isnan(bound).any():
            raise ParameterError(f"an error bound must be >= 0 cm, not {max_error_cm}")
        return np.broadcast_to(bound, self.errors_cm.shape)

    def _keep(self, frames):
        """Keep `frames`: each channel splits the segments they fall in where it deviates."""
        frames = [int(f) for f in frames if int(f) not in self._kept_set]
        if not frames:
            return False
        for f in frames:
            bisect.insort(self._kept, f)
            self._kept_set.add(f)
        self._settle(self._segments_at(frames))
        return True

    def _segments_at(self, frames):
        """[(a, b, channels, True)]: the channels' (fitted) segments a..b that hold `frames`
        (strictly inside)."""
        found = {}
        for c, keys in enumerate(self.keys):
            for f in frames:
                k = bisect.bisect_right(keys, f)
                if keys[k - 1] != f:
                    found.setdefault((keys[k - 1], keys[k]), set()).add(c)
        return [(a, b, np.array(sorted(channels)), True) for (a, b), channels in found.items()]

    def _try_remove(self, frames, bound):
        """Remove each kept frame of `frames` (whose curves must not overlap) with every
        channel's key there, unless that takes an error out of `bound`."""
        undo = {}
        for f in frames:
            merged = {}  # (a, b) -> the channels keyed at f between keys a and b
            for c, keys in enumerate(self.keys):
                if _has(keys, f):
                    i = bisect.bisect_left(keys, f)
                    merged.setdefault((keys[i - 1], keys[i + 1]), []).append(c)
            undo[f] = []
            for (a, b), channels in merged.items():
                channels = np.array(channels)
                undo[f].append((a, b, channels, self.fitted[a:b + 1, channels].copy(),
                                [(self._segments[c][a], self._segments[c].pop(f)) for c in channels]))
                for c in channels:
                    self.keys[c].remove(f)
                self._fit(channels, a, b)
        rows = np.flatnonzero(self._dirty)
        self._dirty[:] = False
        errors = self.errors_cm.copy()
        errors[rows] = self._errors(rows)
        for f, merges in undo.items():
            span = np.unique(np.concatenate([np.arange(a, b + 1) for a, b, *_ in merges] + [[f]]))
            if (errors[span] > bound[span]).any():
                for a, b, channels, fitted, segments in merges:
                    self.fitted[a:b + 1, channels] = fitted
                    for c, (left, right) in zip(channels, segments, strict=True):
                        bisect.insort(self.keys[c], f)
                        self._segments[c][a], self._segments[c][f] = left, right
                continue
            self.errors_cm[span] = errors[span]
            self._kept.remove(f)
            self._kept_set.discard(f)

    def _force(self, t, joint, bound):
        """Key the channels that move `joint` most at frame t (a kept frame), or at the kept frame
        nearest t inside their segment, until those left could not add more than FORCE_SHARE of
        the bound (a linear estimate). False if no channel that deviates at t can take a key."""
        i = bisect.bisect_right(self._kept, t)
        ends = [t] if self._kept[i - 1] == t else [self._kept[i - 1], self._kept[i]]
        chosen, weight = [], []
        for c in np.flatnonzero(self.influence[joint]):
            keys = self.keys[c]
            k = bisect.bisect_right(keys, t)
            a, b = keys[k - 1], keys[min(k, len(keys) - 1)]
            inside = [f for f in ends if a < f < b]
            deviation = abs(self.values[t, c] - self.fitted[t, c])
            if inside and deviation > 0:
                chosen.append((c, min(inside, key=lambda f: abs(f - t))))
                weight.append(deviation * self.sensitivity[c] * 100.0)
        if not chosen:
            return False
        order = np.argsort(-np.array(weight), kind="stable")
        rest = np.cumsum(np.array(weight)[order][::-1])[::-1]  # what the channels from each rank on add
        for n in order[:max(1, int(np.count_nonzero(rest > FORCE_SHARE * bound)))]:
            c, f = chosen[n]
            keys = self.keys[c]
            a = keys[bisect.bisect_right(keys, f) - 1]
            b = self._segments[c][a][0]
            channel = np.array([c])
            self._settle(self._halves(channel, a, f, b))
        return True

    # -- channel curves

    def _fit(self, channels, a, b):
        """Fit the segment a..b of `channels` (index array) and remember it for each of them."""
        step = max(1, FIT_ELEMENTS // (b - a + 1))  # long segments a few channels at a time
        for lo in range(0, len(channels), step):
            group = channels[lo:lo + step]
            samples = self.values[a:b + 1, group]
            curve, ctrl = fit_segment(samples)
            self.fitted[a:b + 1, group] = curve
            deviation = np.abs(curve - samples)
            worst = deviation.argmax(axis=0)
            peak = deviation[worst, np.arange(len(group))]
            for c, inner1, inner2, d, w in zip(group.tolist(), ctrl[1].tolist(), ctrl[2].tolist(),
                                               peak.tolist(), (worst + a).tolist(), strict=True):
                self._segments[c][a] = (b, inner1, inner2, d, w)
        self._dirty[a:b + 1] = True

    def _deviates_at(self, channels, a, b, frames):
        """Which of `channels` (bool per channel), fitted on a..b, deviate more than their
        tolerance on `frames`: then they do on the segment, which need not be fitted to know."""
        if b - a <= CACHED_SEGMENT:
            ctrl = segment_controls(self.values[a:b + 1, channels])
        else:  # the normal equations, from the take's power sums: a long segment is not read again
            ctrl = _long_controls(long_segment_fit(b - a), self._moments(channels, a, b),
                                  self.values[[a, b]][:, channels].astype(np.float64))
        curve = _bernstein(b - a, frames - a) @ ctrl
        return (np.abs(curve - self.values[frames][:, channels]) > self.tolerance[channels]).any(axis=0)

    def _moments(self, channels, a, b):
        """The inner handles' basis on the frames between keys a and b, times the channels'
        values there (2, C): from sums of the values times powers of the frame, Σ (t - a)^k v_t,
        over whole blocks of POWER_BLOCK frames (summed once a reduction) and frame by frame at
        either end."""
        n = b - a
        first, last = -(-(a + 1) // POWER_BLOCK), b // POWER_BLOCK  # the blocks between the keys
        ends = [(a + 1, b)]
        power = np.zeros((4, len(channels)))
        if last > first:
            if self._block_powers is None:
                self._block_powers = _block_powers(self.values)
            offset = (np.arange(first, last) * POWER_BLOCK - a).astype(np.float64)
            weights = BINOMIAL * offset[:, None, None] ** POWER_SHIFT  # (t - a)^k = Σ C(k, m) offset^(k-m) τ^m
            power += np.einsum("bkm,bmc->kc", weights, self._block_powers[first:last][:, :, channels])
            ends = [(a + 1, first * POWER_BLOCK), (last * POWER_BLOCK, b)]
        for lo, hi in ends:
            if hi > lo:
                power += _powers(np.arange(lo, hi) - a) @ self.values[lo:hi, channels]
        s1, s2, s3 = power[1] / n, power[2] / n ** 2, power[3] / n ** 3
        return np.stack([3 * s1 - 6 * s2 + 3 * s3, 3 * s2 - 3 * s3])  # 3s(1-s)², 3s²(1-s)

    def _settle(self, stack):
        """Split segments (a, b, channels, fitted) and their halves at the kept frame nearest each
        channel's largest deviation, while it deviates more than the channel's tolerance.

        Among more than BALANCED_SPLIT kept frames every channel splits at the middle one: a
        long take is then split in log levels, with all its channels fitted together, not
        peeled a frame at a time. Segments not yet `fitted` are fitted here; those that
        are to be split at the middle are first tried on their kept frames alone, and the
        channels that deviate too far there are split without a fit of every frame."""
        stack = list(stack)
        while stack:
            a, b, channels, fitted = stack.pop()
            lo, hi = bisect.bisect_right(self._kept, a), bisect.bisect_left(self._kept, b)
            if not fitted:
                inside = np.array(self._kept[lo:hi]) if hi - lo > BALANCED_SPLIT else None
                over = (np.zeros(len(channels), dtype=bool) if inside is None
                        else self._deviates_at(channels, a, b, inside))
                if not over.all():
                    self._fit(channels[~over], a, b)
                    stack.append((a, b, channels[~over], True))
                if over.any():
                    stack += self._halves(channels[over], a, int(inside[len(inside) // 2]), b)
                continue
            deviation = np.array([self._segments[c][a][3] for c in channels])
            channels = channels[deviation > self.tolerance[channels]]
            if not len(channels) or lo == hi:
                continue  # within tolerance, or no kept frame inside
            inside = np.array(self._kept[lo:hi])
            worst = np.array([self._segments[c][a][4] for c in channels])
            k = np.searchsorted(inside, worst)
            before, after = np.maximum(k - 1, 0), np.minimum(k, len(inside) - 1)
            nearest = np.where(np.abs(worst - inside[before]) <= np.abs(inside[after] - worst), before, after)
            if len(inside) > BALANCED_SPLIT:
                nearest[:] = len(inside) // 2
            split = inside[nearest]
            for f in np.unique(split).tolist():
                stack += self._halves(channels[split == f], a, f, b)

    def _halves(self, channels, a, f, b):
        """Key `channels` at f inside their segment a..b: its two halves, still to fit."""
        for c in channels:
            bisect.insort(self.keys[c], f)
        return [(a, f, channels, False), (f, b, channels, False)]

    def _update_errors(self):
        rows = np.flatnonzero(self._dirty)
        for lo in range(0, len(rows), ROWS_PER_BATCH):  # an hour's poses are never all in memory
            part = rows[lo:lo + ROWS_PER_BATCH]
            self.errors_cm[part] = self._errors(part)
        self._dirty[:] = False

    def _errors(self, rows):
        """(N, J) joint errors in cm of the current curves on frames `rows`."""
        if self._positions is None:
            deviation = np.abs(self.fitted[rows] - self.values[rows]) * self.sensitivity
            return deviation @ self.influence.T * 100.0
        original = self._positions(self.values[rows], rows) if self.original is None else self.original[rows]
        return joint_errors_cm(original, self._positions(self.fitted[rows], rows))


def _powers(t):
    """(4, len(t)) t^0 .. t^3."""
    return np.vander(np.asarray(t, dtype=np.float64), 4, increasing=True).T


def _block_powers(values):
    """(blocks, 4, C): Σ τ^m v over each whole block of POWER_BLOCK frames, τ counted from the block's start."""
    n_blocks = len(values) // POWER_BLOCK
    powers = _powers(np.arange(POWER_BLOCK))
    out = np.empty((n_blocks, 4, values.shape[1]))
    for i in range(n_blocks):
        out[i] = powers @ values[i * POWER_BLOCK:(i + 1) * POWER_BLOCK]
    return out


def _has(keys, f):
    i = bisect.bisect_left(keys, f)
    return i < len(keys) and keys[i] == f


def _insort(keys, f):
    if not _has(keys, f):
        bisect.insort(keys, f)


# ---------------------------------------------------------------------------------------------
# The optimal reference


class OptimalReference:
    """The best kept frames for a number of frames, by dynamic programming over frames.

    Keys on every channel at the kept frames and the curves of `fit_all` between them, so the
    error of a set of frames is a sum (for the mean) or a max over its segments, and the DP over
    (number of frames, last frame) is exact (Salient Poses, Roberts et al. 2018, does the same
    with its own interpolation). Segments longer than `max_gap` frames are not considered: the
    cost is O(T · max_gap²) poses, so this is a reference for short clips.
    """

    def __init__(self, values, positions, max_gap=None):
        self.values = np.asarray(values, dtype=np.float64)
        n_frames = len(self.values)
        if n_frames < 2:
            raise ParameterError("the optimal reference needs at least 2 frames")
        self.max_gap = n_frames - 1 if max_gap is None else max(1, min(int(max_gap), n_frames - 1))
        self._positions = positions
        self.original = np.asarray(positions(self.values, np.arange(n_frames)), dtype=np.float64)
        # worst[i, n], total[i, n]: max and sum of the joint errors (cm) between frames i and i+n
        self.worst = np.full((n_frames, self.max_gap + 1), np.inf)
        self.total = np.full((n_frames, self.max_gap + 1), np.inf)
        self.worst[:, 1] = self.total[:, 1] = 0.0
        for n in range(2, self.max_gap + 1):
            self._segment_errors(n)

    def _segment_errors(self, n):
        basis, controls = segment_operators(n)
        smoother = (basis @ controls)[1:n]  # the curve between the keys, from the n+1 samples
        starts = np.arange(len(self.values) - n)
        per_batch = max(1, ROWS_PER_BATCH // (n - 1))
        for lo in range(0, len(starts), per_batch):
            first = starts[lo:lo + per_batch]
            windows = first[:, None] + np.arange(n + 1)
            fitted = np.einsum("ik,skc->sic", smoother, self.values[windows])
            rows = windows[:, 1:n].ravel()
            posed = self._positions(fitted.reshape(len(rows), -1), rows)
            error = joint_errors_cm(self.original[rows], posed).reshape(len(first), -1)
            self.worst[first, n] = error.max(axis=1)
            self.total[first, n] = error.sum(axis=1)

    def frames(self, n_frames, objective="max", required=()):
        """The `n_frames` kept frames (with both ends, and `required`) of least max or mean error."""
        return self._solve(objective, required, n_frames=n_frames)

    def fewest(self, max_error_cm, required=()):
        """The fewest kept frames (with `required`) whose max error is within `max_error_cm`."""
        return self._solve("max", required, bound=max_error_cm)

    def error_cm(self, frames):
        """(mean, max) error of keys on every channel at `frames`."""
        frames = sorted(set(int(f) for f in frames) | {0, len(self.values) - 1})
        posed = self._positions(fit_all(self.values, frames), np.arange(len(self.values)))
        error = joint_errors_cm(self.original, posed)
        return float(error.mean()), float(error.max())

    def _solve(self, objective, required, n_frames=None, bound=None):
        if objective not in ("max", "mean"):
            raise ParameterError(f"objective must be 'max' or 'mean', not {objective!r}")
        count = len(self.values)
        cost = (self.worst if objective == "max" else self.total).copy()
        needed = np.zeros(count, dtype=np.int64)
        needed[np.asarray(required, dtype=np.int64)] = 1
        before = np.cumsum(needed)  # required frames up to each frame
        for n in range(2, self.max_gap + 1):  # no segment may pass over a required frame
            cost[:count - n, n][before[n - 1:count - 1] - before[:count - n] > 0] = np.inf
        combine = np.maximum if objective == "max" else np.add
        best = np.full(count, np.inf)
        best[0] = 0.0
        back = []
        limit = count if n_frames is None else min(int(n_frames), count)
        if limit < 2:
            raise ParameterError(f"a reduction keeps at least the 2 end frames, not {n_frames}")
        for _ in range(limit - 1):
            new, arg = np.full(count, np.inf), np.zeros(count, dtype=np.int64)
            for n in range(1, self.max_gap + 1):
                candidate = combine(best[:count - n], cost[:count - n, n])
                better = candidate < new[n:]
                new[n:][better] = candidate[better]
                arg[n:][better] = np.arange(count - n)[better]
            best = new
            back.append(arg)
            if bound is not None and best[-1] <= bound:
                break
        if np.isinf(best[-1]):
            raise ParameterError(f"no {limit} frames reach the end with gaps of at most {self.max_gap} "
                                 f"frames and the {len(required)} required")
        frames = [count - 1]
        for arg in reversed(back):
            frames.append(int(arg[frames[-1]]))
        return frames[::-1]


# ---------------------------------------------------------------------------------------------
# Foot contacts

CONTACT_POINTS = ("foot_l", "toe_l", "foot_r", "toe_r")


@dataclass(frozen=True)
class Contact:
    point: str  # the body point (foot_l, toe_r ...)
    joint: int  # its joint in the motion
    start: int  # first and last frame of the contact
    end: int


def find_contacts(motion, body_map=None, height=0.03, speed=0.15, min_duration_s=0.1, gap_s=0.05):
    """Where a foot (or toe) rests on the ground: it is low and slow.

    Low: within `height` body sizes of the lowest level the point reaches (its 2nd percentile
    height, so a stray frame does not set the floor; an ankle never goes as low as a toe).
    Slow: it moves less than `speed` body sizes per second (central differences over 1/60 s).
    Runs of contact frames closer than `gap_s` merge, and shorter than `min_duration_s` go.
    """
    mapping = map_motion(motion, body_map, required=()).points
    found = [p for p in CONTACT_POINTS if p in mapping]
    if not any(p.startswith("foot") for p in found):
        raise MappingError(["foot_l", "foot_r"], "contacts need the feet: cannot find foot_l or foot_r "
                           "(set them by hand, body-point override)")
    size = body_size(motion, mapping)
    fps = motion.fps
    reach = max(1, int(round(fps / 120)))
    min_frames = max(1, int(round(min_duration_s * fps)))
    gap_frames = int(round(gap_s * fps))
    contacts = []
    for point in found:
        joint = motion.index(mapping[point])
        path = motion.positions[:, joint]
        low = path[:, 2] <= np.percentile(path[:, 2], 2) + height * size
        padded = np.concatenate([path[:1].repeat(reach, 0), path, path[-1:].repeat(reach, 0)])
        velocity = (padded[2 * reach:] - padded[:-2 * reach]) * fps / (2 * reach)
        slow = np.linalg.norm(velocity, axis=1) <= speed * size
        for start, end in _runs(low & slow, gap_frames, min_frames):
            contacts.append(Contact(point, joint, start, end))
    return sorted(contacts, key=lambda c: (c.start, c.point))


def _runs(mask, gap, min_length):
    """(start, end) of the runs of True, gaps of at most `gap` False frames closed first."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    runs = [[s, e - 1] for s, e in zip(edges[::2], edges[1::2], strict=True)]
    merged = []
    for run in runs:
        if merged and run[0] - merged[-1][1] - 1 <= gap:
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    return [(int(s), int(e)) for s, e in merged if e - s + 1 >= min_length]


def contact_pins(contacts):
    """(frame, joint) pins of the start and end of each contact, for `Reduction(pins=...)`."""
    return sorted({(f, c.joint) for c in contacts for f in (c.start, c.end)})


def contact_bound(contacts, n_frames, n_joints, max_error_cm):
    """(T, J) bound: `max_error_cm` on each contact's joint during the contact, inf elsewhere."""
    bound = np.full((n_frames, n_joints), np.inf)
    for c in contacts:
        bound[c.start:c.end + 1, c.joint] = max_error_cm
    return bound
