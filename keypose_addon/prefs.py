"""Add-on preferences: how the armature is played when it is sampled."""

import bpy
from bpy.props import EnumProperty
from bpy.types import AddonPreferences

from . import ADDON_PACKAGE


class KEYPOSE_AP_preferences(AddonPreferences):
    bl_idname = ADDON_PACKAGE

    sampling: EnumProperty(
        name="Sampling",
        description="How bone positions are read from the animation",
        items=[
            ('AUTO', "Automatic", "The fast way where it is exact for the rig, frame by frame otherwise"),
            ('EXACT', "Frame by Frame", "Always play the scene frame by frame (slow, always exact)"),
        ],
        default='AUTO',
    )

    def draw(self, context):
        self.layout.prop(self, "sampling")


def exact_sampling(context):
    """The `exact` argument of the API for these preferences (None: the API chooses)."""
    addon = context.preferences.addons.get(ADDON_PACKAGE)
    return True if addon is not None and addon.preferences.sampling == 'EXACT' else None


classes = (KEYPOSE_AP_preferences,)

register, unregister = bpy.utils.register_classes_factory(classes)  # type: ignore[func-returns-value, misc]  # stub says None
