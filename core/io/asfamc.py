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
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..motion import Motion, Rig
from . import AMC_DEFAULT_FPS
from .asf import read_asf
from .chain import AXES, CHUNK_FRAMES, Chain, ChainJoint, lengthen_zero_bones, to_z_up
from .text import (
    CHUNK_BYTES,
    check_number,
    check_size,
    decode,
    in_range,
    last_line,
    line_end,
    parse_count,
    read_bytes,
    resolve_units,
    text_end,
    text_lines,
)

FIRST_FRAME_BYTES = 1 << 20  # a first frame longer than this goes to the line-by-line parser
_FIRST_FRAME = re.compile(rb"(?m)^[ \t]*\d+[ \t]*\r?$")


def read_asf_amc(asf_path, amc_path, units=None, fps=AMC_DEFAULT_FPS, warnings=None):
    """Joint positions (bone heads) of an AMC motion on its ASF skeleton, metres, Z up."""
    skeleton, amc, chain = _load(asf_path, amc_path, units, warnings)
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
        check_size(path, (data.count(b"\n", self.start) + 1) // lines_per_frame, len(skeleton.bones), self.line)

    def values(self):
        """The numbers (frames, columns) in skeleton order (see `columns`).

        Frames whose lines come in the same order as the first frame's (all real files) are
        parsed in bulk; anything else goes through a line-by-line parser, which also names the
        line, frame and bone of every error.
        """
        found = _bulk_values(self.data, self.start, self.skeleton)
        if found is None:
            return _line_values(self.path, self.data, self.start, self.line, self.skeleton)
        return found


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


def _bulk_values(data, start, skeleton):
    """The numbers of every frame in data[start:] in bulk, or None unless every frame repeats the
    first's layout and the frame numbers count up by one.

    Chunk by chunk of whole frames, in a copy of the text the bone names (checked to be the
    expected ones, line by line) and the line ends inside a frame become spaces, so that each
    frame is one row of numbers for np.loadtxt: the frame number, then the bones' values.
    """
    layout, frame_bytes = _first_frame_layout(data, start, skeleton)
    end = text_end(data, start)  # past start: data[start:] opens with a frame number
    if layout is None:
        return None
    per_frame = 1 + len(layout)
    n_lines = data.count(b"\n", start, end) + 1  # data[:end] ends in its last line, not a line end
    if n_lines % per_frame:
        return None
    names = [np.frombuffer(raw, np.uint8) for _, raw, _ in layout]
    order = 1 + _order(layout, skeleton)
    values = np.empty((n_lines // per_frame, len(order)))
    chunk_bytes = max(CHUNK_BYTES, 4 * frame_bytes)
    done, first_frame = 0, None
    while done < len(values):
        chunk_end = line_end(data, start + chunk_bytes, end)
        added = chunk_end == end  # room for the last line's end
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
    return values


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
