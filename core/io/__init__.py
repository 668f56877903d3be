"""Reading motion files: BVH and ASF/AMC to a Motion (joint positions) or a Rig (rest pose + rotations).

`read_motion` and `read_rig` pick the reader from the file name. What the readers share lives
in `text` (bytes, units, numbers in bulk) and `chain` (forward kinematics over frames).
"""

from pathlib import Path

from ..errors import MotionFileError
from ..motion import Motion

AMC_DEFAULT_FPS = 120.0  # AMC files carry no rate; HDM05 (`_120.amc`) and CMU are 120 fps


def read_motion(path, asf=None, units=None, fps=None, warnings=None):
    """Joint positions of a .bvh file, or of an .amc file with its ASF skeleton.

    `asf` defaults to the only .asf file next to the .amc (or the only one whose name starts
    the .amc's name, as HDM_bd.asf for HDM_bd_squat_001_120.amc). `units` is metres per file
    unit (guessed when None), `fps` overrides the file's rate (AMC has none: 120). Notes such as
    the guessed unit are appended to the list `warnings` when one is given.
    """
    from .asfamc import read_asf_amc
    from .bvh import read_bvh

    path, kind = _kind(path)
    if kind == ".bvh":
        motion = read_bvh(path, units=units, warnings=warnings)
        if fps is not None and fps != motion.fps:
            motion = Motion(motion.positions, motion.names, motion.parents, fps, motion.source)
        return motion
    return read_asf_amc(find_asf(path, asf), path, units=units, fps=fps or AMC_DEFAULT_FPS,
                        warnings=warnings)


def read_rig(path, asf=None, units=None, fps=None, warnings=None):
    """The Rig (rest pose, root path, local rotations) of a .bvh or .amc file; see `read_motion`."""
    from .asfamc import read_amc_rig
    from .bvh import read_bvh_rig

    path, kind = _kind(path)
    if kind == ".bvh":
        rig = read_bvh_rig(path, units=units, warnings=warnings)
        if fps is not None:
            rig.fps = float(fps)
        return rig
    return read_amc_rig(find_asf(path, asf), path, units=units, fps=fps or AMC_DEFAULT_FPS,
                        warnings=warnings)


def _kind(path):
    path = Path(path)
    kind = path.suffix.lower()
    if kind == ".asf":
        raise MotionFileError(path, "an .asf file holds only a skeleton: read its .amc motion "
                              "(and give this file with --asf)")
    if kind not in (".bvh", ".amc"):
        raise MotionFileError(path, f"unknown motion file type {path.suffix or '(none)'!r}: "
                              "expected .bvh or .amc")
    return path, kind


def find_asf(amc_path, asf=None):
    """The skeleton of an .amc file: `asf` if given, else the one .asf beside it that fits."""
    if asf is not None:
        return Path(asf)
    amc_path = Path(amc_path)
    folder = amc_path.parent
    found = sorted(p for p in folder.glob("*") if p.suffix.lower() == ".asf" and p.is_file())
    if len(found) > 1:
        stem = amc_path.stem.lower()
        found = [p for p in found if stem.startswith(p.stem.lower() + "_")] or found
    if len(found) != 1:
        listed = ", ".join(p.name for p in found) if found else "none"
        raise MotionFileError(amc_path, f"cannot tell which skeleton (.asf) this motion uses "
                              f"(.asf files beside it: {listed}); give it with --asf")
    return found[0]
