"""The paths a user takes that no other test walks: the Acclaim importer from its operator and
the File > Import menu, `keypose.clear` per target, detecting without markers, reducing by
ratio, the API's refusals, and the batch job's options each on their own."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HOP = ("hdm05", "HDM_bd_hopBothLegs1hops_001_120.amc")  # 82 frames at 120 fps


def own_markers(markers):
    return sorted(m.frame for m in markers if m.name.startswith("KP "))


def run_batch(*args):
    """`python keypose_addon/batch.py -- ARGS` in a fresh process, as a user runs it."""
    return subprocess.run([sys.executable, os.path.join(ROOT, "keypose_addon", "batch.py"), "--", *args],
                          capture_output=True, text=True, timeout=600, env=dict(os.environ))


@pytest.fixture
def hop(mocap):
    return os.path.join(mocap, *HOP)


def reader_motion(kp, amc, asf=None):
    """The motion the installed package's core reads from an .amc."""
    return kp.io.read_rig(amc, asf=asf).motion()


def same_motion(kp, obj, expected, first):
    motion = kp.api.sample(obj, first, first + expected.n_frames - 1)
    order = [motion.names.index(n) for n in expected.names]
    assert np.abs(motion.positions[:, order] - expected.positions).max() < 1e-5


# ------------------------------------------------------------------------ importing Acclaim files


def test_the_import_operator_imports_an_amc_on_the_asf_beside_it(bpy, kp, keypose, scene, hop):
    assert bpy.ops.keypose.import_amc(filepath=hop, frame_start=11) == {'FINISHED'}
    obj = bpy.context.active_object
    assert obj.type == 'ARMATURE' and obj.name == os.path.splitext(HOP[1])[0]
    expected = reader_motion(kp, hop)
    assert kp.api.frame_range(obj) == (11, 10 + expected.n_frames)
    assert scene.render.fps / scene.render.fps_base == pytest.approx(120.0)
    same_motion(kp, obj, expected, 11)


def test_the_import_operator_takes_the_asf_it_is_given(bpy, kp, keypose, scene, hop, mocap, tmp_path):
    alone = tmp_path / HOP[1]  # no .asf beside it
    shutil.copy(hop, alone)
    with pytest.raises(RuntimeError):
        bpy.ops.keypose.import_amc(filepath=str(alone))
    assert not bpy.data.armatures
    asf = os.path.join(mocap, "hdm05", "HDM_bd.asf")
    assert bpy.ops.keypose.import_amc(filepath=str(alone), asf_path=asf) == {'FINISHED'}
    same_motion(kp, bpy.context.active_object, reader_motion(kp, hop), 1)


class MenuLayout:
    """Records the operators a menu's draw function adds, as real operator properties."""

    def __init__(self, bpy):
        self.bpy, self.operators = bpy, []

    def operator(self, idname, text=""):
        self.operators.append((idname, text))
        return self.bpy.context.window_manager.operator_properties_last(idname)


def test_file_import_menu_offers_the_acclaim_importer(bpy, keypose):
    ours = [draw for draw in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
            if getattr(draw, "__module__", "").startswith(keypose.__name__ + ".")]
    assert len(ours) == 1
    layout = MenuLayout(bpy)
    ours[0](type("Menu", (), {"layout": layout})(), bpy.context)
    ((idname, text),) = layout.operators
    assert idname == "keypose.import_amc" and "Acclaim" in text
    assert bpy.ops.keypose.import_amc.idname() == "KEYPOSE_OT_import_amc"


# ------------------------------------------------------------------------------ markers, clear


@pytest.fixture
def marked(bpy, synthetic):
    """The synthetic armature with Keypose's markers on the timeline and in its action, and one
    marker of the user's in each."""
    obj = synthetic[0]
    action = obj.animation_data.action
    bpy.context.scene.timeline_markers.new("mine", frame=3)
    action.pose_markers.new("my pose").frame = 4
    assert bpy.ops.keypose.detect(method="uniform", interval=1.0) == {'FINISHED'}
    assert bpy.ops.keypose.detect(method="uniform", interval=1.0, target='ACTION') == {'FINISHED'}
    frames = [k.frame for k in obj.keypose.keyposes]
    assert own_markers(bpy.context.scene.timeline_markers) == own_markers(action.pose_markers) == frames
    return obj, frames


@pytest.mark.parametrize("target, scene_left, action_left", [
    ('SCENE', False, True), ('ACTION', True, False), ('ALL', False, False)])
def test_clear_removes_our_markers_of_its_target_only(bpy, marked, target, scene_left, action_left):
    obj, frames = marked
    action = obj.animation_data.action
    assert bpy.ops.keypose.clear(target=target) == {'FINISHED'}
    assert own_markers(bpy.context.scene.timeline_markers) == (frames if scene_left else [])
    assert own_markers(action.pose_markers) == (frames if action_left else [])
    assert [m.name for m in bpy.context.scene.timeline_markers if not m.name.startswith("KP ")] == ["mine"]
    assert [m.name for m in action.pose_markers if not m.name.startswith("KP ")] == ["my pose"]


@pytest.mark.parametrize("target", ['SCENE', 'ACTION'])
def test_detect_without_markers_remembers_the_key_poses_and_marks_nothing(bpy, kp, marked, target):
    obj, frames = marked
    action = obj.animation_data.action
    assert bpy.ops.keypose.detect(method="uniform", interval=2.0, markers=False, target=target) == {'FINISHED'}
    found = [k.frame for k in obj.keypose.keyposes]
    first, _ = kp.api.frame_range(obj)
    assert found == [first + int(f) for f in kp.detectors.detect(kp.api.sample(obj), "uniform", interval=2.0).frames]
    assert found != frames  # new key poses, and the markers of the last run left as they were
    assert own_markers(bpy.context.scene.timeline_markers) == own_markers(action.pose_markers) == frames


# ---------------------------------------------------------------------------------- reduction


@pytest.mark.parametrize("ratio", [0.05, 0.2])
def test_reduce_by_ratio_keeps_that_share_of_the_frames(bpy, kp, synthetic, ratio):
    obj, rig, _ = synthetic
    assert bpy.ops.keypose.detect(method="uniform", interval=2.0) == {'FINISHED'}
    assert bpy.ops.keypose.reduce(reduce_mode='RATIO', reduce_ratio=ratio) == {'FINISHED'}
    assert obj.keypose.frames_kept == round(ratio * rig.n_frames)
    assert obj.animation_data.action.name.endswith(".keyposes")


def action_keys(kp, obj):
    return {(fc.data_path, fc.array_index): [tuple(p.co) for p in fc.keyframe_points]
            for fc in kp.actions.action_fcurves(*kp.actions.object_action(obj))}


@pytest.mark.parametrize("given, words", [
    ({"max_error_cm": 0.0}, "max_error_cm"), ({"max_error_cm": -1.0}, "max_error_cm"),
    ({"n_frames": 1}, "n_frames"), ({"n_frames": 0}, "n_frames")])
def test_the_api_refuses_a_bound_not_above_0_and_fewer_than_2_frames(bpy, kp, synthetic, given, words):
    obj = synthetic[0]
    keyposes = kp.api.detect(obj, "uniform", interval=2.0)
    action, before = obj.animation_data.action, action_keys(kp, obj)
    with pytest.raises(kp.errors.KeyposeError, match=words):
        kp.api.reduce(obj, keyposes, **given)
    assert obj.animation_data.action == action and list(bpy.data.actions) == [action]
    assert action_keys(kp, obj) == before


def test_the_api_reduces_to_the_first_and_last_frame_with_n_frames_2(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    report = kp.api.reduce(obj, kp.api.detect(obj, "uniform", interval=100.0), n_frames=2)
    assert report["frames_kept"] == [1, rig.n_frames]


# ------------------------------------------------------------------------- the batch job's options


def batch_report(tmp_path, *args):
    """The entries of a batch run that must succeed."""
    report = tmp_path / "report.json"
    done = run_batch(*args, "--report", str(report))
    assert done.returncode == 0, done.stderr
    return json.loads(report.read_text())


def core_frames(kp, obj, start=None, end=None, method="semantic", **params):
    first, _ = kp.api.frame_range(obj, start, end)
    return [first + int(f) for f in kp.detectors.detect(kp.api.sample(obj, start, end), method, **params).frames]


def test_batch_objects_works_on_the_armatures_named_only(bpy, kp, synthetic, tmp_path):
    first = synthetic[0]
    rig, _ = kp.synth.keypose_rig(n_keyposes=3, seed=7)
    second = kp.importer.build_armature(bpy.context, rig, "Second")
    blend = tmp_path / "two.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    (entry,) = batch_report(tmp_path, "--blend", str(blend), "--objects", "Second")
    assert entry["object"] == "Second" and entry["frames"] == core_frames(kp, second)
    both = batch_report(tmp_path, "--blend", str(blend))
    assert sorted(e["object"] for e in both) == sorted([first.name, "Second"])


def test_batch_target_action_puts_the_markers_in_the_action(bpy, kp, scene, hop, tmp_path):
    out = tmp_path / "out.blend"
    (entry,) = batch_report(tmp_path, "--input", hop, "--method", "uniform", "--interval", "0.1", "--markers",
                            "--target", "ACTION", "--output", str(out))
    bpy.ops.wm.open_mainfile(filepath=str(out))
    action = bpy.data.objects[entry["object"]].animation_data.action
    assert own_markers(action.pose_markers) == entry["frames"] and len(entry["frames"]) >= 6
    assert own_markers(bpy.context.scene.timeline_markers) == []


def test_batch_in_place_reduces_the_action_itself(bpy, kp, scene, hop, tmp_path):
    out = tmp_path / "out.blend"
    (entry,) = batch_report(tmp_path, "--input", hop, "--reduce", "--in-place", "--output", str(out))
    assert entry["reduced_action"] == entry["action"]
    bpy.ops.wm.open_mainfile(filepath=str(out))
    obj = bpy.data.objects[entry["object"]]
    assert obj.animation_data.action.name == entry["action"]
    assert sorted(a.name for a in bpy.data.actions) == [entry["action"], entry["action"] + ".original"]
    assert entry["reference_action"] == entry["action"] + ".original"  # the way back, measured against
    keys = sum(len(fc.keyframe_points) for fc in kp.actions.action_fcurves(*kp.actions.object_action(obj)))
    assert keys == entry["keys_after"] < entry["keys_before"]


def test_batch_frame_start_searches_from_that_frame(bpy, kp, scene, hop, tmp_path):
    (entry,) = batch_report(tmp_path, "--input", hop, "--frame-start", "30", "--method", "uniform",
                            "--interval", "0.1")
    obj, _ = kp.importer.import_amc(bpy.context, hop)
    assert entry["n_frames"] == kp.api.frame_range(obj)[1] - 30 + 1
    assert entry["frames"] == core_frames(kp, obj, 30, None, "uniform", interval=0.1) and entry["frames"][0] >= 30


def test_batch_asf_reads_an_amc_on_the_skeleton_given(kp, keypose, hop, mocap, tmp_path):
    alone = tmp_path / "take.amc"  # no .asf beside it
    shutil.copy(hop, alone)
    without = run_batch("--input", str(alone))
    assert without.returncode == 2
    (entry,) = batch_report(tmp_path, "--input", str(alone), "--asf", os.path.join(mocap, "hdm05", "HDM_bd.asf"))
    assert entry["n_frames"] == reader_motion(kp, hop).n_frames and entry["frames"]


@pytest.mark.parametrize("option, value, kept", [("--frames", "12", lambda n: 12),
                                                  ("--ratio", "0.25", lambda n: round(0.25 * n))])
def test_batch_reduce_keeps_the_frames_asked_for(kp, keypose, hop, tmp_path, option, value, kept):
    (entry,) = batch_report(tmp_path, "--input", hop, "--reduce", option, value)
    assert len(entry["frames_kept"]) == kept(entry["n_frames"])
    assert entry["keys_after"] < entry["keys_before"]
