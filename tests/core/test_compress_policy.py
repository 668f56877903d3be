"""The reduction's policy (core/compress.py) on free points: which original it measures against
(posed, played, or posed again on a long take), windows, contacts, a frame count, the margin
and frames named as the user reads them. Each point's x, y, z are channels (one in centimetres)
riding on a drift that is no channel (as a moving parent is), so a few dozen frames reduce in a
blink and the model is exact unless the player is told to differ."""

import numpy as np
import pytest

from core import compress
from core.compress import MODEL_MARGIN, Animation, Channels, reduce_animation
from core.contacts import CONTACT_ERROR_CM, Contact
from core.fcurves import BEZIER
from core.metrics import joint_errors_cm
from core.reduce import CHANNEL_SHARE
from tests.core.test_compress import FakeAnimation

N_FRAMES = 60
UNITS = np.array([1.0, 1.0, 0.01, 1.0, 1.0, 1.0])  # metres per unit: channel 2 is in centimetres


def smooth(n_channels, seed=0):
    """(T, C) smooth curves moving about 10 cm."""
    rng = np.random.default_rng(seed)
    t = np.arange(N_FRAMES)[:, None]
    return 0.1 * np.sin(rng.uniform(0.05, 0.25, n_channels) * t + rng.uniform(0, 6, n_channels))


class Points:
    """Points whose coordinates are sums of channels (`mix` (C, 3J), default: each point's x, y, z
    its own three), in `units` metres per unit, on a drift: values (T, C), the poser on rows."""

    def __init__(self, values=None, units=UNITS, mix=None, still=False):
        values = smooth(6) if values is None else np.asarray(values, dtype=np.float64)
        self.values = (np.full_like(values, 0.05) if still else values) / units
        self.units, self.mix = units, np.eye(len(units)) if mix is None else mix
        n_frames = len(values)
        self.drift = np.stack([0.01 * np.arange(n_frames), np.zeros(n_frames), np.zeros(n_frames)], axis=1)
        self.sensitivity = units
        self.influence = self.mix.reshape(len(units), -1, 3).any(axis=2).T

    def positions(self, values, rows):
        n_points = self.mix.shape[1] // 3
        points = ((np.asarray(values, dtype=np.float64) * self.units) @ self.mix).reshape(len(values), n_points, 3)
        return points + self.drift[rows, None, :]

    def original(self):
        return self.positions(self.values, np.arange(len(self.values)))


class Recorded(Animation):
    """Plays written keys as the model assumes (Béziers), records each `measure` as (first, last,
    writes so far); `offset_cm` (frame, joint, cm) moves a joint on a frame whatever is written
    (a constraint the model does not know), and `not_exact` says so."""

    def __init__(self, points, offset_cm=None, not_exact=None):
        self.points, self.offset_cm, self.not_exact = points, offset_cm, not_exact
        self.written, self.writes, self.measures = None, 0, []

    def read_channels(self):
        p = self.points
        return Channels(p.values, p.sensitivity, p.influence, p.positions, self.not_exact)

    def write_keys(self, reduction):
        self.writes += 1
        self.written = [reduction.channel_keys(c) for c in range(reduction.values.shape[1])]

    def measure(self, first, last):
        self.measures.append((first, last, self.writes))
        rows = np.arange(first, last + 1)
        values = self.points.values[rows] if self.written is None else np.stack(
            [FakeAnimation.play(keys, rows, BEZIER) for keys in self.written], axis=1)
        positions = self.points.positions(values, rows)
        if self.offset_cm is not None and first <= self.offset_cm[0] <= last:
            frame, joint, cm = self.offset_cm
            positions[frame - first, joint, 0] += cm / 100.0
        return positions

    def played_before_writing(self):
        return [(first, last) for first, last, writes in self.measures if writes == 0]

    def errors_now(self):
        return joint_errors_cm(self.points.original(), self.measure(0, N_FRAMES - 1))


def test_what_is_written_is_measured_a_window_at_a_time(monkeypatch):
    whole = reduce_animation(Recorded(Points()), [20, 41], max_error_cm=0.5)
    monkeypatch.setattr(compress, "MEASURE_WINDOW", 16)
    animation = Recorded(Points())
    windowed = reduce_animation(animation, [20, 41], max_error_cm=0.5)
    assert animation.measures == [(0, 15, 1), (16, 31, 1), (32, 47, 1), (48, 59, 1)]
    assert windowed.frames == whole.frames
    assert windowed.errors_cm.dtype == np.float32 and windowed.errors_cm.shape == (N_FRAMES, 2)
    np.testing.assert_array_equal(windowed.errors_cm, whole.errors_cm)
    np.testing.assert_allclose(windowed.errors_cm, animation.errors_now(), atol=1e-4)


@pytest.mark.parametrize("bound", [0.3, 2.0])
def test_played_as_modelled_the_keys_are_written_once_a_margin_under_the_bound(bound):
    animation, warnings = Recorded(Points()), []
    result = reduce_animation(animation, [20, 41], max_error_cm=bound, warnings=warnings)
    assert animation.played_before_writing() == [] and warnings == []  # the model posed the original
    assert animation.writes == 1 and {0, 20, 41, N_FRAMES - 1} <= set(result.frames)
    assert result.errors_cm.max() <= bound * (1 - MODEL_MARGIN) + 1e-5


@pytest.mark.parametrize("not_exact, play_original", [("a constraint on 'hand'", False), (None, True)])
def test_an_inexact_model_or_the_users_choice_measures_against_what_plays(monkeypatch, not_exact, play_original):
    monkeypatch.setattr(compress, "MEASURE_WINDOW", 32)
    animation, warnings, found_on = Recorded(Points(), offset_cm=(37, 0, 3.0), not_exact=not_exact), [], []
    result = reduce_animation(animation, [20, 41], max_error_cm=0.5, warnings=warnings, play_original=play_original,
                              contacts_of=lambda positions: found_on.append(positions) or [])
    assert animation.played_before_writing() == [(0, 31), (32, 59)]
    played = Recorded(Points(), offset_cm=(37, 0, 3.0)).measure(0, N_FRAMES - 1)
    np.testing.assert_allclose(found_on[0], played, atol=1e-7)  # contacts are found on it too
    assert warnings == ([] if not_exact is None else [
        "the error is estimated from the channels while refining (a constraint on 'hand'); "
        "the bound is checked by playing the result"])
    assert result.errors_cm.max() <= 0.5  # the constraint plays in the original as in the result


def test_a_take_too_long_to_keep_is_posed_again_where_needed(monkeypatch):
    kept = reduce_animation(Recorded(Points()), [20, 41], max_error_cm=0.5)
    monkeypatch.setattr(compress, "STORED_POSES", N_FRAMES - 1)
    animation, found_on = Recorded(Points()), []
    again = reduce_animation(animation, [20, 41], max_error_cm=0.5,
                             contacts_of=lambda positions: found_on.append(positions) or [])
    assert animation.played_before_writing() == []
    np.testing.assert_allclose(found_on[0], Points().original(), atol=1e-7)  # the model's poses
    assert again.frames == kept.frames
    np.testing.assert_allclose(again.errors_cm, kept.errors_cm, atol=1e-5)


def walk():
    """Three points: one free (about 10 cm), a foot planted on frames 10..30 and moving around
    them, one that never moves."""
    t = np.arange(N_FRAMES, dtype=np.float64)
    swing = 0.05 * np.sin(0.2 * (t - np.clip(t, 10, 30)))
    values = np.concatenate([smooth(3), np.stack([swing, swing, 0 * t], 1), np.full((N_FRAMES, 3), 0.2)], axis=1)
    return Points(values, np.ones(9))


def planted(found_on=None):
    """A contacts_of that records the poses it is given and finds the foot (point 1) planted."""
    def contacts_of(positions):
        (found_on if found_on is not None else []).append(positions)
        return [Contact("foot_r", 1, 10, 30)]
    return contacts_of


def test_contacts_are_found_on_the_original_and_pinned_to_their_bound():
    animation, found_on = Recorded(walk()), []
    result = reduce_animation(animation, [], contacts_of=planted(found_on))
    np.testing.assert_allclose(found_on[0], walk().original(), atol=1e-7)
    assert result.contacts == [Contact("foot_r", 1, 10, 30)] and {0, 10, 30, N_FRAMES - 1} <= set(result.frames)
    assert result.errors_cm[10:31, 1].max() <= CONTACT_ERROR_CM  # the foot stays planted
    assert result.errors_cm[[10, 30], 1].max() < 1e-3  # and is where it was where it lands and leaves
    assert result.errors_cm[:, 0].max() > 2 * CONTACT_ERROR_CM  # the free point is not bound
    np.testing.assert_allclose(result.errors_cm, animation.errors_now(), atol=1e-4)
    assert all({10, 30} <= set(animation.written[c][0]) for c in (3, 4))  # the foot's moving channels
    assert all(animation.written[c][0].tolist() == [0, N_FRAMES - 1] for c in (6, 7, 8))  # the still point's


def test_contacts_are_pinned_under_a_bound_too():
    result = reduce_animation(Recorded(walk()), [], max_error_cm=4.0, contacts_of=planted())
    assert result.contacts == [Contact("foot_r", 1, 10, 30)] and {10, 30} <= set(result.frames)
    assert result.errors_cm.max() <= 4.0


def test_a_contact_that_cannot_be_held_is_named_by_its_frame():
    warnings = []
    reduce_animation(Recorded(walk(), offset_cm=(25, 1, 3.0)), [], contacts_of=planted(), warnings=warnings)
    assert warnings == ["the error bound cannot be met on frame 25, even with every channel keyed there"]


def test_a_frame_count_keeps_that_many_frames_and_no_contact_bound():
    animation = Recorded(Points())
    result = reduce_animation(animation, [20], n_frames=7, contacts_of=planted())
    assert len(result.frames) == 7 and {0, 10, 20, 30, N_FRAMES - 1} <= set(result.frames)
    assert result.contacts == [Contact("foot_r", 1, 10, 30)]
    assert animation.writes == 1
    np.testing.assert_allclose(result.errors_cm, animation.errors_now(), atol=1e-4)


def test_a_bound_missed_between_frames_is_named_as_the_scene_frame():
    # two rows a frame (an animation keyed between frames): row 37 is frame 101 + 37 / 2
    warnings = []
    reduce_animation(Recorded(Points(), offset_cm=(37, 0, 3.0)), [20, 41], max_error_cm=1.0, warnings=warnings,
                     frame_start=101, per_frame=2)
    assert warnings == ["the error bound cannot be met on frame 119.5, even with every channel keyed there"]


def test_an_error_exactly_at_the_bound_is_within_it():
    # still points reduce exactly: the one error is the player's, measured first, then made the bound
    first = reduce_animation(Recorded(Points(still=True), offset_cm=(37, 0, 2.0)), [], max_error_cm=5.0)
    at = float(first.errors_cm.max())
    assert at > 1.9 and np.sort(first.errors_cm, axis=None)[-2] < 1e-4
    animation, warnings = Recorded(Points(still=True), offset_cm=(37, 0, 2.0)), []
    reduce_animation(animation, [], max_error_cm=at, warnings=warnings)
    assert warnings == [] and animation.writes == 1


def test_warnings_may_go_unheard():
    result = reduce_animation(Recorded(Points(), not_exact="drivers"), [20], max_error_cm=1.0)
    assert result.errors_cm.max() <= 1.0


def test_a_channel_that_stays_within_its_share_of_the_bound_keeps_only_its_ends():
    # point 1 wiggles 1 cm along x, a channel in centimetres: under a 4 cm bound its share (3 cm)
    # covers it, while point 0's 10 cm need keys between
    t = np.arange(N_FRAMES)
    wiggle = np.stack([0.01 * np.sin(0.4 * t), np.zeros(N_FRAMES), np.zeros(N_FRAMES)], axis=1)
    points = Points(np.concatenate([smooth(3), wiggle], axis=1), np.array([1.0, 1.0, 1.0, 0.01, 1.0, 1.0]))
    animation = Recorded(points)
    result = reduce_animation(animation, [], max_error_cm=4.0)
    assert len(result.frames) > 2 and result.errors_cm.max() <= 4.0
    assert animation.written[3][0].tolist() == [0, N_FRAMES - 1]


def test_keys_are_thinned_up_to_the_bound_not_to_one_channels_share():
    # four channels move one point's x alike, keyed on dense key poses: each may drop keys for
    # its share (3/4) of the bound, together they would exceed it; the bound, not the share,
    # decides where keys come back, so the error uses the room up to the model's margin
    curve = 0.05 * np.sin(0.15 * np.arange(N_FRAMES))
    mix = np.zeros((6, 6))
    mix[:4, 0] = 1.0
    mix[4, 1] = mix[5, 2] = 1.0
    animation = Recorded(Points(np.stack([curve] * 4 + [curve, -curve], axis=1), np.ones(6), mix))
    result = reduce_animation(animation, range(0, N_FRAMES, 3), max_error_cm=1.0)
    assert animation.writes == 1
    assert CHANNEL_SHARE < result.errors_cm.max() <= 1 - MODEL_MARGIN + 1e-5
