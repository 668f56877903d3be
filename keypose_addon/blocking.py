"""Blocking preview: the reduced keys in stepped interpolation, and back to the fitted curves.

Animators review pose-to-pose blocking with every pose held until the next one. Stepping changes
only the keys' interpolation, never their handles: the reduction's fitted (FREE) handles stay in
the keys, so going back to Bézier gives exactly the fitted curves again. Only the keys inside the
reduced range are touched (the reduction wrote them all as Bézier); keys outside keep theirs.
"""

import numpy as np

from ..core.errors import KeyposeError
from . import guards
from .actions import action_fcurves, object_action
from .writing import enum_value


def step(obj):
    """The reduced keys of `obj`'s action held until the next key (CONSTANT interpolation)."""
    _set_interpolation(obj, 'CONSTANT')
    obj.keypose.stepped = True


def fit(obj):
    """The reduced keys of `obj`'s action back on their fitted Bézier curves."""
    _set_interpolation(obj, 'BEZIER')
    obj.keypose.stepped = False


def reduced_action(obj):
    """The action `obj` plays, if it is the one Keypose reduced last; a KeyposeError otherwise."""
    found = obj.keypose
    action, slot = object_action(obj)
    if not found.reduced_action:
        raise KeyposeError(f"{obj.name}: nothing reduced yet (reduce it first)")
    if action is None or action.name != found.reduced_action:
        playing = action.name if action else "no action"
        raise KeyposeError(f"{obj.name} plays {playing!r}, not the reduced action {found.reduced_action!r}")
    guards.require_local(obj, action)
    return action, slot


def _set_interpolation(obj, interpolation):
    action, slot = reduced_action(obj)
    first, last = obj.keypose.reduced_first, obj.keypose.reduced_last
    value = enum_value("interpolation", interpolation)
    for fc in action_fcurves(action, slot):
        points = fc.keyframe_points
        co = np.empty(2 * len(points))
        points.foreach_get("co", co)
        frames = co[0::2]
        modes = np.empty(len(points), dtype=np.int32)
        points.foreach_get("interpolation", modes)
        modes[(frames >= first) & (frames <= last)] = value
        points.foreach_set("interpolation", modes)
    action.update_tag()  # the pose on screen follows
