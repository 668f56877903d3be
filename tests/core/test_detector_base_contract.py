"""The interface every method shares: parameter checks and their messages, the body map, the
result's types and order, frames from seconds, and local maxima at their edges."""

import numpy as np
import pytest

from core import synth
from core.detectors import DETECTORS, detect, get_detector
from core.detectors.base import Detector, KeyPoses, Param, local_maxima, register
from core.errors import MotionError, ParameterError
from core.motion import Motion


class Probe(Detector):
    """A method of no body points that reports what the base class handed it."""

    name = "probe"
    params = (Param("level", 1.0, 0.0, 2.0, "", "a number"),)
    min_frames = 1

    def _detect(self, motion, mapping):
        self.seen = mapping
        return self.result(motion, [2, 0], [0.5, 1], np.zeros(motion.n_frames), 0.25, ("a warning",))


class Bare(Detector):
    name = "bare"


def motion(n_keyposes=1, seed=0):
    return synth.keypose_motion(n_keyposes=n_keyposes, seed=seed)[0]


def with_extra_joint(m, values):
    """`m` plus a joint 'Prop' under the hips (no body point) with the given positions."""
    positions = np.concatenate([m.positions, values[:, None, :]], axis=1)
    return Motion(positions, m.names + ("Prop",), m.parents + (0,), m.fps)


def test_unknown_method_names_the_choices():
    with pytest.raises(ParameterError) as caught:
        get_detector("nope")
    assert str(caught.value) == f"unknown method 'nope'; choose one of {', '.join(DETECTORS)}"


def test_unknown_parameters_are_named_sorted_with_the_known_ones():
    with pytest.raises(ParameterError) as caught:
        get_detector("energy", zz=1, bogus=2)
    assert str(caught.value) == "method 'energy' has no parameter bogus, zz; it takes epsilon, tau"
    with pytest.raises(ParameterError, match="; it takes none$"):
        Bare(x=1)


def test_a_parameter_of_none_is_its_default_and_a_word_is_refused_by_name():
    assert get_detector("energy", tau=None).values["tau"] == 0.3
    with pytest.raises(ParameterError, match=r"^energy: tau must be a number, got 'abc'$"):
        get_detector("energy", tau="abc")


def test_a_parameter_at_either_bound_is_accepted_and_past_it_refused_with_its_range():
    assert get_detector("energy", tau=10.0).values["tau"] == 10.0
    assert get_detector("energy", tau=0.0).values["tau"] == 0.0
    with pytest.raises(ParameterError, match=r"^energy: tau = 11 is outside \[0, 10\] body$"):
        get_detector("energy", tau=11)


def test_a_motion_of_exactly_the_minimum_frames_is_enough_and_one_less_is_refused():
    m = motion()
    assert detect(m.frames(0, 3), "energy").n_frames == 3
    with pytest.raises(MotionError, match="energy needs at least 3 frames, the motion has 2$"):
        detect(m.frames(0, 2), "energy")


def test_the_body_map_override_is_used_and_reported():
    kp = detect(motion(), "energy", body_map={"hand_l": "LeftElbow"})
    assert kp.body_points["hand_l"] == "LeftElbow" and kp.body_points["hand_r"] == "RightWrist"
    assert set(kp.body_points) == set(DETECTORS["energy"].body_points)


def test_only_the_body_points_a_method_reads_are_required():
    m = motion()
    keep = [j for j, name in enumerate(m.names) if not name.endswith("Toe")]  # energy reads no toes
    parents = tuple(keep.index(m.parents[j]) if m.parents[j] >= 0 else -1 for j in keep)
    toeless = Motion(m.positions[:, keep], [m.names[j] for j in keep], parents, m.fps)
    assert list(detect(toeless, "energy").frames) == list(detect(m, "energy").frames)


def test_a_joint_no_body_point_uses_may_be_nan():
    m = motion()
    broken = with_extra_joint(m, np.full((m.n_frames, 3), np.nan))
    assert list(detect(broken, "energy").frames) == list(detect(m, "energy").frames)


def test_the_result_carries_what_the_method_gave_sorted_by_frame():
    probe = Probe()
    kp = probe.detect(motion())
    assert probe.seen == {} and kp.body_points == {}
    assert list(kp.frames) == [0, 2] and list(kp.scores) == [1.0, 0.5]
    assert (kp.threshold, kp.fps, kp.warnings, kp.method) == (0.25, 120.0, ["a warning"], "probe")
    assert kp.params == {"level": 1.0}


def test_key_poses_are_int64_frames_and_float_scores_in_stable_frame_order():
    kp = KeyPoses([7.0] * 20 + [3.0] * 20, list(range(40)), None, None, "x", {}, 50, 30.0)
    assert kp.frames.dtype == np.int64 and kp.scores.dtype == np.float64
    assert list(kp.frames) == [3] * 20 + [7] * 20
    assert list(kp.scores) == list(range(20, 40)) + list(range(20))


def test_to_dict_is_plain_json_rounded_to_six_decimals():
    kp = KeyPoses([2, 1], [0.1234567, 0.5], np.array([0.30000049, 1.0, 2.0]), None, "x", {}, 3, 30.0)
    d = kp.to_dict()
    assert d["frames"] == [1, 2] and type(d["frames"][0]) is int
    assert d["scores"] == [0.5, 0.123457] and type(d["scores"][0]) is float
    assert d["curve"] == [0.3, 1.0, 2.0] and type(d["curve"][0]) is float
    assert KeyPoses([1], [1], None, None, "x", {}, 3, 30.0).to_dict()["curve"] is None


def test_frames_of_rounds_seconds_to_frames_and_never_gives_zero():
    assert Probe().frames_of(0.25, 120) == 30 and Probe().frames_of(0.01, 10) == 1
    assert Probe().frames_of(0.26, 10) == 3


def test_local_maxima_at_the_edges_of_size_and_shape():
    assert list(local_maxima([0, 1, 0])) == [1]
    assert list(local_maxima([0, 1, 0, 1, 0])) == [1, 3]
    assert list(local_maxima([0, 2, 2, 0])) == [1]  # an even plateau: its left middle
    assert list(local_maxima([0, 2, 2, 0, 3, 3, 3, 3, 0])) == [1, 5]
    for flat in ([0, 1], [0, 1, 1, 1], [2, 2, 2, 2]):
        found = local_maxima(flat)
        assert found.size == 0 and found.dtype == np.int64


def test_local_maxima_of_an_unsigned_curve_are_its_values_maxima():
    counts = np.array([0, 5, 3, 0, 4, 0], dtype=np.uint8)
    assert list(local_maxima(counts)) == [1, 4]


def test_a_registered_method_is_found_by_name(monkeypatch):
    monkeypatch.setattr("core.detectors.base.DETECTORS", dict(DETECTORS))
    assert register(Probe) is Probe
    assert isinstance(get_detector("probe", level=2), Probe)
