"""One interface over every key-pose method: parameters, result and registry.

A detector is a class with a `name`, a tuple of `Param` (so the CLI, the Blender panel and
the batch job list the same parameters with the same defaults and ranges) and a
`detect(motion, body_map)` method returning `KeyPoses`.
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import MotionError, ParameterError


@dataclass(frozen=True)
class Param:
    name: str
    default: float
    minimum: float
    maximum: float
    unit: str  # "s" (seconds), "body" (body heights), "deg" (degrees), "" (count or ratio)
    description: str
    integer: bool = False


@dataclass
class KeyPoses:
    frames: np.ndarray  # sorted 0-based frame indices into the motion
    scores: np.ndarray  # one per frame in `frames`: larger is surer
    curve: np.ndarray | None  # (T,) the curve the frames were picked from, if any
    threshold: float | None  # the curve's threshold (τ in curve units), if any
    method: str
    params: dict
    n_frames: int
    fps: float
    body_points: dict = field(default_factory=dict)  # body point -> joint name used
    evidence: dict = field(default_factory=dict)  # body point -> "name", "structure", "both", "override"
    warnings: list = field(default_factory=list)
    frame_start: int = 0  # the scene frame of index 0, where the motion came from Blender

    def __post_init__(self):
        order = np.argsort(np.asarray(self.frames), kind="stable")
        self.frames = np.asarray(self.frames, dtype=np.int64)[order]
        self.scores = np.asarray(self.scores, dtype=np.float64)[order]

    def to_dict(self):
        d = asdict(self)
        d["frames"] = [int(f) for f in self.frames]
        d["scores"] = [round(float(s), 6) for s in self.scores]
        d["curve"] = None if self.curve is None else [round(float(c), 6) for c in self.curve]
        return d


class Detector:
    """Base class: validates parameters against `params`, checks the motion, then `_detect`."""

    name = ""
    label = ""
    description = ""
    params: tuple = ()
    body_points: tuple = ()  # the canonical body points this method reads
    min_frames = 3

    def __init__(self, **values):
        known = {p.name: p for p in self.params}
        unknown = set(values) - set(known)
        if unknown:
            raise ParameterError(
                f"method {self.name!r} has no parameter {', '.join(sorted(unknown))}; "
                f"it takes {', '.join(known) or 'none'}"
            )
        self.values = {}
        for p in self.params:
            v = values.get(p.name, p.default)
            if v is None:
                v = p.default
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{self.name}: {p.name} must be a number, got {v!r}") from None
            if not (p.minimum <= v <= p.maximum):
                raise ParameterError(
                    f"{self.name}: {p.name} = {v:g} is outside [{p.minimum:g}, {p.maximum:g}] {p.unit}"
                )
            self.values[p.name] = int(round(v)) if p.integer else v

    def detect(self, motion, body_map=None):
        """Key poses of `motion`; `body_map` maps body points to joint names (auto if None)."""
        from ..errors import MappingError
        from ..motion import upright
        from ..skeleton import map_motion

        if motion.n_frames < self.min_frames:
            raise MotionError(
                f"{motion.label}: {self.name} needs at least {self.min_frames} frames, "
                f"the motion has {motion.n_frames}"
            )
        mapping, evidence, warnings = {}, {}, []
        if self.body_points:
            try:
                found = map_motion(motion, body_map,
                                   required=[p for p in self.body_points if p not in OPTIONAL_POINTS])
            except MappingError as error:
                free = [name for name, cls in DETECTORS.items() if not cls.body_points]
                raise MappingError(error.missing, f"{error}; or use a method that needs no body points: "
                                   + ", ".join(free)) from None
            mapping, evidence, warnings = found.points, found.evidence, list(found.warnings)
            lacking = [p for p in self.body_points if p not in mapping]
            if lacking:
                warnings.append(f"the rig has no {', '.join(lacking)}: {self.name} bridges or leaves "
                                "out the bones they end (set them by hand to use them)")
            # size points (pelvis, head, legs) are read where present: check those too
            motion.require_finite([motion.index(j) for j in mapping.values()])
        else:
            motion.require_finite()
        note = None
        if "pelvis" in mapping and "head" in mapping:
            motion, note = upright(motion, mapping["pelvis"], mapping["head"])
        result = self._detect(motion, mapping)
        result.body_points = {p: mapping[p] for p in self.body_points if p in mapping}
        result.evidence = {p: evidence[p] for p in result.body_points}
        result.warnings = warnings + list(result.warnings) + ([note] if note else [])
        return result

    def _detect(self, motion, mapping):
        raise NotImplementedError

    def result(self, motion, frames, scores, curve=None, threshold=None, warnings=()):
        return KeyPoses(frames, scores, curve, threshold, self.name, dict(self.values),
                        motion.n_frames, motion.fps, warnings=list(warnings), frame_start=motion.frame_start)

    def frames_of(self, seconds, fps):
        """A duration in seconds as a whole number of frames, at least 1."""
        return max(1, int(round(seconds * fps)))


# points a rig may lack: a bone ending at one is bridged to the next point or left out
OPTIONAL_POINTS = ("neck", "toe_l", "toe_r")
STAND_INS = {"neck": "head"}  # the trunk without a neck bone ends at the head


def usable_bones(bones, mapping):
    """`bones` (body-point pairs) that the mapping can draw: a bone ending at a point the rig
    lacks runs on to the next bone's end (pelvis→neck→head: pelvis→head) or to its stand-in,
    else it is left out."""
    out = []
    for k, (a, b) in enumerate(bones):
        if a not in mapping:
            continue
        if b in mapping:
            out.append((a, b))
            continue
        onward = [c for a2, c in bones[k + 1:] if a2 == b and c in mapping]
        end = onward[0] if onward else STAND_INS.get(b)
        if end in mapping and end != a and (a, end) not in out:
            out.append((a, end))
    return tuple(out)


DETECTORS: dict = {}


def register(cls):
    DETECTORS[cls.name] = cls
    return cls


def params_by_name():
    """{parameter name: [(method, Param), ...]} over every detector, names sorted: the one union
    of parameters that the CLI, the batch job and the panel offer (each name once; a method
    takes the ones it has, with its own default and range)."""
    found = {}
    for cls in DETECTORS.values():
        for p in cls.params:
            found.setdefault(p.name, []).append((cls.name, p))
    return dict(sorted(found.items()))


def param_help(owners):
    """One line on a parameter that several methods may share: each method's meaning and default."""
    return "; ".join(sorted(f"{method}: {p.description} (default {p.default:g}{' ' + p.unit if p.unit else ''})"
                            for method, p in owners))


def given_params(method, value_of):
    """{name: value} of every detector parameter for which `value_of(name)` is not None (the rest
    keep the method's defaults), checked against `method`: a parameter it does not take, or a
    value out of its range, is a ParameterError before any work."""
    params = {name: value for name in params_by_name() if (value := value_of(name)) is not None}
    get_detector(method, **params)
    return params


def get_detector(method, **params):
    try:
        cls = DETECTORS[method]
    except KeyError:
        raise ParameterError(f"unknown method {method!r}; choose one of {', '.join(DETECTORS)}") from None
    return cls(**params)


def detect(motion, method, body_map=None, **params):
    """Run the named method with its parameters on a Motion."""
    return get_detector(method, **params).detect(motion, body_map)


def local_maxima(curve):
    """Indices of the strict local maxima of `curve`; a plateau counts once, at its middle."""
    c = np.asarray(curve, dtype=np.float64)
    if c.size < 3:
        return np.zeros(0, dtype=np.int64)
    d = np.diff(c)
    # walk plateaus: rising edge followed (after zero or more flats) by a falling edge
    nz = np.flatnonzero(d != 0)
    if nz.size < 2:
        return np.zeros(0, dtype=np.int64)
    s = np.sign(d[nz])
    peaks = np.flatnonzero((s[:-1] > 0) & (s[1:] < 0))
    left = nz[peaks] + 1
    right = nz[peaks + 1]
    return ((left + right) // 2).astype(np.int64)
