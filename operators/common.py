"""What every Keypose operator does alike: find its armatures, poll for them, turn errors into reports."""

from ..core.errors import KeyposeError
from ..keypose_addon import guards
from ..keypose_addon.actions import missing_action


def target_armatures(context):
    """The armatures an operator works on: the active one and every selected one, active first."""
    active = context.active_object
    found = [active] if active is not None and active.type == 'ARMATURE' else []
    return found + sorted((o for o in context.selected_objects if o.type == 'ARMATURE' and o != active),
                          key=lambda o: o.name)


def has_action(obj):
    return obj.animation_data is not None and obj.animation_data.action is not None


def poll_armature(cls, context, needs_action=True):
    """True when there is a local armature to work on (with an action if `needs_action`); says why not."""
    armatures = target_armatures(context)
    if not armatures:
        cls.poll_message_set("Select an armature")
        return False
    if needs_action:
        playing = [o for o in armatures if has_action(o)]
        if not playing:
            cls.poll_message_set(missing_action(armatures[0], "to work on"))
            return False
        armatures = playing
    if all(guards.refusal(o) for o in armatures):
        cls.poll_message_set(guards.refusal(armatures[0]))
        return False
    return True


def poll_stored(cls, context, attribute, message):
    """`poll_armature`, and one of the armatures has `obj.keypose.<attribute>` (else says `message`)."""
    if not poll_armature(cls, context):
        return False
    if not any(getattr(obj.keypose, attribute) for obj in target_armatures(context)):
        cls.poll_message_set(message)
        return False
    return True


class ReportingOperator:
    """Mix-in: `run(context)` returns (message, warnings); a KeyposeError becomes an error report.

    The API raises before it changes anything, so a cancelled run leaves the file as it was.
    """

    def execute(self, context):
        try:
            message, warnings = self.run(context)
        except KeyposeError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        for warning in warnings:
            self.report({'WARNING'}, warning)
        self.report({'INFO'}, message)
        return {'FINISHED'}

    def run(self, context):
        raise NotImplementedError

    def each_armature(self, context, work):
        """`work(context, obj)` -> (message, warnings) on every target armature; the joint result.

        An armature that fails is left as it was and named in a warning while the others go on
        (each has its own action); if every one fails, the operator fails with their errors.
        """
        armatures = target_armatures(context)
        messages, warnings, failures = [], [], []
        for obj in armatures:
            name = f"{obj.name}: " if len(armatures) > 1 else ""
            try:
                message, notes = work(context, obj)
            except KeyposeError as error:
                failures.append(str(error))
                continue
            messages.append(name + message)
            warnings += [name + note for note in notes]
        if not messages:
            raise KeyposeError("; ".join(failures))
        return "; ".join(messages), [f"skipped: {failure}" for failure in failures] + warnings
