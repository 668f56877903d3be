"""The Blender side of compression: an action's F-curves as a core `compress.Animation`.

Every animated F-curve is a channel, sampled on every row of the range and made continuous
(`sampling.continuous_samples`): a row a frame, or the grid of a sub-frame action's keys
(`subframes.Timeline`). The rig model is the fast sampler's `ArmatureModel`; where it
is not exact for the rig (constraints, drivers ...) the reduction estimates the error from the
channels, and the measurement after writing (by playing the action) has the last word.

How far a channel moves a joint (its sensitivity, metres per unit) comes from the rest pose:
a bone's rotation or scale moves the joints below it by at most its reach (the farthest bone
head below it, or its own tail), a quaternion component twice that (a change d of a unit
quaternion turns it by up to 2d radians), a location moves the bone and those below it one to
one. The armature object's own transforms move every joint. All of it times the object's scale.
Lengths are metres of the real world: Blender units times the scene's unit scale.
"""

from contextlib import nullcontext
from dataclasses import replace

import bpy
import numpy as np

from ..core.compress import Animation, Channels
from ..core.posefk import BONE_PROPS, OBJECT_PROPS, PROP_SIZES
from . import fastsample, sampling, subframes, writing
from .actions import action_fcurves, object_action
from .sampling import bone_hierarchy


class ActionAnimation(Animation):
    """The action animating `obj` on scene frames frame_start..frame_end, for `compress`, on the
    rows of `self.timeline`: every frame, or the grid of a sub-frame action's keys.

    `measure(first, last)` plays rows first..last as `sample(scene times)` does (a Motion);
    the first `write_keys` writes into the F-curves `written(F-curves read)` gives (a copy of
    the action, or the ones read), so the original is played until then. The original is read
    and played under `source()` (a context manager: `reference.playing` lets the armature play
    the original mocap of an action Keypose reduced before)."""

    def __init__(self, obj, frame_start, frame_end, sample, written=None, source=nullcontext, warnings=None):
        self.obj, self.sample, self.written, self.source = obj, sample, written, source
        self.fcurves = None  # the F-curves read, then those written
        with source():  # the grid of the original's keys
            self.timeline = subframes.timeline(action_fcurves(*object_action(obj)), frame_start, frame_end,
                                               [] if warnings is None else warnings)

    def read_channels(self):
        with self.source():
            self.fcurves, channels = read_channels(self.obj, self.timeline)
        return channels

    def write_keys(self, reduction):
        """Key every channel as the reduction has it: its kept rows at their scene times, FREE
        fitted handles."""
        if self.written is not None:
            self.fcurves, self.written, self.source = self.written(self.fcurves), None, nullcontext
        per_frame, start = self.timeline.per_frame, self.timeline.frame_start
        scale, offset = np.array([1.0 / per_frame, 1.0]), np.array([start, 0.0])
        for c, fc in enumerate(self.fcurves):
            frames, values, left, right = reduction.channel_keys(c)
            writing.rekey(fc, frames / per_frame + start, values, 'BEZIER', 'FREE',
                          handles=(left * scale + offset, right * scale + offset))

    def measure(self, first, last):
        """Real metres, as `sample` gives them (`sampling.in_metres`)."""
        with self.source():  # the original until the first write
            return self.sample(self.timeline.times[first:last + 1]).positions


def read_channels(obj, timeline):
    """(the animated F-curves, their core `Channels`) of the action that animates `obj`, on the
    rows of `timeline`, in metres of the real world."""
    action, slot = object_action(obj)
    fcurves = [fc for fc in action_fcurves(action, slot) if len(fc.keyframe_points)]
    frame_start, frame_end = timeline.frame_start, int(np.ceil(timeline.times[-1]))
    try:
        model, modelled = fastsample.armature_model(obj, frame_start, frame_end, evaluate=False,
                                                    times=timeline.times)
        not_exact = None
    except fastsample.NotExact as error:
        model, modelled, not_exact = None, None, error.reason
    keys = [channel_key(fc) for fc in fcurves]
    if model is not None:
        keys = [k if k in modelled else None for k in keys]
    values = sampling.continuous_samples(fcurves, timeline.times, dtype=np.float32)  # as Blender keeps them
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
