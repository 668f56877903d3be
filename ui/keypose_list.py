"""The Key Poses sub-panel: the list of the armature's key poses, editable, the blocking preview
and the pose assets; under the Keypose panel of each sidebar."""

from bpy.types import UIList

from . import panels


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
        back = found.stepped
        layout.operator("keypose.blocking", text="Back to Curves" if back else "Blocking Preview",
                        icon='IPO_BEZIER' if back else 'IPO_CONSTANT').stepped = not back
    layout.operator("keypose.save_poses", icon='ASSET_MANAGER')


class KeyPosesPanel(panels.KeyposePanel):
    """What the three sub-panels share (the Keypose panel's sidebar tab); only its subclasses are registered."""

    bl_label = "Key Poses"
    draw = draw_keyposes


def sub_panel(parent):
    """The Key Poses panel under `parent`, in its sidebar."""
    name = parent.__name__.replace("KEYPOSE_PT_", "KEYPOSE_PT_keyposes_")
    return type(name, (KeyPosesPanel,), {"bl_space_type": parent.bl_space_type, "bl_parent_id": parent.__name__})


classes = (KEYPOSE_UL_keyposes, *(sub_panel(parent) for parent in panels.classes))
