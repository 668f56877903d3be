"""The Blender side of compression: an action's F-curves as the channels of a core `Reduction`,
and the reduction written back as keys.

Every animated F-curve is a channel, sampled on every frame of the range and made continuous
(`writing.continuous_samples`). The rig model is the fast sampler's `ArmatureModel`; where it
is not exact for the rig (constraints, drivers ...) the reduction estimates the error from the
channels, and the measurement after writing (`api.reduce`) has the last word.

How far a channel moves a joint (its sensitivity, metres per unit) comes from the rest pose:
a bone's rotation or scale moves the joints below it by at most its reach (the farthest bone
head below it, or its own tail), a quaternion component twice that (a change d of a unit
quaternion turns it by up to 2d radians), a location moves the bone and those below it one to
one. The armature object's own transforms move every joint. All of it times the object's scale.
"""

from dataclasses import dataclass, replace

import bpy
import numpy as np

from ..core.metrics import joint_errors_cm
from ..core.motion import Motion
from ..core.posefk import BONE_PROPS, OBJECT_PROPS, PROP_SIZES
from ..core.reduce import (
    CHANNEL_SHARE,
    CONTACT_ERROR_CM,
    DEFAULT_TOLERANCE_CM,
    Reduction,
    contact_bound,
    contact_pins,
)
from ..core.threads import background
from . import fastsample, writing
from .actions import action_fcurves, object_action
from .sampling import bone_hierarchy, in_metres, metres_per_unit

MODEL_MARGIN = 0.01  # the model aims this much (relative) under a bound, for float32 keys
MAX_MEASURED_ROUNDS = 50  # rounds of write, measure, key more: each only adds keys, so it ends
MEASURE_WINDOW = 65_536  # frames posed and measured at a time (an hour is 432,000)
STORED_POSES = 100_000  # frames up to which the original poses are kept (float32, 37 MB on 31 bones)


@dataclass
class Channels:
    fcurves: list  # C animated F-curves
    keys: list  # their posefk channel keys (None: moves no bone head, or not in the model)
    values: np.ndarray  # (T, C) on every frame of the range, continuous
    sensitivity: np.ndarray  # (C,) metres per unit
    influence: np.ndarray  # (J, C) bool: the channels that move each joint (bone_hierarchy order)
    positions: object  # positions(values (N, C), rows (N,)) -> (N, J, 3), None without a model
    not_exact: str | None  # why the fast model is not exact for the rig (None if it is)


def read_channels(obj, frame_start, frame_end):
    """The channels of the action that animates `obj`, on frames frame_start..frame_end."""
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
    values = writing.continuous_samples(fcurves, np.arange(frame_start, frame_end + 1, dtype=np.float64),
                                        dtype=np.float32)  # as Blender keeps them
    sensitivity, influence = _reach(obj, keys)
    positions = None if model is None else _poser(model, keys)
    return Channels(fcurves, keys, values, sensitivity, influence, positions, not_exact)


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


def _poser(model, keys):
    columns = [(i, k) for i, k in enumerate(keys) if k is not None]

    def positions(values, rows):
        posed = model
        if model.object_parent.ndim == 3:  # a moving parent: its matrices on these frames
            posed = replace(model, object_parent=model.object_parent[rows])
        return in_metres(posed.positions({k: values[:, i] for i, k in columns}, n_frames=len(values)),
                         bpy.context.scene)  # as `api.sample` measures the result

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
    scale = float(np.linalg.norm(np.array(obj.matrix_world)[:3, :3], axis=0).max()) * metres_per_unit(bpy.context.scene)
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


def write(channels, reduction, frame_start):
    """Key every channel as the reduction has it: its kept frames, FREE fitted handles."""
    offset = np.array([frame_start, 0.0])
    for c, fc in enumerate(channels.fcurves):
        frames, values, left, right = reduction.channel_keys(c)
        handles = (left + offset, right + offset)
        writing.rekey(fc, frames + frame_start, values, 'BEZIER', 'FREE', handles=handles)


def reduce_action(obj, frame_start, frame_end, frames, measure, max_error_cm=None, n_frames=None,
                  contacts_of=None, play_original=False, warnings=None, written=None):
    """Reduce the action animating `obj` on frame_start..frame_end: (the kept frames (indices
    into the range), the joint errors in cm (T, J) of the result as `measure(first, last)`
    samples it, against the original, the contacts). The keys go to `written(F-curves read)`,
    the F-curves to write in their place (default: those read, in place), called once the
    original is read.

    `frames` (indices into the range) are kept, and the starts and ends of the contacts that
    `contacts_of(original Motion)` finds are pinned. With `max_error_cm` the frames are
    refined until the model's error is within the bound, each channel keeps only the keys it
    needs within it, and then the written action is measured and keyed more until the measured
    error is within it too. With `n_frames` the frames of largest error are kept until there
    are that many. Without either, the contacts are refined to CONTACT_ERROR_CM on their foot.
    Channels thinned without a bound stay within DEFAULT_TOLERANCE_CM of the error they had
    with a key on every kept frame. The original is the model's where that is exact (it poses
    the rig as Blender does), else (or with `play_original`) what `measure()` samples now.
    An hour of mocap fits in memory: values, curves and positions are float32, as Blender keeps
    them, and the result is measured a window of frames at a time.
    """
    warnings = [] if warnings is None else warnings
    channels = read_channels(obj, frame_start, frame_end)
    if channels.not_exact:
        warnings.append(f"the error is estimated from the channels while refining ({channels.not_exact}); "
                        "the bound is checked by playing the result")
    # the original's poses: played, or posed by the model, kept unless the take is so long
    # that they had better be posed again where needed
    if channels.not_exact or play_original:
        original = measure(frame_start, frame_end).positions.astype(np.float32)
    else:
        original = _model_positions(channels) if len(channels.values) <= STORED_POSES else None
    contacts = []
    if contacts_of:
        contacts = contacts_of(_motion(obj, _model_positions(channels) if original is None else original))
    if written is not None:
        channels = replace(channels, fcurves=written(channels.fcurves))
    reduction = Reduction(channels.values, channels.positions, frames, channels.sensitivity,
                          channels.influence, pins=contact_pins(contacts),
                          original=None if channels.positions is None else original)

    def original_at(rows):
        return channels.positions(channels.values[rows], rows) if original is None else original[rows]
    if max_error_cm is not None:
        bound = np.asarray(float(max_error_cm))
        tolerance = CHANNEL_SHARE * float(max_error_cm)
    elif contacts and n_frames is None:
        bound = contact_bound(contacts, *reduction.errors_cm.shape, CONTACT_ERROR_CM)
        tolerance = DEFAULT_TOLERANCE_CM
    else:
        bound, tolerance = None, DEFAULT_TOLERANCE_CM
    if n_frames is not None:
        reduction.grow_to(n_frames)
    if bound is not None:
        reduction.refine(bound * (1.0 - MODEL_MARGIN))
    reduction.thin(tolerance, None if bound is None else bound * (1.0 - MODEL_MARGIN))
    write(channels, reduction, frame_start)
    kept = reduction.frames
    if bound is None:
        del reduction  # its curves and errors, freed before the take is measured
        return kept, _measured_errors(measure, original_at, len(channels.values), frame_start), contacts
    return *_meet_bound(channels, reduction, measure, original_at, bound, frame_start, warnings), contacts


def _meet_bound(channels, reduction, measure, original_at, bound, frame_start, warnings):
    """Measure the written action, key more where it is over the bound, until it is within:
    (kept frames, measured errors (T, J) in cm)."""
    n = len(channels.values)
    errors = _measured_errors(measure, original_at, n, frame_start)
    for _ in range(MAX_MEASURED_ROUNDS):
        if (errors <= bound).all():
            break
        if not reduction.fix(errors, bound):
            worst = frame_start + int(np.argmax((errors - bound).max(axis=1)))
            warnings.append(f"the error bound cannot be met on frame {worst}, even with every channel "
                            "keyed there")
            break
        write(channels, reduction, frame_start)
        errors = _measured_errors(measure, original_at, n, frame_start)
    return reduction.frames, errors


def _measured_errors(measure, original_at, n_frames, frame_start):
    """(T, J) cm of what `measure(first, last)` samples against `original_at(rows)` (N, J, 3).
    The original is posed in a thread of its own while `measure` reads the action."""
    with background() as submit:
        def window(rows):
            original = submit(original_at, rows)
            played = measure(frame_start + rows[0], frame_start + rows[-1]).positions
            return joint_errors_cm(original.result(), played)
        return _by_window(n_frames, window)


def _model_positions(channels):
    """(T, J, 3): what the model poses from the channels."""
    return _by_window(len(channels.values), lambda rows: channels.positions(channels.values[rows], rows))


def _by_window(n_frames, compute):
    """float32 (T, ...) filled from `compute(rows)` a window of MEASURE_WINDOW frames at a time."""
    out = None
    for lo in range(0, n_frames, MEASURE_WINDOW):
        rows = np.arange(lo, min(n_frames, lo + MEASURE_WINDOW))
        part = compute(rows)
        if out is None:
            out = np.empty((n_frames,) + part.shape[1:], dtype=np.float32)
        out[rows] = part
    return out


def _motion(obj, positions):
    """A Motion of the armature's bones at `positions` (the scene's frame rate)."""
    names, parents = bone_hierarchy(obj)
    scene = bpy.context.scene
    action, _ = object_action(obj)
    return Motion(positions, names, parents, scene.render.fps / scene.render.fps_base, f"{obj.name}/{action.name}")
