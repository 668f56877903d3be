"""keypose.detect, keypose.reduce, keypose.clear.

Every parameter is a property of the operator, so `bpy.ops.keypose.detect(method="energy",
tau=0.1)` from a script does what the panel's button does (the button only fills them in).
Each works on the active armature and every selected one, each with its own action (see
`common.each_armature`); the scene has one timeline, so its markers are those of all of them.
"""

from bpy.props import BoolProperty, EnumProperty, IntProperty
from bpy.types import Operator
from bpy_extras.wm_utils.progress_report import ProgressReport

from ..core.detectors import DETECTORS, params_by_name
from ..core.skeleton import BODY_POINTS
from ..keypose_addon import api, curves, editing, guards, writing
from ..keypose_addon.prefs import exact_sampling
from ..keypose_addon.props import (
    body_point_properties,
    method_property,
    param_properties,
    reduce_properties,
    target_property,
)
from .common import ReportingOperator, poll_armature, poll_stored, target_armatures

MAP_PREFIX = "map_"


class KEYPOSE_OT_detect(ReportingOperator, Operator):
    """Find the key poses of the selected armatures' actions and mark them"""

    bl_idname = "keypose.detect"
    bl_label = "Detect Key Poses"
    bl_options = {'REGISTER', 'UNDO'}

    method: method_property()
    use_frame_range: BoolProperty(name="Custom Range", description="Search frame_start..frame_end, "
                                  "not the action's frame range")
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=250)
    markers: BoolProperty(name="Markers", description="Mark the key poses", default=True)
    target: target_property()

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context)

    def run(self, context):
        found = []
        message, warnings = self.each_armature(context, lambda c, obj: self.detect_armature(c, obj, found))
        if self.markers and self.target == 'SCENE':
            api.mark_scene([keyposes for _, keyposes in found], [obj for obj, _ in found])
        return message, warnings

    def detect_armature(self, context, obj, found):
        if self.markers:
            guards.require_markable(obj, self.target)  # before anything is written
        # only the chosen method's parameters, and only those given: the rest keep the method's defaults;
        # another method's, given (or left set in the redo panel when the method changed), are named
        own = {p.name for p in DETECTORS[self.method].params}
        given = {name for name in params_by_name() if self.properties.is_property_set(name)}
        params = {name: _as_typed(getattr(self, name)) for name in own & given}
        ignored = sorted(given - own)
        body_map = {p: getattr(self, MAP_PREFIX + p) for p in BODY_POINTS if getattr(self, MAP_PREFIX + p)}
        start, end = (self.frame_start, self.frame_end) if self.use_frame_range else (None, None)
        with ProgressReport(context.window_manager) as progress:
            keyposes = api.detect(obj, self.method, start, end, body_map=body_map,
                                  exact=exact_sampling(context), progress=progress, **params)
        if self.markers and self.target == 'ACTION':
            api.add_markers(obj, keyposes, self.target)
        curves.remember(obj, keyposes)
        found.append((obj, keyposes))
        frames = api.scene_frames(keyposes)
        notes = [f"{name} is not a parameter of {self.method}: ignored" for name in ignored]
        return f"{len(frames)} key poses ({self.method}): {_frame_list(frames)}", notes + keyposes.warnings


KEYPOSE_OT_detect.__annotations__.update(param_properties())
KEYPOSE_OT_detect.__annotations__.update(body_point_properties(MAP_PREFIX))


class KEYPOSE_OT_reduce(ReportingOperator, Operator):
    """Key the action only on the key poses (Keypose's markers as they are now, or as detected; or
    more frames, to a max error in cm), each channel only where it needs a key, with handles fitted
    to the original"""

    bl_idname = "keypose.reduce"
    bl_label = "Reduce to Key Poses"
    bl_options = {'REGISTER', 'UNDO'}

    in_place: BoolProperty(name="In Place", description="Change the action itself instead of a copy "
                           "(the copy is named <action>.keyposes; the original keeps a fake user)")
    target: target_property()  # whose markers source MARKERS reads

    @classmethod
    def poll(cls, context):
        return poll_stored(cls, context, "method", "Detect key poses first")

    def run(self, context):
        return self.each_armature(context, self.reduce_armature)

    def reduce_armature(self, context, obj):
        mode = self.reduce_mode
        frames, notes = self.marker_frames(obj)
        with ProgressReport(context.window_manager) as progress:
            result = api.reduce(obj, None, frames=frames, stepped=self.stepped, in_place=self.in_place,
                                max_error_cm=self.max_error_cm if mode == 'ERROR' else None,
                                n_frames=self.reduce_frames if mode == 'FRAMES' else None,
                                ratio=self.reduce_ratio if mode == 'RATIO' else None,
                                keep_contacts=self.keep_contacts, exact=exact_sampling(context),
                                progress=progress)
        message = (f"{result['action']}: {len(result['frames_kept'])} frames kept, keys "
                   f"{result['keys_before']} → {result['keys_after']}, error mean "
                   f"{result['mean_error_cm']:.2f} cm, max {result['max_error_cm']:.2f} cm")
        return message, notes + result["warnings"]

    def marker_frames(self, obj):
        """(the frames of the markers to keep, None for the detected key poses; why not the markers)."""
        if self.source == 'DETECTED':
            return None, []
        others = writing.timeline_shared_with(obj) if self.target == 'SCENE' else []
        if others:
            return None, [f"the timeline's markers are the key poses of {', '.join(others)} too: reduced to "
                          "the detected key poses (edit pose markers, Markers: Action, for one armature)"]
        frames = editing.marker_frames(obj, self.target)
        if frames:
            return frames, []
        where = "scene's timeline" if self.target == 'SCENE' else "action's pose markers"
        return None, [f"no Keypose markers in the {where}: reduced to the detected key poses"]


KEYPOSE_OT_reduce.__annotations__.update(reduce_properties())


class KEYPOSE_OT_clear(ReportingOperator, Operator):
    """Remove Keypose's markers (your own markers stay)"""

    bl_idname = "keypose.clear"
    bl_label = "Clear Key Pose Markers"
    bl_options = {'REGISTER', 'UNDO'}

    target: EnumProperty(name="Markers", default='ALL', items=[
        ('ALL', "All", "The scene's markers and the action's pose markers"),
        ('SCENE', "Scene", "Timeline markers of the scene"),
        ('ACTION', "Action", "Pose markers of the armature's action"),
    ])

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context, needs_action=False)

    def run(self, context):
        removed = sum(api.clear_markers(obj, self.target) for obj in target_armatures(context))
        return f"{removed} markers removed", []


def _as_typed(value):
    """A float property keeps single precision (0.1 reads back as 0.10000000149): the decimal typed."""
    return float(f"{value:.7g}") if isinstance(value, float) else value


def _frame_list(frames, most=12):
    text = ", ".join(str(f) for f in frames[:most])
    return text + (" …" if len(frames) > most else "")


classes = (KEYPOSE_OT_detect, KEYPOSE_OT_reduce, KEYPOSE_OT_clear)
