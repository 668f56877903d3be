"""keypose.propagate: carry the active armature's key poses to the other selected armatures.

Each target gets the key poses at the same phases of its own action (`api.propagate`), stored
and marked as if detected there; a target whose alignment cost says it is probably another
movement is still done, with a warning.
"""

from bpy.types import Operator

from ..keypose_addon import api, guards
from ..keypose_addon.prefs import exact_sampling
from ..keypose_addon.props import target_property
from .common import ReportingOperator, poll_armature, target_armatures


class KEYPOSE_OT_propagate(ReportingOperator, Operator):
    """Carry the active armature's key poses to the same phases of every other selected armature's
    action (other takes of the same movement), and mark them"""

    bl_idname = "keypose.propagate"
    bl_label = "Carry Key Poses"
    bl_options = {'REGISTER', 'UNDO'}

    target: target_property()

    @classmethod
    def poll(cls, context):
        if not poll_armature(cls, context):
            return False
        if len(target_armatures(context)) < 2:
            cls.poll_message_set("Select the armatures to carry the active one's key poses to")
            return False
        return True

    def run(self, context):
        source = target_armatures(context)[0]
        reference = api.stored_keyposes(source)  # before anything changes
        found, carried_to = [], []

        def carry(_context, obj):
            if obj == source:
                return f"reference, {len(reference.frames)} key poses", []
            guards.require_markable(obj, self.target)
            keyposes, cost = api.propagate(source, obj, exact=exact_sampling(_context))
            if self.target == 'ACTION':
                api.add_markers(obj, keyposes, 'ACTION')
            found.append(keyposes)
            carried_to.append(obj)
            return f"{len(keyposes.frames)} key poses (cost {cost:.2f})", keyposes.warnings

        message, warnings = self.each_armature(context, carry)
        if self.target == 'SCENE':
            api.mark_scene([reference] + found, [source] + carried_to)
        return message, warnings


classes = (KEYPOSE_OT_propagate,)
