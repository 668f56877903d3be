"""The reduction's policy (core/compress.py) on a fake animation in numpy: the synthetic performer
as channels, keys kept as written and played back by a player that may differ from the model."""

import numpy as np

from core.compress import Animation, Channels, reduce_animation
from core.fcurves import BEZIER, LINEAR, FCurveKeys, evaluate_fcurve
from core.metrics import joint_errors_cm
from tests.core.test_reduce import Performer


class FakeAnimation(Animation):
    """The performer's channels; written keys are played as Béziers but those of `linear` (a
    channel) linearly, and `offset_cm` (frame, joint, cm) moves a joint on a frame whatever the
    keys: an error no key can fix."""

    def __init__(self, performer, linear=None, offset_cm=None):
        self.performer, self.linear, self.offset_cm = performer, linear, offset_cm
        self.written, self.writes = None, 0

    def read_channels(self):
        p = self.performer
        return Channels(p.values, p.sensitivity, p.influence, p.positions)

    def write_keys(self, reduction):
        self.writes += 1
        self.written = [reduction.channel_keys(c) for c in range(reduction.values.shape[1])]

    def measure(self, first, last):
        frames = np.arange(first, last + 1)
        if self.written is None:
            return self.performer.positions(self.performer.values[frames])
        values = np.stack([self.play(keys, frames, LINEAR if c == self.linear else BEZIER)
                           for c, keys in enumerate(self.written)], axis=1)
        positions = self.performer.positions(values)
        if self.offset_cm is not None:
            frame, joint, cm = self.offset_cm
            if first <= frame <= last:
                positions[frame - first, joint, 0] += cm / 100.0
        return positions

    @staticmethod
    def play(keys, frames, interpolation):
        key_frames, values, left, right = keys
        co = np.stack([key_frames, values], axis=1)
        return evaluate_fcurve(FCurveKeys(co, "CONSTANT", left, right, np.full(len(co), interpolation)), frames)


def measured(animation):
    """(T, J) cm of what the animation plays now against the performer's original."""
    performer = animation.performer
    return joint_errors_cm(performer.positions(performer.values), animation.measure(0, len(performer.values) - 1))


def most_moving_channel(performer):
    return int(np.argmax(np.ptp(performer.values, axis=0) * performer.sensitivity))


def test_keys_played_otherwise_than_the_model_are_fixed_to_the_bound():
    performer = Performer(n_keyposes=4, seed=2)
    animation = FakeAnimation(performer, linear=most_moving_channel(performer))  # the model fits Béziers
    warnings = []
    result = reduce_animation(animation, performer.truth, max_error_cm=1.0, warnings=warnings)
    assert animation.writes > 1  # measured over the bound, keyed more, written again
    assert result.errors_cm.max() <= 1.0 and warnings == []
    assert np.allclose(result.errors_cm, measured(animation), atol=1e-4)  # what it reports is what plays
    assert set(performer.truth) <= set(result.frames)


def test_keys_played_as_modelled_are_written_once():
    performer = Performer(n_keyposes=4, seed=2)
    animation = FakeAnimation(performer)
    result = reduce_animation(animation, performer.truth, max_error_cm=1.0)
    assert animation.writes == 1 and result.errors_cm.max() <= 1.0


def test_a_bound_that_cannot_be_met_is_named_by_its_frame():
    performer = Performer(n_keyposes=4, seed=2)
    animation = FakeAnimation(performer, offset_cm=(37, 3, 5.0))  # 5 cm on frame 37, whatever is keyed
    warnings = []
    result = reduce_animation(animation, performer.truth, max_error_cm=1.0, warnings=warnings, frame_start=101)
    assert warnings == ["the error bound cannot be met on frame 138, even with every channel keyed there"]
    assert result.errors_cm[37, 3] > 4.0
    others = np.ones(result.errors_cm.shape, dtype=bool)
    others[37] = False
    assert result.errors_cm[others].max() <= 1.0


def test_without_a_bound_the_key_poses_are_written_and_measured():
    performer = Performer(n_keyposes=4, seed=2)
    animation = FakeAnimation(performer, linear=most_moving_channel(performer))
    result = reduce_animation(animation, performer.truth)
    assert animation.writes == 1 and result.frames == sorted({0, len(performer.values) - 1, *performer.truth})
    assert np.allclose(result.errors_cm, measured(animation), atol=1e-4)
