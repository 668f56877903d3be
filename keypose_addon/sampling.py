"""Blender data in: the world positions of an armature's bone heads over a frame range.

The exact way: `scene.frame_set` per frame, so constraints, drivers and the NLA act as they do
on screen, then read every pose bone's head (armature space) and apply the object's world
matrix. Positions are real metres, Z up: Blender units times the scene's unit scale
(`metres_per_unit`), so a scene set up in centimetres (unit scale 0.01) measures what a metre
scene does.
"""

import bpy
import numpy as np

from ..core.errors import MotionError
from ..core.motion import Motion
from .actions import frame_range, missing_action, object_action

MAX_FRAMES = 1_000_000  # over 2 hours at 120 fps: a longer range is a mistake, not a take


def metres_per_unit(scene):
    """Real metres in one Blender unit: the scene's unit scale (Blender's unit system 'NONE'
    shows raw units, and a unit is then a metre, as Blender's FBX exporter takes it)."""
    units = scene.unit_settings
    return 1.0 if units.system == 'NONE' else float(units.scale_length)


def in_metres(positions, scene):
    """`positions` in Blender units, scaled in place to real metres (see `metres_per_unit`)."""
    scale = metres_per_unit(scene)
    if scale != 1.0:
        positions *= scale
    return positions


def rest_heads(obj, names, scene):
    """(J, 3) the bone heads of `names` in the rest pose, where the object stands now, in real
    metres: the character's own up (`core.motion.upright`)."""
    heads = np.array([obj.data.bones[n].head_local for n in names], dtype=np.float64).reshape(-1, 3)
    world = np.array(obj.matrix_world)
    return in_metres(heads @ world[:3, :3].T + world[:3, 3], scene)


def require_armature(obj):
    if obj is None or obj.type != 'ARMATURE':
        name = "nothing" if obj is None else f"{obj.name!r} ({obj.type.lower()})"
        raise MotionError(f"key poses need an armature; the object is {name}")


def bone_hierarchy(obj):
    """(names, parents) of the armature's bones, every parent listed before its children."""
    bones = obj.data.bones
    order = []
    stack = [b for b in reversed(bones) if b.parent is None]
    while stack:
        bone = stack.pop()
        order.append(bone.name)
        stack.extend(reversed(bone.children))
    index = {name: i for i, name in enumerate(order)}
    parents = tuple(-1 if bones[n].parent is None else index[bones[n].parent.name] for n in order)
    return tuple(order), parents


def action_frame_range(obj):
    """The first and last frame of the action that animates `obj` (`actions.frame_range`)."""
    action, slot = object_action(obj)
    if action is None:
        raise MotionError(missing_action(obj, "to find key poses in"))
    start, end = frame_range(action, slot)
    return int(round(start)), int(round(end))


def sample_exact(obj, frame_start, frame_end, progress=None):
    """Motion of `obj`'s bone heads on the frames frame_start..frame_end (both included).

    The scene's current frame is restored afterwards. `progress` is an optional
    bpy_extras ProgressReport, stepped as the frames are played.
    """
    require_armature(obj)
    scene = bpy.context.scene
    if scene.objects.get(obj.name) != obj:
        raise MotionError(f"{obj.name} is not in the scene {scene.name!r}, so it cannot be played")
    if frame_end < frame_start:
        raise MotionError(f"{obj.name}: empty frame range {frame_start}..{frame_end}")
    if frame_end - frame_start >= MAX_FRAMES:
        raise MotionError(f"{obj.name}: frames {frame_start}..{frame_end} are more than {MAX_FRAMES} "
                          "frames; give a shorter frame range")
    names, parents = bone_hierarchy(obj)
    if not names:
        raise MotionError(f"{obj.name}: the armature has no bones")
    pose_bones = obj.pose.bones
    pose_index = {pb.name: i for i, pb in enumerate(pose_bones)}
    order = np.array([pose_index[name] for name in names])
    heads = np.empty(len(pose_bones) * 3, dtype=np.float32)
    frames = range(frame_start, frame_end + 1)
    positions = np.empty((len(frames), len(names), 3))
    restore = scene.frame_current, scene.frame_subframe
    chunk = max(1, len(frames) // 10)  # progress in tenths: a line per frame would flood a batch log
    if progress:
        progress.enter_substeps(len(frames), f"sampling {obj.name}, frames {frame_start}..{frame_end}")
    try:
        for i, frame in enumerate(frames):
            scene.frame_set(frame)
            pose_bones.foreach_get("head", heads)
            world = np.array(obj.matrix_world)
            positions[i] = heads.reshape(-1, 3)[order] @ world[:3, :3].T + world[:3, 3]
            if progress and (i + 1) % chunk == 0:
                progress.step(nbr=chunk)
    finally:
        scene.frame_set(restore[0], subframe=restore[1])
        if progress:
            progress.leave_substeps()
    in_metres(positions, scene)
    action, _ = object_action(obj)
    source = f"{obj.name}/{action.name}" if action else obj.name
    return Motion(positions, names, parents, scene.render.fps / scene.render.fps_base, source,
                  rest_heads(obj, names, scene), frame_start)
