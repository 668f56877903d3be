"""The fast sampler against `frame_set`: the same bone positions on every frame, on every kind of
armature the tests can build and on real mocap, and the fall back (with its reason) where the
action alone does not decide the pose."""

import os
import re

import numpy as np
import pytest

ROTATION_MODES = ("QUATERNION", "AXIS_ANGLE", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
INHERIT_SCALE = ("FULL", "FIX_SHEAR", "ALIGNED", "AVERAGE", "NONE", "NONE_LEGACY")
INTERPOLATIONS = ("BEZIER", "LINEAR", "CONSTANT")
ROTATION_PROPS = {"QUATERNION": ("rotation_quaternion", (1, 0, 0, 0)),  # the property, keys around
                  "AXIS_ANGLE": ("rotation_axis_angle", (0.5, 0.2, 0.9, 0.1))}


def assert_agree(kp, obj, frame_start, frame_end):
    """Fast and exact positions equal to 1e-5 of the body's height (its extent over the range)."""
    fast = kp.api.sample(obj, frame_start, frame_end, exact=False)
    exact = kp.api.sample(obj, frame_start, frame_end, exact=True)
    assert fast.names == exact.names and fast.parents == exact.parents
    height = np.ptp(exact.positions.reshape(-1, 3), axis=0).max()
    assert height > 0
    error = np.abs(fast.positions - exact.positions).max()
    assert error <= 1e-5 * height, f"fast sampling off by {error:.3g} (height {height:.3g})"
    return fast


def make_armature(bpy, name, bones):
    """An armature object in the scene; `bones` are (name, head, tail, roll, parent, connect)."""
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode='EDIT')
    for bone, head, tail, roll, parent, connect in bones:
        eb = arm.edit_bones.new(bone)
        eb.head, eb.tail, eb.roll = head, tail, roll
        if parent:
            eb.parent = arm.edit_bones[parent]
            eb.use_connect = connect
    bpy.ops.object.mode_set(mode='OBJECT')
    return obj


CHAIN = [  # a twisted chain: rolls, a connected bone, an offset (unconnected) one and a branch
    ("root", (0, 0, 1.0), (0.1, 0.05, 1.4), 0.3, None, False),
    ("spine", (0.1, 0.05, 1.4), (0.05, -0.1, 1.8), -0.7, "root", True),
    ("arm", (0.3, 0.0, 1.7), (0.7, 0.2, 1.75), 1.2, "spine", False),
    ("hand", (0.7, 0.2, 1.75), (0.9, 0.3, 1.6), 0.0, "arm", True),
    ("leg", (0.1, 0.1, 0.9), (0.15, 0.0, 0.3), 2.0, "root", False),
]


def key_curve(kp, obj, path, index, frames, values, interpolation, group, seed):
    """An F-curve keyed at `frames`, with free handles pulled off their automatic place (so the
    Bézier is a real cubic in time and value) and linear extrapolation on odd seeds."""
    rng = np.random.default_rng(seed)
    fc = kp.actions.new_fcurve(obj, path, index, group)
    fc.keyframe_points.add(len(frames))
    for point, frame, value in zip(fc.keyframe_points, frames, values, strict=True):
        point.co = (frame, value)
        point.interpolation = interpolation
    fc.update()
    for point in fc.keyframe_points:
        point.handle_left_type = point.handle_right_type = 'FREE'
        dx_l, dx_r = rng.uniform(0.2, 3.0, 2)
        dy_l, dy_r = rng.normal(0, 0.5, 2)
        point.handle_left = (point.co[0] - dx_l, point.co[1] + dy_l)
        point.handle_right = (point.co[0] + dx_r, point.co[1] + dy_r)
    if seed % 2:
        fc.extrapolation = 'LINEAR'
    return fc


def animate(kp, owner_obj, target, prop, frames, seed, interpolations=INTERPOLATIONS, scale=1.0, base=None):
    """Key every component of `target.prop` (a pose bone or the object) with random values."""
    rng = np.random.default_rng(seed)
    path = target.path_from_id(prop) if target != owner_obj else prop
    size = len(getattr(target, prop))
    for i in range(size):
        values = (base[i] if base is not None else 0.0) + scale * rng.normal(size=len(frames))
        key_curve(kp, owner_obj, path, i, frames, values, interpolations[(seed + i) % len(interpolations)],
                  getattr(target, "name", "Object"), seed * 10 + i)


KEY_FRAMES = (1, 4, 5, 9, 15)


@pytest.mark.parametrize("mode", ROTATION_MODES)
def test_every_rotation_mode_with_bezier_linear_and_constant_keys(bpy, kp, scene, mode):
    obj = make_armature(bpy, "Chain", CHAIN)
    kp.actions.new_action(obj, "Chain")
    for k, pb in enumerate(obj.pose.bones):
        pb.rotation_mode = mode
        prop, base = ROTATION_PROPS.get(mode, ("rotation_euler", None))
        animate(kp, obj, pb, prop, KEY_FRAMES, seed=k, scale=0.6, base=base)
        if not pb.bone.use_connect:
            animate(kp, obj, pb, "location", KEY_FRAMES, seed=k + 20, scale=0.1)
    # out of the keyed range on both sides, and between keys on a subframe-free grid
    assert_agree(kp, obj, -3, 20)


@pytest.mark.parametrize("inherit_rotation", (True, False))
@pytest.mark.parametrize("inherit_scale", INHERIT_SCALE)
def test_inherit_scale_and_rotation_under_a_sheared_parent(bpy, kp, scene, inherit_scale, inherit_rotation):
    obj = make_armature(bpy, "Scaled", CHAIN)
    kp.actions.new_action(obj, "Scaled")
    for k, name in enumerate(("root", "spine", "arm")):
        pb = obj.pose.bones[name]
        pb.rotation_mode = 'XYZ'
        animate(kp, obj, pb, "rotation_euler", KEY_FRAMES, seed=k, scale=0.5)
        animate(kp, obj, pb, "scale", KEY_FRAMES, seed=k + 30, scale=0.3, base=(1.0, 1.5, 0.7))
    for name in ("spine", "arm", "hand", "leg"):
        bone = obj.data.bones[name]
        bone.inherit_scale = inherit_scale
        bone.use_inherit_rotation = inherit_rotation
    assert_agree(kp, obj, 1, 15)


def test_location_in_parent_space_and_bones_keyed_on_some_frames_only(bpy, kp, scene):
    obj = make_armature(bpy, "Loose", CHAIN)
    kp.actions.new_action(obj, "Loose")
    for bone in obj.data.bones:
        bone.use_local_location = bone.name in ("arm",)
    pbs = obj.pose.bones
    pbs["arm"].location = (0.1, -0.2, 0.05)  # static, never keyed
    pbs["leg"].rotation_mode = 'YZX'
    pbs["leg"].rotation_euler = (0.4, 0.0, -0.3)  # Y keyed only, X and Z stay as set here
    key_curve(kp, obj, pbs["leg"].path_from_id("rotation_euler"), 1, (3, 11), (0.2, -0.8), 'BEZIER', "leg", 3)
    key_curve(kp, obj, pbs["root"].path_from_id("location"), 2, (6, 7), (0.0, 0.3), 'LINEAR', "root", 1)
    for k, name in enumerate(("spine", "leg")):  # spine is connected: Blender ignores its location
        animate(kp, obj, pbs[name], "location", (2, 8, 13), seed=k + 40, scale=0.2)
    animate(kp, obj, pbs["arm"], "rotation_quaternion", (2, 8, 13), seed=42, scale=0.4, base=(1, 0, 0, 0))
    assert_agree(kp, obj, 1, 16)


def test_animated_and_parented_armature_object_in_an_offset_range(bpy, kp, scene):
    empty = bpy.data.objects.new("Carrier", None)
    scene.collection.objects.link(empty)
    kp.actions.new_action(empty, "Carrier")
    empty.rotation_mode = 'ZXY'
    frames = tuple(f + 500 for f in KEY_FRAMES)
    animate(kp, empty, empty, "location", frames, seed=5, scale=0.5)
    animate(kp, empty, empty, "rotation_euler", frames, seed=6, scale=0.4)
    animate(kp, empty, empty, "scale", frames, seed=7, scale=0.2, base=(1.0, 1.3, 0.8))
    obj = make_armature(bpy, "Carried", CHAIN)
    obj.parent = empty
    obj.matrix_parent_inverse = np.array(empty.matrix_world.inverted()).T.tolist()
    obj.delta_location = (0.2, 0.0, -0.1)
    obj.delta_scale = (1.1, 1.0, 0.9)
    obj.rotation_mode = 'QUATERNION'
    obj.delta_rotation_quaternion = (0.9, 0.1, 0.3, 0.0)
    kp.actions.new_action(obj, "Carried")
    animate(kp, obj, obj, "rotation_quaternion", frames, seed=8, scale=0.3, base=(1, 0, 0, 0))
    animate(kp, obj, obj, "location", frames, seed=9, scale=0.5)
    for k, pb in enumerate(obj.pose.bones):
        pb.rotation_mode = 'QUATERNION'
        animate(kp, obj, pb, "rotation_quaternion", frames, seed=k + 50, scale=0.4, base=(1, 0, 0, 0))
    fast = assert_agree(kp, obj, 497, 520)
    assert kp.api.fastsample.armature_model(obj, 497, 520)[0].object_parent.shape == (24, 4, 4)
    assert fast.n_frames == 24


def test_fcurve_evaluation_matches_blender_between_and_beyond_keys(bpy, kp, scene):
    obj = make_armature(bpy, "Curves", CHAIN[:1])
    kp.actions.new_action(obj, "Curves")
    frames = np.linspace(-4.0, 20.0, 337)  # subframes: the Bézier is solved for time, not only keyed
    for k, interpolation in enumerate(INTERPOLATIONS * 2):
        values = np.random.default_rng(k).normal(size=5)
        path = ("location", "scale")[k // 3]
        fc = key_curve(kp, obj, path, k % 3, KEY_FRAMES, values, interpolation, "Object", k)
        mixed = [fc.keyframe_points[i] for i in (1, 3)]
        for point in mixed:
            point.interpolation = INTERPOLATIONS[(k + 1) % 3]
        blender = np.array([fc.evaluate(f) for f in frames])
        ours = kp.api.sampling.evaluate(fc, frames)
        np.testing.assert_allclose(ours, blender, atol=2e-5 * (1 + np.abs(blender).max()))


def test_a_curve_of_one_key_is_read(bpy, kp, scene):
    obj = make_armature(bpy, "One", CHAIN[:1])
    kp.actions.new_action(obj, "One")
    fc = key_curve(kp, obj, "location", 0, [3.0], [0.25], "BEZIER", "Object", 0)
    assert kp.api.sampling.read_co(fc).tolist() == [[3.0, 0.25]]


@pytest.fixture(scope="module")
def mocap_paths(mocap):
    return {
        "bvh": [os.path.join(mocap, "cmu_bvh", f"cgspeed_max_131_0{n}.bvh") for n in (1, 3)],
        "amc": [(os.path.join(mocap, "hdm05", "HDM_bd_hopBothLegs1hops_001_120.amc"),
                 os.path.join(mocap, "hdm05", "HDM_bd.asf")),
                (os.path.join(mocap, "cmu_mocap6", "amc", "13_29_first600.amc"),
                 os.path.join(mocap, "cmu_mocap6", "asf", "13.asf"))],
    }


@pytest.mark.parametrize("which", (0, 1))
def test_bvh_through_blenders_importer(bpy, kp, scene, mocap_paths, which):
    path = mocap_paths["bvh"][which]
    assert bpy.ops.import_anim.bvh(filepath=path, global_scale=0.0254 / 0.45, update_scene_fps=True,
                                   update_scene_duration=True) == {'FINISHED'}
    obj = bpy.context.active_object
    start, end = kp.api.frame_range(obj)
    assert {pb.rotation_mode for pb in obj.pose.bones} - {"QUATERNION"}  # the file's Euler orders
    fast = assert_agree(kp, obj, start, end)
    assert fast.n_frames == end - start + 1 > 900


@pytest.mark.parametrize("which", (0, 1))
def test_asf_amc_through_our_importer(bpy, kp, scene, mocap_paths, which):
    amc, asf = mocap_paths["amc"][which]
    obj, _ = kp.importer.import_amc(bpy.context, amc, asf, frame_start=11)
    start, end = kp.api.frame_range(obj)
    assert start == 11
    assert_agree(kp, obj, start, end)


# -- falling back


@pytest.fixture
def chain(bpy, kp, scene):
    obj = make_armature(bpy, "Chain", CHAIN)
    kp.actions.new_action(obj, "Chain")
    for k, pb in enumerate(obj.pose.bones):
        animate(kp, obj, pb, "rotation_quaternion", KEY_FRAMES, seed=k, scale=0.4, base=(1, 0, 0, 0))
    return obj


def assert_falls_back(kp, obj, reason):
    warnings = []
    motion = kp.api.sample(obj, 1, 15, warnings=warnings)
    exact = kp.api.sample(obj, 1, 15, exact=True)
    assert np.array_equal(motion.positions, exact.positions)
    assert len(warnings) == 1 and "frame by frame" in warnings[0] and reason in warnings[0]
    with pytest.raises(kp.api.fastsample.NotExact, match=re.escape(reason)) as refused:
        kp.api.sample(obj, 1, 15, exact=False)
    assert refused.value.reason in warnings[0]


def test_fast_by_default_and_no_warning_when_exact(bpy, kp, chain):
    warnings = []
    motion = kp.api.sample(chain, 1, 15, warnings=warnings)
    assert warnings == []
    np.testing.assert_array_equal(kp.api.sample(chain, 1, 15, exact=False).positions, motion.positions)
    assert_agree(kp, chain, 1, 15)
    assert motion.n_frames == 15


def test_a_bone_constraint_falls_back(bpy, kp, chain):
    constraint = chain.pose.bones["arm"].constraints.new('COPY_ROTATION')
    constraint.target = chain
    constraint.subtarget = "leg"
    assert_falls_back(kp, chain, "bone 'arm' has a constraint")
    constraint.mute = True
    assert_agree(kp, chain, 1, 15)


def test_an_object_constraint_falls_back(bpy, kp, chain):
    chain.constraints.new('LIMIT_LOCATION')
    assert_falls_back(kp, chain, "the object has a constraint")


def test_a_driver_falls_back(bpy, kp, chain):
    fc = chain.pose.bones["hand"].driver_add("rotation_quaternion", 1)
    fc.driver.expression = "frame / 30"
    assert_falls_back(kp, chain, "has a driver on 'pose.bones[\"hand\"].rotation_quaternion'")


def test_an_nla_strip_falls_back_and_a_muted_one_does_not(bpy, kp, chain):
    action = chain.animation_data.action
    track = chain.animation_data.nla_tracks.new()
    strip = track.strips.new("Pushed", 1, action)
    assert_falls_back(kp, chain, f"NLA strip {strip.name!r}")
    track.mute = True
    assert_agree(kp, chain, 1, 15)


def test_an_fcurve_modifier_falls_back(bpy, kp, chain):
    action, slot = kp.actions.object_action(chain)
    kp.actions.action_fcurves(action, slot)[0].modifiers.new('NOISE')
    assert_falls_back(kp, chain, "has a modifier (noise)")


def test_detect_reports_the_fall_back(bpy, kp, synthetic):
    obj, _, _ = synthetic
    assert kp.api.detect(obj, "energy", tau=0.2).warnings == []
    obj.pose.bones[0].constraints.new('LIMIT_ROTATION')
    warnings = kp.api.detect(obj, "energy", tau=0.2).warnings
    assert any("frame by frame" in w and "constraint" in w for w in warnings)


def test_rest_position_falls_back(bpy, kp, chain):
    chain.data.pose_position = 'REST'
    assert_falls_back(kp, chain, "the armature shows its rest position")
