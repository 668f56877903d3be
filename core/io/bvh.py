"""BVH files as a Motion (`read_bvh`, fast) or a Rig (`read_bvh_rig`).

The maths is that of Blender's BVH importer with its defaults (and global_scale = units), so
that the positions here are the bone heads of the armature Blender makes:
- a joint's rest head is the sum of the OFFSETs down to it; posed, its head is
  parent_head + parent_world @ OFFSET, or parent_world @ (its position channels) when it has
  any (Blender keys location = channels - OFFSET; a missing position channel counts as 0);
- its rotation channels, in degrees and file order, give R = R_first @ R_second @ R_third and
  world = parent_world @ R;
- Y up becomes Z up as (x, y, z) -> (x, -z, y); every length is multiplied by `units`.
A bone's tail is its End Site, else its only child's head, else the mean of its children's heads.
"""

import re
from dataclasses import dataclass

import numpy as np

from ..errors import MotionFileError
from ..motion import Motion, Rig
from .chain import AXES, Chain, ChainJoint, lengthen_zero_bones, to_z_up
from .text import (
    UNIT_NAMES,
    check_number,
    check_size,
    decode,
    frame_rate,
    numeric_rows,
    parse_count,
    read_bytes,
    resolve_units,
    text_lines,
)

_MOTION_LINE = re.compile(rb"(?im)^[ \t]*MOTION[ \t]*\r?$")
_CHANNELS = {f"{axis}{kind}": (kind, AXES.index(axis)) for axis in AXES for kind in ("position", "rotation")}
FRAME_TIMES = (1e-5, 1e3)  # seconds: 100 000 fps to one frame in 17 minutes; beyond is no frame rate


def read_bvh(path, units=None, warnings=None):
    """The joint positions (heads) of a BVH file, in metres, Z up; see the module docstring."""
    data = read_bytes(path)
    bvh = _parse_header(path, data)
    chain = bvh.chain(resolve_units(units, bvh.rest_points, UNIT_NAMES, warnings))
    positions = np.empty((bvh.n_frames, len(bvh.names), 3))
    for first, values in bvh.frames(path, data):
        chain.write_positions(values, positions[first:first + len(values)])
    return Motion(positions, bvh.names, bvh.parents, frame_rate(bvh.frame_time), source=str(path))


def read_bvh_rig(path, units=None, warnings=None):
    """The Rig of a BVH file: rest heads/tails, root path, local rotations (metres, Z up).

    `rig.units` is the metres per file unit used and `rig.warnings` says how it was chosen. A
    Rig cannot move non-root joints off their OFFSET: if position channels do that, a warning
    says so and `read_bvh` gives the exact positions.
    """
    data = read_bytes(path)
    bvh = _parse_header(path, data)
    notes = []
    units = resolve_units(units, bvh.rest_points, UNIT_NAMES, notes)
    chain = bvh.chain(units)
    local = np.empty((bvh.n_frames, len(bvh.names), 3, 3))
    root = np.empty((bvh.n_frames, 3))
    moving = set()
    for first, values in bvh.frames(path, data):
        chain.write_rig(values, local[first:first + len(values)], root[first:first + len(values)])
        moving.update(bvh.joints_off_their_offset(values))
    if moving:
        notes.append("position channels move joints " + ", ".join(sorted(moving)) + " away from "
                     "their OFFSET; the Rig keeps the OFFSET (read_bvh gives the exact positions)")
    if warnings is not None:
        warnings.extend(notes)
    tails = lengthen_zero_bones(bvh.heads, bvh.tails)
    rig = Rig(bvh.names, bvh.parents, to_z_up(bvh.heads, units), to_z_up(tails, units), root, local,
              frame_rate(bvh.frame_time), source=str(path), warnings=notes)
    rig.units = units
    return rig


@dataclass
class _Bvh:
    names: list
    parents: list
    offsets: list  # (3,) per joint, file units
    channels: list  # per joint: ((kind, axis, column), ...)
    end_sites: dict  # joint -> End Site offset
    n_frames: int = 0
    frame_time: float = 0.0
    data_start: int = 0  # byte where the frames begin
    data_line: int = 0  # and its line number
    frames_line: int = 0  # the line of `Frames: N`

    @property
    def n_columns(self):
        return sum(len(c) for c in self.channels)

    @property
    def heads(self):
        heads = np.array(self.offsets, dtype=float)
        for j, p in enumerate(self.parents):
            if p >= 0:
                heads[j] += heads[p]
        return heads

    @property
    def rest_points(self):
        return np.concatenate([self.heads, self.tails])

    @property
    def tails(self):
        """Blender's tails: the End Site, else the only child's head, else the children's mean."""
        heads = self.heads
        tails = heads.copy()
        children = {}
        for k, p in enumerate(self.parents):
            children.setdefault(p, []).append(k)
        for j in range(len(self.names)):
            if j in self.end_sites:
                tails[j] = heads[j] + self.end_sites[j]
            elif j in children:
                tails[j] = heads[children[j]].mean(axis=0)
        return tails

    def chain(self, units):
        joints = []
        for parent, offset, channels in zip(self.parents, self.offsets, self.channels, strict=True):
            moves = tuple((axis, col) for kind, axis, col in channels if kind == "position")
            turns = tuple((axis, col) for kind, axis, col in channels if kind == "rotation")
            joints.append(ChainJoint(parent, (0.0, 0.0, 0.0) if moves else tuple(offset), moves, turns))
        return Chain(joints, np.pi / 180.0, units)

    def frames(self, path, data):
        """(first frame, values) chunks of the motion, checked against the header's frame count."""
        done = 0
        for values in self._rows(path, data):
            if done + len(values) <= self.n_frames:
                yield done, values
            done += len(values)  # on to the end, to say how many there are
        self._check_count(path, done)

    def check_room(self, path, data):
        """Before anything is allocated: a frame count that the file cannot hold is an error.

        Every row holds n_columns numbers of at least 2 bytes each.
        """
        if self.n_frames > (len(data) - self.data_start) // (2 * self.n_columns) + 1:
            self._check_count(path, sum(len(values) for values in self._rows(path, data)))

    def _rows(self, path, data):
        return numeric_rows(path, data, self.data_start, self.data_line, self.n_columns)

    def _check_count(self, path, rows):
        if rows != self.n_frames:
            raise MotionFileError(path, f"the header says Frames: {self.n_frames} but the file holds "
                                  f"{rows} rows of numbers", line=self.frames_line)

    def joints_off_their_offset(self, values):
        """Names of non-root joints whose position channels put them elsewhere than their OFFSET."""
        moved = []
        for j, (offset, channels) in enumerate(zip(self.offsets, self.channels, strict=True)):
            moves = {axis: col for kind, axis, col in channels if kind == "position"}
            if j and moves:
                where = np.zeros((len(values), 3))
                for axis, col in moves.items():
                    where[:, axis] = values[:, col]
                if np.abs(where - offset).max(initial=0.0) > 1e-6 * (1.0 + np.abs(offset).max()):
                    moved.append(self.names[j])
        return moved


def _parse_header(path, data):
    """The hierarchy and MOTION header; the frames are left in `data` for bulk parsing."""
    motion = _MOTION_LINE.search(data)
    header_end = motion.start() if motion else len(data)
    lines = text_lines(decode(data[:header_end]))
    if not lines or lines[0][1][0].upper() != "HIERARCHY":
        found = " ".join(lines[0][1])[:40] if lines else ""
        raise MotionFileError(path, f"not a BVH file: it must start with HIERARCHY, not {found!r}",
                              line=lines[0][0] if lines else 1)
    bvh = _Bvh([], [], [], [], {})
    reader = _Lines(path, lines[1:], last_line=lines[-1][0])
    _parse_joints(reader, bvh)
    if not motion:
        raise MotionFileError(path, "no MOTION section after the hierarchy (truncated file?)",
                              line=reader.last_line)
    _parse_motion_header(path, data, motion.end(), bvh)
    return bvh


class _Lines:
    """The header's lines, one at a time, with the errors that name them."""

    def __init__(self, path, lines, last_line):
        self.path, self.lines, self.at, self.last_line = path, lines, 0, last_line

    def next(self, what):
        if self.at >= len(self.lines):
            raise MotionFileError(self.path, f"the hierarchy ends before {what} (truncated file?)",
                                  line=self.last_line)
        self.at += 1
        return self.lines[self.at - 1]

    def expect(self, keyword, n_numbers=None):
        """The words after `keyword` on the next line (checked to be `n_numbers` numbers)."""
        number, words = self.next(keyword)
        if words[0].upper() != keyword.upper():
            self.fail(number, f"expected {keyword}, found {' '.join(words)[:40]!r}")
        if n_numbers is None:
            return number, words[1:]
        if len(words) != n_numbers + 1:
            self.fail(number, f"{keyword} needs {n_numbers} numbers, found {len(words) - 1}")
        return number, [check_number(self.path, w, number) for w in words[1:]]

    def fail(self, number, message):
        raise MotionFileError(self.path, message, line=number)


def _parse_joints(reader, bvh):
    """The ROOT's JOINT/End Site blocks, nested by braces, into `bvh` (parents before children)."""
    open_joints = []  # joints whose '}' is still to come
    known = set()  # the names so far (a list lookup would make a deep hierarchy quadratic)
    column = 0
    while not bvh.names or open_joints:
        number, words = reader.next("the end of the hierarchy")
        keyword = words[0].upper()
        if keyword in ("ROOT", "JOINT"):
            if (keyword == "ROOT") == bool(open_joints):
                reader.fail(number, "a JOINT must be inside the ROOT" if keyword == "JOINT"
                            else "a ROOT cannot be inside a joint")
            name = "_".join(w for w in words[1:] if w != "{")  # Blender joins spaced names with '_'
            if not name:
                reader.fail(number, f"{keyword} without a name")
            if name in known:
                reader.fail(number, f"joint name {name!r} is used twice")
            known.add(name)
            if words[-1] != "{":
                reader.expect("{")
            bvh.parents.append(open_joints[-1] if open_joints else -1)
            bvh.names.append(name)
            bvh.offsets.append(reader.expect("OFFSET", 3)[1])
            channels, column = _parse_channels(reader, column)
            bvh.channels.append(channels)
            open_joints.append(len(bvh.names) - 1)
        elif keyword == "END" and open_joints:
            if words[-1] != "{":
                reader.expect("{")
            bvh.end_sites[open_joints[-1]] = np.array(reader.expect("OFFSET", 3)[1])
            reader.expect("}")
        elif keyword == "}" and open_joints:
            open_joints.pop()
        else:
            reader.fail(number, f"unexpected {' '.join(words)[:40]!r} in the hierarchy")
    if reader.at < len(reader.lines):
        number, words = reader.lines[reader.at]
        reader.fail(number, "only one ROOT is supported" if words[0].upper() == "ROOT"
                    else f"unexpected {' '.join(words)[:40]!r} after the ROOT's closing brace")


def _parse_channels(reader, column):
    """((kind, axis, column), ...) of a CHANNELS line, and the next free column."""
    number, words = reader.expect("CHANNELS")
    if not words:
        reader.fail(number, "CHANNELS must give their count first")
    count, names = parse_count(reader.path, words[0], number, "channel count"), [w.lower() for w in words[1:]]
    if count != len(names):
        reader.fail(number, f"CHANNELS {count} lists {len(names)} channels")
    unknown = [n for n in names if n not in _CHANNELS]
    if unknown or len(set(names)) != len(names):
        reader.fail(number, f"unknown channel {unknown[0]!r}" if unknown else "a channel is listed twice")
    channels = tuple(_CHANNELS[n] + (column + k,) for k, n in enumerate(names))
    return channels, column + count


_FRAMES = re.compile(rb"(?i)[ \t]*frames[ \t]*:[ \t]*(\S+)\s*")
_FRAME_TIME = re.compile(rb"(?i)[ \t]*frame[ \t]+time[ \t]*:[ \t]*(\S+)\s*")


def _parse_motion_header(path, data, motion_end, bvh):
    """`Frames: N` and `Frame Time: T` on the two lines after MOTION; the numbers follow them."""
    start = data.find(b"\n", motion_end) + 1 or len(data)
    line = data.count(b"\n", 0, start) + 1
    fields = []
    for pattern, wanted in ((_FRAMES, "Frames: N"), (_FRAME_TIME, "Frame Time: T")):
        end = data.find(b"\n", start)
        end = len(data) if end < 0 else end
        found = pattern.fullmatch(data, start, end)
        if not found:
            raise MotionFileError(path, f"expected {wanted} here, after MOTION", line=line)
        fields.append(decode(found.group(1)))
        start, line = end + 1, line + 1
    bvh.frames_line = line - 2
    bvh.n_frames = parse_count(path, fields[0], bvh.frames_line, "frame count")
    try:
        bvh.frame_time = float(fields[1])
    except ValueError:
        bvh.frame_time = 0.0
    shortest, longest = FRAME_TIMES
    if not shortest <= bvh.frame_time <= longest:
        need = f"from {shortest:g} to {longest:g} s" if bvh.frame_time > 0 else "> 0"
        raise MotionFileError(path, f"bad frame time {fields[1][:40]!r}: the frame time must be {need}",
                              line=line - 1)
    if bvh.n_columns == 0:
        raise MotionFileError(path, "the hierarchy has no channels", line=bvh.frames_line - 1)
    bvh.data_start, bvh.data_line = min(start, len(data)), line
    bvh.check_room(path, data)
    check_size(path, bvh.n_frames, len(bvh.names), bvh.frames_line)
