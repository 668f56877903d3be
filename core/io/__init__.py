"""Reading motion files: BVH and ASF/AMC to a Motion (joint positions) or a Rig (rest pose + rotations).

`read_motion` and `read_rig` pick the reader from the file name. The rest of this module is what
both readers share: reading the bytes, guessing the length unit and the frame rate, parsing
blocks of numbers in bulk, and forward kinematics vectorised over frames (loop over joints
only), run on chunks of frames so that an hour of mocap needs seconds and well under 2 GB.
"""

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotionFileError, ParameterError
from ..memory import small_pages
from ..motion import Motion
from ..rotations import Y_UP_TO_Z_UP

AMC_DEFAULT_FPS = 120.0  # AMC files carry no rate; HDM05 (`_120.amc`) and CMU are 120 fps
CHUNK_FRAMES = 4096  # frames per forward-kinematics step: keeps its temporaries in the cache
CHUNK_JOINT_FRAMES = 1 << 18  # at most this many joints x frames per step: memory bounded for any rig
# A number beyond this is no mocap value (a billion mm is 1000 km, a billion degrees 2.8 million
# turns); refusing it keeps every sum of the forward kinematics finite.
MAX_VALUE = 1e9
# Frames x joints of the largest motion read (an hour at 240 fps of 77 joints; a Rig's rotations
# are then 4.8 GB): a small file of many frames and many channel-less joints must not ask for more.
MAX_JOINT_FRAMES = 1 << 26
CHUNK_BYTES = 1 << 22  # text per bulk parse: a row that fails is re-read line by line, cheaply
COUNT_BYTES = 1 << 20  # text per step of count_lines: stays in the cache

# metres per file unit, and how to say it
UNIT_NAMES = {1.0: "m", 0.01: "cm", 0.001: "mm", 0.0254: "inch", 0.0254 / 0.45: "1/0.45 inch (CMU)"}
TYPICAL_HEIGHT = 1.7  # metres: the unit that brings the rest skeleton closest to this wins

# frame rates that a Frame Time with few decimals (.0083333) stands for
COMMON_RATES = (24000 / 1001, 24, 25, 30000 / 1001, 30, 48, 50, 60000 / 1001, 60, 72, 90, 96, 100,
                120000 / 1001, 120, 144, 150, 180, 200, 240, 250, 300, 360, 480, 500, 600, 960, 1000)

# right-multiplying by a rotation about axis a mixes the columns (p, q) of the plane it turns
_PLANES = ((1, 2), (2, 0), (0, 1))
AXES = "xyz"


@small_pages()
def read_motion(path, asf=None, units=None, fps=None, warnings=None, workers=1):
    """Joint positions of a .bvh file, or of an .amc file with its ASF skeleton.

    `asf` defaults to the only .asf file next to the .amc (or the only one whose name starts
    the .amc's name, as HDM_bd.asf for HDM_bd_squat_001_120.amc). `units` is metres per file
    unit (guessed when None), `fps` overrides the file's rate (AMC has none: 120). Notes such as
    the guessed unit are appended to the list `warnings` when one is given. A big file is read
    by up to `workers` forked processes on Linux (None: one per CPU; see `parallel`); the
    default, 1, is what a host that must not fork (Blender) needs.
    """
    from .asfamc import read_asf_amc
    from .bvh import read_bvh

    path, kind = _kind(path)
    if kind == ".bvh":
        motion = read_bvh(path, units=units, warnings=warnings, workers=workers)
        if fps is not None and fps != motion.fps:
            motion = Motion(motion.positions, motion.names, motion.parents, fps, motion.source)
        return motion
    return read_asf_amc(find_asf(path, asf), path, units=units, fps=fps or AMC_DEFAULT_FPS,
                        warnings=warnings, workers=workers)


@small_pages()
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


def read_bytes(path):
    """The whole file as bytes; a MotionFileError when it is missing, empty or not text."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise MotionFileError(path, "no such file") from None
    except IsADirectoryError:
        raise MotionFileError(path, "is a folder, not a file") from None
    except OSError as exc:
        raise MotionFileError(path, f"cannot read the file: {exc.strerror or exc}") from None
    if not data or data.isspace():
        raise MotionFileError(path, "the file is empty", line=1)
    if b"\0" in data:
        raise MotionFileError(path, "not a text file (it holds NUL bytes)", line=data.count(b"\n", 0,
                              data.index(b"\0")) + 1)
    if b"\n" not in data:  # old Mac line ends
        data = data.replace(b"\r", b"\n")
    return data


def decode(raw):
    """Text of file bytes: UTF-8 when it is (as Blender reads a BVH), else Latin-1 (HDM05 headers)."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def text_lines(text, first_line=1):
    """(line number, words) of the non-blank lines of `text`, for header parsing (CR is blank)."""
    return [(n, words) for n, words in enumerate((line.split() for line in text.split("\n")), first_line)
            if words]


def last_line(data):
    """The number of the last line of `data` that holds something (1 for blank data)."""
    return data.rstrip().count(b"\n") + 1


def parse_count(path, word, line, what):
    """A non-negative whole number of at most 12 digits (Python's int() would also take '²' or
    5000 digits), or a MotionFileError naming `what`."""
    text = decode(word) if isinstance(word, bytes) else word
    if not (text.isascii() and text.isdigit() and len(text) <= 12):
        raise MotionFileError(path, f"bad {what} {text[:40]!r}: expected a whole number", line=line)
    return int(text)


def check_size(path, n_frames, n_joints, line):
    """A MotionFileError, before anything is allocated, for a motion over MAX_JOINT_FRAMES."""
    if n_frames * n_joints > MAX_JOINT_FRAMES:
        raise MotionFileError(path, f"{n_frames} frames of {n_joints} joints are more than this reader takes "
                              f"({MAX_JOINT_FRAMES} joint-frames): cut the take into parts", line=line)


def guess_units(points, candidates):
    """(metres per file unit, note): the candidate that makes the rest pose closest to 1.7 m tall.

    The size measured is the largest extent of the rest pose's heads and tails, which needs no
    knowledge of the up axis or of the bone names and is within ±30 % of the standing height
    for a T- or A-pose; the candidates are a factor 2.2 or more apart.
    """
    size = float(np.ptp(np.asarray(points, dtype=float), axis=0).max()) if len(points) else 0.0
    if not (math.isfinite(size) and size > 0):
        return 1.0, "length unit: cannot guess it from a skeleton of no size; assuming metres"
    units = min(candidates, key=lambda u: abs(math.log(size * u / TYPICAL_HEIGHT)))
    return units, (f"length unit: {unit_name(units)} ({units:.6g} m per file unit), guessed from the "
                   f"rest pose's size ({size * units:.2f} m)")


def resolve_units(units, points, candidates, warnings):
    """Metres per file unit: `units` if given (checked), else guessed from the rest pose `points`;
    the guess is noted in the list `warnings` (if any)."""
    if units is None:
        units, note = guess_units(points, candidates)
        if warnings is not None:
            warnings.append(note)
    if not (isinstance(units, (int, float)) and 0 < units < float("inf")):
        raise ParameterError(f"units must be a number of metres per file unit > 0, not {units!r}")
    return float(units)


def unit_name(units):
    return next((name for u, name in UNIT_NAMES.items() if math.isclose(u, units, rel_tol=1e-9)),
                f"{units:.6g} m")


def frame_rate(frame_time):
    """Frames per second for a frame time: a common rate when within 0.1 %, else to 3 decimals."""
    fps = 1.0 / frame_time
    nearest = min(COMMON_RATES, key=lambda rate: abs(fps - rate))
    return float(nearest) if abs(fps / nearest - 1.0) <= 1e-3 else round(fps, 3)


def numeric_rows(path, data, start, first_line, n_columns, first_frame=1, stop=None):
    """Arrays (rows, n_columns) of the whitespace-separated numbers in data[start:stop], chunk by chunk.

    Blank lines are skipped. A row with too few or too many numbers, a word that is not a number
    or a NaN/inf raises a MotionFileError naming its line and frame (frames counted from
    `first_frame`).
    """
    at, frame, stop = start, first_frame, len(data) if stop is None else stop
    while at < stop:
        chunk_end = line_end(data, at + CHUNK_BYTES, stop)
        chunk = data[at:chunk_end]
        values = bulk_rows(chunk, n_columns)
        if values is None:
            _diagnose(path, chunk, first_line + data.count(b"\n", start, at), frame, n_columns)
        yield values
        frame += len(values)
        at = chunk_end


def line_end(data, at, end=None):
    """Where the line holding byte `at` ends (after its newline), or `end` (default: the data's end)."""
    end = len(data) if end is None else end
    found = data.find(b"\n", at, end) if at < end else -1
    return end if found < 0 else found + 1


def count_lines(data, start=0, end=None):
    """The line ends in data[start:end]: numpy compares a megabyte at a time, 3.5 times faster
    than bytes.count, which goes byte by byte."""
    end = len(data) if end is None else end
    text = np.frombuffer(data, np.uint8)
    found = np.empty(min(COUNT_BYTES, max(0, end - start)), bool)
    count = 0
    for at in range(start, end, COUNT_BYTES):
        stop = min(at + COUNT_BYTES, end)
        count += np.count_nonzero(np.equal(text[at:stop], ord("\n"), out=found[:stop - at]))
    return count


def text_end(data, start=0):
    """Where data[start:] ends but for trailing white space."""
    end = len(data)
    while end > start and data[end - 1] in b" \t\r\n":
        end -= 1
    return end


def bulk_rows(chunk, n_columns):
    """The rows of numbers in `chunk` as an array, or None if any row is not n_columns numbers
    within ±MAX_VALUE."""
    if not chunk or chunk.isspace():
        return np.empty((0, n_columns))
    try:
        values = np.loadtxt(io.BytesIO(chunk), ndmin=2, comments=None)
    except ValueError:
        return None
    if values.shape[1] != n_columns or not in_range(values):
        return None
    return values


def in_range(values):
    """True when every value is finite and within ±MAX_VALUE (NaN fails both comparisons)."""
    return bool(values.size == 0 or (values.max() <= MAX_VALUE and values.min() >= -MAX_VALUE))


def _diagnose(path, chunk, line, frame, n_columns):
    """Raise the MotionFileError for the first bad row in `chunk` (which `bulk_rows` refused)."""
    for number, text in enumerate(chunk.split(b"\n"), line):
        words = text.split()
        if not words:
            continue
        if len(words) != n_columns:
            raise MotionFileError(path, f"{len(words)} numbers on this line, expected {n_columns}",
                                  line=number, frame=frame)
        for word in words:
            check_number(path, word, number, frame)
        frame += 1
    raise MotionFileError(path, "cannot read the numbers of this block", line=line)


def check_number(path, word, line, frame=None):
    """float(word), or a MotionFileError when it is no number, not finite or beyond ±MAX_VALUE."""
    try:
        value = float(word)
    except ValueError:
        value = None
    if value is None or not abs(value) <= MAX_VALUE:
        what = ("is not a number" if value is None else "is not finite" if not math.isfinite(value)
                else f"is beyond ±{MAX_VALUE:g}")
        shown = decode(word) if isinstance(word, bytes) else word
        raise MotionFileError(path, f"{shown[:40]!r} {what}", line=line, frame=frame)
    return value


def lengthen_zero_bones(heads, tails):
    """Give bones without length a tail 0.1 file units up (+Y), as Blender's BVH importer does."""
    tails = tails.copy()
    short = np.linalg.norm(tails - heads, axis=1) <= 1e-3
    tails[short, 1] += 0.1
    return tails


@dataclass(frozen=True)
class ChainJoint:
    """One joint of a kinematic chain, in the file's axes and units; columns index a frame's numbers.

    head = parent_head + parent_world @ (offset + the translation columns on their axes) and
    world = parent_world @ pre @ R(axis_1, angle column_1) @ R(axis_2, ...) ... @ post.
    """

    parent: int
    offset: tuple = (0.0, 0.0, 0.0)
    translation: tuple = ()  # ((axis 0..2, column), ...)
    rotation: tuple = ()  # ((axis 0..2, column), ...), right-multiplied in this order
    pre: np.ndarray = None  # constant (3, 3) or None
    post: np.ndarray = None


class Chain:
    """Forward kinematics of ChainJoints over frames; results in metres, Z up (Blender's axes).

    Everything is laid out frames-last: a frame's numbers are a column of `columns` (C, frames)
    and a rotation is kept as its three matrix columns world[k] (3, frames), so right-multiplying
    by a rotation about one axis mixes two of them with the frames' cos/sin, and by a constant
    matrix is one small matrix product. Each chunk of frames is posed in the arrays of one
    `_Work`, with no temporaries: freeing and asking back megabytes per chunk made the memory
    system page them in again, which cost twice the maths on an hour of frames.
    """

    def __init__(self, joints, angle_scale, units):
        self.joints = tuple(joints)
        self.angle_scale, self.units = float(angle_scale), float(units)
        self.chunk = max(1, min(CHUNK_FRAMES, CHUNK_JOINT_FRAMES // max(1, len(self.joints))))
        parents = sorted({j.parent for j in self.joints if j.parent >= 0})
        self._world_slot = {joint: slot for slot, joint in enumerate(parents)}

    def write_positions(self, values, out):
        """Joint heads into `out` (frames, joints, 3) for the frames' numbers `values` (frames, C)."""
        for start, work in self._chunks(values):
            n = work.n
            out[start:start + n].reshape(n, -1)[:] = self._heads(work).reshape(-1, n).T

    def write_rig(self, values, rotations, roots):
        """Local rotations (frames, joints, 3, 3) and root heads (frames, 3) into the two arrays."""
        for start, work in self._chunks(values):
            stop = start + work.n
            identity = _columns_of(np.eye(3), work.n)
            local = np.empty((3, 3, work.n))
            for j, joint in enumerate(self.joints):
                _turn(identity, joint, work, local)
                rotations[start:stop, j] = np.einsum("ai,kin,bk->nab", Y_UP_TO_Z_UP, local, Y_UP_TO_Z_UP)
            root = np.empty((3, work.n))
            _displace(_columns_of(self.units * Y_UP_TO_Z_UP, work.n), self.joints[0], work, root)
            roots[start:stop] = root.T

    def _chunks(self, values):
        """(first frame, _Work holding the chunk's columns, cos and sin) for each chunk of frames."""
        works = {}
        for start in range(0, len(values), self.chunk):
            rows = values[start:start + self.chunk]
            if len(rows) not in works:
                works[len(rows)] = _Work(values.shape[1], len(self.joints), len(self._world_slot), len(rows))
            work = works[len(rows)]
            work.columns[...] = rows.T
            np.any(work.columns, axis=1, out=work.turning)
            self._cos_sin(work)
            yield start, work

    def _heads(self, work):
        """The joints' heads (joints, 3, frames) of the chunk in `work`."""
        base = _columns_of(self.units * Y_UP_TO_Z_UP, work.n)  # the roots' parent: file axes to Blender's
        heads = work.heads
        for j, joint in enumerate(self.joints):
            parent = work.worlds[self._world_slot[joint.parent]] if joint.parent >= 0 else base
            _displace(parent, joint, work, heads[j])
            if joint.parent >= 0:
                heads[j] += heads[joint.parent]
            if j in self._world_slot:
                _turn(parent, joint, work, work.worlds[self._world_slot[j]])
        return heads

    def _cos_sin(self, work):
        """cos and sin of all the frames' numbers as angles (the few positions among them do no harm).

        They are computed in float32 from angles in [-2 pi, 2 pi], those beyond first reduced
        there in float64, each on its own so that its result does not depend on its chunk:
        8 times faster than float64 and off by < 5e-7 rad, a fraction of a micrometre per metre
        of limb (Blender itself poses in float32). The matrices are built in float64.
        """
        columns, angles = work.columns, work.angles
        np.multiply(columns, self.angle_scale, out=angles, casting="same_kind")
        limit = 2.0 * np.pi / self.angle_scale
        if columns.max(initial=0.0) > limit or columns.min(initial=0.0) < -limit:
            outside = np.abs(columns) > limit
            radians = columns[outside] * self.angle_scale
            radians -= np.rint(radians * (0.5 / np.pi)) * (2.0 * np.pi)
            angles[outside] = radians
        for function, result in ((np.cos, work.cos), (np.sin, work.sin)):
            function(angles, out=work.trig)
            result[...] = work.trig


class _Work:
    """The arrays that one chunk of n frames is posed in (see Chain)."""

    def __init__(self, n_columns, n_joints, n_worlds, n):
        self.n = n
        self.columns, self.cos, self.sin = (np.empty((n_columns, n)) for _ in range(3))
        self.angles, self.trig = (np.empty((n_columns, n), np.float32) for _ in range(2))
        self.turning = np.empty(n_columns, bool)  # which columns are not 0 on every frame
        self.heads = np.empty((n_joints, 3, n))
        self.worlds = np.empty((n_worlds, 3, 3, n))
        self.turned, self.product = np.empty((3, n)), np.empty((3, n))
        self.unturned = np.empty((3, 3, n))


def _columns_of(matrix, n):
    """A constant matrix for n frames in the column layout: (column k, row i, frame)."""
    return np.broadcast_to(matrix.T[:, :, None], (3, 3, n))


def _times(world, matrix, work, out):
    """out = world @ matrix for a constant matrix, in the column layout."""
    for k in range(3):
        _weighted_sum(matrix[:, k], world, work, out[k])


def _displace(world, joint, work, out):
    """out = world @ (offset + translation columns), (3, frames)."""
    _weighted_sum(joint.offset, world, work, out)
    for axis, column in joint.translation:
        np.multiply(world[axis], work.columns[column], out=work.product)
        out += work.product


def _weighted_sum(weights, vectors, work, out):
    """out = sum of weights[i] * vectors[i], leaving out the zero weights (exactly: they add nothing).

    Element by element, so that a frame's result does not depend on where its chunk starts, as
    the blocked kernels of a matrix product's library may.
    """
    terms = [(float(weight), vector) for weight, vector in zip(weights, vectors) if weight]
    if not terms:
        out[...] = 0.0
        return
    np.multiply(terms[0][1], terms[0][0], out=out)
    for weight, vector in terms[1:]:
        np.multiply(vector, weight, out=work.product)
        out += work.product


def _turn(world, joint, work, out):
    """out = world @ pre @ R(axis_1) @ R(axis_2) ... @ post, in the column layout.

    The first turn reads `world` itself: only the column it leaves alone is copied. Columns
    that are 0 on every frame of the chunk (unused channels: a quarter of a CMU BVH) turn nothing.
    """
    if joint.pre is not None:
        _times(world, joint.pre, work, out)
        world = out
    turned, product = work.turned, work.product
    for axis, column in joint.rotation:
        if not work.turning[column]:
            continue  # all its angles are 0: the turn changes nothing, exactly
        p, q = _PLANES[axis]
        a, b, c, s = world[p], world[q], work.cos[column], work.sin[column]
        np.multiply(c, a, out=turned)
        np.multiply(s, b, out=product)
        turned += product
        np.multiply(b, c, out=out[q])
        np.multiply(s, a, out=product)
        out[q] -= product
        out[p] = turned
        if world is not out:
            out[axis] = world[axis]
            world = out
    if world is not out:
        out[...] = world
    if joint.post is not None:
        work.unturned[...] = out
        _times(work.unturned, joint.post, work, out)


def to_z_up(points, units):
    """Points (..., 3) in file axes and units to metres, Z up."""
    return units * np.asarray(points, dtype=float) @ Y_UP_TO_Z_UP.T
