"""Rig -> armature + action: the posed bone heads are the rig's forward kinematics."""

import importlib
import os

import numpy as np
import pytest


def test_posed_heads_equal_the_rigs_forward_kinematics(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    motion = kp.api.sample(obj)
    expected = rig.motion()
    assert motion.n_frames == rig.n_frames and motion.fps == pytest.approx(rig.fps, rel=1e-6)
    order = [motion.names.index(n) for n in expected.names]
    assert np.abs(motion.positions[:, order] - expected.positions).max() < 1e-5
    def parent_names(m):
        return {name: m.names[p] if p >= 0 else None for name, p in zip(m.names, m.parents, strict=True)}

    assert parent_names(motion) == parent_names(expected)


def test_bones_and_keys_as_the_issue_asks(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    for j, name in enumerate(rig.names):
        bone = obj.data.bones[name]
        assert np.allclose(bone.head_local, rig.rest_heads[j], atol=1e-6)
        assert obj.pose.bones[name].rotation_mode == 'QUATERNION'
    bpy.ops.object.mode_set(mode='EDIT')
    rolls = [eb.roll for eb in obj.data.edit_bones]
    bpy.ops.object.mode_set(mode='OBJECT')
    assert np.allclose(rolls, 0.0, atol=1e-6)
    action, slot = kp.actions.object_action(obj)
    fcurves = kp.actions.action_fcurves(action, slot)
    paths = {(fc.data_path, fc.array_index) for fc in fcurves}
    assert len(fcurves) == 4 * len(rig.names) + 3
    assert ('pose.bones["Hips"].location', 2) in paths
    assert all(len(fc.keyframe_points) == rig.n_frames for fc in fcurves)
    assert tuple(action.frame_range) == (1.0, float(rig.n_frames))
    # the API this Blender has: Action.fcurves up to 4.3, slots from 4.4, only slots from 5.0
    assert hasattr(action, "slots") == (bpy.app.version >= (4, 4, 0))
    if bpy.app.version >= (5, 0, 0):
        assert not hasattr(action, "fcurves")


def test_quaternion_conversion_matches_mathutils(kp):
    from mathutils import Quaternion

    rng = np.random.default_rng(3)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    matrices = np.array([np.array(Quaternion(v).to_matrix()) for v in q])
    back = kp.importer.matrices_to_quaternions(matrices)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", back, q)), 1.0, atol=1e-9)
    assert (back[:, 0] >= 0).all()


def _amc_reader(keypose):
    """The installed package's ASF/AMC reader: an import that fails fails the test."""
    return importlib.import_module(keypose.__name__ + ".core.io.asfamc").read_amc_rig


def test_asf_amc_import_plays_the_readers_motion(bpy, kp, keypose, scene, mocap):
    read_amc_rig = _amc_reader(keypose)
    amc = os.path.join(mocap, "hdm05", "HDM_bd_squat1Reps_001_120.amc")
    obj, _ = kp.importer.import_amc(bpy.context, amc)  # finds HDM_bd.asf beside it
    rig = read_amc_rig(os.path.join(mocap, "hdm05", "HDM_bd.asf"), amc)
    expected = rig.motion()
    motion = kp.api.sample(obj, 1, min(rig.n_frames, 240))
    order = [motion.names.index(n) for n in expected.names]
    assert np.abs(motion.positions[:, order] - expected.positions[:motion.n_frames]).max() < 1e-5
    assert bpy.context.scene.render.fps / bpy.context.scene.render.fps_base == pytest.approx(rig.fps)


def test_import_operator_reports_a_missing_file(bpy, keypose, scene, tmp_path):
    _amc_reader(keypose)
    with pytest.raises(RuntimeError, match="no such file"):
        bpy.ops.keypose.import_amc(filepath=str(tmp_path / "nothing.amc"),
                                   asf_path=str(tmp_path / "nothing.asf"))
    assert not bpy.data.armatures
