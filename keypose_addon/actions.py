"""The one place that knows both action APIs.

Blender 4.2–4.3 keep an action's F-curves in `Action.fcurves`. From 4.4 an action has slots,
and its F-curves live in a channelbag per slot inside layers and strips; 5.0 removed
`Action.fcurves`. Everything else in the add-on goes through these helpers.
"""

import bpy

SLOTTED = bpy.app.version >= (4, 4, 0)


def object_action(obj):
    """(action, slot) that animate `obj`; slot is None before 4.4, action None if there is none."""
    anim = obj.animation_data
    if anim is None or anim.action is None:
        return None, None
    return anim.action, (anim.action_slot if SLOTTED else None)


def missing_action(obj, purpose):
    """The message for an `obj` that plays no action: where its action went if it is in an NLA
    strip (pushed down), and how to make it active again."""
    anim = obj.animation_data
    strips = [(track, strip) for track in (anim.nla_tracks if anim else ()) for strip in track.strips
              if strip.action is not None]
    if not strips:
        return f"{obj.name}: the armature has no action {purpose}"
    track, strip = strips[0]
    return (f"{obj.name}: the armature has no active action; its action {strip.action.name!r} is in the NLA "
            f"strip {strip.name!r} (track {track.name!r}): make it active by selecting the strip in the NLA "
            "Editor and pressing Tab (tweak mode), or pick it in the Action Editor")


def frame_range(action, slot=None):
    """(first, last) frame of `action` as played through `slot`: its manual range if set, else,
    where several slots share the action (one take per armature), the span of that slot's own
    keys, not Blender's `Action.frame_range`, which spans every slot's."""
    if SLOTTED and not action.use_frame_range and slot is not None and len(action.slots) > 1:
        keyed = [fc.keyframe_points for fc in action_fcurves(action, slot) if len(fc.keyframe_points)]
        if keyed:
            return min(k[0].co[0] for k in keyed), max(k[-1].co[0] for k in keyed)
    return tuple(action.frame_range)


def action_fcurves(action, slot=None):
    """The F-curves of `action` that animate `slot` (its first slot if None)."""
    if not SLOTTED:
        return list(action.fcurves)
    slot = slot or next(iter(action.slots), None)
    if slot is None:
        return []
    for layer in action.layers:
        for strip in layer.strips:
            channelbag = strip.channelbag(slot)
            if channelbag:
                return list(channelbag.fcurves)
    return []


def new_action(obj, name, slot_name=None):
    """A new, empty action assigned to `obj`, with a slot for it (named `slot_name`, default the
    object's) where Blender has slots."""
    action = bpy.data.actions.new(name)
    anim = obj.animation_data_create()
    anim.action = action
    if SLOTTED:
        anim.action_slot = action.slots.new(obj.id_type, slot_name or obj.name)
    return action


def new_fcurve(obj, data_path, index, group):
    """A new F-curve in the action (and slot) that animates `obj`."""
    action, slot = object_action(obj)
    if not SLOTTED:
        return action.fcurves.new(data_path, index=index, action_group=group)
    return _channelbag(action, slot).fcurves.new(data_path, index=index, group_name=group)


def new_pose_action(name, obj):
    """A new action that animates nothing yet, made for `obj` (with a slot for it where Blender has
    slots), as Blender's pose library makes a pose asset: (action, `fcurve(data_path, index,
    group)` that makes an F-curve in it)."""
    action = bpy.data.actions.new(name)
    if not SLOTTED:
        action.id_root = 'OBJECT'
        return action, lambda path, index, group: action.fcurves.new(path, index=index, action_group=group)
    slot = action.slots.new(obj.id_type, obj.name)
    return action, lambda path, index, group: _channelbag(action, slot).fcurves.new(path, index=index,
                                                                                    group_name=group)


def _channelbag(action, slot):
    """The channelbag of `slot` in the action's first keyframe strip, made where there is none."""
    layer = action.layers[0] if action.layers else action.layers.new("Layer")
    strip = layer.strips[0] if layer.strips else layer.strips.new(type='KEYFRAME')
    return strip.channelbag(slot, ensure=True)


def assign_action(obj, action, slot=None):
    """Let `action` animate `obj`, through the slot named like `slot` (the one it had before)."""
    identifier = slot.identifier if SLOTTED and slot is not None else None
    anim = obj.animation_data_create()
    anim.action = action
    if identifier is not None:
        anim.action_slot = action.slots[identifier]


FCURVE_SETTINGS = ("extrapolation", "color_mode", "color", "select", "lock", "mute", "hide", "auto_smoothing")
GROUP_SETTINGS = ("color_set", "show_expanded", "lock", "mute", "select")


def copy_without_keys(obj, action, slot, name, frame_start, frame_end):
    """A new action assigned to `obj` like `action` (for `slot`): its F-curves with their groups
    and settings but no keys, its pose markers, frame range and custom properties. Returns
    (action, its F-curves in the order of `action_fcurves`), or None where a curve holds more
    than the keys a reduction of frame_start..frame_end replaces (modifiers, baked samples, no
    keys, keys outside the range), which only a full copy keeps.

    Reducing rekeys every keyed curve: copying an hour of mocap's keys first (3 GB) only to
    replace them would double the memory."""
    fcurves = action_fcurves(action, slot)
    if any(len(fc.modifiers) or len(fc.sampled_points) or not len(fc.keyframe_points)
           or fc.keyframe_points[0].co[0] < frame_start or fc.keyframe_points[-1].co[0] > frame_end
           for fc in fcurves):
        return None
    copy = new_action(obj, name, slot.name_display if SLOTTED and slot is not None else None)
    copied = []
    for fc in fcurves:
        new = new_fcurve(obj, fc.data_path, fc.array_index, fc.group.name if fc.group else "")
        _copy_settings(fc, new, FCURVE_SETTINGS)
        if fc.group is not None:
            _copy_settings(fc.group, new.group, GROUP_SETTINGS)
        copied.append(new)
    for marker in action.pose_markers:
        new_marker = copy.pose_markers.new(marker.name)
        new_marker.frame, new_marker.select = marker.frame, marker.select
    copy.use_frame_range, copy.use_cyclic = action.use_frame_range, action.use_cyclic
    if action.use_frame_range:
        copy.frame_start, copy.frame_end = action.frame_start, action.frame_end
    for key, value in action.items():
        copy[key] = value
    return copy, copied


def _copy_settings(source, target, names):
    for name in names:
        if hasattr(source, name):
            setattr(target, name, getattr(source, name))
