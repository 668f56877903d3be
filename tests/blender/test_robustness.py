"""Keypose never damages a scene: failed operators change nothing, undo restores, re-runs replace
only Keypose's own markers, linked data is refused, every selected armature gets its own result,
unanimated armatures are reported, and a batch over a folder goes on past a bad file.

The scene is compared by content before and after: every F-curve's keys (co, handles,
interpolation, handle types), markers (name, frame, selection), pose markers, selection, the
active object, the action (and slot) each object plays, fake users and what Keypose stored.
"""

import importlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
KEY_ARRAYS = ("co", "handle_left", "handle_right")
KEY_ENUMS = ("interpolation", "handle_left_type", "handle_right_type", "easing")


# ------------------------------------------------------------------------------------ snapshots


def fcurve_keys(fcurve):
    points = fcurve.keyframe_points
    arrays = []
    for name in KEY_ARRAYS:
        buf = np.empty(2 * len(points))
        points.foreach_get(name, buf)
        arrays.append(tuple(buf))
    enums = tuple(tuple(getattr(k, name) for k in points) for name in KEY_ENUMS)
    return tuple(arrays) + enums


def action_state(kp, action):
    slots = list(action.slots) if kp.actions.SLOTTED else [None]
    curves = {}
    for slot in slots:
        for fc in kp.actions.action_fcurves(action, slot):
            curves[(slot.identifier if slot else "", fc.data_path, fc.array_index)] = fcurve_keys(fc)
    return {"library": action.library.filepath if action.library else None, "fake_user": action.use_fake_user,
            "curves": curves, "pose_markers": [(m.name, m.frame, m.select) for m in action.pose_markers]}


def stored_state(obj):
    found = obj.keypose
    return (found.method, found.params, found.action, found.frame_start, found.n_frames,
            tuple((k.frame, k.score) for k in found.keyposes), found.reduced_action)


def snapshot(bpy, kp):
    """Everything of the open file that Keypose could touch, as plain values."""
    scene = bpy.context.scene
    objects = {}
    for obj in bpy.data.objects:
        anim = obj.animation_data
        objects[obj.name] = {
            "selected": obj.select_get(),
            "action": anim.action.name if anim and anim.action else None,
            "slot": anim.action_slot.identifier if kp.actions.SLOTTED and anim and anim.action_slot else None,
            "stored": stored_state(obj) if obj.type == 'ARMATURE' else None,
        }
    active = bpy.context.view_layer.objects.active
    return {"actions": {a.name: action_state(kp, a) for a in bpy.data.actions}, "objects": objects,
            "active": active.name if active else None, "frame": scene.frame_current,
            "markers": [(m.name, m.frame, m.select) for m in scene.timeline_markers]}


def assert_same(after, before):
    """A readable first difference rather than two pages of dicts."""
    for key in before:
        if isinstance(before[key], dict):
            assert after[key].keys() == before[key].keys(), key
            for name in before[key]:
                assert after[key][name] == before[key][name], f"{key}[{name!r}] changed"
        else:
            assert after[key] == before[key], f"{key} changed"


def own_markers(markers):
    return sorted(m.frame for m in markers if m.name.startswith("KP "))


def users_touches(bpy, obj):
    """Markers and pose markers of the user's, some on frames where key poses will be, one selected."""
    scene = bpy.context.scene
    for name, frame in (("mine", 10), ("KPop", 55), ("kp 1", 151), ("KP", 200)):
        scene.timeline_markers.new(name, frame=frame)
    scene.timeline_markers["mine"].select = True
    obj.animation_data.action.pose_markers.new("pose of mine").frame = 20


def select_only(bpy, *objects):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    for obj in objects:
        obj.select_set(True)
    bpy.context.view_layer.objects.active = objects[0] if objects else None


@pytest.fixture
def compression(keypose):
    return importlib.import_module(f"{keypose.__name__}.keypose_addon.compression")


# ---------------------------------------------------------------------------- failures and undo


def test_a_failing_operator_changes_nothing(bpy, kp, synthetic, compression, monkeypatch):
    obj = synthetic[0]
    users_touches(bpy, obj)
    assert bpy.ops.keypose.detect(target='ACTION') == {'FINISHED'}
    assert bpy.ops.keypose.detect() == {'FINISHED'}
    before = snapshot(bpy, kp)
    backwards = {"use_frame_range": True, "frame_start": 50, "frame_end": 10}
    for kwargs, words in (({"map_hand_l": "NoSuchBone"}, "NoSuchBone"), (backwards, "empty frame range"),
                          ({"method": "semantic", "epsilon": 9.0}, "epsilon = 9 is outside")):
        with pytest.raises(RuntimeError, match=words):
            bpy.ops.keypose.detect(**kwargs)
        assert_same(snapshot(bpy, kp), before)

    real, written = kp.api.reduce_animation, []
    keys = kp.writing.key_count(kp.actions.action_fcurves(*kp.actions.object_action(obj)))

    def fails_after_writing(animation, *args, **kwargs):
        real(animation, *args, **kwargs)
        armature = animation.obj
        written.append(kp.writing.key_count(kp.actions.action_fcurves(*kp.actions.object_action(armature))))
        raise kp.errors.KeyposeError("injected failure after the keys were written")

    def reduce_fails_and_changes_nothing(words):
        for in_place in (False, True):
            with pytest.raises(RuntimeError, match=words):
                bpy.ops.keypose.reduce(in_place=in_place)
            assert_same(snapshot(bpy, kp), before)

    monkeypatch.setattr(kp.api, "reduce_animation", fails_after_writing)
    reduce_fails_and_changes_nothing("injected failure after")
    assert len(written) == 2 and max(written) < keys  # the keys had been cut when it failed

    def fails_reading(*args, **kwargs):
        raise kp.errors.KeyposeError("injected failure before anything was written")

    monkeypatch.setattr(compression, "read_channels", fails_reading)
    reduce_fails_and_changes_nothing("injected failure before")


def undo_and_redo(bpy, kp, operator, **properties):
    """Run the operator between the undo steps the user interface pushes; undo, compare, redo, compare."""
    bpy.ops.ed.undo_push(message="before")
    before = snapshot(bpy, kp)
    assert operator(**properties) == {'FINISHED'}
    bpy.ops.ed.undo_push(message=operator.idname())
    after = snapshot(bpy, kp)
    assert after != before
    bpy.ops.ed.undo()
    assert_same(snapshot(bpy, kp), before)
    bpy.ops.ed.redo()
    assert_same(snapshot(bpy, kp), after)


def test_undo_restores_the_scene_after_detect_and_after_reduce(bpy, kp, synthetic):
    """Blender pushes an undo step after an operator with 'UNDO' in its options, but not in background
    mode (where not even object.add does): the test pushes the steps the user interface pushes around
    the operator, then undoes and redoes. Whatever the operator wrote must be undo data."""
    for name in ("KEYPOSE_OT_detect", "KEYPOSE_OT_reduce", "KEYPOSE_OT_clear"):
        assert {'REGISTER', 'UNDO'} <= getattr(bpy.types, name).bl_options
    users_touches(bpy, synthetic[0])
    undo_and_redo(bpy, kp, bpy.ops.keypose.detect, target='ACTION')
    undo_and_redo(bpy, kp, bpy.ops.keypose.reduce)
    bpy.ops.ed.undo()  # back to the original action, for a reduction in place
    undo_and_redo(bpy, kp, bpy.ops.keypose.reduce, in_place=True)
    undo_and_redo(bpy, kp, bpy.ops.keypose.clear)


def test_detect_twice_gives_each_marker_once_and_leaves_the_users_alone(bpy, kp, synthetic):
    obj = synthetic[0]
    users_touches(bpy, obj)
    scene = bpy.context.scene
    users = [(m.name, m.frame, m.select) for m in scene.timeline_markers]
    pose_users = [(m.name, m.frame) for m in obj.animation_data.action.pose_markers]
    for _ in range(2):
        assert bpy.ops.keypose.detect() == {'FINISHED'}
    expected = [k.frame for k in obj.keypose.keyposes]
    assert expected and own_markers(scene.timeline_markers) == expected
    names = [m.name for m in scene.timeline_markers if m.name.startswith("KP ")]
    assert len(names) == len(set(names)) == len(expected)
    theirs = [(m.name, m.frame, m.select) for m in scene.timeline_markers if not m.name.startswith("KP ")]
    assert theirs == users
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    assert bpy.ops.keypose.clear() == {'FINISHED'}
    assert [(m.name, m.frame, m.select) for m in scene.timeline_markers] == users
    original = bpy.data.actions[obj.keypose.action]
    assert [(m.name, m.frame) for m in original.pose_markers] == pose_users


# ----------------------------------------------------------------------------- linked data


@pytest.fixture
def library(bpy, kp, synthetic, tmp_path):
    """A .blend holding the synthetic armature and its action; the open file no longer has them."""
    obj = synthetic[0]
    path = tmp_path / "library.blend"
    blocks = {obj, obj.data, obj.animation_data.action}
    bpy.data.libraries.write(str(path), blocks, fake_user=True)
    names = obj.name, obj.animation_data.action.name
    for block in (obj, obj.data, obj.animation_data.action):
        block.user_clear()
    bpy.data.objects.remove(obj)
    bpy.data.armatures.remove(bpy.data.armatures[names[0]])
    bpy.data.actions.remove(bpy.data.actions[names[1]])
    return path, names


def test_a_linked_armature_is_refused_and_nothing_changes(bpy, kp, library):
    path, (name, _) = library
    with bpy.data.libraries.load(str(path), link=True) as (_, linked):
        linked.objects = [name]
    obj = linked.objects[0]
    bpy.context.scene.collection.objects.link(obj)
    select_only(bpy, obj)
    assert obj.library is not None
    before = snapshot(bpy, kp)
    for operator in (bpy.ops.keypose.detect, bpy.ops.keypose.reduce):
        with pytest.raises(RuntimeError, match=rf"{name}.*linked from .*library\.blend"):
            operator()
        assert_same(snapshot(bpy, kp), before)
    with pytest.raises(kp.errors.KeyposeError, match="linked"):
        kp.api.detect(obj)
    override = obj.override_create(remap_local_usages=True)  # a local override, the usual way to animate one
    select_only(bpy, override)
    before = snapshot(bpy, kp)
    with pytest.raises(RuntimeError, match=rf"{name}.*is a library override"):
        bpy.ops.keypose.detect()
    assert_same(snapshot(bpy, kp), before)


def test_a_linked_action_is_refused_where_keypose_would_write(bpy, kp, library):
    path, (name, action_name) = library
    with bpy.data.libraries.load(str(path), link=True) as (_, linked):
        linked.actions = [action_name]
    action = linked.actions[0]
    rig, _ = kp.synth.keypose_rig(n_keyposes=4, seed=1)
    obj = kp.importer.build_armature(bpy.context, rig, name)
    made = obj.animation_data.action
    kp.actions.assign_action(obj, action, kp.actions.object_action(obj)[1])
    bpy.data.actions.remove(made)
    before = snapshot(bpy, kp)
    with pytest.raises(RuntimeError, match=rf"{action_name}.*linked"):
        bpy.ops.keypose.detect(target='ACTION')
    assert_same(snapshot(bpy, kp), before)
    assert bpy.ops.keypose.detect(target='SCENE') == {'FINISHED'}  # reads the linked action, writes the scene
    assert own_markers(bpy.context.scene.timeline_markers) == [k.frame for k in obj.keypose.keyposes]
    before = snapshot(bpy, kp)
    for in_place in (False, True):
        with pytest.raises(RuntimeError, match=rf"{action_name}.*linked"):
            bpy.ops.keypose.reduce(in_place=in_place)
        assert_same(snapshot(bpy, kp), before)


# --------------------------------------------------------------------- several and odd armatures


def second_armature(bpy, kp, name="Second", seed=7):
    rig, _ = kp.synth.keypose_rig(n_keyposes=3, seed=seed)
    return kp.importer.build_armature(bpy.context, rig, name)


def expected_frames(kp, obj, method="semantic"):
    first, _ = kp.api.frame_range(obj)
    return [int(f) + first for f in kp.detectors.detect(kp.api.sample(obj), method).frames]


def test_every_selected_armature_gets_its_own_key_poses_and_reduction(bpy, kp, synthetic):
    first, second = synthetic[0], second_armature(bpy, kp)
    select_only(bpy, first, second)
    wanted = {obj.name: expected_frames(kp, obj) for obj in (first, second)}
    assert wanted[first.name] != wanted[second.name]
    assert bpy.ops.keypose.detect(target='ACTION') == {'FINISHED'}
    for obj in (first, second):
        assert [k.frame for k in obj.keypose.keyposes] == wanted[obj.name]
        assert own_markers(obj.animation_data.action.pose_markers) == wanted[obj.name]
    assert bpy.ops.keypose.detect(target='SCENE') == {'FINISHED'}
    both = sorted(set(wanted[first.name] + wanted[second.name]))
    assert own_markers(bpy.context.scene.timeline_markers) == both
    actions = {obj.name: obj.animation_data.action.name for obj in (first, second)}
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    for obj in (first, second):
        assert obj.animation_data.action.name == actions[obj.name] + ".keyposes"
        assert obj.keypose.reduced_action == obj.animation_data.action.name
    assert bpy.ops.keypose.clear() == {'FINISHED'}
    assert own_markers(bpy.context.scene.timeline_markers) == []
    assert all(own_markers(obj.animation_data.action.pose_markers) == [] for obj in (first, second))


def test_armatures_without_animation_are_reported_not_crashed_on(bpy, kp, synthetic):
    obj = synthetic[0]
    still = bpy.data.objects.new("Still", bpy.data.armatures.new("Still"))
    bpy.context.scene.collection.objects.link(still)
    select_only(bpy, still)
    with pytest.raises(RuntimeError, match="no action"):
        bpy.ops.keypose.detect()
    with pytest.raises(kp.errors.KeyposeError, match="no action"):
        kp.api.detect(still)
    empty = bpy.data.objects.new("Empty action", bpy.data.armatures.new("Empty action"))
    bpy.context.scene.collection.objects.link(empty)
    kp.actions.new_action(empty, "nothing keyed")
    select_only(bpy, empty)
    with pytest.raises(RuntimeError, match="no keyframes"):
        bpy.ops.keypose.detect()
    with pytest.raises(kp.errors.KeyposeError, match="no keyframes"):
        kp.api.detect(empty)
    select_only(bpy, obj, still, empty)  # the others are skipped, and said so
    before = {o.name: stored_state(o) for o in (still, empty)}
    assert bpy.ops.keypose.detect() == {'FINISHED'}
    assert [k.frame for k in obj.keypose.keyposes] == expected_frames(kp, obj)
    assert {o.name: stored_state(o) for o in (still, empty)} == before


# ------------------------------------------------------------------------------------- batch


def run_batch(*args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "keypose_addon", "batch.py"), "--", *args],
                          capture_output=True, text=True, timeout=600, env=dict(os.environ))


def test_a_batch_over_a_folder_goes_on_past_bad_files(kp, keypose, mocap, tmp_path):
    """Good takes (linked to the real files, read in place) and bad ones in one folder: each good
    one is done in its own fresh file, each bad one reported, and the job fails at the end."""
    takes = tmp_path / "takes"
    takes.mkdir()
    for real in ("cmu_bvh/cgspeed_max_131_03.bvh", "hdm05/HDM_bd_squat1Reps_001_120.amc", "hdm05/HDM_bd.asf"):
        os.symlink(os.path.join(mocap, real), takes / os.path.basename(real))
    (takes / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n")
    (takes / "garbage.amc").write_bytes(b"\x00\xff" * 100)
    (takes / "notes.txt").write_text("not a take")
    out, report = tmp_path / "out", tmp_path / "report.json"
    done = run_batch("--input", str(takes), "--method", "uniform", "--frame-end", "240", "--markers",
                     "--output", str(out), "--report", str(report))
    assert done.returncode == 2, done.stderr
    entries = json.loads(report.read_text())
    by_file = {os.path.basename(e["file"]): e for e in entries}
    assert sorted(by_file) == ["HDM_bd_squat1Reps_001_120.amc", "broken.bvh", "cgspeed_max_131_03.bvh",
                               "garbage.amc"]
    for bad, words in (("broken.bvh", "broken.bvh:4"), ("garbage.amc", "not a text file")):
        assert words in by_file[bad]["error"] and "frames" not in by_file[bad]
        assert any(bad in line and "error" in line for line in done.stderr.splitlines())
    for good in ("HDM_bd_squat1Reps_001_120.amc", "cgspeed_max_131_03.bvh"):
        entry = by_file[good]
        assert "error" not in entry and entry["n_frames"] == 240 and entry["frames"]
        assert (out / (os.path.splitext(good)[0] + ".blend")).is_file()
    assert sorted(p.name for p in out.iterdir()) == ["HDM_bd_squat1Reps_001_120.blend",
                                                     "cgspeed_max_131_03.blend"]
    # each take in its own file: the second file holds one armature, not the first one's too
    check = run_batch("--blend", str(out / "cgspeed_max_131_03.blend"), "--method", "uniform", "--report",
                      str(tmp_path / "again.json"))
    assert check.returncode == 0, check.stderr
    assert [e["object"] for e in json.loads((tmp_path / "again.json").read_text())] == \
        [by_file["cgspeed_max_131_03.bvh"]["object"]]


def test_a_batch_of_several_input_files_reports_each(kp, keypose, mocap, tmp_path):
    good = os.path.join(mocap, "hdm05", "HDM_bd_squat1Reps_001_120.amc")
    missing = str(tmp_path / "missing.amc")
    report = tmp_path / "report.json"
    done = run_batch("--input", missing, "--input", good, "--method", "uniform", "--report", str(report))
    assert done.returncode == 2
    first, second = json.loads(report.read_text())
    assert first["file"] == missing and "no such file" in first["error"]
    assert second["file"] == good and second["frames"] and "error" not in second
