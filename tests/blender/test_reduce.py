"""Reduction to keyframes in Blender: the bound holds as Blender plays the result (frame_set), on
real clips through Blender's BVH importer and our ASF/AMC importer; every key is on a kept frame;
the original action is untouched; planted feet stay planted; every kind of channel is fitted."""

import importlib
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="session")
def core(kp):
    """The installed extension's core module of a name: core("reduce") is its core.reduce."""
    return lambda name: importlib.import_module(kp.api.__name__.replace("keypose_addon.api", f"core.{name}"))


def keyframes(kp, obj, action):
    """{(data path, index): every attribute of every key} of an action, to compare."""
    found = {}
    for fc in kp.actions.action_fcurves(action, kp.actions.object_action(obj)[1]):
        n = len(fc.keyframe_points)
        data = []
        for attribute, size in (("co", 2), ("handle_left", 2), ("handle_right", 2), ("interpolation", 1),
                                ("handle_left_type", 1), ("handle_right_type", 1)):
            buf = np.empty(n * size, dtype=np.float64 if size == 2 else np.int32)
            fc.keyframe_points.foreach_get(attribute, buf)
            data.append(buf.astype(np.float64))
        found[(fc.data_path, fc.array_index)] = np.concatenate(data)
    return found


def same_keys(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def played_error_cm(kp, obj, original, first, last):
    """(T, J) joint error of what Blender plays now (frame_set, always exact) against `original`."""
    played = kp.api.sample(obj, first, last, exact=True)
    return np.linalg.norm(played.positions - original.positions, axis=2) * 100.0


def check_keys_on_kept_frames(kp, obj, source_action, report):
    """Every F-curve of the reduced action: keys only on kept frames (both ends always), Bézier
    with free fitted handles, the original's value on each key; some channels skip kept frames."""
    kept = report["frames_kept"]
    slot = kp.actions.object_action(obj)[1]
    sources = {(fc.data_path, fc.array_index): fc for fc in kp.actions.action_fcurves(source_action, slot)}
    fcurves = kp.actions.action_fcurves(obj.animation_data.action, slot)
    assert len(fcurves) == len(sources)
    counts = []
    for fc in fcurves:
        frames = [round(p.co[0]) for p in fc.keyframe_points]
        assert set(frames) <= set(kept) and frames[0] == kept[0] and frames[-1] == kept[-1]
        assert {p.interpolation for p in fc.keyframe_points} == {'BEZIER'}
        assert {p.handle_left_type for p in fc.keyframe_points} == {'FREE'}
        source = sources[(fc.data_path, fc.array_index)]
        for f in frames[::7]:
            delta = fc.evaluate(f) - source.evaluate(f)
            if fc.data_path.endswith("rotation_euler"):
                delta = math.remainder(delta, 2 * math.pi)
            assert abs(delta) < 1e-5
        counts.append(len(frames))
    assert min(counts) < len(kept) and report["keys_after"] == sum(counts) < len(fcurves) * len(kept)


def test_the_bound_holds_as_blender_plays_a_cmu_bvh(bpy, kp, bvh_armature):
    obj = bvh_armature
    source = obj.animation_data.action
    before = keyframes(kp, obj, source)
    keyposes = kp.api.detect(obj, "energy")
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    report = kp.api.reduce(obj, keyposes, max_error_cm=1.0)
    errors = played_error_cm(kp, obj, original, first, last)
    assert errors.max() <= 1.0 and report["warnings"] == []
    assert report["max_error_cm"] == pytest.approx(errors.max(), abs=1e-4)
    assert report["mean_error_cm"] == pytest.approx(errors.mean(), abs=1e-4)
    assert set(kp.api.scene_frames(keyposes)) <= set(report["frames_kept"])
    assert len(report["frames_kept"]) < 0.1 * (last - first + 1)
    check_keys_on_kept_frames(kp, obj, source, report)
    assert source.use_fake_user and same_keys(keyframes(kp, obj, source), before)  # the original is untouched


def test_the_bound_holds_on_hdm05_through_our_importer(bpy, kp, scene, mocap):
    amc = os.path.join(mocap, "hdm05", "HDM_bd_kickLFront1Reps_001_120.amc")
    obj, _ = kp.importer.import_amc(bpy.context, amc)
    source = obj.animation_data.action
    before = keyframes(kp, obj, source)
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    for bound in (2.0, 0.5):
        kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
        report = kp.api.reduce(obj, kp.api.detect(obj, "energy"), max_error_cm=bound)
        assert played_error_cm(kp, obj, original, first, last).max() <= bound
        check_keys_on_kept_frames(kp, obj, source, report)
    assert same_keys(keyframes(kp, obj, source), before)


def test_key_poses_only_and_a_number_of_frames(bpy, kp, bvh_armature):
    obj = bvh_armature
    source = obj.animation_data.action
    keyposes = kp.api.detect(obj, "energy")
    first, last = kp.api.frame_range(obj)
    only = kp.api.reduce(obj, keyposes)
    assert only["frames_kept"] == sorted({first, last, *kp.api.scene_frames(keyposes)})
    check_keys_on_kept_frames(kp, obj, source, only)
    for wanted, asked in ((60, {"n_frames": 60}), (round(0.05 * (last - first + 1)), {"ratio": 0.05})):
        kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
        report = kp.api.reduce(obj, keyposes, **asked)
        assert len(report["frames_kept"]) == wanted and report["mean_error_cm"] < only["mean_error_cm"]
    with pytest.raises(kp.errors.KeyposeError, match="one of"):
        kp.api.reduce(obj, keyposes, max_error_cm=1.0, ratio=0.1)
    with pytest.raises(kp.errors.KeyposeError, match="ratio"):
        kp.api.reduce(obj, keyposes, ratio=1.5)


def action_settings(kp, obj, action):
    """What a copy of an action must carry besides its keys (and the original it records)."""
    curves = [(fc.data_path, fc.array_index, fc.group.name if fc.group else "", fc.extrapolation, fc.mute,
               fc.hide, fc.lock) for fc in kp.actions.action_fcurves(action, kp.actions.object_action(obj)[1])]
    properties = {k: v for k, v in action.items() if k != "keypose_original"}
    return (curves, [(m.name, m.frame) for m in action.pose_markers], properties,
            action.use_frame_range, tuple(action.frame_range))


def test_the_copy_carries_all_but_the_keys_and_gives_what_a_full_copy_gives(bpy, kp, bvh_armature):
    """The reduced copy is built without the original's keys (an hour of them is 3 GB), yet it
    is the action a full copy would be: curves, groups, settings, markers, properties, keys."""
    obj = bvh_armature
    source = obj.animation_data.action
    fcurves = kp.actions.action_fcurves(source, kp.actions.object_action(obj)[1])
    fcurves[3].mute, fcurves[4].extrapolation, fcurves[5].lock = True, 'LINEAR', True
    source.pose_markers.new("contact").frame = 40
    source["take"] = "131_03"
    expected = action_settings(kp, obj, source)
    keyposes = kp.api.detect(obj, "energy")
    first, last = kp.api.frame_range(obj)
    thin = kp.api.reduce(obj, keyposes)
    assert action_settings(kp, obj, obj.animation_data.action) == expected
    thin_keys = keyframes(kp, obj, obj.animation_data.action)
    kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
    assert kp.actions.copy_without_keys(obj, source, kp.actions.object_action(obj)[1], "x", first + 1, last) is None
    kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
    kp.actions.new_fcurve(obj, '["unused"]', 0, "")  # a curve with no keys: only a full copy keeps it
    before = keyframes(kp, obj, source)
    full = kp.api.reduce(obj, keyposes)
    full_keys = keyframes(kp, obj, obj.animation_data.action)
    assert len(full_keys.pop(('["unused"]', 0))) == 0
    assert same_keys(full_keys, thin_keys) and full["keys_after"] == thin["keys_after"]
    assert same_keys(keyframes(kp, obj, source), before)


def foot_error_in_contacts(kp, obj, original, report, first, last):
    """The largest distance (cm) of a contact's foot from where the original plants it."""
    errors = played_error_cm(kp, obj, original, first, last)
    names = list(original.names)
    mapping = kp.skeleton.map_body_points(original.names, original.parents, required=())
    return max(errors[c["start"] - first:c["end"] - first + 1, names.index(mapping[c["point"]])].max()
               for c in report["contacts"])


def test_planted_feet_of_a_walk_stay_planted(bpy, kp, scene, mocap, core):
    path = os.path.join(mocap, "cmu_bvh", "cgspeed_max_131_01.bvh")  # start, walk, stop
    bpy.ops.import_anim.bvh(filepath=path, global_scale=0.0254 / 0.45, update_scene_fps=True,
                            update_scene_duration=True)
    obj = bpy.context.active_object
    source = obj.animation_data.action
    keyposes = kp.api.detect(obj, "energy")
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    slides = kp.api.reduce(obj, keyposes)
    kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
    planted = kp.api.reduce(obj, keyposes, keep_contacts=True)
    steps = [c for c in planted["contacts"] if c["point"] == "foot_l"]
    assert len(steps) >= 4 and slides["contacts"] == []
    for c in planted["contacts"]:  # the contacts' ends are keys
        assert {c["start"], c["end"]} <= set(planted["frames_kept"])
    assert foot_error_in_contacts(kp, obj, original, planted, first, last) <= core("contacts").CONTACT_ERROR_CM
    kp.actions.assign_action(obj, bpy.data.actions[slides["action"]], kp.actions.object_action(obj)[1])
    assert foot_error_in_contacts(kp, obj, original, planted, first, last) > 2 * core("contacts").CONTACT_ERROR_CM
    kp.actions.assign_action(obj, source, kp.actions.object_action(obj)[1])
    bounded = kp.api.reduce(obj, keyposes, keep_contacts=True, max_error_cm=0.5)
    assert foot_error_in_contacts(kp, obj, original, bounded, first, last) <= 0.5


def test_every_kind_of_channel_is_fitted(bpy, kp, synthetic, core):
    obj, rig, _ = synthetic
    bound = 0.5
    frames = np.arange(1, rig.n_frames + 1)
    t = frames / rig.fps
    elbow, head = obj.pose.bones["LeftElbow"], obj.pose.bones["Head"]
    head.rotation_mode = 'XYZ'
    obj["weight"] = 0.0
    reach = (elbow.bone.head_local - obj.pose.bones["LeftWrist"].bone.head_local).length
    curves = {  # (data path, index): values, and how far it may deviate
        (elbow.path_from_id("scale"), 1): (1 + 0.2 * np.sin(2 * t), bound / 100 / reach),
        (head.path_from_id("rotation_euler"), 2): (4 * np.pi * t / t[-1], bound / 100 / head.bone.length),
        ('["weight"]', 0): (np.cos(0.5 * t), None),  # a custom property: moves no joint
    }
    for (path, index), (values, _) in curves.items():
        fc = kp.actions.new_fcurve(obj, path, index, "Extra")
        kp.writing.rekey(fc, frames, values, interpolation='LINEAR')
    source = obj.animation_data.action
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    report = kp.api.reduce(obj, kp.api.detect(obj, "energy"), max_error_cm=bound)
    assert played_error_cm(kp, obj, original, first, last).max() <= bound
    check_keys_on_kept_frames(kp, obj, source, report)
    slot = kp.actions.object_action(obj)[1]
    fcurves = kp.actions.action_fcurves(obj.animation_data.action, slot)
    reduced = {(fc.data_path, fc.array_index): fc for fc in fcurves}
    for key, (values, allowed) in curves.items():
        fc = reduced[key]
        played = np.array([fc.evaluate(float(f)) for f in frames])
        allowed = allowed or core("reduce").RELATIVE_TOLERANCE * np.ptp(values)
        assert np.abs(played - values).max() <= allowed * 1.001  # follows the original between keys
        assert len(fc.keyframe_points) < 0.5 * len(report["frames_kept"])  # a smooth curve: few keys


def test_quaternion_signs_do_not_matter(bpy, kp, synthetic):
    obj, _, _ = synthetic
    source = obj.animation_data.action
    slot = kp.actions.object_action(obj)[1]
    keyposes = kp.api.detect(obj, "energy")

    def reduced_keys():
        kp.api.reduce(obj, keyposes, max_error_cm=0.5)
        keys = keyframes(kp, obj, obj.animation_data.action)
        kp.actions.assign_action(obj, source, slot)
        return keys

    plain = reduced_keys()
    for fc in kp.actions.action_fcurves(source, slot):
        if fc.data_path.endswith(('"Hips"].rotation_quaternion', '"Spine"].rotation_quaternion')):
            co = np.empty(2 * len(fc.keyframe_points))
            fc.keyframe_points.foreach_get("co", co)
            co[3::4] *= -1  # the same rotations, the sign flipped on every other frame
            fc.keyframe_points.foreach_set("co", co)
            fc.update()
    assert same_keys(reduced_keys(), plain)


def test_a_rig_the_fast_model_cannot_pose_still_holds_the_bound(bpy, kp, synthetic):
    obj, _, _ = synthetic
    constraint = obj.pose.bones["LeftElbow"].constraints.new('LIMIT_ROTATION')
    constraint.use_limit_x, constraint.max_x = True, 0.2
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    report = kp.api.reduce(obj, kp.api.detect(obj, "energy"), max_error_cm=1.0)
    assert played_error_cm(kp, obj, original, first, last).max() <= 1.0
    assert any("estimated" in w and "constraint" in w for w in report["warnings"])


def test_automatic_handles_of_the_baseline_are_blenders(bpy, kp, synthetic, core):
    obj, _, _ = synthetic
    rng = np.random.default_rng(4)
    frames = np.sort(rng.choice(np.arange(1, 300), 25, replace=False)).astype(float)
    values = np.cumsum(rng.normal(size=25))
    fc = kp.actions.new_fcurve(obj, obj.pose.bones["Head"].path_from_id("location"), 0, "Head")
    fc.auto_smoothing = 'NONE'  # what the baseline models (not 'CONT_ACCEL', which solves for all keys)
    kp.writing.rekey(fc, frames, values)  # AUTO_CLAMPED, as Blender computes them
    left, right = core("bezier").auto_clamped_handles(frames, values)
    ours = np.concatenate([left, right], axis=1)
    blenders = np.array([(*p.handle_left, *p.handle_right) for p in fc.keyframe_points])
    assert np.abs(ours - blenders).max() < 1e-4


def test_the_operator_and_the_batch_job_take_the_same_choices(bpy, kp, synthetic, tmp_path):
    obj, rig, _ = synthetic
    assert bpy.ops.keypose.detect(method="energy") == {'FINISHED'}
    assert bpy.ops.keypose.reduce(reduce_mode='FRAMES', reduce_frames=30) == {'FINISHED'}
    assert obj.keypose.frames_kept == 30
    kp.actions.assign_action(obj, bpy.data.actions[obj.keypose.action], kp.actions.object_action(obj)[1])
    assert bpy.ops.keypose.reduce(reduce_mode='ERROR', max_error_cm=0.5, keep_contacts=True) == {'FINISHED'}
    assert obj.keypose.max_error_cm <= 0.5 and obj.keypose.frames_kept > 2
    report = tmp_path / "report.json"
    done = subprocess.run([sys.executable, os.path.join(ROOT, "keypose_addon", "batch.py"), "--", "--demo",
                           "--max-error-cm", "0.5", "--keep-contacts", "--report", str(report)],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(report.read_text())
    assert entry["max_error_cm"] <= 0.5 and entry["frames_kept"][0] == 1
    done = subprocess.run([sys.executable, os.path.join(ROOT, "keypose_addon", "batch.py"), "--", "--demo",
                           "--frames", "20", "--ratio", "0.1"], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ))
    assert done.returncode != 0 and "not allowed with" in done.stderr


def test_keys_blender_plays_otherwise_than_modelled_are_measured_and_fixed(bpy, kp, synthetic, monkeypatch):
    """The safety net: one curve's keys are written LINEAR (the model fits Béziers), so Blender
    plays the first result outside the bound; the measured errors are keyed away until what
    Blender plays (frame_set) is within it."""
    obj = synthetic[0]
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    fcurves = kp.actions.action_fcurves(*kp.actions.object_action(obj))
    moving = [fc for fc in fcurves if "rotation" in fc.data_path and '"Hips"' not in fc.data_path]
    chosen = max(moving, key=lambda fc: np.ptp(kp.api.sampling.read_co(fc)[:, 1]))
    chosen = (chosen.data_path, chosen.array_index)
    real, writes = kp.writing.rekey, []

    def rekey(fc, frames, values, interpolation='BEZIER', *args, **kwargs):
        if (fc.data_path, fc.array_index) == chosen:
            writes.append(len(frames))
            interpolation = 'LINEAR'
        return real(fc, frames, values, interpolation, *args, **kwargs)

    monkeypatch.setattr(kp.writing, "rekey", rekey)
    report = kp.api.reduce(obj, kp.api.detect(obj, "energy"), max_error_cm=1.0)
    errors = played_error_cm(kp, obj, original, first, last)
    assert len(writes) > 1 and writes[-1] > writes[0]  # measured over the bound, keyed more, written again
    assert errors.max() <= 1.0 and report["warnings"] == []
    assert report["max_error_cm"] == pytest.approx(errors.max(), abs=1e-4)


def test_errors_are_centimetres_of_the_real_world(bpy, kp, synthetic):
    """In a scene of 0.01 m units the rig is 100 times smaller in the world: the error reported
    is what Blender plays times the unit scale, and the bound is met in true centimetres."""
    obj = synthetic[0]
    source, slot = kp.actions.object_action(obj)
    first, last = kp.api.frame_range(obj)
    original = kp.api.sample(obj, first, last, exact=True)
    keyposes = kp.api.detect(obj, "energy")
    metres = kp.api.reduce(obj, keyposes, max_error_cm=0.5)
    kp.actions.assign_action(obj, source, slot)
    bpy.context.scene.unit_settings.scale_length = 0.01
    try:
        small = kp.api.reduce(obj, keyposes, max_error_cm=0.5)
        units = played_error_cm(kp, obj, original, first, last)  # cm of Blender units
    finally:
        bpy.context.scene.unit_settings.scale_length = 1.0
    assert small["max_error_cm"] == pytest.approx(0.01 * units.max(), abs=1e-5)
    assert small["max_error_cm"] <= 0.5 < units.max()
    assert len(small["frames_kept"]) < len(metres["frames_kept"])
