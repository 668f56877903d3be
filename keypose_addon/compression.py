"""The Blender side of compression: an action's F-curves as a core `compress.Animation`.

Every animated F-curve is a channel, sampled on every frame of the range and made continuous
(`sampling.continuous_samples`). The rig model is the fast sampler's `ArmatureModel`; where it
is not exact for the rig (constraints, drivers ...) the reduction estimates the error from the
channels, and the measurement after writing (by playing the action) has the last word.

How far a channel moves a joint (its sensitivity, metres per unit) comes from the rest pose:
a bone's rotation or scale moves the joints below it by at most its reach (the farthest bone
head below it, or its own tail), a quaternion component twice that (a change d of a unit
quaternion turns it by up to 2d radians), a location moves the bone and those below it one to
one. The armature object's own transforms move every joint. All of it times the object's scale.
Lengths are metres of the real world: Blender units times the scene's unit scale.
"""

from dataclasses import replace

import bpy
import numpy as np

from ..core.compress import Animation, Channels
from ..core.posefk import BONE_PROPS, OBJECT_PROPS, PROP_SIZES
from . import fastsample, sampling, writing
from .actions import action_fcurves, object_action
from .sampling import bone_hierarchy


class ActionAnimation(Animation):
    """The action animating `obj` on scene frames frame_start..frame_end, for `compress`.

    `measure(first, last)` plays it as `sample(obj, scene first, scene last)` does (a Motion);
    the first `write_keys` writes into the F-curves `written(F-curves read)` gives (a copy of
    the action, or the ones read), so the original is played until then."""

    def __init__(self, obj, frame_start, frame_end, sample, written=None):
        self.obj, self.frame_start, self.frame_end = obj, frame_start, frame_end
        self.sample, self.written = sample, written
        self.fcurves = None  # the F-curves read, then those written

    def read_channels(self):
        self.fcurves, channels = read_channels(self.obj, self.frame_start, self.frame_end)
        return channels

    def write_keys(self, reduction):
        """Key every channel as the reduction has it: its kept frames, FREE fitted handles."""
        if self.written is not None:
            self.fcurves, self.written = self.written(self.fcurves), None
        offset = np.array([self.frame_start, 0.0])
        for c, fc in enumerate(self.fcurves):
            frames, values, left, right = reduction.channel_keys(c)
            writing.rekey(fc, frames + self.frame_start, values, 'BEZIER', 'FREE',
                          handles=(left + offset, right + offset))

    def measure(self, first, last):
        """Real metres, as `sample` gives them (`sampling.in_metres`)."""
        return self.sample(self.frame_start + first, self.frame_start + last).positions


def read_channels(obj, frame_start, frame_end):
    """(the animated F-curves, their core `Channels`) of the action that animates `obj`, on
    frames frame_start..frame_end, in metres of the real world."""
    action, slot = object_action(obj)
    fcurves = [fc for fc in action_fcurves(action, slot) if len(fc.keyframe_points)]
    try:
        model, modelled = fastsample.armature_model(obj, frame_start, frame_end, evaluate=False)
        not_exact = None
    except fastsample.NotExact as error:
        model, modelled, not_exact = None, None, error.reason
    keys = [channel_key(fc) for fc in fcurves]
    if model is not None:
        keys = [k if k in modelled else None for k in keys]
    values = sampling.continuous_samples(fcurves, np.arange(frame_start, frame_end + 1, dtype=np.float64),
                                         dtype=np.float32)  # as Blender keeps them
    scale = sampling.metres_per_unit(bpy.context.scene)
    sensitivity, influence = _reach(obj, keys)
    positions = None if model is None else _poser(model, keys, scale)
    return fcurves, Channels(values, sensitivity * scale, influence, positions, not_exact)


def channel_key(fc):
    """(bone name or None, prop, index) of a transform F-curve, None for anything else."""
    match = fastsample.BONE_PATH.match(fc.data_path)
    if match:
        bone, prop = bpy.utils.unescape_identifier(match.group(1)), match.group(2)[1:]
        props = BONE_PROPS if match.group(2).startswith(".") else ()
    else:
        bone, prop, props = None, fc.data_path, OBJECT_PROPS
    if prop in props and fc.array_index < PROP_SIZES[prop]:
        return bone, prop, fc.array_index
    return None


def _poser(model, keys, scale):
    columns = [(i, k) for i, k in enumerate(keys) if k is not None]

    def positions(values, rows):
        posed = model
        if model.object_parent.ndim == 3:  # a moving parent: its matrices on these frames
            posed = replace(model, object_parent=model.object_parent[rows])
        moved = posed.positions({k: values[:, i] for i, k in columns}, n_frames=len(values))
        if scale != 1.0:
            moved *= scale
        return moved

    return positions


def _reach(obj, keys):
    """(sensitivity (C,), influence (J, C)) of the channels (see the module docstring)."""
    names, parents = bone_hierarchy(obj)
    bones = obj.data.bones
    heads = np.array([bones[n].head_local for n in names]).reshape(-1, 3)
    tails = np.array([bones[n].tail_local for n in names]).reshape(-1, 3)
    below = np.zeros((len(names), len(names)), dtype=bool)  # below[k, a]: a is an ancestor of k
    for k, p in enumerate(parents):
        if p >= 0:
            below[k] = below[p]
            below[k, p] = True
    reach = np.linalg.norm(tails - heads, axis=1)
    for a in range(len(names)):
        reach[a] = np.linalg.norm(heads[below[:, a]] - heads[a], axis=1).max(initial=reach[a])
    whole = float(np.linalg.norm(np.concatenate([heads, tails]), axis=1).max(initial=0.0))
    scale = float(np.linalg.norm(np.array(obj.matrix_world)[:3, :3], axis=0).max())
    index = {n: i for i, n in enumerate(names)}
    sensitivity = np.zeros(len(keys))
    influence = np.zeros((len(names), len(keys)), dtype=bool)
    for c, key in enumerate(keys):
        if key is None or (key[0] is not None and key[0] not in index):
            continue
        bone, prop, _ = key
        prop = prop.removeprefix("delta_")
        if bone is None:
            lever, moved = whole, np.ones(len(names), dtype=bool)
        else:
            j = index[bone]
            lever, moved = reach[j], below[:, j].copy()
            moved[j] = prop == "location"
        sensitivity[c] = scale * (1.0 if prop == "location" else 2 * lever if prop == "rotation_quaternion"
                                  else lever)
        influence[:, c] = moved
    return sensitivity, influence
