"""Issue 19 in real Blender: a centimetre scene measures what a metre scene does, a rig lying in
the world gets its upright key poses, two armatures playing one action through two slots each
get their own take's range, and every refusal is one line, before any work, changing nothing:
an action pushed down to the NLA, a parameter the method does not take or a value out of its
range, a value of the wrong type, an output that cannot be written, a BVH Blender's importer
would choke on. Frames read in a report are the frames the markers carry."""

import json
import math
import os
import re

import numpy as np
import pytest

from tests.blender.test_robustness import assert_same, run_batch, snapshot

TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333
0 0 0 0 0 0 0 0 0
0 1 0 0 0 0 0 0 0
"""


@pytest.fixture
def units(bpy, scene):
    """The scene's unit settings, put back to metres afterwards."""
    yield scene.unit_settings
    scene.unit_settings.system, scene.unit_settings.scale_length = 'METRIC', 1.0


def import_bvh(bpy, path, global_scale):
    assert bpy.ops.import_anim.bvh(filepath=path, global_scale=global_scale, update_scene_fps=True,
                                   update_scene_duration=True) == {'FINISHED'}
    return bpy.context.active_object


# ------------------------------------------------------------------------------ scene units


def measured(kp, obj):
    """Key poses of all the take, positions fast and frame by frame, a reduction to 1 cm of 300 frames."""
    frames = kp.api.detect(obj).frames
    positions = kp.api.sample(obj).positions, kp.api.sample(obj, 1, 30, exact=True).positions
    return frames, *positions, kp.api.reduce(obj, kp.api.detect(obj, frame_end=300), max_error_cm=1.0)


def test_a_centimetre_scene_gives_the_key_poses_positions_and_errors_of_the_metre_scene(bpy, kp, scene, units,
                                                                                          cmu_bvh):
    """The same BVH imported in metres, then with global_scale for centimetres in a scene of unit
    scale 0.01 (one unit a centimetre, as FBX from game pipelines): the same key poses, positions
    in real metres equal to 1e-4 m (on the fast path and frame by frame), and a reduction to 1 cm
    keeps the same frames with the same errors in real cm."""
    path, metres_per_file_unit = cmu_bvh
    metre = import_bvh(bpy, path, metres_per_file_unit)
    found = {"metre": measured(kp, metre)}
    bpy.data.objects.remove(metre)
    units.system, units.scale_length = 'METRIC', 0.01
    centimetre = import_bvh(bpy, path, 100 * metres_per_file_unit)
    assert np.ptp(np.array([b.head_local for b in centimetre.data.bones])[:, 2]) > 10  # units are cm here
    found["cm"] = measured(kp, centimetre)
    (frames_m, fast_m, exact_m, reduced_m), (frames_cm, fast_cm, exact_cm, reduced_cm) = found["metre"], found["cm"]
    assert len(frames_m) >= 3
    np.testing.assert_array_equal(frames_cm, frames_m)
    assert np.abs(fast_cm - fast_m).max() < 1e-4 and np.abs(exact_cm - exact_m).max() < 1e-4
    assert 0.3 < reduced_m["max_error_cm"] <= 1.0  # the bound holds in real cm, and is not met trivially
    assert reduced_cm["frames_kept"] == reduced_m["frames_kept"]
    for error in ("mean_error_cm", "max_error_cm"):
        assert abs(reduced_cm[error] - reduced_m[error]) < 1e-3
    original = bpy.data.actions[reduced_cm["source_action"]]
    kp.actions.assign_action(centimetre, original, kp.actions.object_action(centimetre)[1])
    units.system = 'NONE'  # raw units: Blender shows no unit, and a unit is a metre
    assert np.abs(kp.api.sample(centimetre, 1, 30).positions - 100 * exact_m).max() < 1e-2


# --------------------------------------------------------------------------- a lying rig


def contacts(kp, obj, keyposes):
    """The foot contacts a reduction keeps, the reduction then undone (the original played again)."""
    action, slot = kp.actions.object_action(obj)
    found = kp.api.reduce(obj, keyposes, keep_contacts=True)["contacts"]
    reduced = kp.actions.object_action(obj)[0]
    kp.actions.assign_action(obj, action, slot)
    reduced.user_clear()
    return found


def test_a_rig_lying_in_the_world_gets_its_upright_key_poses_contacts_and_a_note(bpy, kp, synthetic):
    obj = synthetic[0]
    standing = kp.api.detect(obj, frame_end=480)
    standing_contacts = contacts(kp, obj, standing)
    obj.rotation_euler = (math.pi / 2, 0.0, 0.0)  # on its back, as an import in the wrong axes lies
    bpy.context.view_layer.update()
    for exact in (None, True):
        lying = kp.api.detect(obj, frame_end=480, exact=exact)
        np.testing.assert_array_equal(lying.frames, standing.frames)
        assert any("90° from world Z" in w for w in lying.warnings), lying.warnings
    assert not any("world Z" in w for w in standing.warnings)
    assert standing_contacts and contacts(kp, obj, lying) == standing_contacts


# ---------------------------------------------------------------------- two slots, one action


def play_through_a_new_slot(bpy, kp, obj, action):
    """`obj`'s own keys moved into `action` under a slot of its own, which `obj` then plays."""
    own, own_slot = kp.actions.object_action(obj)
    slot = action.slots.new('OBJECT', obj.name)
    bag = action.layers[0].strips[0].channelbag(slot, ensure=True)
    for fc in kp.actions.action_fcurves(own, own_slot):
        co = np.empty(2 * len(fc.keyframe_points))
        fc.keyframe_points.foreach_get("co", co)
        new = bag.fcurves.new(fc.data_path, index=fc.array_index, group_name=fc.group.name)
        kp.writing.rekey(new, co[0::2], co[1::2], interpolation='LINEAR')
    obj.animation_data.action = action
    obj.animation_data.action_slot = slot
    bpy.data.actions.remove(own)


def test_two_armatures_playing_one_action_through_two_slots_each_get_their_own_range(bpy, kp, synthetic):
    if not kp.actions.SLOTTED:
        pytest.skip(f"Blender {bpy.app.version_string} has no action slots (they came in 4.4)")
    long_take, rig, _ = synthetic
    short_rig, _ = kp.synth.keypose_rig(n_keyposes=2, seed=5)
    short_take = kp.importer.build_armature(bpy.context, short_rig, "Short")
    action = kp.actions.object_action(long_take)[0]
    play_through_a_new_slot(bpy, kp, short_take, action)
    assert len(action.slots) == 2 and round(action.frame_range[1]) == rig.n_frames  # Blender's: the union
    assert short_rig.n_frames < rig.n_frames
    for obj, n in ((long_take, rig.n_frames), (short_take, short_rig.n_frames)):
        assert kp.api.frame_range(obj) == (1, n)
        assert kp.api.detect(obj, "uniform").n_frames == n
    long_slot = kp.actions.object_action(long_take)[1]
    before = {fc.data_path + str(fc.array_index): tuple(k.co[:] for k in fc.keyframe_points)
              for fc in kp.actions.action_fcurves(action, long_slot)}
    report = kp.api.reduce(short_take)
    assert max(report["frames_kept"]) == short_rig.n_frames
    keys = [k.co[0] for fc in kp.actions.action_fcurves(*kp.actions.object_action(short_take))
            for k in fc.keyframe_points]
    assert min(keys) == 1 and max(keys) == short_rig.n_frames  # not re-keyed past its own end
    assert kp.actions.object_action(long_take)[0] == action
    assert {fc.data_path + str(fc.array_index): tuple(k.co[:] for k in fc.keyframe_points)
            for fc in kp.actions.action_fcurves(action, long_slot)} == before


# ----------------------------------------------------------------- refusals that say what to do


def test_an_action_pushed_down_to_the_nla_is_named_with_how_to_make_it_active(bpy, kp, synthetic):
    obj = synthetic[0]
    anim = obj.animation_data
    action = anim.action
    track = anim.nla_tracks.new()
    track.name = "Takes"
    track.strips.new("Walk take", 1, action)
    anim.action = None
    before = snapshot(bpy, kp)
    words = r"no active action; its action 'Synthetic' is in the NLA strip 'Walk take' \(track 'Takes'\).*Tab"
    with pytest.raises(kp.errors.MotionError, match=words):
        kp.api.detect(obj)
    with pytest.raises(RuntimeError, match=words):
        bpy.ops.keypose.detect()
    assert_same(snapshot(bpy, kp), before)


def test_a_value_out_of_range_is_named_as_given_and_a_wrong_type_in_one_line(bpy, kp, synthetic):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect(frame_end=240, use_frame_range=True) == {'FINISHED'}
    before = snapshot(bpy, kp)
    for given, words in ((0.0, r"epsilon = 0 is outside \[0.02, 5\]"), (-3.0, r"epsilon = -3 is outside"),
                         (50.0, r"epsilon = 50 is outside")):
        with pytest.raises(RuntimeError, match=words):
            bpy.ops.keypose.detect(method='semantic', epsilon=given)
        assert_same(snapshot(bpy, kp), before)
    for kwargs, words in (({"max_error_cm": "1"}, r"max_error_cm must be a number, not '1' \(str\)"),
                          ({"n_frames": [9]}, r"n_frames must be a number, not \[9\] \(list\)"),
                          ({"ratio": True}, r"ratio must be a number, not True \(bool\)")):
        with pytest.raises(kp.errors.ParameterError, match=words):
            kp.api.reduce(obj, **kwargs)
        assert_same(snapshot(bpy, kp), before)
    with pytest.raises(kp.errors.ParameterError, match="method 'uniform' has no parameter tau"):
        kp.api.detect(obj, "uniform", tau=0.1)
    assert_same(snapshot(bpy, kp), before)
    for kwargs, words in (({"reduce_mode": 'ERROR', "max_error_cm": 0.0}, "above 0 cm, not 0.0"),
                          ({"reduce_mode": 'RATIO', "reduce_ratio": 1.5}, r"in \(0, 1\], not 1.5"),
                          ({"reduce_mode": 'FRAMES', "reduce_frames": 1}, "n_frames 1 < 2")):
        with pytest.raises(RuntimeError, match=words):
            bpy.ops.keypose.reduce(**kwargs)
        assert_same(snapshot(bpy, kp), before)


def test_the_html_report_numbers_frames_as_the_markers_do(bpy, kp, synthetic, tmp_path):
    obj = synthetic[0]
    assert bpy.ops.keypose.detect() == {'FINISHED'}
    markers = sorted(m.frame for m in bpy.context.scene.timeline_markers)
    assert markers and markers[0] > 1
    path = tmp_path / "report.html"
    assert bpy.ops.keypose.report(filepath=str(path)) == {'FINISHED'}
    labelled = sorted({int(f) for f in re.findall(r"frame (\d+)", path.read_text())})
    assert labelled == markers == [k.frame for k in obj.keypose.keyposes]


# ------------------------------------------------------------------------------- the batch job


def read_only_folder(tmp_path):
    """A folder no new file can go into: read-only for a user, /proc for root (who may write anywhere
    else)."""
    if os.geteuid() == 0:
        if not os.path.isdir("/proc"):
            pytest.skip("running as root without /proc: no folder here is read-only to root")
        return "/proc"
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    return str(folder)


def batch_refusals(tmp_path, bvh):
    """(arguments, words of the one error line) for runs that must stop before any work."""
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder")
    (tmp_path / "a-folder").mkdir()
    report = ["--report", str(tmp_path / "report.json")]
    return [
        (["--input", bvh, "--output", os.path.join(read_only_folder(tmp_path), "out.blend"), *report],
         "--output .*out.blend: cannot be written in"),
        (["--input", bvh, "--report", str(tmp_path / "no-such-folder" / "report.json")],
         "--report .*report.json: the file cannot be made, .*no-such-folder does not exist"),
        (["--input", bvh, *report, "--report-html", str(tmp_path / "a-folder")],
         "--report-html .*a-folder: this is a folder, not a file"),
        (["--input", bvh, "--input", bvh + ".again", "--output", str(a_file / "takes"), *report],
         "--output .*takes: the folder cannot be made, .*a-file is a file"),
        (["--input", bvh, "--method", "uniform", "--tau", "0.1", *report],
         "method 'uniform' has no parameter tau"),
        (["--input", bvh, "--method", "semantic", "--epsilon", "0", *report],
         r"epsilon = 0 is outside \[0.02, 5\]"),
    ]


@pytest.mark.parametrize("case", range(6))
def test_a_batch_that_cannot_write_its_outputs_or_has_a_bad_parameter_stops_before_any_work(
        keypose, cmu_bvh, tmp_path, case):
    args, words = batch_refusals(tmp_path, cmu_bvh[0])[case]
    before = sorted(os.listdir(tmp_path))
    done = run_batch(*args)
    errors = [line for line in done.stderr.splitlines() if line.startswith("keypose:")]
    assert done.returncode == 2, done.stderr
    assert len(errors) == 1 and re.search(words, errors[0]) and errors[0].startswith("keypose: error: "), errors
    assert "Traceback" not in done.stderr and "sampling" not in done.stderr  # nothing was imported or sampled
    assert sorted(os.listdir(tmp_path)) == before


def test_bvh_files_blenders_importer_chokes_on_are_named_by_keyposes_pre_read(keypose, tmp_path):
    takes = tmp_path / "takes"
    takes.mkdir()
    lines = TINY_BVH.splitlines(keepends=True)
    (takes / "no_frames.bvh").write_text("".join(lines[:-2]).replace("Frames: 2", "Frames: 0"))
    (takes / "no_motion.bvh").write_text("".join(lines[:15]))
    (takes / "short_row.bvh").write_text("".join(lines[:-1]) + "0 1 0 0 0\n")
    (takes / "good.bvh").write_text(TINY_BVH)
    report = tmp_path / "report.json"
    done = run_batch("--input", str(takes), "--units", "0.01", "--method", "uniform", "--report", str(report))
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    by_file = {os.path.basename(e["file"]): e for e in json.loads(report.read_text())}
    for name, words in (("no_frames.bvh", "no_frames.bvh: Frames: 0: the file holds no motion"),
                        ("no_motion.bvh", "no_motion.bvh:15: no MOTION section"),
                        ("short_row.bvh", "short_row.bvh:20")):
        assert words in by_file[name]["error"], by_file[name]
        assert [line for line in done.stderr.splitlines() if name in line and "error" in line]
    assert "error" not in by_file["good.bvh"]


def test_a_batch_reports_the_frames_of_the_markers_in_json_and_html(keypose, cmu_bvh, tmp_path):
    report, html = tmp_path / "report.json", tmp_path / "report.html"
    done = run_batch("--input", cmu_bvh[0], "--frame-start", "21", "--frame-end", "260", "--markers",
                     "--report", str(report), "--report-html", str(html))
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(report.read_text())
    assert entry["frames"] and min(entry["frames"]) > 21
    assert sorted({int(f) for f in re.findall(r"frame (\d+)", html.read_text())}) == entry["frames"]


def test_the_operator_names_a_parameter_its_method_does_not_take(bpy, kp, synthetic, capfd):
    """Not refused: the redo panel keeps a parameter set when the method is changed there."""
    capfd.readouterr()
    assert bpy.ops.keypose.detect(method='uniform', tau=0.1, interval=0.5) == {'FINISHED'}
    warnings = [line for line in capfd.readouterr().out.splitlines() if line.startswith("Warning:")]
    assert any("tau is not a parameter of uniform: ignored" in w for w in warnings), warnings
    assert not any("interval" in w for w in warnings)
