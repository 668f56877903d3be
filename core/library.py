"""The command line's work on one file, as functions a worker process or a Dask worker can run.

Each takes the options of the command (a dict: asf, units, fps, method, params) and a path,
and returns what the command keeps of the file, small and picklable; the command writes its
outputs itself once every file is done (see `pool`).
"""

import time
from pathlib import Path

from . import report
from .detectors import detect
from .io import read_motion


def read(options, path):
    return read_motion(path, asf=options.get("asf"), units=options.get("units"), fps=options.get("fps"))


def timed_detect(options, path):
    """(motion, key poses, seconds the detector took) of one file."""
    motion = read(options, path)
    start = time.perf_counter()
    keyposes = detect(motion, options["method"], **options.get("params", {}))
    return motion, keyposes, time.perf_counter() - start


def detect_file(options, path):
    """The `detect --json` object of one file."""
    _motion, kp, seconds = timed_detect(options, path)
    return {"file": str(path), "frames": [int(f) for f in kp.frames],
            "scores": [round(float(s), 6) for s in kp.scores], "n_frames": kp.n_frames, "fps": kp.fps,
            "method": kp.method, "params": kp.params, "body_points": kp.body_points, "warnings": kp.warnings,
            "seconds": round(seconds, 4)}


def positions_file(options, path):
    """The arrays `positions` saves of one file."""
    motion = read(options, path)
    return {"positions": motion.positions, "names": list(motion.names), "parents": list(motion.parents),
            "fps": motion.fps}


def report_section(options, path):
    """The HTML report's section of one file."""
    motion, kp, seconds = timed_detect(options, path)
    return report.motion_section(Path(path).name, motion, kp, {"seconds": round(seconds, 3)})
