"""Thin operators, one job each: they read their own properties and call `keypose_addon.api`."""

import bpy

from . import import_amc, keyposes, loop, propagate, report

classes = keyposes.classes + loop.classes + import_amc.classes + report.classes + propagate.classes

register, unregister = bpy.utils.register_classes_factory(classes)  # type: ignore[func-returns-value, misc]  # stub says None
