"""Blender data out: markers and keyframes. Writing never destroys.

Markers carry the add-on's prefix, and a re-run removes only markers with that prefix. Keys
are written in bulk (`keyframe_points.add` + `foreach_set`); re-keying a curve replaces only the
keys inside the frame range it is given: the keys outside keep every attribute they had (Blender
recomputes automatic handles, as after any edit).
"""

import json

import bpy
import numpy as np

from .actions import object_action

MARKER_PREFIX = "KP "

# every attribute of a keyframe, with its number of values
KEY_ATTRIBUTES = {
    "co": 2, "handle_left": 2, "handle_right": 2, "interpolation": 1, "handle_left_type": 1,
    "handle_right_type": 1, "easing": 1, "type": 1, "back": 1, "amplitude": 1, "period": 1,
}
ENUM_ATTRIBUTES = ("interpolation", "handle_left_type", "handle_right_type", "easing", "type")


def is_own_marker(marker):
    return marker.name.startswith(MARKER_PREFIX)


def marker_collections(obj, target):
    """The marker lists a target names: 'SCENE' (timeline), 'ACTION' (pose markers) or 'ALL'."""
    found = []
    if target in {'SCENE', 'ALL'}:
        found.append(bpy.context.scene.timeline_markers)
    action, _ = object_action(obj)
    if target in {'ACTION', 'ALL'} and action is not None:
        found.append(action.pose_markers)
    return found


def mark_timeline_of(armatures):
    """Record whose key poses the scene's Keypose markers now are (none recorded: anyone's)."""
    bpy.context.scene.keypose.timeline_of = json.dumps(sorted(obj.name for obj in armatures))


def timeline_shared_with(obj):
    """The other armatures whose key poses the scene's markers are too (detected together)."""
    return [name for name in json.loads(bpy.context.scene.keypose.timeline_of or "[]") if name != obj.name]


def remove_own_markers(markers):
    """Remove the add-on's markers from one marker list; the number removed."""
    own = [m for m in markers if is_own_marker(m)]
    for marker in own:
        markers.remove(marker)
    return len(own)


def replace_markers(markers, frames):
    """The add-on's markers in `markers` become one per frame, named by rank in time."""
    remove_own_markers(markers)
    for i, frame in enumerate(frames):
        markers.new(f"{MARKER_PREFIX}{i + 1}").frame = int(frame)


def key_count(fcurves):
    return sum(len(fc.keyframe_points) for fc in fcurves)


def enum_value(attribute, identifier):
    return bpy.types.Keyframe.bl_rna.properties[attribute].enum_items[identifier].value


def _read_keys(points):
    n = len(points)
    keys = {}
    for name, size in KEY_ATTRIBUTES.items():
        buf = np.empty(n * size, dtype=np.int32 if name in ENUM_ATTRIBUTES else np.float32)
        points.foreach_get(name, buf)
        keys[name] = buf.reshape(n, size)
    return keys


def rekey(fcurve, frames, values, interpolation='BEZIER', handle_type='AUTO_CLAMPED', handles=None):
    """Key `fcurve` at `frames` (sorted) with `values`, replacing its keys between the first and
    the last of them; keys outside that range stay as they were. `handles` (left, right), each
    (K, 2) [frame, value], places the handles (with handle_type 'FREE' Blender keeps them)."""
    frames = np.asarray(frames, dtype=np.float64)
    points = fcurve.keyframe_points
    # keys are sorted: only when the first or the last lies outside are they all read
    some_outside = len(points) and (points[0].co[0] < frames[0] or points[-1].co[0] > frames[-1])
    old = _read_keys(points) if some_outside else {"co": np.empty((0, 2))}
    outside = (old["co"][:, 0] < frames[0]) | (old["co"][:, 0] > frames[-1])
    n_kept = int(outside.sum())
    points.clear()
    points.add(n_kept + len(frames))
    keys = _read_keys(points)  # fresh keys hold Blender's defaults
    for name in KEY_ATTRIBUTES if n_kept else ():
        keys[name][:n_kept] = old[name][outside]
    new = slice(n_kept, None)
    co = np.stack([frames, np.asarray(values, dtype=np.float64)], axis=1)
    for name in ("co", "handle_left", "handle_right"):
        keys[name][new] = co
    if handles is not None:
        keys["handle_left"][new], keys["handle_right"][new] = handles
    keys["interpolation"][new] = enum_value("interpolation", interpolation)
    for name in ("handle_left_type", "handle_right_type"):
        keys[name][new] = enum_value(name, handle_type)
    for name, buf in keys.items():
        points.foreach_set(name, buf.ravel())
    fcurve.update()  # sorts the kept keys into place and computes the automatic handles
