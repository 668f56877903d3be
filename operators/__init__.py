"""Thin operators, one job each: they read their own properties and call `keypose_addon.api`."""

from ..keypose_addon.registration import register_classes, unregister_classes
from . import import_amc, keyposes, loop, propagate, report

classes = keyposes.classes + loop.classes + import_amc.classes + report.classes + propagate.classes


def register():
    register_classes(classes)


def unregister():
    unregister_classes(classes)
