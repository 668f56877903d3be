"""The animator's loop on the key poses: add and delete them by hand, preview the reduction as
stepped blocking and go back to its curves, save them as pose assets.

The list's operators work on the active armature (the list is its key poses); the blocking ones
on every selected armature, as `keypose.reduce` does.
"""

from bpy.props import IntProperty
from bpy.types import Operator

from ..keypose_addon import blocking, editing, poses
from ..keypose_addon.props import target_property
from .common import ReportingOperator, poll_armature, target_armatures


def poll_keyposes(cls, context):
    """An armature with key poses found (the active one)."""
    if not poll_armature(cls, context, needs_action=False):
        return False
    obj = context.active_object
    if obj is None or obj.type != 'ARMATURE' or not obj.keypose.method:
        cls.poll_message_set("Detect key poses first")
        return False
    return True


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
        editing.add_keypose(context.active_object, frame, self.target)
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
        obj = context.active_object
        frame = editing.remove_keypose(obj, self.index if self.index >= 0 else obj.keypose.active_keypose,
                                       self.target)
        return f"key pose at frame {frame} deleted", []


class BlockingOperator(ReportingOperator):
    """What the two blocking operators share: `change(obj)` on every reduced armature, said as `done`."""

    @classmethod
    def poll(cls, context):
        if not poll_armature(cls, context):
            return False
        if not any(obj.keypose.reduced_action for obj in target_armatures(context)):
            cls.poll_message_set("Reduce the action first")
            return False
        return True

    def run(self, context):
        def change(context, obj):
            self.change(obj)
            return f"{obj.animation_data.action.name}: {self.done}", []
        return self.each_armature(context, change)


class KEYPOSE_OT_blocking(BlockingOperator, Operator):
    """Hold every reduced key until the next (stepped interpolation), to review the key poses as blocking"""

    bl_idname = "keypose.blocking"
    bl_label = "Blocking Preview"
    bl_options = {'REGISTER', 'UNDO'}
    change = staticmethod(blocking.step)
    done = "stepped keys"


class KEYPOSE_OT_fitted_curves(BlockingOperator, Operator):
    """Back from the blocking preview to the curves the reduction fitted"""

    bl_idname = "keypose.fitted_curves"
    bl_label = "Back to Curves"
    bl_options = {'REGISTER', 'UNDO'}
    change = staticmethod(blocking.fit)
    done = "fitted curves"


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
        saved = poses.save_poses(context.active_object)
        return f"{len(saved)} pose assets saved: {saved[0].name} … {saved[-1].name}", []


classes = (KEYPOSE_OT_add_keypose, KEYPOSE_OT_remove_keypose, KEYPOSE_OT_blocking, KEYPOSE_OT_fitted_curves,
           KEYPOSE_OT_save_poses)
