"""What a reduction is measured against, in Blender: a sub-frame action (keys every half frame)
holds its bound between whole frames too; reducing an action Keypose already reduced (copy and
in place) is measured against the original mocap, not the reduced keys; an in-place reduction
keeps the original as the way back. Every error is checked against an independent measurement:
the original and the result played frame by frame (and half frame) with api.sample."""

import numpy as np
import pytest


def error_cm(kp, obj, original, first, last, per_frame=1):
    """(T, J) what Blender plays now (frame_set, exact) against `original` (a Motion)."""
    played = kp.api.sample(obj, first, last, exact=True, per_frame=per_frame)
    return np.linalg.norm(played.positions - original.positions, axis=2) * 100.0


def key_times(kp, obj):
    """Every key time of the action the armature plays."""
    action, slot = kp.actions.object_action(obj)
    return np.concatenate([[p.co[0] for p in fc.keyframe_points] for fc in kp.actions.action_fcurves(action, slot)])


def keys_of(kp, action, slot):
    """{(data path, index): (K, 2) keys} of an action, to compare."""
    found = {}
    for fc in kp.actions.action_fcurves(action, slot):
        co = np.empty(2 * len(fc.keyframe_points))
        fc.keyframe_points.foreach_get("co", co)
        found[fc.data_path, fc.array_index] = co.reshape(-1, 2)
    return found


@pytest.fixture
def half_frames(bpy, kp, bvh_armature):
    """The CMU clip played at half its rate: a key every 0.5 frame (frame 1 + (f - 1) / 2)."""
    obj = bvh_armature
    action, slot = kp.actions.object_action(obj)
    for fc in kp.actions.action_fcurves(action, slot):
        for name in ("co", "handle_left", "handle_right"):
            co = np.empty(2 * len(fc.keyframe_points))
            fc.keyframe_points.foreach_get(name, co)
            co[0::2] = 1.0 + (co[0::2] - 1.0) / 2.0
            fc.keyframe_points.foreach_set(name, co)
        fc.update()
    return obj


def test_a_sub_frame_action_holds_its_bound_between_whole_frames(bpy, kp, half_frames):
    obj = half_frames
    first, last = kp.api.frame_range(obj)
    assert np.any(key_times(kp, obj) % 1.0 == 0.5)  # the fixture keys half frames
    original = kp.api.sample(obj, first, last, exact=True, per_frame=2)
    fast = kp.api.sample(obj, first, last, per_frame=2)  # the fast sampler between frames, as Blender plays
    render = bpy.context.scene.render
    assert fast.fps == pytest.approx(2 * render.fps / render.fps_base)
    assert np.abs(fast.positions - original.positions).max() < 1e-4
    keyposes = kp.api.detect(obj, "energy")
    assert any("every 1/2 frame" in w and "whole frames" in w for w in keyposes.warnings)
    report = kp.api.reduce(obj, keyposes, max_error_cm=1.0)
    errors = error_cm(kp, obj, original, first, last, per_frame=2)
    assert errors[1::2].max() <= 1.0 and errors.max() <= 1.0  # between whole frames too
    assert report["max_error_cm"] == pytest.approx(errors.max(), rel=1e-5, abs=1e-4)  # measured where it is
    times = key_times(kp, obj)
    inside = times[(times >= first) & (times <= last)]
    assert np.all(inside * 2 == np.round(inside * 2))  # keys on the action's own grid
    assert any(f % 1 for f in report["frames_kept"]) and set(report["frames_kept"]) >= set(inside.tolist())


def test_detection_on_whole_frames_says_nothing_of_sub_frames(bpy, kp, bvh_armature):
    keyposes = kp.api.detect(bvh_armature, "energy")
    assert not any("between frames" in w for w in keyposes.warnings)


def test_a_second_reduction_is_measured_against_the_mocap(bpy, kp, bvh_armature):
    obj = bvh_armature
    source = obj.animation_data.action
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    keyposes = kp.api.detect(obj, "energy")
    once = kp.api.reduce(obj, keyposes)  # key poses only: far from the mocap
    reduced_once = obj.animation_data.action
    assert error_cm(kp, obj, original, first, last).max() == pytest.approx(once["max_error_cm"], rel=1e-5, abs=1e-4)
    again = kp.api.reduce(obj, keyposes)  # the same key poses: the same distance from the mocap
    errors = error_cm(kp, obj, original, first, last)
    assert again["max_error_cm"] == pytest.approx(errors.max(), rel=1e-5, abs=1e-4)
    assert again["max_error_cm"] == pytest.approx(once["max_error_cm"], rel=0.05) and errors.max() > 2.0
    assert again["reference_action"] == source.name and again["reference_is_reduced"] is False
    assert any(source.name in w and "reduced again" in w for w in again["warnings"])
    assert reduced_once.use_fake_user and reduced_once.name in bpy.data.actions  # the first result stays
    bounded = kp.api.reduce(obj, keyposes, max_error_cm=1.0)  # a bound reached from the mocap's own curves
    assert error_cm(kp, obj, original, first, last).max() <= 1.0
    assert bounded["reference_action"] == source.name


def test_a_second_in_place_reduction_is_measured_against_the_kept_original(bpy, kp, bvh_armature):
    obj = bvh_armature
    action, slot = kp.actions.object_action(obj)
    name, before = action.name, keys_of(kp, action, slot)
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    keyposes = kp.api.detect(obj, "energy")
    once = kp.api.reduce(obj, keyposes, in_place=True)
    backup = bpy.data.actions[name + ".original"]
    assert obj.animation_data.action == action and action.name == name
    assert backup.use_fake_user and once["reference_action"] == backup.name
    again = kp.api.reduce(obj, keyposes, in_place=True, max_error_cm=1.0)
    errors = error_cm(kp, obj, original, first, last)
    assert errors.max() <= 1.0 and again["max_error_cm"] == pytest.approx(errors.max(), rel=1e-5, abs=1e-4)
    assert again["reference_action"] == backup.name and again["reference_is_reduced"] is False
    assert name + ".original.001" not in bpy.data.actions  # one way back, not a copy of a reduction
    # the way back: the backup holds the original's keys, and plays as the original did
    after = keys_of(kp, backup, slot)
    assert after.keys() == before.keys() and all(np.array_equal(after[k], before[k]) for k in before)
    kp.actions.assign_action(obj, backup, slot)
    assert error_cm(kp, obj, original, first, last).max() < 1e-4


def test_a_reduction_whose_original_is_lost_says_so(bpy, kp, bvh_armature):
    obj = bvh_armature
    source = obj.animation_data.action
    keyposes = kp.api.detect(obj, "energy")
    kp.api.reduce(obj, keyposes)
    reduced = obj.animation_data.action
    bpy.data.actions.remove(source)
    again = kp.api.reduce(obj, keyposes)
    assert again["reference_is_reduced"] is True and again["reference_action"] == reduced.name
    assert any("original is lost" in w for w in again["warnings"])
