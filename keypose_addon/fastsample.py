"""The fast sampler: the action's F-curves evaluated for all frames at once and the armature's
forward kinematics in numpy (core/fcurves.py, core/posefk.py), instead of `frame_set` per frame.

It is exact only where Blender's evaluation is the action alone. `NotExact` says what else
would move the bones (constraints, drivers, the NLA, F-curve modifiers, parenting to a bone ...);
then the caller plays the scene frame by frame instead.

    model, channels = armature_model(obj, frame_start, frame_end)
    positions = model.positions(channels)            # (T, J, 3), as sampling.sample_exact
"""

import re

import bpy
import numpy as np

from ..core.errors import MotionError
from ..core.fcurves import TimeMaps, on_every_key
from ..core.posefk import BONE_PROPS, OBJECT_PROPS, PROP_SIZES, ArmatureModel
from .actions import SLOTTED, action_fcurves, object_action
from .sampling import (
    bone_hierarchy,
    in_metres,
    motion_of,
    read_co,
    read_keys,
    require_armature,
    require_frame_range,
    time_step,
)

BONE_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\](.*)$')


class NotExact(MotionError):
    """The fast sampler would not be exact for this armature; `reason` says why."""

    def __init__(self, obj, reason):
        self.reason = reason
        super().__init__(f"{obj.name}: fast sampling is not exact here: {reason}")


def sample_fast(obj, frame_start, frame_end, times=None):
    """The Motion `sampling.sample_exact` gives, computed from the action; raises NotExact."""
    model, channels = armature_model(obj, frame_start, frame_end, times=times)
    frames = np.arange(frame_start, frame_end + 1) if times is None else times
    positions = model.positions(channels, n_frames=len(frames))
    return motion_of(obj, in_metres(positions, bpy.context.scene), frame_start, time_step(frames))


def armature_model(obj, frame_start, frame_end, evaluate=True, times=None):
    """(ArmatureModel, channels) of `obj` on frames frame_start..frame_end (or at the scene
    `times` in that range, between frames too): the channels are the animated F-curves' values
    there, {(bone name or None, prop, index): (T,) array} (None without `evaluate`, for a caller
    that only needs the model and which channels it poses).

    Raises NotExact when Blender's result would depend on more than the action.
    """
    require_armature(obj)
    require_frame_range(obj, frame_start, frame_end)
    _check_scene(obj)
    _check_armature(obj)
    frames = np.arange(frame_start, frame_end + 1, dtype=np.float64) if times is None else np.asarray(times)
    channels = object_channels(obj, frames, bone_names={b.name for b in obj.data.bones}, evaluate=evaluate)
    names, parents = bone_hierarchy(obj)
    bones = [obj.data.bones[n] for n in names]
    pose_bones = [obj.pose.bones[n] for n in names]
    model = ArmatureModel(
        names, parents, np.array([np.array(b.matrix_local) for b in bones]).reshape(-1, 4, 4),
        rotation_modes=[pb.rotation_mode for pb in pose_bones],
        use_connect=[b.use_connect for b in bones],
        inherit_rotation=[b.use_inherit_rotation for b in bones],
        inherit_scale=[b.inherit_scale for b in bones],
        use_local_location=[b.use_local_location for b in bones],
        static={**_static_values(obj, None, OBJECT_PROPS),
                **{k: v for pb in pose_bones for k, v in _static_values(pb, pb.name, BONE_PROPS).items()}},
        object_rotation_mode=obj.rotation_mode,
        object_parent=_parent_matrix(obj, obj, frames),
    )
    return model, channels


def _check_scene(obj):
    render = bpy.context.scene.render
    if render.frame_map_old != render.frame_map_new:
        raise NotExact(obj, f"the scene remaps time ({render.frame_map_old} → {render.frame_map_new})")


def _check_armature(obj):
    arm = obj.data
    if arm.pose_position == 'REST':
        raise NotExact(obj, "the armature shows its rest position")
    if obj.mode == 'EDIT':
        raise NotExact(obj, "the armature is in edit mode")
    if arm.animation_data is not None and (arm.animation_data.action or len(arm.animation_data.drivers)
                                           or len(arm.animation_data.nla_tracks)):
        raise NotExact(obj, f"the armature data {arm.name!r} is animated or driven")
    for pb in obj.pose.bones:
        active = [c for c in pb.constraints if not c.mute]
        if active:
            raise NotExact(obj, f"bone {pb.name!r} has a constraint ({active[0].name!r})")


def _check_object(obj, ob):
    """What, besides its action, moves the object `ob` (obj itself or one of its parents)."""
    whose = "the object" if ob is obj else f"its parent {ob.name!r}"
    active = [c for c in ob.constraints if not c.mute]
    if active:
        raise NotExact(obj, f"{whose} has a constraint ({active[0].name!r})")
    if getattr(ob, "rigid_body", None) is not None:
        raise NotExact(obj, f"{whose} is a rigid body")
    if ob.parent is not None and ob.parent_type != 'OBJECT':
        raise NotExact(obj, f"{whose} is parented to a {ob.parent_type.lower()} of {ob.parent.name!r}")
    anim = ob.animation_data
    if anim is None:
        return
    drivers = [d for d in anim.drivers if not d.mute]
    if drivers:
        raise NotExact(obj, f"{whose} has a driver on {drivers[0].data_path!r}")
    if anim.use_tweak_mode:
        raise NotExact(obj, f"{whose} has its NLA in tweak mode")
    if not anim.use_nla or not len(anim.nla_tracks):
        return  # only the active action is evaluated
    for track in anim.nla_tracks:
        strips = [s for s in track.strips if not s.mute]
        if not track.mute and strips:
            raise NotExact(obj, f"{whose} has the NLA strip {strips[0].name!r} on track {track.name!r}")
    if anim.action is not None and (anim.action_blend_type != 'REPLACE' or anim.action_influence != 1.0):
        raise NotExact(obj, f"{whose} blends its action with the NLA ({anim.action_blend_type}, "
                            f"influence {anim.action_influence:g})")


def object_channels(obj, frames, bone_names=(), ob=None, evaluate=True):
    """{(bone name or None, prop, index): values (T,) at `frames`} of the action animating `ob`
    (default `obj`): its own transforms, and the pose bones named in `bone_names`. The values are
    float32, as Blender keeps the properties the F-curves write (and half the memory of a take);
    None without `evaluate`, for a caller that evaluates the curves itself (nor are their keys
    read then: an hour's are 41 million)."""
    ob = ob or obj
    _check_object(obj, ob)
    action, slot = object_action(ob)
    if action is None or (SLOTTED and slot is None):
        return {}
    if SLOTTED and (len(action.layers) > 1 or any(len(layer.strips) > 1 for layer in action.layers)):
        raise NotExact(obj, f"the action {action.name!r} has more than one layer or strip")
    anim = ob.animation_data
    nla_on = anim.use_nla and len(anim.nla_tracks)
    first, last = action.frame_range
    if nla_on and (frames[0] < first or frames[-1] > last):
        raise NotExact(obj, f"the NLA holds the action {action.name!r} outside its frame range")
    animated = []
    for fc in action_fcurves(action, slot):
        key = _channel(obj, ob, fc, bone_names)
        if key is None or fc.mute or (fc.group is not None and fc.group.mute):
            continue
        if len(fc.modifiers):
            raise NotExact(obj, f"the F-curve {fc.data_path}[{fc.array_index}] has a modifier "
                                f"({fc.modifiers[0].type.lower()})")
        if len(fc.sampled_points):
            raise NotExact(obj, f"the F-curve {fc.data_path}[{fc.array_index}] is baked to samples")
        if len(fc.keyframe_points):
            animated.append((key, fc))
    if not evaluate:
        return {key: None for key, _ in animated}
    maps = TimeMaps(frames)
    channels = {}
    for key, fc in animated:  # one curve's keys in memory at a time
        co = read_co(fc)
        if on_every_key(co[:, 0], frames):  # mocap: the keys are the values
            channels[key] = co[:, 1].copy()
            continue
        keys = read_keys(fc, frames, co)
        reason = keys.unsupported()
        if reason:
            raise NotExact(obj, f"the F-curve {fc.data_path}[{fc.array_index}] has {reason}")
        if np.any(np.diff(keys.co[:, 0]) < 0):
            raise NotExact(obj, f"the F-curve {fc.data_path}[{fc.array_index}] has keys out of order")
        channels[key] = maps.values(keys).astype(np.float32)  # as Blender stores it
    return channels


def _channel(obj, ob, fc, bone_names):
    """The channel key an F-curve animates; None for what cannot move a bone head (custom
    properties, B-Bone shape, bones the armature lacks, which Blender skips too)."""
    path, index = fc.data_path, fc.array_index
    match = BONE_PATH.match(path)
    if match and ob is not obj:
        return None  # a parent's bones do not move the parent object
    if match:
        bone, prop = bpy.utils.unescape_identifier(match.group(1)), match.group(2)
        if bone not in bone_names or prop.startswith('[') or prop.startswith(".bbone_"):
            return None
        if prop[1:] in BONE_PROPS and prop.startswith(".") and index < PROP_SIZES[prop[1:]]:
            return bone, prop[1:], index
        raise NotExact(obj, f"the action animates {path!r}, which the fast sampler does not model")
    if path.startswith('['):
        return None
    if path in OBJECT_PROPS and index < PROP_SIZES[path]:
        return None, path, index
    whose = "" if ob is obj else f" of {ob.name!r}"
    raise NotExact(obj, f"the action animates {path!r}{whose}, which the fast sampler does not model")


def _static_values(owner, bone, props):
    """{(bone, prop, index): value} of an object's or pose bone's current transform values."""
    return {(bone, prop, i): float(v) for prop in props for i, v in enumerate(getattr(owner, prop))}


def _parent_matrix(obj, ob, frames):
    """parent world @ matrix_parent_inverse of `ob` (`obj` or one of its parents): (4, 4), or
    (T, 4, 4) if a parent moves."""
    if ob.parent is None:
        return np.eye(4)
    return _world_matrices(obj, ob.parent, frames) @ np.array(ob.matrix_parent_inverse)


def _world_matrices(obj, ob, frames):
    """matrix_world of `ob`, a parent of `obj`, on `frames` (from its own action and parents)."""
    channels = object_channels(obj, frames, ob=ob)
    parent = _parent_matrix(obj, ob, frames)
    model = ArmatureModel((), (), np.zeros((0, 4, 4)), (), (), (), (), (), static=_static_values(
        ob, None, OBJECT_PROPS), object_rotation_mode=ob.rotation_mode, object_parent=parent)
    moves = bool(channels) or parent.ndim == 3
    world = model.object_matrices(channels, n_frames=len(frames) if moves else 1)
    return world if moves else world[0]
