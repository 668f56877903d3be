"""The reduction's policy: choose the frames to a bound, write the keys, measure what was written
and key more where it exceeds the bound, behind a small interface (`Animation`).

The host implements `Animation` (keypose_addon/compression.py for Blender; the tests fake it in
numpy): it reads the channels, writes keys and plays poses, all lengths in metres of the real
world, so that every error here is in true centimetres. The rig model in the channels is what
the reduction refines against; the poses the host plays have the last word, as it may play the
keys otherwise than the model assumed (a rig the model is not exact for, float32 keys).
"""

from dataclasses import dataclass

import numpy as np

from .contacts import CONTACT_ERROR_CM, contact_bound, contact_pins
from .metrics import joint_errors_cm
from .reduce import CHANNEL_SHARE, DEFAULT_TOLERANCE_CM, Reduction
from .threads import background

MODEL_MARGIN = 0.01  # the model aims this much (relative) under a bound, for float32 keys
MAX_MEASURED_ROUNDS = 50  # rounds of write, measure, key more: each only adds keys, so it ends
MEASURE_WINDOW = 65_536  # frames posed and measured at a time (an hour is 432,000)
STORED_POSES = 100_000  # frames up to which the original poses are kept (float32, 37 MB on 31 bones)


@dataclass
class Channels:
    """The animated channels of a frame range and how they move the joints (metres)."""

    values: np.ndarray  # (T, C) on every frame of the range, continuous
    sensitivity: np.ndarray  # (C,) metres a joint moves per unit of the channel at most
    influence: np.ndarray  # (J, C) bool: the channels that move each joint
    positions: object  # positions(values (N, C), rows (N,)) -> (N, J, 3) metres; None without a model
    not_exact: str | None = None  # why the model is not exact for the rig (None if it is)


class Animation:
    """What a reduction needs of the animation it reduces. Frames are indices into the range."""

    def read_channels(self):
        """The `Channels` of the range, as the animation is before anything is written."""
        raise NotImplementedError

    def write_keys(self, reduction):
        """Key every channel c as `reduction.channel_keys(c)` has it (replacing its keys)."""
        raise NotImplementedError

    def measure(self, first, last):
        """(N, J, 3) metres: the joints as the animation plays on frames first..last (the original
        before the first `write_keys`, then what was written)."""
        raise NotImplementedError


@dataclass
class Result:
    frames: list  # the kept frames
    errors_cm: np.ndarray  # (T, J) float32: the measured error of what was written
    contacts: list  # the foot contacts pinned (core.contacts.Contact)


def reduce_animation(animation, frames, max_error_cm=None, n_frames=None, contacts_of=None,
                     play_original=False, warnings=None, frame_start=0, per_frame=1):
    """Reduce `animation` to keys on `frames` (key poses) and the frames a target asks for.

    With `max_error_cm` the frames are refined until the model's error is within the bound, each
    channel keeps only the keys it needs within it, and then what was written is measured and
    keyed more until the measured error is within it too (else a warning names the frame). With
    `n_frames` the frames of largest error are kept until there are that many. The starts and
    ends of the contacts that `contacts_of(original positions (T, J, 3))` finds are pinned;
    without a bound or `n_frames` the contacts are then refined to CONTACT_ERROR_CM on their
    foot. The original is the model's where that is exact, else (or with `play_original`) what
    `animation.measure` plays before writing. Warnings name frames as frame_start + index /
    per_frame (`per_frame` rows a frame: an animation keyed between frames is reduced on them).
    """
    warnings = [] if warnings is None else warnings
    channels = animation.read_channels()
    n = len(channels.values)
    if channels.not_exact:
        warnings.append(f"the error is estimated from the channels while refining ({channels.not_exact}); "
                        "the bound is checked by playing the result")
    # the original's poses: played, or posed by the model, kept unless the take is so long
    # that they had better be posed again where needed
    if channels.not_exact or play_original:
        original = _by_window(n, lambda rows: animation.measure(rows[0], rows[-1]))
    else:
        original = _by_window(n, _model(channels)) if n <= STORED_POSES else None
    contacts = []
    if contacts_of:
        contacts = contacts_of(_by_window(n, _model(channels)) if original is None else original)
    reduction = Reduction(channels.values, channels.positions, frames, channels.sensitivity,
                          channels.influence, pins=contact_pins(contacts),
                          original=None if channels.positions is None else original)

    def original_at(rows):
        return _model(channels)(rows) if original is None else original[rows]

    bound, tolerance = _bound(max_error_cm, n_frames, contacts, reduction.errors_cm.shape)
    if n_frames is not None:
        reduction.grow_to(n_frames)
    if bound is not None:
        reduction.refine(bound * (1.0 - MODEL_MARGIN))
    reduction.thin(tolerance, None if bound is None else bound * (1.0 - MODEL_MARGIN))
    animation.write_keys(reduction)
    kept = reduction.frames
    if bound is None:
        del reduction  # its curves and errors, freed before the take is measured
        return Result(kept, measured_errors(animation, original_at, n), contacts)
    errors = measured_errors(animation, original_at, n)
    errors = _meet_bound(animation, reduction, original_at, bound, errors, warnings, frame_start, per_frame)
    return Result(reduction.frames, errors, contacts)


def _bound(max_error_cm, n_frames, contacts, shape):
    """(the bound in cm, a number or (T, J), or None; each channel's tolerance in cm)."""
    if max_error_cm is not None:
        return np.asarray(float(max_error_cm)), CHANNEL_SHARE * float(max_error_cm)
    if contacts and n_frames is None:
        return contact_bound(contacts, *shape, CONTACT_ERROR_CM), DEFAULT_TOLERANCE_CM
    return None, DEFAULT_TOLERANCE_CM


def _meet_bound(animation, reduction, original_at, bound, errors, warnings, frame_start, per_frame):
    """Key more where the measured `errors` exceed the bound, write, measure, until they do not:
    the errors last measured."""
    for _ in range(MAX_MEASURED_ROUNDS):
        if (errors <= bound).all():
            break
        if not reduction.fix(errors, bound):
            worst = frame_start + int(np.argmax((errors - bound).max(axis=1))) / per_frame
            warnings.append(f"the error bound cannot be met on frame {worst:.10g}, even with every channel "
                            "keyed there")
            break
        animation.write_keys(reduction)
        errors = measured_errors(animation, original_at, len(errors))
    return errors


def measured_errors(animation, original_at, n_frames):
    """(T, J) cm of what `animation` plays against `original_at(rows)` (N, J, 3). The original is
    posed in a thread of its own while the animation is played (the host's data may belong to
    the calling thread)."""
    with background() as submit:
        def window(rows):
            original = submit(original_at, rows)
            return joint_errors_cm(original.result(), animation.measure(rows[0], rows[-1]))
        return _by_window(n_frames, window)


def _model(channels):
    """rows -> (N, J, 3): what the model poses from the channels on those frames."""
    return lambda rows: channels.positions(channels.values[rows], rows)


def _by_window(n_frames, compute):
    """float32 (T, ...) filled from `compute(rows)` a window of MEASURE_WINDOW frames at a time."""
    out = None
    for lo in range(0, n_frames, MEASURE_WINDOW):
        rows = np.arange(lo, min(n_frames, lo + MEASURE_WINDOW))
        part = compute(rows)
        if out is None:
            out = np.empty((n_frames,) + part.shape[1:], dtype=np.float32)
        out[rows] = part
    return out
