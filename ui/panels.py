"""The Keypose panel: one draw function, one panel class per editor sidebar."""

from functools import lru_cache

from bpy.types import Panel

from ..core.detectors import DETECTORS
from ..core.skeleton import BODY_POINTS, map_rig
from ..keypose_addon.props import method_param
from ..keypose_addon.sampling import bone_hierarchy
from ..operators.keyposes import MAP_PREFIX


@lru_cache(maxsize=32)
def auto_mapping(names, parents, rest):
    """The core's `BodyMap` of a rig without overrides, from its bone names and rest heads
    (cached: drawn on every redraw)."""
    return map_rig(names, parents, rest, required=())


def rest_mapping(obj):
    """`auto_mapping` of an armature: its hierarchy and bone heads at rest (armature space)."""
    names, parents = bone_hierarchy(obj)
    bones = obj.data.bones
    rest = tuple(tuple(round(c, 6) for c in bones[n].head_local) for n in names)
    return auto_mapping(names, parents, rest)


def fill_detect(op, settings, obj):
    """Give the detect button the panel's settings and the armature's overrides."""
    op.method, op.target = settings.method, settings.target
    for p in DETECTORS[settings.method].params:
        setattr(op, p.name, getattr(settings, method_param(settings.method, p.name)))
    op.use_frame_range = settings.use_frame_range
    op.frame_start, op.frame_end = settings.frame_start, settings.frame_end
    for point in BODY_POINTS:
        setattr(op, MAP_PREFIX + point, getattr(obj.keypose.mapping, point))


def draw_keypose(panel, context):
    layout = panel.layout
    layout.use_property_split = True
    layout.use_property_decorate = False
    obj = context.active_object
    if obj is None or obj.type != 'ARMATURE':
        layout.label(text="Select an armature", icon='INFO')
        return
    settings = context.scene.keypose
    layout.prop(settings, "method")
    column = layout.column(align=True)
    for p in DETECTORS[settings.method].params:
        column.prop(settings, method_param(settings.method, p.name))
    layout.prop(settings, "use_frame_range")
    if settings.use_frame_range:
        column = layout.column(align=True)
        column.prop(settings, "frame_start")
        column.prop(settings, "frame_end")
    layout.prop(settings, "target", expand=True)
    layout.prop(settings, "show_curve")
    _draw_mapping(layout, obj)

    row = layout.row(align=True)
    fill_detect(row.operator("keypose.detect", icon='MARKER_HLT'), settings, obj)
    row.operator("keypose.clear", text="", icon='X')
    _draw_reduce(layout, settings)
    layout.operator("keypose.report", icon='FILE_TEXT')
    _draw_result(layout, obj.keypose)


REDUCE_FIELDS = {'ERROR': "max_error_cm", 'FRAMES': "reduce_frames", 'RATIO': "reduce_ratio"}
REDUCE_SETTINGS = ("in_place", "source", "reduce_mode", *REDUCE_FIELDS.values(), "keep_contacts", "stepped",
                   "target")


def _draw_reduce(layout, settings):
    """The reduction's settings and its button, which gets them all."""
    column = layout.column(align=True)
    column.prop(settings, "source")
    column.prop(settings, "reduce_mode")
    if settings.reduce_mode in REDUCE_FIELDS:
        column.prop(settings, REDUCE_FIELDS[settings.reduce_mode])
    column.prop(settings, "keep_contacts")
    column.prop(settings, "stepped")
    row = layout.row(align=True)
    row.prop(settings, "in_place")
    op = row.operator("keypose.reduce", icon='ACTION')
    for name in REDUCE_SETTINGS:
        setattr(op, name, getattr(settings, name))


def _draw_mapping(layout, obj):
    found = obj.keypose
    layout.prop(found, "show_mapping", icon='TRIA_DOWN' if found.show_mapping else 'TRIA_RIGHT',
                emboss=False)
    if not found.show_mapping:
        return
    auto = rest_mapping(obj)
    box = layout.box()
    box.use_property_split = False
    for point in BODY_POINTS:
        row = box.row(align=True)
        split = row.split(factor=0.55, align=True)
        split.prop_search(found.mapping, point, obj.data, "bones")
        split.label(text=mapping_label(auto, point, getattr(found.mapping, point)))
    for warning in auto.warnings[:2]:
        box.label(text=warning, icon='ERROR')


def mapping_label(auto, point, override):
    """What the panel says of a body point: its bone and evidence (name, structure, both)."""
    if override:
        return "(override)"
    if point not in auto.points:
        return "—"
    return f"{auto.points[point]} ({auto.evidence[point]})"


def _draw_result(layout, found):
    if not found.method:
        return
    box = layout.box()
    box.label(text=f"{len(found.keyposes)} key poses ({found.method}) in {found.action}")
    frames = [k.frame for k in found.keyposes]
    if frames:
        box.label(text=", ".join(str(f) for f in frames[:10]) + (" …" if len(frames) > 10 else ""))
    if found.reduced_action:
        box.label(text=f"{found.reduced_action}: keys {found.keys_before} → {found.keys_after} "
                       f"on {found.frames_kept} frames")
        box.label(text=f"error mean {found.mean_error_cm:.2f} cm, max {found.max_error_cm:.2f} cm")


class KeyposePanel(Panel):
    """What the three panels share; only its subclasses are registered."""

    bl_label = "Keypose"
    bl_region_type = 'UI'
    bl_category = "Keypose"
    draw = draw_keypose


class KEYPOSE_PT_view3d(KeyposePanel):
    bl_space_type = 'VIEW_3D'


class KEYPOSE_PT_dopesheet(KeyposePanel):
    bl_space_type = 'DOPESHEET_EDITOR'


class KEYPOSE_PT_graph(KeyposePanel):
    bl_space_type = 'GRAPH_EDITOR'


classes = (KEYPOSE_PT_view3d, KEYPOSE_PT_dopesheet, KEYPOSE_PT_graph)
