"""The animator's loop in Blender: reduce to the markers as the user left them (moved, deleted,
added), the key-pose list and its edits, the stepped blocking preview and back, key poses saved as
pose assets. Each undoable, each leaving the file as it was on bad input."""

import importlib

import numpy as np
import pytest

from tests.blender.test_robustness import (
    assert_same,
    fcurve_keys,
    second_armature,
    select_only,
    snapshot,
    undo_and_redo,
)
from tests.blender.test_ui import RecordingLayout


def own_markers(markers):
    return sorted(m.frame for m in markers if m.name.startswith("KP "))


def by_frame(markers):
    return {m.frame: m for m in markers if m.name.startswith("KP ")}


def curves_of(kp, obj, action=None):
    """{(data path, index): keys} of the action `obj` plays (or `action`, through its slot)."""
    action = action or obj.animation_data.action
    slot = kp.actions.object_action(obj)[1]
    return {(fc.data_path, fc.array_index): fcurve_keys(fc) for fc in kp.actions.action_fcurves(action, slot)}


def keyed_frames(kp, obj):
    """Every frame that carries a key in some F-curve of the action `obj` plays."""
    frames = set()
    for fc in kp.actions.action_fcurves(*kp.actions.object_action(obj)):
        frames |= {round(p.co[0]) for p in fc.keyframe_points}
    return frames


@pytest.fixture
def edited(bpy, kp, synthetic):
    """The synthetic armature after detection, its markers then edited by hand on the timeline: one
    moved, one deleted, one added (named KP …), plus markers of the user's own that do not count.
    Returns (object, the frames the edited markers are on, the detected frames)."""
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    detected = [k.frame for k in obj.keypose.keyposes]
    assert len(detected) >= 3
    markers = bpy.context.scene.timeline_markers
    own = by_frame(markers)
    own[detected[0]].frame = detected[0] + 7  # moved
    markers.remove(own[detected[1]])  # deleted
    markers.new("KP hop", frame=detected[-1] + 40)  # added by the user, named as Keypose's
    for name, frame in (("mine", 30), ("KP", 60), ("KPx", 90)):  # the user's: not key poses
        markers.new(name, frame=frame)
    frames = sorted({detected[0] + 7, *detected[2:], detected[-1] + 40})
    return obj, frames, detected


# ------------------------------------------------------------------------ reduce to the markers


def test_reduce_keeps_exactly_the_edited_markers_and_the_range_ends(bpy, kp, edited):
    obj, frames, detected = edited
    first, last = obj.keypose.frame_start, obj.keypose.frame_start + obj.keypose.n_frames - 1
    assert bpy.ops.keypose.reduce() == {'FINISHED'}  # source MARKERS is the default
    expected = sorted({first, last, *frames})
    assert obj.keypose.frames_kept == len(expected)
    assert keyed_frames(kp, obj) == set(expected)  # every edited frame keyed by some channel, no other
    assert detected[1] not in keyed_frames(kp, obj) and detected[0] not in keyed_frames(kp, obj)


def test_reduce_to_the_detected_key_poses_ignores_the_markers(bpy, kp, edited):
    obj, _, detected = edited
    assert bpy.ops.keypose.reduce(source='DETECTED') == {'FINISHED'}
    first, last = obj.keypose.frame_start, obj.keypose.frame_start + obj.keypose.n_frames - 1
    assert keyed_frames(kp, obj) == {first, last, *detected}


def test_reduce_to_edited_pose_markers_of_the_action(bpy, kp, synthetic):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy", target='ACTION') == {'FINISHED'}
    detected = [k.frame for k in obj.keypose.keyposes]
    pose_markers = obj.animation_data.action.pose_markers
    by_frame(pose_markers)[detected[-1]].frame = detected[-1] - 5
    bpy.context.scene.timeline_markers.new("KP 1", frame=detected[0] + 3)  # the scene's: not this target
    assert bpy.ops.keypose.reduce(target='ACTION') == {'FINISHED'}
    first, last = obj.keypose.frame_start, obj.keypose.frame_start + obj.keypose.n_frames - 1
    assert keyed_frames(kp, obj) == {first, last, *detected[:-1], detected[-1] - 5}


def test_without_markers_the_detected_key_poses_are_kept_with_a_warning(bpy, kp, synthetic, capfd):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy", markers=False) == {'FINISHED'}
    capfd.readouterr()
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    assert "no Keypose markers" in capfd.readouterr().out
    first, last = obj.keypose.frame_start, obj.keypose.frame_start + obj.keypose.n_frames - 1
    assert keyed_frames(kp, obj) == {first, last, *(k.frame for k in obj.keypose.keyposes)}


def test_timeline_markers_of_several_armatures_are_not_one_armatures_key_poses(bpy, kp, synthetic, capfd):
    first, second = synthetic[0], second_armature(bpy, kp)
    select_only(bpy, first, second)
    assert bpy.ops.keypose.detect() == {'FINISHED'}  # the timeline: the key poses of both
    own = {obj.name: {k.frame for k in obj.keypose.keyposes} for obj in (first, second)}
    assert own[first.name] != own[second.name]
    select_only(bpy, first)
    capfd.readouterr()
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    assert "the key poses of Second too" in capfd.readouterr().out
    ends = {1, first.keypose.n_frames}
    assert keyed_frames(kp, first) == ends | own[first.name]  # not the second's
    bpy.ops.ed.undo_push(message="reduced")
    kp.actions.assign_action(first, bpy.data.actions["Synthetic"], kp.actions.object_action(first)[1])
    assert bpy.ops.keypose.detect() == {'FINISHED'}  # now the timeline is the first's alone
    bpy.context.scene.timeline_markers.new("KP added", frame=77)
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    assert keyed_frames(kp, first) == ends | own[first.name] | {77}


def test_undo_restores_the_action_after_reducing_to_the_markers(bpy, kp, edited):
    obj, frames, _ = edited
    name, source = obj.name, obj.animation_data.action.name
    assert {'REGISTER', 'UNDO'} <= bpy.types.KEYPOSE_OT_reduce.bl_options
    undo_and_redo(bpy, kp, bpy.ops.keypose.reduce)
    bpy.ops.ed.undo()  # undo makes new Python objects
    obj = bpy.data.objects[name]
    assert obj.animation_data.action.name == source and own_markers(bpy.context.scene.timeline_markers) == frames
    undo_and_redo(bpy, kp, bpy.ops.keypose.reduce, in_place=True)


def test_api_reduce_keeps_the_frames_given_and_the_modes_add_to_them(bpy, kp, synthetic):
    obj = synthetic[0]
    first, last = kp.api.frame_range(obj)
    given = [first + 100, first + 333, last - 50]
    source, slot = kp.actions.object_action(obj)
    report = kp.api.reduce(obj, frames=[float(given[1]), *given[::2]])  # no detection needed
    assert report["frames_kept"] == [first, *given, last] and keyed_frames(kp, obj) == set(report["frames_kept"])
    kp.actions.assign_action(obj, source, slot)
    grown = kp.api.reduce(obj, frames=given, n_frames=20, in_place=True)
    assert set(given) < set(grown["frames_kept"]) and len(grown["frames_kept"]) == 20


@pytest.mark.parametrize("frames, words", [([0], "frame 0 to keep is outside the range 1.."),
                                           ([50, 10**6], "frame 1000000 to keep is outside"),
                                           ([50, 60.5], "frame 60.5 to keep is not a whole scene frame"),
                                           (["70"], "frame '70' to keep is not a whole")])
def test_bad_frames_are_refused_before_anything_changes(bpy, kp, synthetic, frames, words):
    obj = synthetic[0]
    before = snapshot(bpy, kp)
    with pytest.raises(kp.errors.KeyposeError, match=words):
        kp.api.reduce(obj, frames=frames)
    assert_same(snapshot(bpy, kp), before)


def test_a_marker_moved_out_of_the_range_is_refused_naming_its_frame(bpy, kp, edited):
    obj, _, _ = edited
    last = obj.keypose.frame_start + obj.keypose.n_frames - 1
    bpy.context.scene.timeline_markers.new("KP far", frame=last + 12)
    before = snapshot(bpy, kp)
    with pytest.raises(RuntimeError, match=f"frame {last + 12} to keep is outside"):
        bpy.ops.keypose.reduce()
    assert_same(snapshot(bpy, kp), before)


# ---------------------------------------------------------------------------- the key-pose list


def test_the_loops_operators_are_undoable(bpy, keypose):
    for name in ("add_keypose", "remove_keypose", "blocking", "save_poses"):
        cls = getattr(bpy.types, f"KEYPOSE_OT_{name}")
        assert cls.bl_idname == f"keypose.{name}" and {'REGISTER', 'UNDO'} <= cls.bl_options


def draw_list(bpy, keypose):
    panel = importlib.import_module(keypose.__name__ + ".ui.keypose_list")
    layout = ListLayout(bpy)
    panel.draw_keyposes(type("Panel", (), {"layout": layout})(), bpy.context)
    return panel, layout


class ListLayout(RecordingLayout):
    def template_list(self, list_type, list_id, data, name, active_data, active_name, **kwargs):
        assert hasattr(self.bpy.types, list_type)
        assert name in data.bl_rna.properties and active_name in active_data.bl_rna.properties
        self.props.append((name, active_name))


def test_the_list_shows_frame_time_and_score_and_a_click_jumps_there(bpy, kp, keypose, synthetic):
    obj = synthetic[0]
    panel, layout = draw_list(bpy, keypose)
    assert layout.labels == ["Detect key poses first"]
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    panel, layout = draw_list(bpy, keypose)
    assert ("keyposes", "active_keypose") in layout.props
    assert layout.operators == ["keypose.add_keypose", "keypose.remove_keypose", "keypose.save_poses"]
    found = obj.keypose
    item = found.keyposes[2]
    row = ListLayout(bpy)
    panel.KEYPOSE_UL_keyposes.draw_item(None, bpy.context, row, found, item, 0, found, "active_keypose", 2)
    assert row.labels == [str(item.frame), f"{(item.frame - found.frame_start) / found.fps:.2f} s",
                          f"{item.score:.3g}"]
    assert found.fps == 120.0 and found.frame_start == 1
    found.active_keypose = 2
    assert bpy.context.scene.frame_current == item.frame
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    blocking = bpy.context.window_manager.operator_properties_last("keypose.blocking")
    for stepped in (False, True):  # the button steps the keys, then brings the curves back
        assert draw_list(bpy, keypose)[1].operators[2] == "keypose.blocking" and blocking.stepped != stepped
        assert bpy.ops.keypose.blocking(stepped=not stepped) == {'FINISHED'}


def test_add_and_delete_keep_the_markers_and_the_stored_key_poses_in_step(bpy, kp, synthetic):
    obj = synthetic[0]
    scene = bpy.context.scene
    scene.timeline_markers.new("mine", frame=222)
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    found = obj.keypose
    detected = [k.frame for k in found.keyposes]
    new = (detected[0] + detected[1]) // 2
    scene.frame_set(new)
    assert bpy.ops.keypose.add_keypose() == {'FINISHED'}
    frames = sorted([*detected, new])
    assert [k.frame for k in found.keyposes] == frames == own_markers(scene.timeline_markers)
    assert found.keyposes[1].by_user and found.active_keypose == 1
    names = {m.frame: m.name for m in scene.timeline_markers}
    assert [names[f] for f in frames] == [f"KP {i + 1}" for i in range(len(frames))]  # by time
    assert kp.api.stored_keyposes(obj).frames.tolist() == [f - 1 for f in frames]

    before = snapshot(bpy, kp)
    for kwargs, words in (({"frame": new}, "is a key pose already"), ({"frame": 10**5}, "outside the range")):
        with pytest.raises(RuntimeError, match=words):
            bpy.ops.keypose.add_keypose(**kwargs)
        assert_same(snapshot(bpy, kp), before)
    with pytest.raises(RuntimeError, match="no key pose number"):
        bpy.ops.keypose.remove_keypose(index=len(frames))
    assert_same(snapshot(bpy, kp), before)

    found.active_keypose = 2
    assert bpy.ops.keypose.remove_keypose() == {'FINISHED'}
    frames.remove(detected[1])
    assert [k.frame for k in found.keyposes] == frames == own_markers(scene.timeline_markers)
    assert ("mine", 222) in [(m.name, m.frame) for m in scene.timeline_markers]
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    assert keyed_frames(kp, obj) == {1, found.n_frames, *frames}


def test_list_edits_of_pose_markers_are_undoable(bpy, kp, synthetic):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy", target='ACTION') == {'FINISHED'}
    bpy.context.scene.frame_set(5)
    name = obj.name
    undo_and_redo(bpy, kp, bpy.ops.keypose.add_keypose, target='ACTION')
    assert 5 in own_markers(bpy.data.objects[name].animation_data.action.pose_markers)  # redone
    undo_and_redo(bpy, kp, bpy.ops.keypose.remove_keypose, index=0, target='ACTION')
    assert 5 not in own_markers(bpy.data.objects[name].animation_data.action.pose_markers)


# ---------------------------------------------------------------------------- blocking preview


def interpolations(kp, obj):
    return {p.interpolation for fc in kp.actions.action_fcurves(*kp.actions.object_action(obj))
            for p in fc.keyframe_points}


def test_stepped_preview_holds_each_pose_and_going_back_is_exact(bpy, kp, synthetic):
    obj, rig, _ = synthetic
    start, end = 200, 700
    assert bpy.ops.keypose.detect(method="energy", use_frame_range=True, frame_start=start,
                                  frame_end=end) == {'FINISHED'}
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    fitted = curves_of(kp, obj)
    assert bpy.ops.keypose.blocking() == {'FINISHED'} and obj.keypose.stepped
    stepped = curves_of(kp, obj)
    for path, keys in stepped.items():
        frames = keys[0][0::2]
        inside = [(start <= f <= end) for f in frames]
        assert keys[3] == tuple('CONSTANT' if i else m for i, m in zip(inside, fitted[path][3]))
        assert 'BEZIER' in fitted[path][3] and keys[:3] == fitted[path][:3]  # co and handles unchanged
    held = 0
    for fc in kp.actions.action_fcurves(*kp.actions.object_action(obj)):
        inside = [p.co for p in fc.keyframe_points if start <= p.co[0] <= end]
        for a, b in zip(inside, inside[1:]):  # each pose held until the next
            assert fc.evaluate(b[0] - 0.5) == pytest.approx(a[1], abs=1e-7)
            held += abs(b[1] - a[1]) > 1e-3
    assert held  # and the poses differ
    assert bpy.ops.keypose.blocking(stepped=False) == {'FINISHED'} and not obj.keypose.stepped
    assert curves_of(kp, obj) == fitted  # exactly the fitted curves


def test_reduce_stepped_writes_the_same_keys_stepped(bpy, kp, synthetic):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    action = obj.animation_data.action
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    fitted = curves_of(kp, obj)
    kp.actions.assign_action(obj, action, kp.actions.object_action(obj)[1])
    bpy.data.actions.remove(bpy.data.actions[action.name + ".keyposes"])
    assert bpy.ops.keypose.reduce(stepped=True) == {'FINISHED'}
    assert interpolations(kp, obj) == {'CONSTANT'} and obj.keypose.stepped
    assert {k: v[:3] for k, v in curves_of(kp, obj).items()} == {k: v[:3] for k, v in fitted.items()}
    name = obj.name
    undo_and_redo(bpy, kp, bpy.ops.keypose.blocking, stepped=False)
    obj = bpy.data.objects[name]  # undo makes new Python objects
    assert interpolations(kp, obj) == {'BEZIER'} and curves_of(kp, obj) == fitted


def test_blocking_needs_the_reduced_action(bpy, kp, synthetic):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    assert not bpy.ops.keypose.blocking.poll()
    action = obj.animation_data.action
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    kp.actions.assign_action(obj, action, kp.actions.object_action(obj)[1])
    before = snapshot(bpy, kp)
    with pytest.raises(RuntimeError, match="not the reduced action"):
        bpy.ops.keypose.blocking()
    assert_same(snapshot(bpy, kp), before)


# ---------------------------------------------------------------------------- pose assets


def pose_assets(bpy):
    return sorted(a.name for a in bpy.data.actions if a.asset_data is not None)


def test_key_poses_become_pose_assets_that_pose_the_rig(bpy, kp, synthetic):
    obj = synthetic[0]
    source = obj.animation_data.action.name
    mine = bpy.data.actions.new("My pose")
    mine.asset_mark()
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    frames = [k.frame for k in obj.keypose.keyposes]
    original = kp.api.sample(obj, exact=True).positions  # index 0 is frame 1
    assert bpy.ops.keypose.reduce() == {'FINISHED'}  # the poses are the original's, not the reduction's
    name = obj.name
    undo_and_redo(bpy, kp, bpy.ops.keypose.save_poses)
    obj = bpy.data.objects[name]  # undo makes new Python objects
    names = [f"{source} KP {i + 1}" for i in range(len(frames))]
    assert pose_assets(bpy) == sorted(["My pose", *names])

    rig = bpy.data.objects.new("Posed", obj.data)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.update()  # gives it its pose
    for name, frame in zip(names, frames):
        asset = bpy.data.actions[name]
        slot = asset.slots[0] if kp.actions.SLOTTED else None
        if slot is not None:
            assert slot.target_id_type == 'OBJECT'
        curves = kp.actions.action_fcurves(asset, slot)
        assert {fc.data_path.split('"]')[1] for fc in curves} == {".location", ".rotation_quaternion", ".scale"}
        assert len(curves) == 10 * len(obj.pose.bones)
        assert {tuple(p.co[0] for p in fc.keyframe_points) for fc in curves} == {(float(frame),)}
        kp.actions.assign_action(rig, asset, slot)
        # the asset poses the rig as the original action does on its frame (here: at frame 1)
        posed = kp.api.sample(rig, 1, 1, exact=True).positions[0]
        assert np.abs(posed - original[frame - 1]).max() < 1e-6
        assert np.abs(posed - original[frame - 1 + 30]).max() > 1e-3  # a pose of its own
    rig.animation_data.action = None

    assert bpy.ops.keypose.save_poses() == {'FINISHED'}  # again: its own assets replaced, no copies
    assert pose_assets(bpy) == sorted(["My pose", *names])


def test_saving_poses_needs_key_poses(bpy, kp, synthetic):
    assert not bpy.ops.keypose.save_poses.poll()
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    obj.animation_data.action.name = "Renamed"
    before = snapshot(bpy, kp)
    with pytest.raises(RuntimeError, match="is gone"):
        bpy.ops.keypose.save_poses()
    assert_same(snapshot(bpy, kp), before)
