"""The Key Poses sub-panel: the list of the armature's key poses, editable, the blocking preview
and the pose assets; under the Keypose panel of each sidebar."""

from bpy.types import Panel, UIList

from .panels import KEYPOSE_PT_dopesheet, KEYPOSE_PT_graph, KEYPOSE_PT_view3d


class KEYPOSE_UL_keyposes(UIList):
    """One row per key pose: its scene frame, its time from the start of the range, its score.
    Clicking one makes it the active key pose, which moves the scene there (props._jump_to_keypose)."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=str(item.frame), icon='KEYFRAME_HLT' if item.by_user else 'KEYFRAME')
        row.label(text=f"{(item.frame - data.frame_start) / data.fps:.2f} s" if data.fps else "")
        row.label(text="added" if item.by_user else f"{item.score:.3g}")


def draw_keyposes(panel, context):
    layout = panel.layout
    obj = context.active_object
    if obj is None or obj.type != 'ARMATURE' or not obj.keypose.method:
        layout.label(text="Detect key poses first", icon='INFO')
        return
    found, target = obj.keypose, context.scene.keypose.target
    header = layout.row()
    for text in ("Frame", "Time", "Score"):
        header.label(text=text)
    row = layout.row()
    row.template_list("KEYPOSE_UL_keyposes", "", found, "keyposes", found, "active_keypose", rows=5)
    column = row.column(align=True)
    column.operator("keypose.add_keypose", text="", icon='ADD').target = target
    column.operator("keypose.remove_keypose", text="", icon='REMOVE').target = target
    if found.reduced_action:
        if found.stepped:
            layout.operator("keypose.fitted_curves", icon='IPO_BEZIER')
        else:
            layout.operator("keypose.blocking", icon='IPO_CONSTANT')
    layout.operator("keypose.save_poses", icon='ASSET_MANAGER')


class KeyPosesPanel(Panel):
    """What the three sub-panels share; only its subclasses are registered."""

    bl_label = "Key Poses"
    bl_region_type = 'UI'
    bl_category = "Keypose"
    draw = draw_keyposes


class KEYPOSE_PT_keyposes_view3d(KeyPosesPanel):
    bl_space_type = 'VIEW_3D'
    bl_parent_id = KEYPOSE_PT_view3d.__name__


class KEYPOSE_PT_keyposes_dopesheet(KeyPosesPanel):
    bl_space_type = 'DOPESHEET_EDITOR'
    bl_parent_id = KEYPOSE_PT_dopesheet.__name__


class KEYPOSE_PT_keyposes_graph(KeyPosesPanel):
    bl_space_type = 'GRAPH_EDITOR'
    bl_parent_id = KEYPOSE_PT_graph.__name__


classes = (KEYPOSE_UL_keyposes, KEYPOSE_PT_keyposes_view3d, KEYPOSE_PT_keyposes_dopesheet, KEYPOSE_PT_keyposes_graph)
