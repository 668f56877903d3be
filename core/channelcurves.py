"""Channels keyed on kept frames, each with its own keys and the Bézier segments fitted between
them: the bookkeeping under a `Reduction`.

Every key of every channel is on a kept frame; a channel's segment from key a to key b is the
fitted Bézier of `bezier.fit_segment`, remembered with its largest deviation from the samples.
A segment is split top down at the kept frame nearest its largest deviation while it deviates
more than the channel's tolerance (`_settle`). Long segments are fitted from block power sums of
the channels (Σ (t - a)^k v_t over blocks of frames), so they are not read again.
"""

import bisect

import numpy as np

from . import bezier
from .bezier import (
    bernstein,
    bezier_handles,
    fit_segment,
    long_controls,
    long_segment_fit,
    segment_controls,
)

FIT_ELEMENTS = 1 << 21  # samples fitted at once (frames x channels), so long takes stay in memory
BALANCED_SPLIT = 4  # a segment with more kept frames inside is split at the middle one
POWER_BLOCK = 1024  # frames a block of the power sums that long segments are fitted from
BINOMIAL = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 2, 1, 0], [1, 3, 3, 1]], dtype=np.float64)  # C(k, m)
POWER_SHIFT = np.maximum(np.arange(4)[:, None] - np.arange(4), 0)  # k - m


class ChannelCurves:
    """Channels `values` (T, C) keyed on the kept frames `kept` (with both ends); `keys[c]` are
    channel c's key frames, `fitted` (T, C) its curves, `tolerance` (C,) how far each may deviate.

    Frames whose curves changed are marked in `_dirty`, for the caller to measure again.
    """

    def __init__(self, values, kept):
        self.values = values
        n_frames, n_channels = values.shape
        self._kept = sorted(kept)
        self._kept_set = set(self._kept)
        self.tolerance = np.zeros(n_channels)
        self.fitted = np.empty_like(values)
        self._dirty = np.zeros(n_frames, dtype=bool)
        self._block_powers = None  # see _moments
        self.keys, self._segments = [], []

    @property
    def frames(self):
        """The kept frames (sorted): every key of every channel is on one of them."""
        return list(self._kept)

    @property
    def n_keys(self):
        return sum(len(k) for k in self.keys)

    def channel_keys(self, c):
        """(frames (K,), values (K,), handle_left (K, 2), handle_right (K, 2)) of channel c."""
        frames = np.array(self.keys[c])
        segments = self._segments[c]
        inner = np.array([segments[a][1:3] for a in frames[:-1]]).reshape(-1, 2)
        values = self.values[frames, c]
        return (frames, values, *bezier_handles(frames, values, inner))

    def key_channels(self, keys):
        """Key channel c on `keys[c]` (sorted kept frames, with both ends) and fit it, top down
        from there: channels keyed alike are fitted together."""
        self.keys = keys
        self._segments = [{} for _ in keys]  # start -> (end, inner1, inner2, deviation, worst)
        alike = {}
        for c, channel_keys in enumerate(keys):
            alike.setdefault(tuple(channel_keys), []).append(c)
        self._settle([(a, b, np.array(channels), False) for frames, channels in alike.items()
                      for a, b in zip(frames[:-1], frames[1:], strict=True)])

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

    def _span(self, f):
        """(first, last + 1) of the frames whose curves change when kept frame f goes."""
        lo = hi = f
        for keys in self.keys:
            i = bisect.bisect_left(keys, f)
            if i < len(keys) and keys[i] == f:
                lo, hi = min(lo, keys[i - 1]), max(hi, keys[i + 1])
        return lo, hi + 1

    def _replace_kept(self, old, new):
        self._kept.remove(old)
        bisect.insort(self._kept, new)
        self._kept_set.discard(old)
        self._kept_set.add(new)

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
        if b - a <= bezier.CACHED_SEGMENT:
            ctrl = segment_controls(self.values[a:b + 1, channels])
        else:  # the normal equations, from the take's power sums: a long segment is not read again
            ctrl = long_controls(long_segment_fit(b - a), self._moments(channels, a, b),
                                  self.values[[a, b]][:, channels].astype(np.float64))
        curve = bernstein(b - a, frames - a) @ ctrl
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


def has(keys, f):
    i = bisect.bisect_left(keys, f)
    return i < len(keys) and keys[i] == f


def insort(keys, f):
    if not has(keys, f):
        bisect.insort(keys, f)
