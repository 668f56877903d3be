"""Blender data in: the world positions of an armature's bone heads over a frame range, and
the keys and values of F-curves.

The exact way: `scene.frame_set` per frame, so constraints, drivers and the NLA act as they do
on screen, then read every pose bone's head (armature space) and apply the object's world
matrix (`fastsample` is the fast way). Positions are real metres, Z up: Blender units times the
scene's unit scale (`metres_per_unit`), so a scene set up in centimetres (unit scale 0.01)
measures what a metre scene does. F-curves are read in bulk (`foreach_get`) and evaluated in
numpy where Blender's evaluation is modelled (core/fcurves.py), else with `FCurve.evaluate`.
"""

import bpy
import numpy as np

from ..core.errors import MotionError
from ..core.fcurves import FCurveKeys, TimeMaps, on_every_key
from ..core.motion import Motion
from ..core.rotations import quaternion_continuity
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


def require_frame_range(obj, frame_start, frame_end):
    """A MotionError naming `obj` when frame_start..frame_end is empty or longer than MAX_FRAMES."""
    if frame_end < frame_start:
        raise MotionError(f"{obj.name}: empty frame range {frame_start}..{frame_end}")
    if frame_end - frame_start >= MAX_FRAMES:
        raise MotionError(f"{obj.name}: frames {frame_start}..{frame_end} are more than {MAX_FRAMES} "
                          "frames; give a shorter frame range")


def motion_of(obj, positions, frame_start, step=1.0):
    """A Motion of `obj`'s bones (bone_hierarchy order) at `positions` (T, J, 3) in real metres,
    at the scene's frame rate over `step` (the frames between two rows: 0.5 on half frames),
    named after the object and its action, with its rest pose (`rest_heads`) and the scene frame
    of its first row."""
    names, parents = bone_hierarchy(obj)
    action, _ = object_action(obj)
    source = f"{obj.name}/{action.name}" if action else obj.name
    scene = bpy.context.scene
    return Motion(positions, names, parents, scene.render.fps / scene.render.fps_base / step, source,
                  rest_heads(obj, names, scene), frame_start)


def time_step(times):
    """Frames between two samples at `times` (1 on whole frames, 0.5 on half frames)."""
    return float(times[1] - times[0]) if len(times) > 1 else 1.0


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


def sample_exact(obj, frame_start, frame_end, progress=None, times=None):
    """Motion of `obj`'s bone heads on the frames frame_start..frame_end (both included), or at
    the scene `times` (sorted, in that range, between frames too: a sub-frame action's keys).

    The scene's current frame is restored afterwards. `progress` is an optional
    bpy_extras ProgressReport, stepped as the frames are played.
    """
    require_armature(obj)
    scene = bpy.context.scene
    if scene.objects.get(obj.name) != obj:
        raise MotionError(f"{obj.name} is not in the scene {scene.name!r}, so it cannot be played")
    require_frame_range(obj, frame_start, frame_end)
    names, _ = bone_hierarchy(obj)
    if not names:
        raise MotionError(f"{obj.name}: the armature has no bones")
    pose_bones = obj.pose.bones
    pose_index = {pb.name: i for i, pb in enumerate(pose_bones)}
    order = np.array([pose_index[name] for name in names])
    heads = np.empty(len(pose_bones) * 3, dtype=np.float32)
    frames = np.arange(frame_start, frame_end + 1, dtype=np.float64) if times is None else np.asarray(times)
    positions = np.empty((len(frames), len(names), 3))
    restore = scene.frame_current, scene.frame_subframe
    chunk = max(1, len(frames) // 10)  # progress in tenths: a line per frame would flood a batch log
    if progress:
        progress.enter_substeps(len(frames), f"sampling {obj.name}, frames {frame_start}..{frame_end}")
    try:
        for i, time in enumerate(frames):
            frame = int(np.floor(time))
            scene.frame_set(frame, subframe=float(time - frame))
            pose_bones.foreach_get("head", heads)
            world = np.array(obj.matrix_world)
            positions[i] = heads.reshape(-1, 3)[order] @ world[:3, :3].T + world[:3, 3]
            if progress and (i + 1) % chunk == 0:
                progress.step(nbr=chunk)
    finally:
        scene.frame_set(restore[0], subframe=restore[1])
        if progress:
            progress.leave_substeps()
    return motion_of(obj, in_metres(positions, scene), frame_start, time_step(frames))


def read_keys(fc, frames=None, co=None):
    """An F-curve's keys as arrays (foreach_get; `co` if read already); handles and
    interpolation only when `frames` (None: always) fall between keys or beyond them with
    linear extrapolation."""
    points = fc.keyframe_points
    keys = FCurveKeys(read_co(fc) if co is None else co, fc.extrapolation)
    if frames is not None and not keys.needs_details(frames):
        return keys
    details = {}
    for name in ("handle_left", "handle_right"):
        buf = np.empty(2 * len(points), dtype=np.float32)
        points.foreach_get(name, buf)
        details[name] = buf.reshape(-1, 2).astype(np.float64)
    ipo = np.empty(len(points), dtype=np.int32)
    points.foreach_get("interpolation", ipo)
    return FCurveKeys(keys.co, fc.extrapolation, interpolation=ipo, **details)


def read_co(fc):
    """(K, 2) the F-curve's keys as [frame, value], float32 as Blender keeps them (an hour's
    keys are 3.5 MB a curve), in one foreach_get."""
    points = fc.keyframe_points
    co = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", co)
    return co.reshape(-1, 2)


def evaluate(fc, frames):
    """An F-curve's values (T,) at `frames` (see evaluate_many)."""
    return next(evaluate_many([fc], frames))


def evaluate_many(fcurves, frames):
    """Yields the values (T,) of each F-curve at `frames`: in bulk where Blender's evaluation is
    modelled (curves keyed alike share the work), else with `FCurve.evaluate` per frame
    (modifiers, easing, baked samples). One curve's keys are in memory at a time."""
    frames = np.asarray(frames, dtype=np.float64)
    maps = TimeMaps(frames)
    for fc in fcurves:
        co = None if len(fc.modifiers) or len(fc.sampled_points) else read_co(fc)
        if co is not None and on_every_key(co[:, 0], frames):
            yield co[:, 1].astype(np.float64)
            continue
        keys = None if co is None else read_keys(fc, frames, co)
        if keys is not None and keys.unsupported() is None:
            yield maps.values(keys)
        else:
            yield np.array([fc.evaluate(float(f)) for f in frames])


def continuous_samples(fcurves, frames, dtype=np.float64):
    """(T, C) the F-curves' values on `frames` (every frame of a range), made continuous so that
    keys taken from them interpolate the way the original turns. Channel-major in memory (the
    transpose of a (C, T) array): a channel's frames are contiguous, as a reduction reads them.

    Euler angles are unwrapped (a 360° jump between two frames would otherwise become a slow
    spin between two keys); each quaternion gets the sign nearest the frame before's, so
    interpolation takes the short way as the original did. Quaternions are grouped by data
    path, so an object's own transforms are treated alike.
    """
    rows = np.empty((len(fcurves), len(frames)), dtype=dtype)  # a curve per row: written in one pass
    for i, (fc, curve) in enumerate(zip(fcurves, evaluate_many(fcurves, frames), strict=True)):
        rows[i] = _unwrap(curve) if fc.data_path.endswith("rotation_euler") else curve
    for quaternion_rows in _quaternion_rows(fcurves):
        rows[quaternion_rows] = quaternion_continuity(rows[quaternion_rows].T).T
    return rows.T


def _unwrap(angles):
    """np.unwrap, skipped where no step exceeds half a turn (most mocap curves)."""
    return angles if np.abs(np.diff(angles)).max(initial=0.0) <= np.pi else np.unwrap(angles)


def _quaternion_rows(fcurves):
    """The positions in `fcurves` of the (w, x, y, z) curves of every quaternion with all four
    channels animated."""
    by_path = {}
    for row, fc in enumerate(fcurves):
        if fc.data_path.endswith("rotation_quaternion"):
            by_path.setdefault(fc.data_path, {})[fc.array_index] = row
    return [[c[i] for i in range(4)] for c in by_path.values() if len(c) == 4]
