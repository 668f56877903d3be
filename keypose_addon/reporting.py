"""HTML reports of armatures (the core's report, with what Blender knows: action, keys, error)."""

import time

from ..core import report
from ..core.detectors import detect
from . import api
from .actions import object_action


def armature_section(obj, method, body_map=None, exact=None, **params):
    """Sample and detect `obj` (nothing in the scene changes) and return its report section."""
    start = time.perf_counter()
    notes = []
    motion = api.sample(obj, exact=exact, warnings=notes)
    keyposes = detect(motion, method, body_map=body_map, **params)
    keyposes.warnings[:0] = notes
    keyposes.frame_start = api.frame_range(obj)[0]  # labelled in scene frames, as the markers are
    found = obj.keypose
    reduced = {"action": found.reduced_action, "keys_before": found.keys_before, "keys_after": found.keys_after,
               "mean_error_cm": found.mean_error_cm, "max_error_cm": found.max_error_cm}
    return section(obj, motion, keyposes, time.perf_counter() - start, reduced if found.reduced_action else None)


def section(obj, motion, keyposes, seconds, reduced=None):
    """The report section of one armature: its curve and key poses, time, and reduction if any."""
    numbers = {"seconds": round(seconds, 3)}
    if reduced:
        numbers.update({"reduced action": reduced["action"],
                        "keys": f"{reduced['keys_before']} → {reduced['keys_after']}",
                        "error (cm)": f"mean {reduced['mean_error_cm']:.2f}, max {reduced['max_error_cm']:.2f}"})
    action, _ = object_action(obj)
    title = f"{obj.name} · {action.name if action else 'no action'}"
    return report.motion_section(title, motion, keyposes, numbers)


def write(path, sections, title="Keypose report"):
    report.write(path, title, sections)
