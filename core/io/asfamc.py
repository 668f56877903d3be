"""ASF/AMC (Acclaim) files as a Motion (`read_asf_amc`, fast) or a Rig (`read_amc_rig`).

The maths is Acclaim's, as the CMU parsers and Blender's old acclaim importer have it:
- `axis a1 a2 a3 ORDER` gives C, the rotations by a1, a2, a3 about the axes ORDER names,
  applied in that order (XYZ: C = Rz @ Ry @ Rx); a bone's AMC values, in its `dof` order, give
  M the same way (rx ry rz: M = Rz @ Ry @ Rx);
- the bone's local rotation is L = C @ M @ C^-1 and world = parent_world @ L;
- a bone starts at its parent's end and ends at its head + world @ direction * length; the
  root's children start at the root, which is at the ASF `position` + the AMC TX TY TZ and
  turns by C_root @ M_root @ C_root^-1 (C_root from `orientation` and `axis`).
Joints are 'root' and the bones, parents first; a joint's position is its bone's head. Y up
becomes Z up as (x, y, z) -> (x, -z, y). Lengths: `:units length 0.45` makes a file unit
1/0.45 inch (0.0254/0.45 m, as CMU documents); the HDM05 actors then stand 1.59 m (bd) and
1.76 m (bk) tall from toes to the top of the head, CMU's subject 13 1.63 m. With units=None the
unit is guessed as for BVH, the candidates also divided by `length`.
"""

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..motion import Motion, Rig
from ..rotations import euler_matrix
from . import (
    AMC_DEFAULT_FPS,
    AXES,
    CHUNK_BYTES,
    CHUNK_FRAMES,
    MAX_VALUE,
    UNIT_NAMES,
    Chain,
    ChainJoint,
    check_number,
    check_size,
    count_lines,
    decode,
    in_range,
    last_line,
    lengthen_zero_bones,
    line_end,
    parallel,
    parse_count,
    read_bytes,
    resolve_units,
    text_end,
    text_lines,
    to_z_up,
)

ROTATION_DOFS = ("rx", "ry", "rz")
ROOT_DOFS = ("tx", "ty", "tz", "rx", "ry", "rz")
FIRST_FRAME_BYTES = 1 << 20  # a first frame longer than this goes to the line-by-line parser
_FIRST_FRAME = re.compile(rb"(?m)^[ \t]*\d+[ \t]*\r?$")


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


def read_asf_amc(asf_path, amc_path, units=None, fps=AMC_DEFAULT_FPS, warnings=None, workers=1):
    """Joint positions (bone heads) of an AMC motion on its ASF skeleton, metres, Z up.

    A big file is read by up to `workers` processes (None: one per CPU; see `parallel`).
    """
    skeleton, amc, chain = _load(asf_path, amc_path, units, warnings)
    blocks = parallel.block_count(workers, len(amc.data) - amc.start)
    positions = amc.positions_in_blocks(chain, blocks) if blocks > 1 else None
    if positions is None:
        values = amc.values()
        positions = np.empty((len(values), len(skeleton.bones), 3))
        chain.write_positions(values, positions)
    return Motion(positions, skeleton.names, skeleton.parents, float(fps), source=str(amc_path))


def read_amc_rig(asf_path, amc_path, units=None, fps=AMC_DEFAULT_FPS, warnings=None):
    """The Rig of an AMC motion: rest heads/tails (head + direction * length), root path, rotations.

    `rig.units` is the metres per file unit used and `rig.warnings` says how it was chosen.
    """
    notes = []
    skeleton, amc, chain = _load(asf_path, amc_path, units, notes)
    values = amc.values()
    units = chain.units
    local = np.empty((len(values), len(skeleton.bones), 3, 3))
    root = np.empty((len(values), 3))
    chain.write_rig(values, local, root)
    if warnings is not None:
        warnings.extend(notes)
    heads = skeleton.rest_heads()
    tails = lengthen_zero_bones(heads, skeleton.rest_tails())
    rig = Rig(skeleton.names, skeleton.parents, to_z_up(heads, units), to_z_up(tails, units), root, local,
              float(fps), source=str(amc_path), warnings=notes)
    rig.units = units
    return rig


def _load(asf_path, amc_path, units, warnings):
    """The skeleton, the AMC text (its header read) and the Chain that poses its numbers."""
    skeleton = read_asf(asf_path)
    amc = _Amc(amc_path, skeleton)
    points = np.concatenate([skeleton.rest_heads(), skeleton.rest_tails()])
    units = resolve_units(units, points, skeleton.unit_candidates(), warnings)
    return skeleton, amc, _chain(skeleton, amc.angle_scale, units)


def _chain(skeleton, angle_scale, units):
    """The skeleton as ChainJoints over the AMC columns laid out by `columns`."""
    joints = []
    for j, (bone, parent, first) in enumerate(zip(skeleton.bones, skeleton.parents, columns(skeleton),
                                                 strict=True)):
        dofs = [(dof, first + k) for k, dof in enumerate(bone.dofs)]
        moves = tuple((AXES.index(d[1]), col) for d, col in dofs if d[0] == "t")
        turns = tuple((AXES.index(d[1]), col) for d, col in reversed(dofs) if d[0] == "r")
        offset = skeleton.root_position if j == 0 else skeleton.vector(parent)
        axis = bone.axis if turns else None
        joints.append(ChainJoint(parent, tuple(offset), moves, turns, axis,
                                 None if axis is None else axis.T))
    return Chain(joints, angle_scale, units)


def columns(skeleton):
    """The first column of each joint's dofs in a frame's row (the rows are in skeleton order)."""
    return np.concatenate([[0], np.cumsum([len(b.dofs) for b in skeleton.bones])[:-1]]).astype(int)


# ---------------------------------------------------------------------------------------- ASF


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
    return euler_matrix(np.array(angles[::-1]) * angle_scale, order[::-1].upper())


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


# ---------------------------------------------------------------------------------------- AMC


class _Amc:
    """An AMC file's text, its header read: the angle scale, and where the frames start."""

    def __init__(self, path, skeleton):
        self.path, self.skeleton = path, skeleton
        self.data = data = read_bytes(path)
        first = _FIRST_FRAME.search(data)
        if not first:
            raise MotionFileError(path, "no frames: no line holds just a frame number", line=last_line(data))
        self.start = first.start()
        self.angle_scale = _amc_header(path, data[:self.start], skeleton)
        self.line = data.count(b"\n", 0, self.start) + 1
        lines_per_frame = 1 + sum(bool(bone.dofs) for bone in skeleton.bones)  # its number, its moving bones
        check_size(path, (count_lines(data, self.start) + 1) // lines_per_frame, len(skeleton.bones), self.line)

    def values(self):
        """The numbers (frames, columns) in skeleton order (see `columns`).

        Frames whose lines come in the same order as the first frame's (all real files) are
        parsed in bulk; anything else goes through a line-by-line parser, which also names the
        line, frame and bone of every error.
        """
        found = _bulk_values(self.data, self.start, self.skeleton)
        if found is None:
            return _line_values(self.path, self.data, self.start, self.line, self.skeleton)
        return found[1]

    def positions_in_blocks(self, chain, n_blocks):
        """The positions, each of `n_blocks` blocks of whole frames posed by its own process; None
        unless every frame repeats the first one's lines and their numbers count up by one."""
        layout, _ = _first_frame_layout(self.data, self.start, self.skeleton)
        if layout is None:
            return None
        per_frame = 1 + len(layout)
        blocks = parallel.line_blocks(self.data, self.start, text_end(self.data, self.start), n_blocks,
                                      lines_per_block=per_frame)
        if blocks[-1][3] % per_frame:
            return None
        positions = parallel.shared_empty((blocks[-1][3] // per_frame, len(self.skeleton.bones), 3))

        def pose_block(block):
            """Pose the block's frames; the number they give the file's first frame (the
            block's first number less the frames before it): the same for every block."""
            start, stop, first, after = block
            found = _bulk_values(self.data, start, self.skeleton, stop)
            if found is None or len(found[1]) != (after - first) // per_frame:
                return None
            number, values = found
            chain.write_positions(values, positions[first // per_frame:after // per_frame])
            return number - first // per_frame

        numbers = parallel.fork_map(pose_block, blocks)
        return positions if numbers[0] is not None and numbers == numbers[:1] * len(numbers) else None


def _amc_header(path, header, skeleton):
    """The angle scale the AMC's header sets (:DEGREES / :RADIANS, else the ASF's unit)."""
    unit = skeleton.angle_unit
    for number, words in text_lines(decode(header)):
        keyword = words[0].upper()
        if keyword in (":DEGREES", ":RADIANS"):
            unit = keyword[1:4].lower()
        elif not words[0].startswith((":", "#")):
            raise MotionFileError(path, f"{' '.join(words)[:40]!r} before the first frame number",
                                  line=number)
    return math.pi / 180.0 if unit == "deg" else 1.0


def _first_frame_layout(data, start, skeleton):
    """[(bone name, its bytes, value count), ...] of the first frame's lines, and the frame's size
    in bytes; the layout is None unless the frame has every moving bone, each once with its dofs."""
    layout, size = [], 0
    for text in data[start:start + FIRST_FRAME_BYTES].split(b"\n")[1:]:
        words = text.split()
        if words and words[0].isdigit():
            break
        size += len(text) + 1
        if words:
            layout.append((decode(words[0]), words[0], len(words) - 1))
    dofs = {bone.name: len(bone.dofs) for bone in skeleton.bones}
    names = [name for name, _, _ in layout]
    complete = {name for name, count in dofs.items() if count} <= set(names)
    if complete and len(set(names)) == len(names) and all(dofs.get(n) == c for n, _, c in layout):
        return layout, size
    return None, size


def _bulk_values(data, start, skeleton, stop=None):
    """(first frame's number, the numbers of every frame in data[start:stop]) in bulk, or None
    unless every frame repeats the first's layout and the frame numbers count up by one.

    Chunk by chunk of whole frames, in a copy of the text the bone names (checked to be the
    expected ones, line by line) and the line ends inside a frame become spaces, so that each
    frame is one row of numbers for np.loadtxt: the frame number, then the bones' values.
    """
    layout, frame_bytes = _first_frame_layout(data, start, skeleton)
    end = text_end(data, start) if stop is None else stop
    if layout is None or end <= start:
        return None
    per_frame = 1 + len(layout)
    lacks_line_end = data[end - 1] != ord("\n")
    n_lines = count_lines(data, start, end) + lacks_line_end
    if n_lines % per_frame:
        return None
    names = [np.frombuffer(raw, np.uint8) for _, raw, _ in layout]
    order = 1 + _order(layout, skeleton)
    values = np.empty((n_lines // per_frame, len(order)))
    chunk_bytes = max(CHUNK_BYTES, 4 * frame_bytes)
    done, first_frame = 0, None
    while done < len(values):
        chunk_end = line_end(data, start + chunk_bytes, end)
        added = chunk_end == end and lacks_line_end  # the line end the file lacks
        text = np.empty(chunk_end - start + added, np.uint8)
        text[:chunk_end - start] = np.frombuffer(data, np.uint8, chunk_end - start, start)
        text[-1] = ord("\n")
        line_ends = np.flatnonzero(text == ord("\n"))
        line_ends = line_ends[:len(line_ends) // per_frame * per_frame].reshape(-1, per_frame)
        if not line_ends.size:
            return None
        rows = _frame_rows(text[:line_ends[-1, -1] + 1], line_ends, names)
        first_frame = rows[0, 0] if first_frame is None and rows is not None else first_frame
        if rows is None or (rows[:, 0] != first_frame + done + np.arange(len(rows))).any():
            return None
        values[done:done + len(rows)] = rows[:, order]
        done += len(rows)
        start += line_ends[-1, -1] + 1
    return int(first_frame), values


def _frame_rows(text, line_ends, names):
    """(frames, 1 + values) rows of whole frames of AMC text, or None if a name or number is off.

    `text` is a writable copy; `line_ends` (frames, lines per frame) the positions of its line ends.
    """
    line_starts = np.concatenate([[0], line_ends.ravel()[:-1] + 1]).reshape(line_ends.shape)
    for k, code in enumerate(names, 1):
        starts = line_starts[:, k]
        if (line_ends[:, k] - starts < len(code)).any():
            return None
        where = starts[:, None] + np.arange(len(code))
        if not ((text[where] == code).all() and (text[starts + len(code)] <= ord(" ")).all()):
            return None
        text[where] = ord(" ")
    inner = line_ends[:, :-1].ravel()
    text[inner] = ord(" ")
    before = inner - 1
    text[before[text[before] == ord("\r")]] = ord(" ")
    try:
        rows = np.loadtxt(io.BytesIO(text.tobytes()), ndmin=2, comments=None)
    except ValueError:  # a word that is no number, or the count of numbers varies
        return None
    return rows if len(rows) == len(line_ends) and in_range(rows[:, 1:]) else None


def _order(layout, skeleton):
    """For each column of the skeleton's rows, the column of the layout's rows it comes from."""
    first, at = {}, 0
    for name, _, count in layout:
        first[name] = at
        at += count
    return np.array([first[bone.name] + k for bone in skeleton.bones for k in range(len(bone.dofs))],
                    dtype=np.intp)


def _line_values(path, data, start, line, skeleton):
    """The numbers of every frame, line by line: any order of bones; every error named."""
    index = {bone.name: j for j, bone in enumerate(skeleton.bones)}
    first_column = columns(skeleton)
    n_columns = sum(len(b.dofs) for b in skeleton.bones)
    blocks, rows = [], []
    frame = frame_line = row = seen = None
    source = Path(skeleton.source).name
    for number, text in enumerate(io.BytesIO(data[start:]), line):
        words = text.split()
        if not words:
            continue
        if words[0].isdigit():
            following = parse_count(path, words[0], number, "frame number")
            if len(words) > 1:
                raise MotionFileError(path, "a frame number line holds more than the number",
                                      line=number, frame=following)
            if row is not None:
                _check_complete(path, skeleton, seen, frame, frame_line)
                rows.append(row)
                if len(rows) == CHUNK_FRAMES:
                    blocks.append(np.array(rows))
                    rows = []
            if frame is not None and following != frame + 1:
                raise MotionFileError(path, _frame_gap(frame, following), line=number, frame=following)
            frame, frame_line, row, seen = following, number, [0.0] * n_columns, set()
            continue
        name = decode(words[0])
        j = index.get(name)
        if j is None:
            raise MotionFileError(path, f"bone {name[:40]!r} is not in {source}", line=number, frame=frame)
        if name in seen:
            raise MotionFileError(path, f"bone {name!r} appears twice in this frame", line=number,
                                  frame=frame)
        dofs = skeleton.bones[j].dofs
        if len(words) - 1 != len(dofs):
            raise MotionFileError(path, f"bone {name!r} has {len(words) - 1} values, its dofs "
                                  f"({' '.join(dofs) or 'none'}) need {len(dofs)}", line=number, frame=frame)
        seen.add(name)
        row[first_column[j]:first_column[j] + len(dofs)] = [
            check_number(path, w, number, frame) for w in words[1:]]
    _check_complete(path, skeleton, seen, frame, frame_line)
    rows.append(row)
    return np.concatenate(blocks + [np.array(rows)])


def _check_complete(path, skeleton, seen, frame, line):
    for bone in skeleton.bones:
        if bone.dofs and bone.name not in seen:
            raise MotionFileError(path, f"bone {bone.name!r} is missing from this frame", line=line,
                                  frame=frame)


def _frame_gap(frame, following):
    if following == frame:
        return f"frame {frame} appears twice"
    if following > frame + 1:
        missing = f"frame {frame + 1}" if following == frame + 2 else f"frames {frame + 1}-{following - 1}"
        return f"{missing} missing: frame {frame} is followed by frame {following}"
    return f"frame {following} comes after frame {frame}: frames must count up by one"
