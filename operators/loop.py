"""The animator's loop on the key poses: add and delete them by hand, preview the reduction as
stepped blocking and go back to its curves, save them as pose assets.

The list's operators work on the active armature (the list is its key poses); the blocking one
on every selected armature, as `keypose.reduce` does.
"""

from bpy.props import BoolProperty, IntProperty
from bpy.types import Operator

from ..keypose_addon import blocking, editing, poses
from ..keypose_addon.props import target_property
from .common import ReportingOperator, poll_stored, target_armatures


def poll_keyposes(cls, context):
    return poll_stored(cls, context, "method", "Detect key poses first")


def active_armature(context):
    """The armature whose key poses the list shows: the active one (else the first selected)."""
    return target_armatures(context)[0]


class KEYPOSE_OT_add_keypose(ReportingOperator, Operator):
    """Add a key pose at the current frame, with its marker"""

    bl_idname = "keypose.add_keypose"
    bl_label = "Add Key Pose"
    bl_options = {'REGISTER', 'UNDO'}

    frame: IntProperty(name="Frame", description="Scene frame of the new key pose (default: the current frame)")
    target: target_property()

    @classmethod
    def poll(cls, context):
        return poll_keyposes(cls, context)

    def run(self, context):
        frame = self.frame if self.properties.is_property_set("frame") else context.scene.frame_current
        editing.add_keypose(active_armature(context), frame, self.target)
        return f"key pose added at frame {frame}", []


class KEYPOSE_OT_remove_keypose(ReportingOperator, Operator):
    """Delete the selected key pose and its marker"""

    bl_idname = "keypose.remove_keypose"
    bl_label = "Delete Key Pose"
    bl_options = {'REGISTER', 'UNDO'}

    index: IntProperty(name="Index", default=-1, description="Which key pose in the list (-1: the selected one)")
    target: target_property()

    @classmethod
    def poll(cls, context):
        return poll_keyposes(cls, context)

    def run(self, context):
        obj = active_armature(context)
        frame = editing.remove_keypose(obj, self.index if self.index >= 0 else obj.keypose.active_keypose,
                                       self.target)
        return f"key pose at frame {frame} deleted", []


class KEYPOSE_OT_blocking(ReportingOperator, Operator):
    """Stepped: hold every reduced key until the next, to review the key poses as blocking. Not
    stepped: back to the curves the reduction fitted"""

    bl_idname = "keypose.blocking"
    bl_label = "Blocking Preview"
    bl_options = {'REGISTER', 'UNDO'}

    stepped: BoolProperty(name="Stepped", default=True,
                          description="Stepped interpolation (off: back to the fitted curves)")

    @classmethod
    def poll(cls, context):
        return poll_stored(cls, context, "reduced_action", "Reduce the action first")

    def run(self, context):
        def change(context, obj):
            (blocking.step if self.stepped else blocking.fit)(obj)
            return f"{obj.animation_data.action.name}: {'stepped keys' if self.stepped else 'fitted curves'}", []
        return self.each_armature(context, change)


class KEYPOSE_OT_save_poses(ReportingOperator, Operator):
    """Save each key pose of the active armature as a pose asset (<action> KP <n>) in this file,
    replacing those saved before for the action"""

    bl_idname = "keypose.save_poses"
    bl_label = "Save as Pose Assets"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return poll_keyposes(cls, context)

    def run(self, context):
        saved = poses.save_poses(active_armature(context))
        return f"{len(saved)} pose assets saved: {saved[0].name} … {saved[-1].name}", []


classes = (KEYPOSE_OT_add_keypose, KEYPOSE_OT_remove_keypose, KEYPOSE_OT_blocking, KEYPOSE_OT_save_poses)
