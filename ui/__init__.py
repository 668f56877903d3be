"""Panels in the sidebars of the 3D Viewport, Dope Sheet and Graph Editor, and the import menu entry."""

import bpy

from . import keypose_list, menus, overlay, panels

PANELS = panels.classes + keypose_list.classes  # sub-panels after their parents
_register_panels, _unregister_panels = bpy.utils.register_classes_factory(PANELS)  # type: ignore[func-returns-value, misc]  # stub says None


def register():
    _register_panels()
    menus.register()
    overlay.register()


def unregister():
    overlay.unregister()
    menus.unregister()
    _unregister_panels()
