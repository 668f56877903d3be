"""The optimal reference of a reduction, for benchmarks and tests only (it does not ship in the
extension: bench/ is left out of the zip): the best k kept frames by dynamic programming.

    from bench.optimal_reference import OptimalReference     # with the repository on sys.path
"""

import numpy as np

from core.bezier import fit_all, segment_operators
from core.errors import ParameterError
from core.metrics import joint_errors_cm

ROWS_PER_BATCH = 8192  # frames posed at once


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
