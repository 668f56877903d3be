"""Which action a reduction is measured against, and how the armature plays it while it is read.

A reduction by Keypose records on the action it writes (an ID custom property, ORIGINAL_KEY)
the action it came from: the original the copy mode keeps with a fake user, or the backup of
the original that an in-place reduction keeps (`<action>.original`, with a fake user: the way
back). Reducing that result again then reads, keys and measures the original mocap, not the
reduced keys, so the error the user is told is the distance from the mocap.

Where the original is lost (deleted, or its curves no longer match the result's), the action
itself is the reference and the result says so (`Reference.reduced`).
"""

from contextlib import contextmanager
from dataclasses import dataclass

import bpy

from .actions import SLOTTED, action_fcurves, assign_action, object_action

ORIGINAL_KEY = "keypose_original"  # on a reduced action: the action it was reduced from
BACKUP_SUFFIX = ".original"  # the in-place reduction's backup of the original


@dataclass(frozen=True)
class Reference:
    action: object  # the action read and measured against (bpy.types.Action)
    reduced: bool  # whether it is itself a reduction by Keypose (its original lost)
    note: str | None  # what the user is told about it (None: the action itself, not reduced)


def find(obj, action, slot):
    """The Reference for reducing `action` (which `obj` plays through `slot`): the oldest action
    it was reduced from, following reductions back, whose curves match it; else `action`."""
    chain, current = [action], action
    while ORIGINAL_KEY in current:
        parent = current[ORIGINAL_KEY]
        if not isinstance(parent, bpy.types.Action) or parent in chain:
            break
        chain.append(parent)
        current = parent
    reference = next((a for a in reversed(chain) if a is action or _same_curves(a, action, slot)), action)
    reduced = ORIGINAL_KEY in reference or (reference is action and obj.keypose.reduced_action == action.name)
    if reference is not action:
        note = (f"{action.name!r} is a reduction by Keypose: it is reduced again from its original "
                f"{reference.name!r}, and the error is measured against that")
        if reduced:
            note += ", itself a reduction by Keypose whose original is lost"
    elif reduced:
        note = (f"{action.name!r} is already a reduction by Keypose and its original is lost: the error is "
                "measured against its keys, not against the mocap")
    else:
        note = None
    return Reference(reference, reduced, note)


def _same_curves(original, action, slot):
    """Whether `original` animates, through the slot like `slot`, the same channels as `action`."""
    other = original.slots.get(slot.identifier) if SLOTTED and slot is not None else None
    if SLOTTED and slot is not None and other is None:
        return False
    return _channels(original, other) == _channels(action, slot)


def _channels(action, slot):
    return {(fc.data_path, fc.array_index) for fc in action_fcurves(action, slot) if len(fc.keyframe_points)}


@contextmanager
def playing(obj, action):
    """`obj` plays `action` (through its slot like the one it has now) for the while, then what
    it played before."""
    current, slot = object_action(obj)
    if action is current:
        yield
        return
    assign_action(obj, action, slot)
    try:
        yield
    finally:
        assign_action(obj, current, slot)


def record(reduced, reference):
    """Record on the `reduced` action the action it was reduced from."""
    reduced[ORIGINAL_KEY] = reference


def keep_backup(action, backup):
    """Keep `backup` (a copy of `action` from before an in-place reduction) as its original: the
    way back, with a fake user, recorded on `action`."""
    backup.name = action.name + BACKUP_SUFFIX
    backup.use_fake_user = True
    record(action, backup)
