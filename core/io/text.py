"""What the BVH and ASF/AMC readers share about text: reading a file's bytes, header words,
the length unit and frame rate, and blocks of numbers parsed in bulk.

A block of frames is parsed with one `np.loadtxt` (the bulk path); a block it refuses is read
again line by line, which names the line and frame of the first bad row (`numeric_rows`).
"""

import io
import math
from pathlib import Path

import numpy as np

from ..errors import MotionFileError, ParameterError

# A number beyond this is no mocap value (a billion mm is 1000 km, a billion degrees 2.8 million
# turns); refusing it keeps every sum of the forward kinematics finite.
MAX_VALUE = 1e9
# Frames x joints of the largest motion read (an hour at 240 fps of 77 joints; a Rig's rotations
# are then 4.8 GB): a small file of many frames and many channel-less joints must not ask for more.
MAX_JOINT_FRAMES = 1 << 26
CHUNK_BYTES = 1 << 22  # text per bulk parse: a row that fails is re-read line by line, cheaply

# metres per file unit, and how to say it
UNIT_NAMES = {1.0: "m", 0.01: "cm", 0.001: "mm", 0.0254: "inch", 0.0254 / 0.45: "1/0.45 inch (CMU)"}
TYPICAL_HEIGHT = 1.7  # metres: the unit that brings the rest skeleton closest to this wins

# frame rates that a Frame Time with few decimals (.0083333) stands for
COMMON_RATES = (24000 / 1001, 24, 25, 30000 / 1001, 30, 48, 50, 60000 / 1001, 60, 72, 90, 96, 100,
                120000 / 1001, 120, 144, 150, 180, 200, 240, 250, 300, 360, 480, 500, 600, 960, 1000)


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


def numeric_rows(path, data, start, first_line, n_columns):
    """Arrays (rows, n_columns) of the whitespace-separated numbers in data[start:], chunk by chunk.

    Blank lines are skipped. A row with too few or too many numbers, a word that is not a number
    or a NaN/inf raises a MotionFileError naming its line and frame (frames counted from 1).
    """
    at, frame, stop = start, 1, len(data)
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
