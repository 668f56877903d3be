"""Key poses as pose assets of Blender's pose library, in the current file, for reuse on the rig.

A pose asset is an action marked as an asset that keys one frame (Blender's manual); Blender's own
Create Pose Asset makes one the same way, with a key on every bone's location, rotation (of its
rotation mode) and scale. Making the action directly works on 4.2 and 5.x alike and without a
window, where the pose library's operator needs an asset browser's context.

Each pose holds the values of the action the key poses were found in (not of a reduced copy), so
the asset is the captured pose itself. The assets carry a tag naming that action: a re-run
replaces those and no other.
"""

import bpy

from ..core.errors import KeyposeError
from . import guards, writing
from .actions import SLOTTED, action_fcurves, new_pose_action, object_action

POSE_TAG = "keypose_pose_of"  # custom property of an asset: the action whose key pose it holds
ROTATION_PROPS = {'QUATERNION': ("rotation_quaternion", 4), 'AXIS_ANGLE': ("rotation_axis_angle", 4)}


def pose_name(action_name, rank):
    return f"{action_name} KP {rank}"


def save_poses(obj):
    """A pose asset per stored key pose of `obj`, named `<action> KP <n>` in time order, in place
    of those an earlier run made for that action; the new assets."""
    found = obj.keypose
    if not found.method or not len(found.keyposes):
        raise KeyposeError(f"{obj.name}: no key poses found yet (detect them first)")
    guards.require_local(obj)
    source = bpy.data.actions.get(found.action)
    if source is None:
        raise KeyposeError(f"{obj.name}: the action {found.action!r} the key poses were found in is gone")
    fcurves = {(fc.data_path, fc.array_index): fc for fc in action_fcurves(source, _slot_in(obj, source))}
    for old in [a for a in bpy.data.actions if a.get(POSE_TAG) == source.name and a.library is None]:
        bpy.data.actions.remove(old)
    return [_pose_asset(obj, source, fcurves, rank + 1, k.frame) for rank, k in enumerate(found.keyposes)]


def _pose_asset(obj, source, fcurves, rank, frame):
    action, new_fcurve = new_pose_action(pose_name(source.name, rank), obj)
    action.user_clear()  # actions.new() gives a user; marking it an asset gives it a fake one
    for bone in obj.pose.bones:
        for prop, size in _pose_channels(bone):
            path = bone.path_from_id(prop)
            for index in range(size):
                fc = fcurves.get((path, index))
                value = fc.evaluate(frame) if fc is not None else getattr(bone, prop)[index]
                writing.rekey(new_fcurve(path, index, bone.name), [frame], [value])
    action[POSE_TAG] = source.name
    action.asset_mark()
    action.asset_data.description = f"Key pose {rank} of {source.name}, frame {frame}"
    return action


def _pose_channels(bone):
    """(property, size) of a pose bone's transforms, its rotation as its rotation mode has it."""
    return (("location", 3), ROTATION_PROPS.get(bone.rotation_mode, ("rotation_euler", 3)), ("scale", 3))


def _slot_in(obj, action):
    """The slot of `action` that animates `obj`: the one it plays through, by identifier."""
    playing, slot = object_action(obj)
    if not SLOTTED or slot is None or playing == action:
        return slot
    return action.slots.get(slot.identifier)
