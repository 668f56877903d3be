"""Sub-frame keys: the time grid an action's keys lie on, so that a reduction keys and measures
where the action has keys, not only on whole frames (mocap played at half the rate it was
taken has a key every 0.5 frame, and the motion between whole frames is the user's too).

A reduction works on the rows of a `Timeline`: `per_frame` rows a frame, row r at scene time
frame_start + r / per_frame. A whole-frame action has one row a frame, as before.
"""

from dataclasses import dataclass

import numpy as np

from .sampling import read_co

MAX_PER_FRAME = 8  # the finest grid looked for: keys every 1/8 frame
ON_GRID = 1e-3  # frames a key may be off its grid point (key times are float32)


@dataclass(frozen=True)
class Timeline:
    frame_start: int  # the scene frame of row 0
    per_frame: int  # rows a frame
    n_rows: int

    @property
    def times(self):
        """(n_rows,) the scene time of each row."""
        return self.frame_start + np.arange(self.n_rows, dtype=np.float64) / self.per_frame

    def rows(self, frames):
        """Rows of whole frames given as indices into the range."""
        return [int(f) * self.per_frame for f in frames]

    def offsets(self, rows):
        """Frames after frame_start of `rows`: ints on whole frames, else fractions."""
        return [int(r) // self.per_frame if r % self.per_frame == 0 else int(r) / self.per_frame for r in rows]

    def time(self, row):
        """The scene time of a row, as a user reads it (12, 12.5)."""
        return self.frame_start + self.offsets([row])[0]


def grid(frame_start, frame_end, per_frame=1):
    """Scene times frame_start, frame_start + 1/per_frame, ... frame_end."""
    return Timeline(frame_start, per_frame, (frame_end - frame_start) * per_frame + 1).times


def key_subdivision(fcurves, frame_start, frame_end):
    """The fewest rows a frame (1..MAX_PER_FRAME) whose grid holds every key of `fcurves` in
    frame_start..frame_end; None if a key lies off all of them (irregular times)."""
    fractions = []
    for fc in fcurves:
        if len(fc.keyframe_points) == 0:
            continue
        t = read_co(fc)[:, 0].astype(np.float64)
        t = t[(t >= frame_start) & (t <= frame_end)]
        off = t - np.round(t)
        if np.any(np.abs(off) > ON_GRID):
            fractions.append(np.unique(np.round(off, 4)))
    if not fractions:
        return 1
    off = np.unique(np.concatenate(fractions))
    for k in range(2, MAX_PER_FRAME + 1):
        if np.all(np.abs(off * k - np.round(off * k)) <= ON_GRID * k):
            return k
    return None


def timeline(fcurves, frame_start, frame_end, warnings):
    """The Timeline a reduction of frame_start..frame_end works on: the grid of the keys of
    `fcurves`; whole frames, with a warning, where keys lie between frames off any grid."""
    k = key_subdivision(fcurves, frame_start, frame_end)
    if k is None:
        warnings.append(f"keys lie between frames at irregular times (not on a grid of 1/2 .. 1/{MAX_PER_FRAME} "
                        "frame): the reduction keys and measures whole frames only, not the motion between them")
        k = 1
    return Timeline(frame_start, k, (frame_end - frame_start) * k + 1)


def detection_note(fcurves, frame_start, frame_end):
    """What detection on a sub-frame action samples (None for a whole-frame action)."""
    k = key_subdivision(fcurves, frame_start, frame_end)
    if k == 1:
        return None
    grid_text = "at irregular times" if k is None else f"every 1/{k} frame"
    return (f"the action has keys between frames ({grid_text}): key poses are found on whole frames only, "
            "a reduction keeps and measures the keys between them")
