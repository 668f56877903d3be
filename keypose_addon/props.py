"""Settings and results stored in the .blend: scene settings, per-armature overrides and results.

`scene.keypose` holds what the panel edits (method, parameters, target); `object.keypose` holds,
per armature, the body-point overrides and the last key poses and reduction. The properties of
the detector parameters and body points are built from the core's registry, so the panel, the
operators and the batch job list the same ones.
"""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from bpy.types import PropertyGroup

from ..core.detectors import DEFAULT_METHOD, DETECTORS, params_by_name
from ..core.skeleton import BODY_POINTS

# kept at module level: Blender does not keep a reference to static enum items
METHOD_ITEMS = [(name, cls.label or name, cls.description) for name, cls in DETECTORS.items()]
TARGET_ITEMS = [
    ('SCENE', "Scene", "Timeline markers of the scene"),
    ('ACTION', "Action", "Pose markers of the armature's action"),
]
SOURCE_ITEMS = [
    ('MARKERS', "Markers", "Keypose's markers (KP …) of the chosen target as they are now: moved, deleted or "
                           "added by you (the detected key poses where there are none)"),
    ('DETECTED', "Detected", "The key poses detection found, whatever the markers say now"),
]
REDUCE_MODE_ITEMS = [
    ('KEY_POSES', "Key Poses", "Keys on the key poses only (and the first and last frame)"),
    ('ERROR', "Max Error", "Key poses, then more frames until no joint is off by more than Max Error"),
    ('FRAMES', "Frames", "Key poses, then the frames of largest error until there are this many"),
    ('RATIO', "Ratio", "Key poses, then the frames of largest error until this share of the frames"),
]


def method_property():
    return EnumProperty(name="Method", description="How key poses are found", items=METHOD_ITEMS,
                        default=DEFAULT_METHOD)


def target_property():
    return EnumProperty(name="Markers", description="Where the markers go", items=TARGET_ITEMS,
                        default='SCENE')


def reduce_properties():
    """How keypose.reduce chooses its frames: the same properties on the operator and the panel.
    Their limits bound the sliders only (soft): the API refuses a value out of range by name."""
    return {
        "source": EnumProperty(name="Key Poses", description="Which key poses the reduction keeps",
                               items=SOURCE_ITEMS, default='MARKERS'),
        "reduce_mode": EnumProperty(name="Keep", description="Which frames the reduction keeps",
                                    items=REDUCE_MODE_ITEMS, default='KEY_POSES'),
        "max_error_cm": FloatProperty(name="Max Error (cm)", default=1.0, soft_min=0.001, soft_max=10.0,
                                      description="No joint may be further than this from the original, "
                                                  "as Blender plays the result"),
        "reduce_frames": IntProperty(name="Frames", default=100, soft_min=2,
                                     description="How many frames to keep (with the key poses)"),
        "reduce_ratio": FloatProperty(name="Ratio", default=0.1, soft_min=0.001, soft_max=1.0, subtype='FACTOR',
                                      description="Which share of the frames to keep"),
        "keep_contacts": BoolProperty(name="Keep Foot Contacts", default=False,
                                      description="Keep the start and end of every foot contact, so reduced "
                                                  "walks do not slide"),
        "stepped": BoolProperty(name="Stepped (Blocking)", default=False,
                                description="Leave the result in stepped interpolation, to review the key poses "
                                            "as pose-to-pose blocking (Back to Curves restores the fitted curves)"),
    }


def _param_property(params, name, clamp=True):
    """A Blender property for detector parameters that share a name: first default, union of ranges.

    Without `clamp` the range only bounds the slider: Blender would clamp a value a script gives
    to a hard limit silently, and the core's error would then name a value nobody gave."""
    first = params[0]
    text = "; ".join(sorted({f"{p.description} ({p.unit})" if p.unit else p.description for p in params}))
    kind, cast = (IntProperty, int) if first.integer else (FloatProperty, float)
    lo, hi = cast(min(p.minimum for p in params)), cast(max(p.maximum for p in params))
    limits = {"min": lo, "max": hi} if clamp else {"soft_min": lo, "soft_max": hi}
    return kind(name=name.replace("_", " ").title(), description=text, default=cast(first.default), **limits)


def param_properties():
    """The operator's parameters: one property per distinct name across the detectors.

    Methods that share a name share the property. The operator passes a parameter only when
    it is set, so a method gets its own default otherwise, and the core checks its own range
    (the property does not clamp: the error names the value given).
    """
    return {name: _param_property([p for _, p in owners], name, clamp=False)
            for name, owners in params_by_name().items()}


def method_param(method, name):
    """The panel's property of one method's parameter: each method keeps its own value."""
    return f"{method}_{name}"


def method_param_properties():
    """The panel's parameters: one property per method and parameter, with that method's default."""
    return {method_param(cls.name, p.name): _param_property([p], p.name)
            for cls in DETECTORS.values() for p in cls.params}


def body_point_properties(prefix=""):
    """A bone-name property per body point; empty means 'found automatically'."""
    return {prefix + point: StringProperty(
        name=point.replace("_l", " L").replace("_r", " R").title(),
        description=f"Bone whose head is the {point.replace('_', ' ')} "
                    "(empty: found from the skeleton's shape and the bone names)")
        for point in BODY_POINTS}


class KEYPOSE_PG_mapping(PropertyGroup):
    """Body-point overrides of one armature."""


KEYPOSE_PG_mapping.__annotations__.update(body_point_properties())


class KEYPOSE_PG_keypose(PropertyGroup):
    frame: IntProperty(name="Frame", description="Scene frame of the key pose")
    score: FloatProperty(name="Score", description="How sure the method is (larger is surer)")
    by_user: BoolProperty(name="Added", description="Added by hand, not found by the method")


def _jump_to_keypose(found, context):
    """Clicking a key pose in the list moves the scene to it."""
    if 0 <= found.active_keypose < len(found.keyposes):
        context.scene.frame_current = found.keyposes[found.active_keypose].frame


class KEYPOSE_PG_object(PropertyGroup):
    """What Keypose keeps on an armature: overrides, the last key poses, the last reduction."""

    mapping: PointerProperty(type=KEYPOSE_PG_mapping)
    show_mapping: BoolProperty(name="Body Points", description="Show the body-point mapping")
    keyposes: CollectionProperty(type=KEYPOSE_PG_keypose)
    active_keypose: IntProperty(name="Key Pose", description="The key pose selected in the list",
                                default=-1, update=_jump_to_keypose)
    method: StringProperty(name="Method")
    params: StringProperty(name="Parameters", description="The detector's parameters, as JSON")
    body_points: StringProperty(name="Body Points", description="Body point to bone used, as JSON")
    action: StringProperty(name="Action", description="The action the key poses were found in")
    frame_start: IntProperty(name="First Frame")
    n_frames: IntProperty(name="Frames", description="Length of the range searched")
    fps: FloatProperty(name="FPS")
    reduced_action: StringProperty(name="Reduced Action")
    keys_before: IntProperty(name="Keys Before")
    keys_after: IntProperty(name="Keys After")
    mean_error_cm: FloatProperty(name="Mean Error (cm)")
    max_error_cm: FloatProperty(name="Max Error (cm)")
    frames_kept: IntProperty(name="Frames Kept", description="Frames that carry a key after the reduction")
    reduced_first: IntProperty(name="First Reduced Frame")
    reduced_last: IntProperty(name="Last Reduced Frame")
    stepped: BoolProperty(name="Stepped", description="The reduced keys are stepped (blocking preview)")


class KEYPOSE_PG_scene(PropertyGroup):
    """The panel's settings; its buttons pass them to the operators."""

    method: method_property()
    target: target_property()
    use_frame_range: BoolProperty(name="Custom Range",
                                  description="Search a frame range of your own instead of the action's")
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=250)
    in_place: BoolProperty(name="In Place",
                           description="Reduce the action itself instead of a copy")
    timeline_of: StringProperty(name="Timeline Markers Of",
                                description="The armatures whose key poses the scene's Keypose markers are, as JSON")
    show_curve: BoolProperty(name="Show Curve", default=True,
                             description="Draw the detector's curve and the key poses over the Dope Sheet "
                                         "and Timeline")


KEYPOSE_PG_scene.__annotations__.update(method_param_properties())
KEYPOSE_PG_scene.__annotations__.update(reduce_properties())

classes = (KEYPOSE_PG_mapping, KEYPOSE_PG_keypose, KEYPOSE_PG_object, KEYPOSE_PG_scene)


_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)  # type: ignore[func-returns-value, misc]  # stub says None


def register():
    _register_classes()
    bpy.types.Scene.keypose = PointerProperty(type=KEYPOSE_PG_scene)
    bpy.types.Object.keypose = PointerProperty(type=KEYPOSE_PG_object)


def unregister():
    del bpy.types.Object.keypose
    del bpy.types.Scene.keypose
    _unregister_classes()
