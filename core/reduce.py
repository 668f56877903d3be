"""Compression of a motion to keyframes: which frames to keep and which channels to key on them,
within a bound on the joint error.

A reduction works on channels. `values` (T, C) holds every animated F-curve sampled on every
frame of the range (Euler angles unwrapped and quaternions sign-continuous, so a curve between
two keys can follow them), and `positions(values, rows)` poses the rig: it turns channel values
(N, C) on the frames `rows` into joint positions (N, J, 3) in metres, as Blender does
(`core.posefk.ArmatureModel` for an armature). The error of a reduction is the distance in cm
between the joints posed by the original values and by the reduced curves, on every frame and
joint: its mean and max are what the user is told. The curves are `bezier`'s, their keys kept
by `channelcurves`.

Frames, with every channel keyed on them. The kept frames start as the key poses and the
range's ends. `refine` keeps more frames until the error is within a bound, `grow_to` until
there are n: each round keeps, in every stretch between two kept frames where the error
exceeds the bound, the frame of largest error. Greedy insertion keeps frames that later ones
make redundant, and leaves frames where the error was rather than where they serve best, so
`refine` then prunes the frames it added that the bound does not need and slides the others
to better places (`prune`, `slide`); the key poses stay.

Channels. `thin` then gives each channel keys on a subset of the kept frames only: its curve is
built top down until it deviates by less than the channel's tolerance (a share of the bound, in
joint motion, divided by how far a unit of the channel moves a joint, `sensitivity`). Where the
joint error then exceeds the bound, the channels that move that joint most get a key back on
the kept frames around it (`Reduction._force`); no frame is added. `fix` does the same against
errors measured after writing (see `compress`).
"""

import bisect

import numpy as np

from .bezier import fit_segment
from .channelcurves import ChannelCurves, has, insort
from .errors import ParameterError
from .metrics import joint_errors_cm

DEFAULT_TOLERANCE_CM = 0.25  # joint motion a channel may skip a kept frame for, without a bound
CHANNEL_SHARE = 0.75  # of an error bound, what one channel may spend by skipping a kept frame
RELATIVE_TOLERANCE = 1e-3  # channels that move no joint (custom properties): of their range
FORCE_SHARE = 0.5  # forcing keys on a frame stops when the rest could add this much of the bound
ROWS_PER_BATCH = 8192  # frames posed at once (memory stays bounded on an hour of mocap)
SLIDE_PASSES = 2  # rounds of moving kept frames to better places, then pruning, after refinement
SLIDE_CANDIDATES = 8  # places tried for a kept frame between its neighbours


def channel_tolerances(values, sensitivity, tolerance_cm):
    """How far (channel units) each channel of `values` (T >= 1, C) may deviate: `tolerance_cm` of
    joint motion through its `sensitivity` ((C,) metres per unit), or a small part of its range
    where it moves no joint."""
    moving = sensitivity > 0
    return np.where(moving, tolerance_cm / 100.0 / np.where(moving, sensitivity, 1.0),
                    RELATIVE_TOLERANCE * np.ptp(values, axis=0))


class Reduction(ChannelCurves):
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
        values = values.astype(np.result_type(values.dtype, np.float32), copy=False)  # float32 stays
        if values.ndim != 2 or len(values) < 2:
            raise ParameterError(f"a reduction needs channels of shape (frames >= 2, channels), got "
                                 f"{values.shape}")
        n_frames, n_channels = values.shape
        self._positions = positions
        if positions is None:
            if influence is None:
                raise ParameterError("a reduction without a rig model needs the channels' influence")
            self.original = None
            n_joints = len(influence)
        else:
            # without `original` the original poses are posed again where they are needed: an
            # hour's of them would be as big as the channels
            self.original = None if original is None else np.asarray(original, dtype=values.dtype)
            n_joints = (self.original if original is not None else positions(values[:1], np.arange(1))).shape[1]
        self.sensitivity = (np.ones(n_channels) if sensitivity is None
                            else np.asarray(sensitivity, dtype=np.float64))
        self.influence = (np.ones((n_joints, n_channels), dtype=bool) if influence is None
                          else np.asarray(influence, dtype=bool))
        if self.sensitivity.shape != (n_channels,) or self.influence.shape != (n_joints, n_channels):
            raise ParameterError(f"sensitivity must be ({n_channels},) and influence ({n_joints}, "
                                 f"{n_channels}), got {self.sensitivity.shape} and {self.influence.shape}")
        self._pins = [(_frame(f, n_frames), int(j)) for f, j in pins]
        if any(not 0 <= j < n_joints for _, j in self._pins):
            raise ParameterError(f"a pinned joint must be one of the {n_joints} joints")
        super().__init__(values, {0, n_frames - 1, *(_frame(f, n_frames) for f in frames),
                                  *(f for f, _ in self._pins)})
        self._protected = set(self._kept)  # the key poses, ends and pins: never pruned
        self.errors_cm = np.empty((n_frames, n_joints), dtype=values.dtype)
        self._rebuild(every_frame=True)

    def _rebuild(self, every_frame=False):
        """Every channel's curve anew over the kept frames: keyed on all of them (`every_frame`),
        else on its pinned ones and then top down."""
        last = len(self.values) - 1
        keys = [list(self._kept) if every_frame else [0, last] for _ in range(self.values.shape[1])]
        for f, j in self._pins:
            for c in np.flatnonzero(self.influence[j]):
                insort(keys[c], f)
        self.key_channels(keys)
        self._update_errors()

    @property
    def mean_cm(self):
        return float(self.errors_cm.mean())

    @property
    def max_cm(self):
        return float(self.errors_cm.max())

    def refine(self, max_error_cm):
        """Keep frames until every error is within `max_error_cm` (a number, or an array that
        broadcasts to (T, J), inf where unbounded), then prune. True if the bound holds."""
        bound = self._bound(max_error_cm)
        while (self.errors_cm > bound).any():
            if not self._add_frames(self.errors_cm, bound):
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
            if not self._add_frames(self.errors_cm, self._bound(0.0), limit=n_frames - len(self._kept),
                                    key_kept=False):
                break

    def prune(self, max_error_cm):
        """Drop kept frames that refinement added but no longer needs: each in turn (those amid
        the smallest errors first) goes if every error stays within `max_error_cm` without it.
        Greedy insertion keeps early frames that later ones made redundant; this takes them out.
        Frames whose curves do not overlap are tried together, in one posing of the rig."""
        bound = self._bound(max_error_cm)
        frame_error = self.errors_cm.max(axis=1)
        pending = [f for f in self._kept if f not in self._protected]
        pending.sort(key=lambda f: frame_error[slice(*self._span(f))].max())  # a span holds f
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
        channels = [c for c, keys in enumerate(self.keys) if has(keys, f)]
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
        channels = np.array([c for c, keys in enumerate(self.keys) if has(keys, f)])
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
            if not self._add_keys(self.errors_cm, bound):
                return False
        return True

    def fix(self, errors_cm, max_error_cm):
        """One round against `errors_cm` (T, J) measured after writing: key every channel that
        moves the worst joint on the kept frames around each error above `max_error_cm` (the
        model's deviations do not tell which channel is played otherwise), or keep the frame
        where none can take a key. False if nothing could change."""
        return self._add_keys(errors_cm, self._bound(max_error_cm), share=0.0, keep_unkeyable=True)

    def _stretch_worst(self, errors_cm, bound):
        """(excess over the bound (T, J), the worst joint of each frame, the kept frames as a mask,
        the frame of largest excess in each stretch between kept frames, worst first)."""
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
        return excess, worst_joint, kept, worst[np.argsort(-frame_excess[worst], kind="stable")]

    def _key_kept_frames(self, excess, worst_joint, kept, bound, share):
        """Keys on the kept frames (`kept`, a mask) whose error exceeds the bound, channels of the
        worst joint until the others could add `share` of the bound. True if any was added."""
        changed = False
        for f in np.flatnonzero(kept & (excess.max(axis=1) > 0)):
            if not self._dirty[f]:
                changed |= self._force(f, worst_joint[f], share * bound[f, worst_joint[f]])
        return changed

    def _add_frames(self, errors_cm, bound, limit=None, key_kept=True):
        """One round: in each stretch between kept frames, keep the frame of largest error above
        the bound (at most `limit`, the worst first); with `key_kept`, key the kept frames above
        it. False if nothing changed."""
        excess, worst_joint, kept, worst = self._stretch_worst(errors_cm, bound)
        changed = self._keep(worst[:limit])
        if key_kept:
            changed |= self._key_kept_frames(excess, worst_joint, kept, bound, FORCE_SHARE)
        self._update_errors()
        return changed

    def _add_keys(self, errors_cm, bound, share=FORCE_SHARE, keep_unkeyable=False):
        """One round: in each stretch between kept frames, key the kept frames around the frame of
        largest error above the bound (with `keep_unkeyable`, keep that frame where no channel can
        take a key), then the kept frames above it; channels of the worst joint until the others
        could add `share` of the bound. False if nothing changed."""
        excess, worst_joint, kept, worst = self._stretch_worst(errors_cm, bound)
        changed = False
        for t in worst:  # keys change the curves around them: errors there are stale until the next round
            if not self._dirty[t]:
                keyed = self._force(t, worst_joint[t], share * bound[t, worst_joint[t]])
                changed |= keyed or (keep_unkeyable and self._keep([t]))
        changed |= self._key_kept_frames(excess, worst_joint, kept, bound, share)
        self._update_errors()
        return changed

    def _bound(self, max_error_cm):
        bound = np.asarray(max_error_cm, dtype=np.float64)
        if (bound < 0).any() or np.isnan(bound).any():
            raise ParameterError(f"an error bound must be >= 0 cm, not {max_error_cm}")
        return np.broadcast_to(bound, self.errors_cm.shape)

    def _try_remove(self, frames, bound):
        """Remove each kept frame of `frames` (whose curves must not overlap) with every
        channel's key there, unless that takes an error out of `bound`."""
        undo = {}
        for f in frames:
            merged = {}  # (a, b) -> the channels keyed at f between keys a and b
            for c, keys in enumerate(self.keys):
                if has(keys, f):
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

    def _force(self, t, joint, allowed_cm):
        """Key the channels that move `joint` most at frame t (a kept frame), or at the kept frame
        nearest t inside their segment, until those left could not add more than `allowed_cm`
        (a linear estimate). False if no channel that deviates at t can take a key."""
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
        for n in order[:max(1, int(np.count_nonzero(rest > allowed_cm)))]:
            c, f = chosen[n]
            keys = self.keys[c]
            a = keys[bisect.bisect_right(keys, f) - 1]
            b = self._segments[c][a][0]
            channel = np.array([c])
            self._settle(self._halves(channel, a, f, b))
        return True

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


def _frame(f, n_frames):
    f = int(f)
    if not 0 <= f < n_frames:
        raise ParameterError(f"frame {f} is outside the range 0..{n_frames - 1}")
    return f
