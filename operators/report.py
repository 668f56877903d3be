"""keypose.report: an HTML report of the active armature's key poses, written to a file."""

from bpy.props import StringProperty
from bpy.types import Operator
from bpy_extras.io_utils import ExportHelper

from ..core.detectors import DETECTORS
from ..keypose_addon import api, reporting
from ..keypose_addon.prefs import exact_sampling
from ..keypose_addon.props import method_param
from .common import ReportingOperator, poll_armature


class KEYPOSE_OT_report(ReportingOperator, Operator, ExportHelper):  # type: ignore[misc]
    """Write the curve and the key poses of the active armature, as the panel's settings find them, to an HTML file"""

    bl_idname = "keypose.report"
    bl_label = "Write Report"
    bl_options = {'REGISTER'}  # writes a file, changes nothing in the scene

    filename_ext = ".html"
    filter_glob: StringProperty(default="*.html", options={'HIDDEN'})

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context)

    def run(self, context):
        obj, settings = context.active_object, context.scene.keypose
        params = {p.name: getattr(settings, method_param(settings.method, p.name))
                  for p in DETECTORS[settings.method].params}
        section = reporting.armature_section(obj, settings.method, api.body_map(obj), exact_sampling(context),
                                              **params)
        reporting.write(self.filepath, [section])
        return f"wrote {self.filepath}", []


classes = (KEYPOSE_OT_report,)
