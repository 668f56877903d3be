"""keypose.propagate: the active armature's key poses carried to the other selected armatures."""

import os

import numpy as np
import pytest


def _select(bpy, active, *others):
    for obj in (active,) + others:
        obj.select_set(True)
    bpy.context.view_layer.objects.active = active


def test_key_poses_land_on_the_same_phases_of_a_slower_take_and_are_marked(bpy, kp, scene):
    rig_a, truth_a = kp.synth.keypose_rig(n_keyposes=4, seed=1)
    rig_b, truth_b = kp.synth.keypose_rig(n_keyposes=4, seed=1, swing_s=1.2, rest_s=0.6)
    a = kp.importer.build_armature(bpy.context, rig_a, "A")
    b = kp.importer.build_armature(bpy.context, rig_b, "B", frame_start=11)
    reference = kp.api.detect(a)
    assert np.abs(reference.frames - truth_a).max() <= 1  # the detector found the swings' extremes
    _select(bpy, a, b)
    assert bpy.ops.keypose.propagate(target='ACTION') == {'FINISHED'}
    carried = kp.api.stored_keyposes(b)
    expected = truth_b + 11  # B's action starts at scene frame 11
    assert carried.frame_start == 11 and len(carried.frames) == len(reference.frames)
    assert np.abs(np.array(kp.api.scene_frames(carried)) - expected).max() <= 4
    np.testing.assert_allclose(carried.scores, reference.scores)
    marked = sorted(m.frame for m in b.animation_data.action.pose_markers)
    assert marked == kp.api.scene_frames(carried)
    assert kp.api.scene_frames(kp.api.stored_keyposes(a)) == kp.api.scene_frames(reference)  # untouched


def test_scene_markers_show_the_reference_and_the_carried_key_poses(bpy, kp, scene):
    rig, _ = kp.synth.keypose_rig(n_keyposes=3, seed=4)
    a = kp.importer.build_armature(bpy.context, rig, "A")
    b = kp.importer.build_armature(bpy.context, rig, "B", frame_start=101)
    reference = kp.api.detect(a)
    _select(bpy, a, b)
    assert bpy.ops.keypose.propagate() == {'FINISHED'}
    frames = sorted(m.frame for m in scene.timeline_markers)
    own = kp.api.scene_frames(reference)
    assert frames == sorted(set(own) | {f + 100 for f in own})  # the same take, 100 frames later


def test_another_movement_is_carried_with_a_warning(bpy, kp, scene, mocap):
    hdm = os.path.join(mocap, "hdm05")
    squat, _ = kp.importer.import_amc(bpy.context, os.path.join(hdm, "HDM_bd_squat1Reps_001_120.amc"))
    other, _ = kp.importer.import_amc(bpy.context, os.path.join(hdm, "HDM_bk_squat1Reps_013_120.amc"))
    kick, _ = kp.importer.import_amc(bpy.context, os.path.join(hdm, "HDM_bk_kickLFront1Reps_007_120.amc"))
    kp.api.detect(squat)
    same, cost_same = kp.api.propagate(squat, other)
    wrong, cost_wrong = kp.api.propagate(squat, kick)
    assert cost_same < 1.0 < cost_wrong
    assert not any("not the same movement" in w for w in same.warnings)
    assert any("probably not the same movement" in w for w in wrong.warnings)


def test_nothing_changes_without_key_poses_on_the_active_armature(bpy, kp, scene):
    rig, _ = kp.synth.keypose_rig(n_keyposes=2, seed=2)
    a = kp.importer.build_armature(bpy.context, rig, "A")
    assert not bpy.ops.keypose.propagate.poll()  # one armature: nothing to carry to
    b = kp.importer.build_armature(bpy.context, rig, "B")
    _select(bpy, a, b)
    with pytest.raises(RuntimeError, match="A: no key poses found yet"):
        bpy.ops.keypose.propagate()
    assert not b.keypose.method and len(scene.timeline_markers) == 0
