"""The operators on a real clip (CMU 131_03 through Blender's BVH importer) and on the synthetic rig."""

import math

import numpy as np
import pytest


def own_markers(markers):
    return sorted(m.frame for m in markers if m.name.startswith("KP "))


def keyframes(kp, obj, action=None):
    """{(data path, index): (co, handles) arrays} of an action's keys, to compare before and after."""
    action = action or obj.animation_data.action
    slot = kp.actions.object_action(obj)[1]
    found = {}
    for fc in kp.actions.action_fcurves(action, slot):
        data = []
        for attribute in ("co", "handle_left", "handle_right"):
            buf = np.empty(2 * len(fc.keyframe_points))
            fc.keyframe_points.foreach_get(attribute, buf)
            data.append(buf)
        found[(fc.data_path, fc.array_index)] = np.concatenate(data)
    return found


def by_channel(fcurves):
    return {(fc.data_path, fc.array_index): fc for fc in fcurves}


def same_keys(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def expected_frames(kp, obj, start=None, end=None, method="energy", **params):
    """Scene frames where the core puts key poses on the motion Blender plays."""
    first, _ = kp.api.frame_range(obj, start, end)
    found = kp.detectors.detect(kp.api.sample(obj, start, end), method, **params)
    return [int(f) + first for f in found.frames]


def test_detect_marks_where_the_core_says_and_a_rerun_replaces_only_its_own(bpy, kp, bvh_armature):
    obj = bvh_armature
    scene = bpy.context.scene
    scene.timeline_markers.new("mine", frame=10)
    obj.animation_data.action.pose_markers.new("pose of mine").frame = 20
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    expected = expected_frames(kp, obj)
    assert expected and own_markers(scene.timeline_markers) == expected
    assert [k.frame for k in obj.keypose.keyposes] == expected
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    assert own_markers(scene.timeline_markers) == expected
    users = [(m.name, m.frame) for m in scene.timeline_markers if not m.name.startswith("KP ")]
    assert users == [("mine", 10)]
    assert [(m.name, m.frame) for m in obj.animation_data.action.pose_markers] == [("pose of mine", 20)]


def test_detect_with_parameters_a_range_and_pose_markers(bpy, kp, bvh_armature):
    obj = bvh_armature
    result = bpy.ops.keypose.detect(method="energy", tau=0.4, use_frame_range=True, frame_start=100,
                                    frame_end=400, target='ACTION')
    assert result == {'FINISHED'}
    expected = expected_frames(kp, obj, 100, 400, tau=0.4)
    assert 0 < len(expected) < len(expected_frames(kp, obj, 100, 400))  # tau was passed on
    assert own_markers(obj.animation_data.action.pose_markers) == expected
    assert own_markers(bpy.context.scene.timeline_markers) == []
    assert kp.api.stored_keyposes(obj).params["tau"] == 0.4


def test_a_failed_run_changes_nothing(bpy, kp, bvh_armature):
    obj = bvh_armature
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    before = (own_markers(bpy.context.scene.timeline_markers), [k.frame for k in obj.keypose.keyposes],
              keyframes(kp, obj), obj.animation_data.action.name, len(bpy.data.actions))
    with pytest.raises(RuntimeError, match="NoSuchBone"):
        bpy.ops.keypose.detect(method="energy", tau=0.01, map_hand_l="NoSuchBone")
    with pytest.raises(RuntimeError, match="empty frame range"):
        bpy.ops.keypose.detect(method="energy", use_frame_range=True, frame_start=500, frame_end=100)
    with pytest.raises(RuntimeError, match="shorter frame range"):
        bpy.ops.keypose.detect(method="energy", use_frame_range=True, frame_start=1, frame_end=10**9)
    after = (own_markers(bpy.context.scene.timeline_markers), [k.frame for k in obj.keypose.keyposes],
             keyframes(kp, obj), obj.animation_data.action.name, len(bpy.data.actions))
    assert before[:2] == after[:2] and same_keys(before[2], after[2]) and before[3:] == after[3:]


def test_reduce_writes_a_copy_keyed_on_the_key_poses(bpy, kp, bvh_armature):
    obj = bvh_armature
    original_action = obj.animation_data.action
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    original_keys = keyframes(kp, obj)
    original_motion = kp.api.sample(obj)
    assert bpy.ops.keypose.reduce() == {'FINISHED'}

    reduced = obj.animation_data.action
    assert reduced.name == original_action.name + ".keyposes"
    assert original_action.use_fake_user and same_keys(keyframes(kp, obj, original_action), original_keys)
    first, last = (int(f) for f in original_action.frame_range)
    kept = sorted({first, last, *(k.frame for k in obj.keypose.keyposes)})
    slot = kp.actions.object_action(obj)[1]
    fcurves = kp.actions.action_fcurves(reduced, slot)
    originals = by_channel(kp.actions.action_fcurves(original_action, slot))
    assert len(fcurves) == len(originals)
    for fc in fcurves:  # keys on the kept frames only, each channel on those it needs
        points = fc.keyframe_points
        frames = [int(p.co[0]) for p in points]
        assert set(frames) <= set(kept) and frames[0] == first and frames[-1] == last
        assert {p.interpolation for p in points} == {'BEZIER'}
        handles = {p.handle_left_type for p in points} | {p.handle_right_type for p in points}
        assert handles == {'FREE'}  # fitted to the original
        source = originals[(fc.data_path, fc.array_index)]
        for f in frames:
            delta = fc.evaluate(f) - source.evaluate(f)
            if fc.data_path.endswith("rotation_euler"):
                delta = math.remainder(delta, 2 * math.pi)
            assert abs(delta) < 1e-5
    found = obj.keypose
    assert found.keys_before == sum(len(fc.keyframe_points) for fc in originals.values())
    assert found.keys_after == sum(len(fc.keyframe_points) for fc in fcurves) < len(fcurves) * len(kept)
    assert found.frames_kept == len(kept)
    result = kp.api.sample(obj)
    mean_cm, max_cm = kp.metrics.reconstruction_error_cm(original_motion, result)
    assert found.mean_error_cm == pytest.approx(mean_cm, rel=1e-5)
    assert found.max_error_cm == pytest.approx(max_cm, rel=1e-5)


def test_reduce_in_place(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    action = obj.animation_data.action
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    assert bpy.ops.keypose.reduce(in_place=True) == {'FINISHED'}
    assert obj.animation_data.action == action and len(bpy.data.actions) == 2
    assert bpy.data.actions[action.name + ".original"].use_fake_user  # the way back
    assert 0 < obj.keypose.keys_after < obj.keypose.keys_before


def test_reduce_of_a_range_keeps_the_keys_outside_it(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    original_action = obj.animation_data.action
    start, end = 200, 500
    assert bpy.ops.keypose.detect(method="energy", use_frame_range=True, frame_start=start,
                                  frame_end=end) == {'FINISHED'}
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    kept = sorted({start, end, *(k.frame for k in obj.keypose.keyposes)})
    slot = kp.actions.object_action(obj)[1]
    originals = by_channel(kp.actions.action_fcurves(original_action, slot))
    outside = [f for f in range(1, rig.n_frames + 1) if f < start or f > end]
    for fc in kp.actions.action_fcurves(obj.animation_data.action, slot):
        source = originals[(fc.data_path, fc.array_index)]
        keys = [(p.co[0], p.co[1], p.interpolation) for p in fc.keyframe_points]
        old = [(p.co[0], p.co[1], p.interpolation) for p in source.keyframe_points]
        inside = [k[0] for k in keys if start <= k[0] <= end]
        assert set(inside) <= set(kept) and (inside[0], inside[-1]) == (start, end)
        assert [k for k in keys if not start <= k[0] <= end] == [k for k in old if not start <= k[0] <= end]
        assert max(abs(fc.evaluate(f) - source.evaluate(f)) for f in outside) < 1e-7


def test_reduce_needs_key_poses_of_the_action_it_plays(bpy, kp, synthetic):
    obj, _, _ = synthetic
    assert not bpy.ops.keypose.reduce.poll()
    assert bpy.ops.keypose.detect(method="uniform") == {'FINISHED'}
    other = kp.actions.new_action(obj, "Other")
    kp.actions.assign_action(obj, other)
    with pytest.raises(RuntimeError, match="detect them again"):
        bpy.ops.keypose.reduce()
    assert obj.animation_data.action == other and len(bpy.data.actions) == 2


def test_continuity_of_quaternions_and_eulers(bpy, kp, synthetic):
    obj, _, _ = synthetic
    bone = obj.pose.bones["Hips"]
    frames = np.arange(1, 11)
    angle = np.linspace(0.0, 1.0, frames.size)
    # a quaternion curve whose keys flip sign every other frame: the same rotations
    q = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * angle, 0 * angle], axis=1)
    q[1::2] *= -1
    # an Euler curve that jumps by 2π half-way: the same rotations again
    euler = angle.copy()
    euler[5:] -= 2 * math.pi
    action = kp.actions.new_action(obj, "Flips")
    curves = []
    for k in range(4):
        fc = kp.actions.new_fcurve(obj, bone.path_from_id("rotation_quaternion"), k, "Hips")
        kp.writing.rekey(fc, frames, q[:, k], interpolation='LINEAR')
        curves.append(fc)
    euler_curve = kp.actions.new_fcurve(obj, bone.path_from_id("rotation_euler"), 0, "Hips")
    kp.writing.rekey(euler_curve, frames, euler, interpolation='LINEAR')
    slot = kp.actions.object_action(obj)[1]
    fcurves = kp.actions.action_fcurves(action, slot)
    kept = np.array([1, 4, 7, 10])
    values = kp.api.sampling.continuous_samples(fcurves, np.arange(1, 11))[kept - 1]
    for fc, column in zip(fcurves, values.T, strict=True):
        kp.writing.rekey(fc, kept, column)
    reduced_q = np.array([[p.co[1] for p in fc.keyframe_points] for fc in curves]).T
    assert (np.einsum("ij,ij->i", reduced_q[1:], reduced_q[:-1]) > 0).all()
    euler_keys = np.array([p.co[1] for p in euler_curve.keyframe_points])
    assert np.abs(np.diff(euler_keys)).max() < math.pi
    assert np.allclose(np.cos(euler_keys), np.cos(angle[[0, 3, 6, 9]]))


def test_clear_removes_only_own_markers(bpy, kp, synthetic):
    obj, _, _ = synthetic
    scene = bpy.context.scene
    scene.timeline_markers.new("mine", frame=3)
    assert bpy.ops.keypose.detect(method="uniform", interval=1.0) == {'FINISHED'}
    assert bpy.ops.keypose.detect(method="uniform", interval=1.0, target='ACTION') == {'FINISHED'}
    assert own_markers(scene.timeline_markers) and own_markers(obj.animation_data.action.pose_markers)
    assert bpy.ops.keypose.clear() == {'FINISHED'}
    assert [m.name for m in scene.timeline_markers] == ["mine"]
    assert own_markers(obj.animation_data.action.pose_markers) == []


def test_poll_needs_an_armature_with_an_action(bpy, kp, scene):
    assert not bpy.ops.keypose.detect.poll()
    arm = bpy.data.objects.new("Bare", bpy.data.armatures.new("Bare"))
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    assert not bpy.ops.keypose.detect.poll()
    assert bpy.ops.keypose.clear.poll()


def test_warnings_become_warning_reports(bpy, synthetic, capfd):
    obj, _, _ = synthetic
    assert bpy.ops.keypose.detect(method="uniform", interval=2.0) == {'FINISHED'}
    obj.pose.bones["LeftElbow"].constraints.new('LIMIT_ROTATION')  # the fast model cannot pose that
    capfd.readouterr()
    assert bpy.ops.keypose.reduce(reduce_mode='ERROR', max_error_cm=2.0) == {'FINISHED'}
    warnings = [line for line in capfd.readouterr().out.splitlines() if line.startswith("Warning:")]
    assert any("frame by frame" in w for w in warnings) and any("estimated" in w for w in warnings)
