"""A core `Rig` (read from ASF/AMC, or made by `core.synth`) as a Blender armature and action.

Bones get the rig's rest heads and tails with roll 0. The rig's rotations are relative to a
rest frame equal to the world frame; a pose bone's rotation is relative to its own rest frame
R (Y along the bone), so the key written is the conjugate Rᵀ·L·R. Root bones also get the
location that moves their head along the rig's root path. Then the posed heads are the rig's
forward kinematics, which the tests check to 1e-5 m.
"""

import os

import bpy
import numpy as np

from ..core.io import read_rig
from ..core.rotations import quaternion_continuity
from . import writing
from .actions import new_action, new_fcurve

STUB_LENGTH = 0.05  # metres: a tail for bones the rig gives no length (Blender drops those)


def matrices_to_quaternions(m):
    """Unit quaternions (..., 4) as (w, x, y, z) of rotation matrices (..., 3, 3).

    From whichever of w, x, y, z is largest, so no division is by a small number.
    """
    m = np.asarray(m, dtype=np.float64)
    d0, d1, d2 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    squares = np.stack([1 + d0 + d1 + d2, 1 + d0 - d1 - d2, 1 - d0 + d1 - d2, 1 - d0 - d1 + d2], axis=-1)
    big = np.argmax(squares, axis=-1)
    r = 0.5 * np.sqrt(np.maximum(np.take_along_axis(squares, big[..., None], -1)[..., 0], 1e-300))
    f = 0.25 / r
    a, b, c = m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]
    s01, s02, s12 = m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]
    candidates = np.stack([
        np.stack([r, a * f, b * f, c * f], axis=-1),
        np.stack([a * f, r, s01 * f, s02 * f], axis=-1),
        np.stack([b * f, s01 * f, r, s12 * f], axis=-1),
        np.stack([c * f, s02 * f, s12 * f, r], axis=-1),
    ], axis=-2)
    q = np.take_along_axis(candidates, big[..., None, None], -2)[..., 0, :]
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def build_armature(context, rig, name, frame_start=1, update_scene=True):
    """A new armature object playing `rig` from `frame_start`, linked to the scene and active.

    `update_scene` sets the scene's frame rate to the rig's and extends its frame range to the
    clip, as Blender's BVH importer does when asked.
    """
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    (context.collection or context.scene.collection).objects.link(obj)
    if context.object is not None and context.object.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    for other in context.view_layer.objects.selected:
        other.select_set(False)
    context.view_layer.objects.active = obj
    obj.select_set(True)
    names = _add_bones(obj, rig)
    for pb in obj.pose.bones:
        pb.rotation_mode = 'QUATERNION'
    _add_action(obj, rig, names, name, frame_start)
    if update_scene:
        scene = context.scene
        scene.render.fps = max(1, int(round(rig.fps)))
        scene.render.fps_base = scene.render.fps / rig.fps
        scene.frame_end = max(scene.frame_end, frame_start + rig.n_frames - 1)
    return obj


def _add_bones(obj, rig):
    """Edit bones from the rig's rest pose; the bone names Blender gave (it may shorten them)."""
    heads = np.asarray(rig.rest_heads, dtype=np.float64)
    tails = np.array(rig.rest_tails, dtype=np.float64)
    short = np.linalg.norm(tails - heads, axis=1) < 1e-3
    tails[short] = heads[short] + (0.0, 0.0, STUB_LENGTH)
    bpy.ops.object.mode_set(mode='EDIT')
    edit_bones = obj.data.edit_bones
    made = []
    for j, name in enumerate(rig.names):
        eb = edit_bones.new(name)
        eb.head, eb.tail, eb.roll = heads[j], tails[j], 0.0
        made.append(eb)
    for j, p in enumerate(rig.parents):
        if p >= 0:
            made[j].parent = made[p]
            made[j].use_connect = bool(np.allclose(tails[p], heads[j], atol=1e-9))
    names = [eb.name for eb in made]
    bpy.ops.object.mode_set(mode='OBJECT')
    return names


def _add_action(obj, rig, names, action_name, frame_start):
    new_action(obj, action_name)
    frames = frame_start + np.arange(rig.n_frames)
    heads = np.asarray(rig.rest_heads, dtype=np.float64)
    for j, name in enumerate(names):
        bone = obj.data.bones[name]
        pb = obj.pose.bones[name]
        rest = np.array(bone.matrix_local)[:3, :3]
        basis = rest.T @ rig.local_rotations[:, j] @ rest
        channels = [("rotation_quaternion", quaternion_continuity(matrices_to_quaternions(basis)))]
        if rig.parents[j] < 0:
            channels.append(("location", (rig.root_positions - heads[0]) @ rest))
        for attribute, values in channels:
            path = pb.path_from_id(attribute)
            for k in range(values.shape[1]):
                fc = new_fcurve(obj, path, k, name)
                writing.rekey(fc, frames, values[:, k], interpolation='LINEAR')



def import_amc(context, amc_path, asf_path=None, frame_start=1, units=None):
    """An armature playing an Acclaim motion: (object, the reader's warnings).

    Without `asf_path` the core finds the skeleton beside the .amc; `units` (metres per file
    unit) is guessed when None.
    """
    rig = read_rig(amc_path, asf=asf_path, units=units)
    name = os.path.splitext(os.path.basename(amc_path))[0]
    return build_armature(context, rig, name, frame_start), list(rig.warnings)
