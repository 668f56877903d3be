"""ASF (Acclaim skeleton) files: the bones, their axes and dofs, and the hierarchy (`read_asf`).

`axis a1 a2 a3 ORDER` gives C, the rotations by a1, a2, a3 about the axes ORDER names, applied
in that order (XYZ: C = Rz @ Ry @ Rx). A bone starts at its parent's end and ends at its head +
direction * length; `:units length 0.45` makes a file unit 1/0.45 inch (see `asfamc`).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MotionFileError
from ..rotations import euler_matrix
from .text import MAX_VALUE, UNIT_NAMES, check_number, decode, read_bytes, text_lines

ROTATION_DOFS = ("rx", "ry", "rz")
ROOT_DOFS = ("tx", "ty", "tz", "rx", "ry", "rz")


@dataclass(frozen=True)
class AsfBone:
    name: str
    direction: tuple  # unit vector, file axes (Y up)
    length: float  # file units
    axis: np.ndarray  # C (3, 3): the frame in which the dofs turn
    dofs: tuple  # in file order: ('rx', 'rz'), or the root's `order` (tx ty tz rx ry rz)


@dataclass(frozen=True)
class AsfSkeleton:
    """An ASF skeleton: bones[0] is the root (no length), parents come before children."""

    bones: tuple
    parents: tuple
    root_position: tuple  # file units
    length_unit: float  # the `:units length` value
    angle_unit: str  # "deg" or "rad"
    mass: float
    source: str

    @property
    def names(self):
        return tuple(bone.name for bone in self.bones)

    def rest_heads(self):
        """(J, 3) bone heads at rest in file units: each bone starts where its parent ends."""
        heads = np.empty((len(self.bones), 3))
        for j, p in enumerate(self.parents):
            heads[j] = self.root_position if p < 0 else heads[p] + self.vector(p)
        return heads

    def rest_tails(self):
        heads = self.rest_heads()
        return heads + np.array([self.vector(j) for j in range(len(self.bones))])

    def vector(self, j):
        """Bone j from head to tail at rest: direction * length (file units and axes)."""
        return np.asarray(self.bones[j].direction) * self.bones[j].length

    def unit_candidates(self):
        """Metres per file unit to choose from: the usual ones, and them per `length` (ASF scale)."""
        return tuple(UNIT_NAMES) + tuple(u / self.length_unit for u in (1.0, 0.01, 0.001, 0.0254))


def read_asf(path):
    """The skeleton of an ASF file; a MotionFileError naming the line for anything malformed."""
    sections = _sections(path, text_lines(decode(read_bytes(path))))
    units = {words[0].lower(): (number, words[1:]) for number, words in sections.get(":units", [])}
    length_unit, mass = (_positive(path, units, key) for key in ("length", "mass"))
    number, angle = units.get("angle", (None, ["deg"]))
    angle_unit = angle[0].lower()[:3] if angle else ""
    if angle_unit not in ("deg", "rad"):
        raise MotionFileError(path, "the angle unit must be deg or rad", line=number)
    angle_scale = math.pi / 180.0 if angle_unit == "deg" else 1.0
    root, root_position = _root(path, sections.get(":root", []), angle_scale)
    bones, bone_lines = {}, {}
    for block in _blocks(path, sections):
        bone = _bone(path, block, angle_scale)
        if bone.name in bones:
            raise MotionFileError(path, f"bone name {bone.name!r} is used twice", line=block["name"][0])
        bones[bone.name], bone_lines[bone.name] = bone, block["name"][0]
    order, parents = _hierarchy(path, sections.get(":hierarchy", []), bones, bone_lines)
    return AsfSkeleton((root,) + tuple(bones[name] for name in order[1:]), tuple(parents),
                       tuple(root_position), length_unit, angle_unit, mass, str(path))


def _sections(path, lines):
    """{':keyword': [(line, words), ...]} of the ASF's sections."""
    sections, current = {}, None
    for number, words in lines:
        if words[0].startswith("#"):
            continue
        if words[0].startswith(":"):
            current = sections.setdefault(words[0].lower(), [])
        elif current is None:
            raise MotionFileError(path, "not an ASF file: text before the first :section", line=number)
        else:
            current.append((number, words))
    if ":bonedata" not in sections and ":hierarchy" not in sections:
        raise MotionFileError(path, "not an ASF file: no :bonedata or :hierarchy section", line=lines[-1][0])
    return sections


def _positive(path, units, key):
    number, words = units.get(key, (None, ["1"]))
    value = _numbers(path, number, words, 1, key)[0]
    if not value >= 1.0 / MAX_VALUE:  # a smaller unit would make lengths overflow when it is divided out
        need = f"at least {1.0 / MAX_VALUE:g}" if value > 0 else "> 0"
        raise MotionFileError(path, f"the {key} unit must be {need}", line=number)
    return value


def _numbers(path, line, words, n, what):
    if len(words) < n:
        raise MotionFileError(path, f"{what} needs {n} number{'s' * (n > 1)}", line=line)
    return [check_number(path, w, line) for w in words[:n]]


def _rotation(path, line, angles, order, angle_scale):
    """C: rotations by `angles` about the axes of `order`, applied in that order."""
    order = order.lower()
    if sorted(order) != ["x", "y", "z"]:
        raise MotionFileError(path, f"rotation order {order.upper()!r} is not an order of X, Y, Z", line=line)
    if not any(angles):  # most bones: no matrices to build, which counts for rigs of thousands of bones
        return np.eye(3)
    by_axis = [angles[order.index(axis)] for axis in "xyz"]
    return euler_matrix(np.array(by_axis) * angle_scale, order.upper())


def _root(path, lines, angle_scale):
    fields = {words[0].lower(): (number, words[1:]) for number, words in lines}
    number, order = fields.get("order", (None, [d.upper() for d in ROOT_DOFS]))
    dofs = tuple(w.lower() for w in order)
    if any(d not in ROOT_DOFS for d in dofs) or len(set(dofs)) != len(dofs):
        raise MotionFileError(path, f"root order {' '.join(order)!r}: only TX TY TZ RX RY RZ, "
                              "each once", line=number)
    position = _numbers(path, *fields.get("position", (None, ["0"] * 3)), 3, "root position")
    angles = _numbers(path, *fields.get("orientation", (None, ["0"] * 3)), 3, "root orientation")
    number, axis = fields.get("axis", (None, ["XYZ"]))
    root_axis = _rotation(path, number, angles, axis[0] if axis else "", angle_scale)
    return AsfBone("root", (0.0, 0.0, 0.0), 0.0, root_axis, dofs), position


def _blocks(path, sections):
    """{key: (line, words)} for each `begin ... end` bone block of :bonedata."""
    block = None
    for number, words in sections.get(":bonedata", []):
        key = words[0].lower()
        if key == "begin" and block is None:
            block = {"begin": (number, [])}
        elif key == "end" and block is not None:
            yield block
            block = None
        elif block is None:
            raise MotionFileError(path, f"{' '.join(words)[:40]!r} outside a begin/end bone block",
                                  line=number)
        elif key == "begin":
            raise MotionFileError(path, "begin before the bone block's end", line=number)
        elif not key.startswith("("):  # `limits` go on over several lines of (min max)
            block[key] = (number, words[1:])
    if block is not None:
        raise MotionFileError(path, "the bone block has no end (truncated file?)", line=block["begin"][0])


def _bone(path, block, angle_scale):
    start = block["begin"][0]
    if "name" not in block or not block["name"][1]:
        raise MotionFileError(path, "bone without a name", line=start)
    name = block["name"][1][0]
    if name == "root":
        raise MotionFileError(path, "a bone cannot be called 'root'", line=block["name"][0])
    for key in ("direction", "length"):
        if key not in block:
            raise MotionFileError(path, f"bone {name!r} has no {key}", line=start)
    direction = np.array(_numbers(path, *block["direction"], 3, "direction"))
    norm = np.linalg.norm(direction)
    length = _numbers(path, *block["length"], 1, "length")[0]
    if length < 0:
        raise MotionFileError(path, f"bone {name!r} has a negative length", line=block["length"][0])
    number, axis = block.get("axis", (start, ["0", "0", "0", "XYZ"]))
    angles = _numbers(path, number, axis, 3, "axis")
    rotation = _rotation(path, number, angles, axis[3] if len(axis) > 3 else "XYZ", angle_scale)
    number, dofs = block.get("dof", (start, []))
    dofs = tuple(d.lower() for d in dofs)
    for dof in dofs:
        if dof not in ROTATION_DOFS:
            raise MotionFileError(path, f"bone {name!r}: dof {dof!r} is "
                                  + ("not supported (only rx ry rz)" if dof in ROOT_DOFS + ("l",)
                                     else "unknown"), line=number)
    if len(set(dofs)) != len(dofs):
        raise MotionFileError(path, f"bone {name!r} lists a dof twice", line=number)
    return AsfBone(name, tuple(direction / norm if norm > 0 else direction), length, rotation, dofs)


def _hierarchy(path, lines, bones, bone_lines):
    """Joint names in depth-first order from the root and their parent indices.

    `bone_lines` gives the line of each bone's name, for the error about bones that do not hang
    from the root (a cycle is named at the line that closes it)."""
    children = {}
    parent_line = {}
    for number, words in lines:
        if words[0].lower() in ("begin", "end"):
            continue
        for name in words:
            if name != "root" and name not in bones:
                raise MotionFileError(path, f":hierarchy names bone {name!r}, which :bonedata does not "
                                      "define", line=number)
        for child in words[1:]:
            if child == "root" or child in parent_line:
                raise MotionFileError(path, f"bone {child!r} has a second parent here (first on line "
                                      f"{parent_line.get(child, number)})", line=number)
            parent_line[child] = number
        children.setdefault(words[0], []).extend(words[1:])
    order, parents, stack = [], [], [("root", -1)]
    while stack:
        name, parent = stack.pop()
        order.append(name)
        parents.append(parent)
        stack.extend((child, len(order) - 1) for child in reversed(children.get(name, [])))
    reached = set(order)
    lost = [name for name in bones if name not in reached]
    if lost:
        cycle = all(name in parent_line for name in lost)
        why = "form a cycle" if cycle else "are not in the :hierarchy"
        line = parent_line[lost[0]] if cycle else bone_lines[next(n for n in lost if n not in parent_line)]
        raise MotionFileError(path, f"bones {', '.join(lost[:10])} {why}: they do not hang from the root",
                              line=line)
    return order, parents
