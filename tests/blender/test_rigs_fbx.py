"""A rig through FBX maps as it does from BVH: Blender's FBX export and import convert the axes
and units and add end bones, and the body points and key poses must stay the same."""

import importlib

import numpy as np


def _fbx_copy(bpy, obj, tmp_path):
    """`obj` exported to FBX and imported back: the new armature (names kept, end bones added)."""
    path = str(tmp_path / "rig.fbx")
    bpy.ops.object.select_all(action='DESELECT')
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.export_scene.fbx(filepath=path, use_selection=True, object_types={'ARMATURE'},
                                    global_scale=0.01, apply_unit_scale=False, axis_forward='Z', axis_up='Y',
                                    add_leaf_bones=True, bake_anim=True) == {'FINISHED'}
    before = set(bpy.data.objects)
    assert bpy.ops.import_scene.fbx(filepath=path, global_scale=1.0, axis_forward='Z', axis_up='Y',
                                    use_anim=True, automatic_bone_orientation=True) == {'FINISHED'}
    return next(o for o in set(bpy.data.objects) - before if o.type == 'ARMATURE')


def test_an_armature_through_fbx_maps_and_detects_like_the_bvh(bpy, kp, keypose, bvh_armature, tmp_path):
    fbx = _fbx_copy(bpy, bvh_armature, tmp_path)
    assert len(fbx.data.bones) > len(bvh_armature.data.bones)  # the exporter's end bones
    assert abs(fbx.matrix_world.to_scale()[0] - 0.01) < 1e-6  # the FBX unit scale, kept on the object
    sc = bpy.context.scene
    start, end = sc.frame_start, min(sc.frame_end, sc.frame_start + 299)
    bvh, fbx_motion = kp.api.sample(bvh_armature, start, end), kp.api.sample(fbx, start, end)
    same_bones = [fbx_motion.names.index(n) for n in bvh.names]
    # the same motion at a hundredth of the size, to the precision of FBX's baked keys
    assert np.abs(bvh.positions - 100 * fbx_motion.positions[:, same_bones]).max() < 0.01
    for method in kp.detectors.DETECTORS:
        from_bvh = kp.api.detect(bvh_armature, method, start, end)
        from_fbx = kp.api.detect(fbx, method, start, end)
        assert from_fbx.body_points == from_bvh.body_points, method
        if method in ("semantic", "xiao", "uniform"):  # gong and energy turn on sub-millimetre noise
            assert list(from_fbx.frames) == list(from_bvh.frames), method
    panels = importlib.import_module(keypose.__name__ + ".ui.panels")
    rest = panels.rest_mapping(fbx)
    assert rest.points["knee_l"] == "LeftKnee" and rest.points["hand_r"] == "RightWrist"
    assert rest.evidence["knee_l"] == "both"
    assert panels.mapping_label(rest, "knee_l", "") == "LeftKnee (both)"
