"""The Python API of the extension. The operators, the batch job and scripts all call these.

    from bl_ext.user_default.keypose.keypose_addon import api
    kp = api.detect(obj)                         # key poses, remembered on the armature
    api.add_markers(obj, kp, target="SCENE")     # "KP 1", "KP 2" ... markers
    report = api.reduce(obj, kp)                 # a reduced copy of the action, with its error
    api.reduce(obj, frames=[12, 40, 77])         # keeping exactly these scene frames (and the ends)

Frames in a `KeyPoses` are indices into the sampled range; `keyposes.frame_start` is the scene
frame of index 0 (set by `detect`). Errors are `core.errors.KeyposeError`s, raised before
anything in the .blend has changed.
"""

import json
import math
import numbers

import bpy
import numpy as np

from ..core.compress import reduce_animation
from ..core.contacts import find_contacts
from ..core.detectors import DEFAULT_METHOD, KeyPoses, get_detector
from ..core.detectors import detect as core_detect
from ..core.errors import KeyposeError, MotionError, ParameterError
from ..core.propagate import propagate as core_propagate
from ..core.skeleton import BODY_POINTS
from . import blocking, compression, fastsample, guards, reference, sampling, subframes, writing
from .actions import action_fcurves, assign_action, copy_without_keys, missing_action, object_action

REDUCED_SUFFIX = ".keyposes"


def frame_range(obj, frame_start=None, frame_end=None):
    """The range asked for, the action's own range where a bound is None."""
    if frame_start is None or frame_end is None:
        guards.require_keyframes(obj)
        first, last = sampling.action_frame_range(obj)
        frame_start = first if frame_start is None else frame_start
        frame_end = last if frame_end is None else frame_end
    return int(frame_start), int(frame_end)


def sample(obj, frame_start=None, frame_end=None, exact=None, progress=None, warnings=None, per_frame=1):
    """World positions of `obj`'s bone heads (metres, Z up) as a core Motion.

    `exact=None` evaluates the action in numpy where that is exact for the rig, else plays the
    scene frame by frame and appends why to `warnings` (a list, if given); `exact=True` always
    plays frame by frame; `exact=False` always evaluates, or raises `fastsample.NotExact`.
    `per_frame` samples a frame (2: every half frame, for an action keyed between frames).
    """
    sampling.require_armature(obj)
    start, end = frame_range(obj, frame_start, frame_end)
    if not (isinstance(per_frame, int) and per_frame >= 1):
        raise KeyposeError(f"per_frame must be a whole number of samples a frame (1 or more), not {per_frame!r}")
    return _sample(obj, start, end, subframes.grid(start, end, per_frame), exact, progress, warnings)


def sample_times(obj, times, exact=None, progress=None, warnings=None):
    """`sample` at the scene times `times` (sorted, at least one; between frames too)."""
    return _sample(obj, int(np.floor(times[0])), int(np.ceil(times[-1])), times, exact, progress, warnings)


def _sample(obj, start, end, times, exact, progress, warnings):
    """`sample` at `times` within the frames start..end."""
    if exact is not True:
        try:
            return fastsample.sample_fast(obj, start, end, times)
        except fastsample.NotExact as error:
            if exact is False:
                raise
            note = f"sampled frame by frame (slow): {error.reason}"
            if warnings is not None and note not in warnings:
                warnings.append(note)
    return sampling.sample_exact(obj, start, end, progress, times)


def detect(obj, method=DEFAULT_METHOD, frame_start=None, frame_end=None, body_map=None, exact=None,
           progress=None, **params):
    """Key poses of `obj`'s motion by `method`, remembered on the armature for `reduce`.

    `body_map` ({body point: bone name}) overrides the automatic mapping; `params` are the
    method's parameters (its defaults where absent).
    """
    sampling.require_armature(obj)
    guards.require_local(obj)  # the key poses are remembered on it
    get_detector(method, **params)  # a bad method or parameter fails before the motion is sampled
    start, end = frame_range(obj, frame_start, frame_end)
    notes = []
    motion = sample(obj, start, end, exact, progress, warnings=notes)
    between = subframes.detection_note(action_fcurves(*object_action(obj)), start, end)
    notes += [between] if between else []
    keyposes = core_detect(motion, method, body_map=body_map, **params)
    keyposes.warnings[:0] = notes
    keyposes.frame_start = start
    _remember(obj, keyposes)
    return keyposes


def first_frame(keyposes):
    """The scene frame of index 0 of `keyposes` (which `detect` sets)."""
    start = getattr(keyposes, "frame_start", None)
    if start is None:
        raise KeyposeError("these key poses do not say where their range starts: set keyposes.frame_start "
                           "to the scene frame of index 0")
    return int(start)


def scene_frames(keyposes):
    """The scene frames of the key poses."""
    return [int(f) + first_frame(keyposes) for f in keyposes.frames]


def add_markers(obj, keyposes, target="SCENE"):
    """Mark the key poses on the scene's timeline or in `obj`'s action; our old markers go."""
    if target not in {"SCENE", "ACTION"}:
        raise KeyposeError(f"marker target must be SCENE or ACTION, not {target!r}")
    guards.require_markable(obj, target)
    writing.replace_markers(writing.marker_collections(obj, target)[0], scene_frames(keyposes))
    if target == "SCENE":
        writing.mark_timeline_of([obj])


def mark_scene(all_keyposes, armatures=()):
    """The scene's markers for the key poses of several armatures (those of `armatures`, recorded
    so that a reduction to the markers knows whose they are): the timeline is one for all."""
    frames = sorted({frame for keyposes in all_keyposes for frame in scene_frames(keyposes)})
    writing.replace_markers(bpy.context.scene.timeline_markers, frames)
    writing.mark_timeline_of(armatures)


def clear_markers(obj, target="ALL"):
    """Remove the add-on's markers (the user's stay); how many were removed."""
    return sum(writing.remove_own_markers(m) for m in writing.marker_collections(obj, target))


def stored_keyposes(obj):
    """The key poses `detect` remembered on `obj`."""
    found = obj.keypose
    if not found.method:
        raise KeyposeError(f"{obj.name}: no key poses found yet (detect them first)")
    action, _ = object_action(obj)
    if action is None or action.name != found.action:
        playing = action.name if action else "no action"
        raise KeyposeError(f"{obj.name}: the key poses were found in the action {found.action!r}, "
                           f"the armature now plays {playing!r}; detect them again")
    keyposes = KeyPoses([k.frame - found.frame_start for k in found.keyposes],
                        [k.score for k in found.keyposes], None, None, found.method,
                        json.loads(found.params or "{}"), found.n_frames, found.fps,
                        body_points=json.loads(found.body_points or "{}"))
    keyposes.frame_start = found.frame_start
    return keyposes


def propagate(source, target, exact=None):
    """The key poses stored on `source` carried to the same phases of `target`'s action.

    Both are sampled (the source over the range its key poses were found in, the target over
    its action's range) and aligned in time (`core.propagate`). The result is remembered on
    `target` as its key poses and returned with the alignment's cost; its warnings say when
    the two are probably not the same movement, or some key poses fall outside the target.
    """
    sampling.require_armature(target)
    guards.require_local(target)
    reference = stored_keyposes(source)
    notes = []
    first = first_frame(reference)
    motion = sample(source, first, first + reference.n_frames - 1, exact, warnings=notes)
    start, end = frame_range(target)
    other = sample(target, start, end, exact, warnings=notes)
    result = core_propagate(motion, reference.frames, other)
    scores = reference.scores[np.searchsorted(reference.frames, result.sources)]
    keyposes = KeyPoses(result.frames, scores, None, None, reference.method, reference.params, other.n_frames,
                        other.fps, body_points=reference.body_points, warnings=notes + result.warnings)
    keyposes.frame_start = start
    _remember(target, keyposes)
    return keyposes, result.cost


def reduce(obj, keyposes=None, in_place=False, max_error_cm=None, n_frames=None, ratio=None,
           keep_contacts=False, exact=None, progress=None, frames=None, stepped=False):
    """Reduce the action to keys on the key poses (and the range's first and last frame).

    Only key poses by default; with `max_error_cm`, more frames until the joint error (as
    Blender plays the result, measured after writing) is at most that many cm; or the frames
    of largest error until there are `n_frames` (or `ratio` of the range's frames). Every
    channel is keyed only on the kept frames that it needs, with handles fitted to the
    original. `keep_contacts` keeps the start and end of each foot contact (and, with key poses
    only, refines the planted foot to core.contacts.CONTACT_ERROR_CM) so feet do not slide.

    Writes into a copy of the action named `<action>.keyposes` that the armature then plays;
    the original keeps a fake user. `in_place` changes the action itself, and keeps the
    original as `<action>.original` with a fake user, the way back (a failure half-way puts the
    action back as it was). The error is the joint-position error of the result against the
    original on the whole range (between frames too, where the action has keys between them).
    An action Keypose reduced is reduced again from its original mocap, and measured against
    it (`reference`); the report names the reference action, and whether it is itself reduced.
    The report's frames are scene frames (12.5 a half frame, where the action has keys between
    frames: it is reduced, keyed and measured on the grid of its keys, `subframes`).
    `keyposes=None` takes those `detect` remembered; `frames` (scene frames, e.g. the markers as
    the user left them) are kept instead of the key poses (see `_frames_to_keep`); `exact` is
    `sample`'s. `stepped` leaves the result in stepped interpolation, as blocking is reviewed
    (`blocking.fit` brings the fitted curves back).
    Errors are centimetres of the real world (Blender units times the scene's unit scale).
    Returns a dict for reports.
    """
    sampling.require_armature(obj)
    guards.require_local(obj)
    keyposes = _frames_to_keep(obj, keyposes, frames)
    n_frames = _frame_target(max_error_cm, n_frames, ratio, keyposes)
    action, slot = object_action(obj)
    if action is None:
        raise MotionError(missing_action(obj, "to reduce"))
    guards.require_local(action)
    first = first_frame(keyposes)
    last = first + keyposes.n_frames - 1
    source = reference.find(obj, action, slot)  # the action read and measured against
    warnings = [] if source.note is None else [source.note]
    keys_before = writing.key_count(action_fcurves(action, slot))
    fake_users = [(a, a.use_fake_user) for a in {action, source.action}]
    backup = action.copy() if in_place else None  # what a failure half-way puts back: never half-written keys
    try:
        def contacts_of(positions):  # with the rest pose, which says where the character's up is
            motion = sampling.motion_of(obj, positions, first, 1.0 / animation.timeline.per_frame)
            return find_contacts(motion, body_map(obj))

        def written(fcurves):
            if in_place:
                return _matching(action_fcurves(action, slot), fcurves)
            action.use_fake_user = True  # the action played before stays, whichever the copy is made from
            return _copy_action(obj, source.action, slot, fcurves, first, last)

        animation = compression.ActionAnimation(
            obj, first, last, lambda times: sample_times(obj, times, exact, progress, warnings), written,
            lambda: reference.playing(obj, source.action), warnings)
        timeline = animation.timeline
        result = reduce_animation(animation, timeline.rows(keyposes.frames), max_error_cm, n_frames,
                                  contacts_of if keep_contacts else None, play_original=exact is True,
                                  warnings=warnings, frame_start=first, per_frame=timeline.per_frame)
    except BaseException:
        if in_place:
            _put_back(action, backup)
        else:
            playing = object_action(obj)[0]
            if playing is not action:  # the copy, made here
                assign_action(obj, action, slot)
                if playing is not None:
                    bpy.data.actions.remove(playing)
            for a, fake_user in fake_users:
                a.use_fake_user = fake_user
        raise
    reduced = object_action(obj)[0]
    measured_against = _record_reference(reduced, source.action, backup)
    errors, contacts = result.errors_cm, result.contacts
    offsets = timeline.offsets
    mean_cm, max_cm = float(errors.mean(dtype=np.float64)), float(errors.max())
    report = {
        "object": obj.name, "action": reduced.name, "source_action": action.name,
        "frames_kept": [first + f for f in offsets(result.frames)], "keys_before": keys_before,
        "keys_after": writing.key_count(action_fcurves(*object_action(obj))),
        "mean_error_cm": mean_cm, "max_error_cm": max_cm, "max_error_bound_cm": max_error_cm,
        "reference_action": measured_against.name, "reference_is_reduced": source.reduced,
        "contacts": [{"point": c.point, "start": first + offsets([c.start])[0], "end": first + offsets([c.end])[0]}
                     for c in contacts],
        "warnings": list(dict.fromkeys(warnings)),  # each measured window says the same
    }
    _remember_reduction(obj, report)
    if stepped:
        blocking.step(obj)
    return report


def _frames_to_keep(obj, keyposes, frames):
    """The KeyPoses a reduction keeps: `keyposes` (default: those `detect` remembered), or with
    `frames` (scene frames) exactly those, on the range of `keyposes` (default: the detected range,
    the action's whole range when nothing was detected).
    A frame that is not a whole number or lies outside the range is an error, raised here."""
    if frames is None:
        return keyposes if keyposes is not None else stored_keyposes(obj)
    if keyposes is None and obj.keypose.method:
        keyposes = stored_keyposes(obj)
    if keyposes is None:
        first, last = frame_range(obj)
        n_frames, fps = last - first + 1, bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    else:
        first, n_frames, fps = first_frame(keyposes), keyposes.n_frames, keyposes.fps
    for frame in frames:
        if isinstance(frame, bool) or not isinstance(frame, numbers.Real) or not float(frame).is_integer():
            raise KeyposeError(f"frame {frame!r} to keep is not a whole scene frame")
        if not first <= frame <= first + n_frames - 1:
            raise KeyposeError(f"frame {int(frame)} to keep is outside the range {first}..{first + n_frames - 1} "
                               "that is reduced")
    indices = sorted({int(frame) - first for frame in frames})
    kept = KeyPoses(indices, np.zeros(len(indices)), None, None, "frames", {}, n_frames, fps)
    kept.frame_start = first
    return kept


def _frame_target(max_error_cm, n_frames, ratio, keyposes):
    """The number of frames asked for (None: key poses, or refinement to `max_error_cm`)."""
    values = {"max_error_cm": max_error_cm, "n_frames": n_frames, "ratio": ratio}
    given = [name for name, v in values.items() if v is not None]
    for name in given:
        if isinstance(values[name], bool) or not isinstance(values[name], numbers.Real):
            raise ParameterError(f"{name} must be a number, not {values[name]!r} ({type(values[name]).__name__})")
    if len(given) > 1:
        raise KeyposeError(f"give one of max_error_cm, n_frames and ratio, not {' and '.join(given)}")
    if max_error_cm is not None and not max_error_cm > 0:
        raise KeyposeError(f"max_error_cm must be a length above 0 cm, not {max_error_cm}")
    if ratio is not None:
        if not 0 < ratio <= 1:
            raise KeyposeError(f"ratio must be a fraction of the frames in (0, 1], not {ratio}")
        n_frames = round(ratio * keyposes.n_frames)
    if n_frames is not None and not 2 <= n_frames:
        raise KeyposeError(f"a reduction keeps at least the first and last frame: n_frames {n_frames} < 2")
    return None if n_frames is None else int(n_frames)


def body_map(obj):
    """The body-point overrides set on the armature ({body point: bone name})."""
    mapping = obj.keypose.mapping
    return {p: getattr(mapping, p) for p in BODY_POINTS if getattr(mapping, p)}


def _put_back(action, backup):
    """Let `backup` (a copy of `action` made before it was changed) take its place, name and users."""
    name, fake_user = action.name, action.use_fake_user
    action.user_remap(backup)
    bpy.data.actions.remove(action)
    backup.name, backup.use_fake_user = name, fake_user


def _record_reference(reduced, original, backup):
    """Record on the `reduced` action the `original` it was reduced from; in place, where that
    is the action itself, its `backup` is kept as the original (the way back), else dropped.
    The action that holds what the result was measured against."""
    if backup is not None and original is reduced:
        reference.keep_backup(reduced, backup)
        return backup
    if backup is not None:
        bpy.data.actions.remove(backup)
    reference.record(reduced, original)
    return original


def _matching(fcurves, read):
    """The F-curves of `fcurves` that animate what the F-curves `read` do, in their order."""
    by_path = {(fc.data_path, fc.array_index): fc for fc in fcurves}
    return [by_path[fc.data_path, fc.array_index] for fc in read]


def _copy_action(obj, action, slot, fcurves, first, last):
    """The copy of `action` that `obj` then plays (the original keeps a fake user): its F-curves
    that match `fcurves`, in their order. Without the keys where it can (`copy_without_keys`)."""
    name = action.name + REDUCED_SUFFIX
    action.use_fake_user = True
    thin = copy_without_keys(obj, action, slot, name, first, last)
    if thin is None:
        copy = action.copy()
        copy.name = name
        assign_action(obj, copy, slot)
        copied = action_fcurves(*object_action(obj))
    else:
        copied = thin[1]
    return _matching(copied, fcurves)


def _remember(obj, keyposes):
    found = obj.keypose
    action, _ = object_action(obj)
    found.keyposes.clear()
    for frame, score in zip(scene_frames(keyposes), np.asarray(keyposes.scores, dtype=float), strict=True):
        item = found.keyposes.add()
        item.frame, item.score = frame, float(score)
    found.method = keyposes.method
    found.params = json.dumps(keyposes.params)
    found.body_points = json.dumps(keyposes.body_points)
    found.action = action.name if action else ""
    found.frame_start, found.n_frames, found.fps = keyposes.frame_start, keyposes.n_frames, keyposes.fps
    found.reduced_action = ""


def _remember_reduction(obj, report):
    found = obj.keypose
    found.reduced_action = report["action"]
    found.keys_before, found.keys_after = report["keys_before"], report["keys_after"]
    found.mean_error_cm, found.max_error_cm = report["mean_error_cm"], report["max_error_cm"]
    found.frames_kept = len(report["frames_kept"])
    found.reduced_first = math.floor(report["frames_kept"][0])  # the keys it wrote lie in between
    found.reduced_last = math.ceil(report["frames_kept"][-1])
    found.stepped = False
