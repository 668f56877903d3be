"""Canonical body points and the automatic mapping of a rig onto them.

A body point is the *head* of a bone (the joint where it starts): `knee_l` is the head of the
left shin (`ltibia`, `LeftLeg`, `LeftKnee`, `DEF-shin.L`, `calf_l` ...). Where joint positions
are known (a rest pose, or frames of a motion: `map_motion`), the skeleton's shape decides
(`structure`, `structure_names`) and names break ties and give the sides. By names alone
(`map_by_names`), a side marker and a stem are read from each name, the stem is looked up in a
list of synonyms in order of preference, and the hierarchy breaks ties: a limb point must lie
below the point above it (knee below hip, hand below elbow) and, among equals, the bone
nearest the root wins.
"""

import re
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .errors import MappingError
from .structure_names import combine

CENTRE_POINTS = ("pelvis", "spine", "chest", "neck", "head")
LIMB_POINTS = ("shoulder", "elbow", "hand", "hip", "knee", "foot", "toe")
SIDES = ("l", "r")
BODY_POINTS = CENTRE_POINTS + tuple(f"{p}_{s}" for s in SIDES for p in LIMB_POINTS)

# stems (lower case, no separators) by preference; a stem may serve two points only where
# the second is further down the chain (SMPL's L_Foot is a toe once L_Ankle is the foot).
SYNONYMS = {
    "pelvis": ("pelvis", "hips", "hip", "root", "hipsroot", "spine"),
    "spine": ("spine1", "spine01", "spine001", "lowerback", "abdomenlower", "abdomen",
              "abdomen1", "waist", "spine", "spine2"),
    "chest": ("chest", "thorax", "upperback", "spine2", "spine02", "spine003", "chestlower",
              "chestupper", "upperchest", "spine3", "spine03", "chest2"),
    "neck": ("neck", "lowerneck", "neck1", "neck01", "necklower", "necktwist01", "spine004"),
    "head": ("head", "spine006"),
    "shoulder": ("upperarm", "humerus", "shldrbend", "shldr", "arm", "uparm", "uarm", "shoulder"),
    "elbow": ("forearm", "lowerarm", "radius", "forearmbend", "elbow", "lowarm", "farm"),
    "hand": ("wrist", "hand"),
    "hip": ("thigh", "upleg", "upperleg", "femur", "thighbend", "hip"),
    "knee": ("shin", "calf", "lowerleg", "leg", "tibia", "knee", "lowleg", "crus"),
    "foot": ("ankle", "foot"),
    "toe": ("toebase", "toes", "toe", "ball", "toe0", "foot"),
}
# chains: a point must be a descendant of the point before it
LIMB_CHAINS = (("shoulder", "elbow", "hand"), ("hip", "knee", "foot", "toe"))

_CENTRE_STEMS = frozenset(stem for point in CENTRE_POINTS for stem in SYNONYMS[point])
_NAMESPACE = re.compile(r"^.*[:|]")
_PREFIX = re.compile(r"^(def|org|mch|cc_base|bip\d*|b|j|jnt|bn|valvebiped\.bip01|skeleton|c)[-_ .]", re.I)
_SIDE_WORD = re.compile(r"(?:^|[-_ .])(left|right|l|r|gauche|droite|g|d|izquierd[oa]|izq|derech[oa]|der"
                        r"|links|rechts)(?=$|[-_ .])", re.I)
_SIDE_KANJI = re.compile("[左右]")  # MMD: 左腕, 右ひざ
# first letters of side words in French, Spanish, German and Japanese, as the character's l or r
_SIDE_LETTER = {"g": "l", "d": "r", "i": "l", "左": "l", "右": "r"}
_SIDE_START = re.compile(r"^((?i:left|right))(?=[A-Z0-9_\- .])|^([lLrR])(?=[A-Z])")
_SIDE_END = re.compile(r"(?<=[a-z])((?i:left|right)|L|R)$")
_TRAILING_NUMBER = re.compile(r"[-_ .]?0*\d+$")


@dataclass
class BodyMap:
    """Body point -> bone name, each with its evidence, and warnings for the user.

    Evidence is "name", "structure", "both" (name and shape agree) or "override".
    """

    points: dict
    evidence: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)


def _stem(text):
    return re.sub(r"[^a-z0-9]", "", text.lower())


@lru_cache(maxsize=8192)
def parse_bone_name(name):
    """(side, stem) of a bone name: side 'l', 'r' or '' and the stem without side or prefix."""
    base = _NAMESPACE.sub("", name)
    while True:
        stripped = _PREFIX.sub("", base)
        if stripped == base or not stripped:
            break
        base = stripped
    low = _stem(base)
    if low in _CENTRE_STEMS:  # ROOT, HIPS: a centre bone, whatever its first letter
        return "", low
    for pattern in (_SIDE_KANJI, _SIDE_WORD, _SIDE_START, _SIDE_END):
        m = pattern.search(base)
        if m:
            group = m.lastindex or 0
            side = m.group(group)[0].lower()
            side = _SIDE_LETTER.get(side, side)
            rest = base[: m.start(group)] + base[m.end(group):]
            return side, _stem(_TRAILING_NUMBER.sub("", rest) or rest)
    # no case or separator marks the side (lhumerus, Rightarm): a side only if the rest is a limb stem
    for word in ("left", "right", "l", "r"):
        if low.startswith(word) and _is_limb_stem(low[len(word):]):
            return word[0], low[len(word):]
    return "", low


def _is_limb_stem(stem):
    return any(stem in SYNONYMS[p] for p in LIMB_POINTS)


def _depths(parents):
    depth = []
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    return depth


def _is_below(parents, joint, ancestor):
    while joint >= 0:
        joint = parents[joint]
        if joint == ancestor:
            return True
    return False


def map_by_names(names, parents, chosen=None):
    """{point: joint index} found from the bone names alone (with `chosen` points fixed)."""
    parsed = [parse_bone_name(n) for n in names]
    depth = _depths(parents)
    chosen = dict(chosen or {})

    by_stem = {}
    for j, (side, stem) in enumerate(parsed):
        by_stem.setdefault((side, stem), []).append(j)

    def pick(point, kind, side, below=None):
        used = set(chosen.values())
        best = None
        for j in (j for stem in SYNONYMS[kind] for j in by_stem.get((side, stem), ())):
            stem = parsed[j][1]
            if j in used:
                continue
            if below is not None and not _is_below(parents, j, below):
                continue
            key = (SYNONYMS[kind].index(stem), depth[j], j)
            if best is None or key < best[0]:
                best = (key, j)
        if best is not None:
            chosen[point] = best[1]

    for point in CENTRE_POINTS:
        if point not in chosen:
            pick(point, point, "")
    for side in SIDES:
        for chain in LIMB_CHAINS:
            above = None
            for kind in chain:
                point = f"{kind}_{side}"
                if point not in chosen:
                    pick(point, kind, side, below=above)
                above = chosen.get(point, above)
    return chosen


def map_body_points(names, parents, overrides=None, required=BODY_POINTS, positions=None):
    """Map body points to bone names: {point: name} for every point found (see `map_rig`)."""
    return map_rig(names, parents, positions, overrides, required).points


def map_motion(motion, overrides=None, required=BODY_POINTS):
    """`map_rig` of a Motion, its shape read from up to `SHAPE_FRAMES` frames spread over it."""
    frames = np.unique(np.linspace(0, motion.n_frames - 1, min(motion.n_frames, SHAPE_FRAMES)).astype(int))
    positions = motion.positions[frames] if motion.n_frames else None
    if positions is not None and not np.isfinite(positions).all():
        positions = None  # the detector names the bad joint and frame; names alone map here
    return map_rig(motion.names, motion.parents, positions, overrides, required)


def map_rig(names, parents, positions=None, overrides=None, required=BODY_POINTS):
    """The body points of a rig, how each was decided, and what to warn about (`BodyMap`).

    With `positions` ((J, 3) rest or (F, J, 3) frames) the skeleton's shape is the first
    witness (`structure.find_body`) and names break ties and give the sides; without, names
    alone (`map_by_names`). `overrides` ({point: bone name}) win over both. Raises
    MappingError naming the `required` points that cannot be found, or an override naming
    no bone, before any work.
    """
    names = list(names)
    parents = list(parents)
    overrides = {k: v for k, v in (overrides or {}).items() if v}
    for point, bone in overrides.items():
        if point not in BODY_POINTS:
            raise MappingError([point], f"unknown body point {point!r}; body points are "
                               + ", ".join(BODY_POINTS))
        if bone not in names:
            raise MappingError([point], f"body point {point}: the rig has no bone named {bone!r}")
    fixed = {p: names.index(b) for p, b in overrides.items()}
    by_name = map_by_names(names, parents, fixed)
    warnings = []
    if positions is None:
        chosen, evidence = by_name, {p: "name" for p in by_name}
    else:
        try:
            sides = [parse_bone_name(n)[0] for n in names]
            chosen, evidence, warnings = combine(names, parents, positions, by_name, sides)
        except MappingError as error:
            if all(p in by_name for p in required):
                chosen, evidence = by_name, {p: "name" for p in by_name}
                warnings = [f"{error}; mapped from the bone names alone"]
            else:
                raise MappingError([p for p in required if p not in by_name], str(error)) from None
        chosen.update(fixed)
    evidence.update({p: "override" for p in fixed})
    missing = [p for p in required if p not in chosen]
    if missing:
        raise MappingError(missing, "cannot find body points " + ", ".join(missing)
                           + " among the bones " + ", ".join(names[:40])
                           + ("…" if len(names) > 40 else "")
                           + "; set them by hand (body-point override)")
    points = {p: names[chosen[p]] for p in BODY_POINTS if p in chosen}
    return BodyMap(points, {p: evidence[p] for p in points}, warnings)


SHAPE_FRAMES = 16  # frames of a motion that show its skeleton's shape and where it bends
SIZE_SAMPLES = 10_000  # frames enough for a median bone length; a long take is subsampled


def body_size(motion, mapping):
    """The performer's height in metres, from the mapped legs and trunk where they are known.

    Median over frames of leg length (hip-knee-foot, mean of both sides) plus pelvis-to-head;
    without those points, `Motion.body_height()` (bone chains). Parameters given in body
    heights multiply this, so they survive a change of rig or unit.
    """
    step = max(1, motion.n_frames // SIZE_SAMPLES)

    def seg(a, b):
        d = np.linalg.norm(motion.joint(mapping[a])[::step] - motion.joint(mapping[b])[::step], axis=1)
        d = d[np.isfinite(d)]
        return float(np.median(d)) if d.size else 0.0

    legs = [seg(f"hip_{s}", f"knee_{s}") + seg(f"knee_{s}", f"foot_{s}") for s in SIDES
            if all(f"{p}_{s}" in mapping for p in ("hip", "knee", "foot"))]
    if legs and "pelvis" in mapping and "head" in mapping:
        size = float(np.mean(legs)) + seg("pelvis", "head")
        if size > 0:
            return size
    return motion.body_height()
