"""Panels in the sidebars of the 3D Viewport, Dope Sheet and Graph Editor, and the import menu entry."""

from ..keypose_addon.registration import register_classes, unregister_classes
from . import keypose_list, menus, overlay, panels


def register():
    register_classes(panels.classes + keypose_list.classes)  # sub-panels after their parents
    menus.register()
    overlay.register()


def unregister():
    overlay.unregister()
    menus.unregister()
    unregister_classes(panels.classes + keypose_list.classes)
