"""The readers under attack: generated and mutated BVH and ASF/AMC files, and named worst cases.

Every input ends in one of two ways, within a memory bound: a Motion and a Rig with finite
positions, or a MotionFileError that names one of the input files and a line in it. A file the
generator made valid must read, with the joints and frames it was made with.
Hypothesis draws from one seed (KEYPOSE_FUZZ_SEED, default 0; no example database), so every run
tries the same inputs; a failure names the seed and prints Hypothesis's `@reproduce_failure` blob.
The number of inputs tried is printed at the end of the module. Speed is measured in bench/.
"""

import functools
import os
import re
import tracemalloc
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from core.errors import MotionFileError
from core.io import read_motion, read_rig

PEAK_BYTES = 64e6  # tracemalloc peak of one input, both readers (the largest real file needs ~25 MB)
SEED = int(os.environ.get("KEYPOSE_FUZZ_SEED", "0"))
FUZZ = settings(database=None, deadline=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def fuzz(examples):
    """Decorate a Hypothesis test: `examples` inputs drawn from SEED, which a failure names."""
    def decorate(test):
        test = seed(SEED)(settings(FUZZ, max_examples=examples)(test))

        @functools.wraps(test)
        def run(*args, **kwargs):
            try:
                return test(*args, **kwargs)
            except BaseException as error:
                error.add_note(f"fuzz seed {SEED}: KEYPOSE_FUZZ_SEED={SEED} tries these inputs again")
                raise
        return run
    return decorate


def editor_lines(data):
    """Lines as an editor shows them: each CRLF, LF or lone CR ends one. The reader ends a line at
    each LF, and at each CR of a file without LF (old Mac), so the line of its errors is at most this."""
    return len(re.split(rb"\r\n|\r|\n", data))

BVH_CHANNELS = [f"{axis}{kind}" for kind in ("position", "rotation") for axis in "XYZ"]
ROOT_DOFS = ["TX", "TY", "TZ", "RX", "RY", "RZ"]
# words that parsers trip on: non-numbers, non-finite and huge numbers, keywords out of place,
# a number too long for int(), a digit int() refuses, a float too small for a frame rate
NASTY_WORDS = ["nan", "inf", "-inf", "1e308", "-1e309", "9" * 5000, "", "x", "{", "}", "ROOT", "JOINT",
               "End", "CHANNELS", "OFFSET", "MOTION", "Frames:", "begin", "end", ":hierarchy",
               ":bonedata", "root", "1000000000", "-1", "0", "\u00b2", "1e-320", "\r", "\t\t"]


@pytest.fixture(scope="module")
def tried(pytestconfig):
    """Inputs tried, by kind; printed when the module is done (the README quotes the total)."""
    counts = Counter()
    yield counts
    summary = (f"fuzzed readers (seed {SEED}): {sum(counts.values())} inputs ("
               + ", ".join(f"{kind} {n}" for kind, n in sorted(counts.items())) + ")")
    plugins = pytestconfig.pluginmanager
    with plugins.get_plugin("capturemanager").global_and_fixture_disabled():  # shown even under -q
        print("\n" + summary)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def attempt(counts, kind, path, asf=None):
    """Read `path` as a Motion and as a Rig; the Motion, or the MotionFileError both raise.

    Asserts the memory bound, that a success has finite positions of the right shape
    and that an error names one of the files and a line inside it.
    """
    counts[kind] += 1
    files = [Path(path)] + ([Path(asf)] if asf else [])
    outcomes = []
    for read in (read_motion, read_rig):
        tracemalloc.start()
        try:
            outcomes.append(read(path, asf=asf))
        except MotionFileError as error:
            outcomes.append(error)
        finally:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        assert peak < PEAK_BYTES, f"{read.__name__} peaked at {peak / 1e6:.0f} MB"
    motion, rig = outcomes
    if isinstance(motion, MotionFileError):
        assert isinstance(rig, MotionFileError) and str(rig) == str(motion)
        named = Path(motion.path)
        assert named in files, f"the error names {named}, not an input"
        assert motion.line is not None and 1 <= motion.line <= editor_lines(named.read_bytes()), str(motion)
        return motion
    assert not isinstance(rig, MotionFileError), f"the Rig reader refused what the Motion reader read: {rig}"
    assert motion.positions.shape == (motion.n_frames, len(motion.names), 3)
    assert np.isfinite(motion.positions).all()
    assert rig.n_frames == motion.n_frames and tuple(rig.names) == motion.names
    assert np.isfinite(rig.motion().positions).all() and np.isfinite(rig.rest_tails).all()
    return motion


def must_read(outcome, joints, frames):
    assert not isinstance(outcome, MotionFileError), f"a valid file was refused: {outcome}"
    assert sorted(outcome.names) == sorted(joints) and outcome.n_frames == frames


# ----------------------------------------------------------------------------------- mutations


@st.composite
def mutated(draw, data):
    """`data` after 1-4 random edits: truncation, a byte or a word replaced, bytes inserted, a line
    removed, repeated or moved, or the numbers of a line cut short."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            data += draw(st.binary(min_size=1, max_size=8))
            continue
        at = draw(st.integers(0, len(data) - 1))
        edit = draw(st.sampled_from(["truncate", "byte", "insert", "word", "word", "line", "short"]))
        if edit == "truncate":
            del data[at:]
        elif edit == "byte":
            data[at] = draw(st.integers(0, 255))
        elif edit == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif edit == "word":
            start = data.rfind(b" ", 0, at) + 1
            stop = min([i for i in (data.find(b" ", at), data.find(b"\n", at)) if i >= 0] + [len(data)])
            data[start:stop] = draw(st.sampled_from(NASTY_WORDS)).encode()
        else:
            lines = bytes(data).split(b"\n")
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            if edit == "short":
                lines[i] = b" ".join(lines[i].split(b" ")[:-1])
            else:
                line = lines.pop(i)
                if draw(st.booleans()):
                    lines.insert(j, line)
                    lines.insert(i, line) if draw(st.booleans()) else None
            data = bytearray(b"\n".join(lines))
    return bytes(data)


@st.composite
def retyped(draw, data):
    """`data` after 1-4 edits that a reader must take in its stride: a decimal number replaced by
    another, a space made a tab or two, a line end made CRLF, white space at a line's end."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(data) - 1))
        edit = draw(st.sampled_from(["number", "space", "crlf", "trailing"]))
        if edit == "number":
            found = re.compile(rb"-?\d+\.\d+").search(bytes(data), at)
            if found:
                value = draw(st.floats(-500, 500, allow_nan=False))
                data[found.start():found.end()] = b"%.4f" % value
        elif edit == "space":
            at = data.find(b" ", at)
            data[at:at + 1] = draw(st.sampled_from([b"\t", b"  ", b" \t"])) if at >= 0 else b""
        else:
            at = data.find(b"\n", at)
            if at > 0 and data[at - 1:at] != b"\r":
                data[at:at] = b"\r" if edit == "crlf" else b" \t"
    return bytes(data)


def first_frames(data, frames, bvh):
    """The header and the first `frames` frames of a real file, so that edits often hit the header."""
    if bvh:
        head, rest = data.split(b"MOTION", 1)
        lines = rest.split(b"\n")
        lines[1] = re.sub(rb"\d+", str(frames).encode(), lines[1])
        return head + b"MOTION" + b"\n".join(lines[:3 + frames]) + b"\n"
    return data[:re.search(rb"\n%d\r?\n" % (frames + 1), data).start() + 1]


REAL = {  # name: (motion file, skeleton) under tests/data
    "cmu_bvh": ("cmu_bvh/cgspeed_max_131_03.bvh", None),
    "hdm05": ("hdm05/HDM_bk_kickLFront1Reps_007_120.amc", "hdm05/HDM_bk.asf"),
    "cmu_amc": ("cmu_mocap6/amc/13_29_first600.amc", "cmu_mocap6/asf/13.asf"),
}


@pytest.fixture(scope="module")
def real_files(mocap):
    """{name: (motion bytes, skeleton bytes or None)}."""
    return {name: ((mocap / motion).read_bytes(), (mocap / skeleton).read_bytes() if skeleton else None)
            for name, (motion, skeleton) in REAL.items()}


def write_pair(workdir, name, motion, skeleton):
    path = workdir / (f"{name}.bvh" if skeleton is None else f"{name}.amc")
    path.write_bytes(motion)
    asf = None
    if skeleton is not None:
        asf = workdir / f"{name}.asf"
        asf.write_bytes(skeleton)
    return path, asf


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_files_cut_short_and_edited(real_files, workdir, tried, name):
    motion_bytes, skeleton_bytes = real_files[name]
    seed = first_frames(motion_bytes, 10, skeleton_bytes is None)
    seeds = [seed] if skeleton_bytes is None else [seed, skeleton_bytes]

    @fuzz(60)
    @given(which=st.integers(0, len(seeds) - 1), data=st.data())
    def edited(which, data):
        files = list(seeds) + [None] * (2 - len(seeds))
        files[which] = data.draw(mutated(seeds[which]))
        attempt(tried, f"{name} edited", *write_pair(workdir, name, *files))

    edited()


@pytest.mark.parametrize("name", sorted(REAL))
def test_whole_real_files_edited(real_files, workdir, tried, name):
    """Edits anywhere in a whole take (the bulk parsers' chunks, the last frame, the file's end)."""
    motion_bytes, skeleton_bytes = real_files[name]
    whole = attempt(tried, f"{name} whole", *write_pair(workdir, name, motion_bytes, skeleton_bytes))
    assert not isinstance(whole, MotionFileError) and whole.n_frames > 250

    @fuzz(6)
    @given(data=st.data())
    def edited(data):
        attempt(tried, f"{name} whole", *write_pair(workdir, name, data.draw(mutated(motion_bytes)),
                                                     skeleton_bytes))

    edited()


# ----------------------------------------------------------------------------------- generated


@st.composite
def generators(draw):
    """A numpy generator seeded by Hypothesis, for the bulk of a file's numbers: drawing each
    number through Hypothesis would cost more than reading the file. Hypothesis draws the shape."""
    return np.random.default_rng(draw(st.integers(0, 2**32 - 1)))


def numbers(rng, low, high, n):
    return " ".join(f"{v:.6g}" for v in rng.uniform(low, high, n))


@st.composite
def trees(draw, max_joints=8):
    """Parent indices of a random tree, parents first."""
    n = draw(st.integers(1, max_joints))
    return [-1] + [draw(st.integers(0, j - 1)) for j in range(1, n)]


def children_of(parents):
    children = {}
    for j, p in enumerate(parents):
        children.setdefault(p, []).append(j)
    return children


@st.composite
def bvh_files(draw):
    """(text, joint names, frames): a valid BVH of a random tree, channels, offsets and rows."""
    parents, rng = draw(trees()), draw(generators())
    names = [f"J{j}" for j in range(len(parents))]
    channels = [draw(st.lists(st.sampled_from(BVH_CHANNELS), unique=True, max_size=6)) for _ in parents]
    channels[0] = channels[0] or ["Yrotation"]
    children = children_of(parents)
    lines = ["HIERARCHY"]

    def joint(j, depth):
        tab = "\t" * depth
        lines.extend([f"{tab}{'ROOT' if j == 0 else 'JOINT'} {names[j]}", tab + "{",
                      f"{tab}\tOFFSET {numbers(rng, -50, 50, 3)}",
                      f"{tab}\tCHANNELS {len(channels[j])} {' '.join(channels[j])}".rstrip()])
        for child in children.get(j, []):
            joint(child, depth + 1)
        if j not in children or draw(st.booleans()):
            lines.extend([f"{tab}\tEnd Site", f"{tab}\t{{", f"{tab}\t\tOFFSET {numbers(rng, -9, 9, 3)}",
                          f"{tab}\t}}"])
        lines.append(tab + "}")

    joint(0, 0)
    frames = draw(st.integers(0, 12))
    frame_time = draw(st.sampled_from(["0.0083333", ".04", "0.01"]))
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time}"]
    lines += [numbers(rng, -720, 720, sum(len(c) for c in channels)) for _ in range(frames)]
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    return newline.join(lines) + newline, names, frames


@st.composite
def asf_amc_files(draw):
    """(ASF text, AMC text, joint names, frames): a valid pair of a random tree and random dofs."""
    parents, rng = draw(trees()), draw(generators())
    names = ["root"] + [f"b{j}" for j in range(1, len(parents))]
    dofs = [draw(st.permutations(ROOT_DOFS))] + [
        draw(st.lists(st.sampled_from(["rx", "ry", "rz"]), unique=True, max_size=3)) for _ in parents[1:]]
    angle = draw(st.sampled_from(["deg", "rad"]))
    asf = [":version 1.10", ":name fuzz", ":units", "  mass 1.0", f"  length {numbers(rng, 0.01, 10, 1)}",
           f"  angle {angle}", ":root", f"   order {' '.join(dofs[0])}",
           f"   axis {''.join(draw(st.permutations('XYZ')))}", "   position 0 0 0", "   orientation 0 0 0",
           ":bonedata"]
    for j in range(1, len(parents)):
        asf += ["  begin", f"     id {j}", f"     name {names[j]}",
                f"     direction {numbers(rng, -1, 1, 3)}", f"     length {numbers(rng, 0, 20, 1)}",
                f"     axis {numbers(rng, -180, 180, 3)} {''.join(draw(st.permutations('XYZ')))}"]
        asf += [f"     dof {' '.join(dofs[j])}"] if dofs[j] else []
        asf.append("  end")
    asf += [":hierarchy", "  begin"] + [f"    {names[p]} " + " ".join(names[c] for c in kids)
                                        for p, kids in children_of(parents).items() if p >= 0]
    asf.append("  end")
    frames = draw(st.integers(1, 10))
    shuffle = draw(st.booleans())  # bone lines in another order in some frames: the line-by-line parser
    amc = [":FULLY-SPECIFIED", ":DEGREES" if angle == "deg" else ":RADIANS"]
    moving = [j for j in range(len(parents)) if dofs[j]]
    for number in range(1, frames + 1):
        amc.append(str(number))
        order = rng.permutation(moving) if shuffle else moving
        amc += [f"{names[j]} {numbers(rng, -360, 360, len(dofs[j]))}" for j in order]
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    return newline.join(asf) + newline, newline.join(amc) + newline, names, frames


@fuzz(120)
@given(bvh=bvh_files())
def test_generated_bvh_files_read(workdir, tried, bvh):
    text, names, frames = bvh
    path, _ = write_pair(workdir, "made", text.encode(), None)
    must_read(attempt(tried, "bvh made", path), names, frames)


@fuzz(150)
@given(bvh=bvh_files(), data=st.data())
def test_generated_bvh_files_edited(workdir, tried, bvh, data):
    attempt(tried, "bvh made+edited", *write_pair(workdir, "made", data.draw(mutated(bvh[0].encode())), None))


@fuzz(100)
@given(files=asf_amc_files())
def test_generated_asf_amc_files_read(workdir, tried, files):
    asf, amc, names, frames = files
    must_read(attempt(tried, "asf/amc made", *write_pair(workdir, "made", amc.encode(), asf.encode())),
              names, frames)


@fuzz(150)
@given(files=asf_amc_files(), edit_asf=st.booleans(), data=st.data())
def test_generated_asf_amc_files_edited(workdir, tried, files, edit_asf, data):
    asf, amc = (text.encode() for text in files[:2])
    if edit_asf:
        asf = data.draw(mutated(asf))
    else:
        amc = data.draw(mutated(amc))
    attempt(tried, "asf/amc made+edited", *write_pair(workdir, "made", amc, asf))


# --------------------------------------------------------------------------------- worst cases


def small_bvh(channels="CHANNELS 3 Zrotation Xrotation Yrotation", offset="0 -1 0", rows=("0 0 0 0 0 0",),
              frames=None, frame_time="0.01"):
    """A root and one child, both with `channels`, and `rows` of numbers."""
    return (f"HIERARCHY\nROOT Hips\n{{\n\tOFFSET 0 0 0\n\t{channels}\n\tJOINT Knee\n\t{{\n\tOFFSET {offset}\n"
            f"\t{channels}\n\tEnd Site\n\t{{\n\tOFFSET 0 -1 0\n\t}}\n\t}}\n}}\nMOTION\n"
            f"Frames: {len(rows) if frames is None else frames}\nFrame Time: {frame_time}\n"
            + "".join(row + "\n" for row in rows))


def joint_chain(n, channels="CHANNELS 1 Xrotation", rows=2):
    """BVH: a chain of n joints nested n deep, each with `channels`."""
    width = int(channels.split()[1]) if channels.split()[1] != "0" else 0
    text = "HIERARCHY\n" + "".join(f"{'ROOT' if j == 0 else 'JOINT'} J{j}\n{{\nOFFSET 0 1 0\n"
                                   f"{channels if j else 'CHANNELS 1 Xposition'}\n" for j in range(n))
    return (text + "}\n" * n + f"MOTION\nFrames: {rows}\nFrame Time: 0.01\n"
            + ("0 " * (width * (n - 1) + 1) + "\n") * rows)


BAD_BVH = {  # name: (text, words of the message)
    "empty": ("", "empty"),
    "blank": (" \n\t\r\n", "empty"),
    "NUL bytes": ("HIERARCHY\n\0\0ROOT", "not a text file"),
    "only HIERARCHY": ("HIERARCHY\n", "ends before"),
    "cut in the hierarchy": (small_bvh().split("\tOFFSET 0 -1 0")[0], "truncated"),
    "cut in a row": (small_bvh(rows=["0 0 0 0 0 0"] * 3)[:-5], "numbers on this line"),
    "a billion frames": (small_bvh(frames=10**9), "Frames: 1000000000"),
    "5000-digit frame count": (small_bvh(frames="9" * 5000), "frame count"),
    "negative frame count": (small_bvh(frames=-1), "frame count"),
    "5000-digit channel count": (small_bvh(channels="CHANNELS " + "9" * 5000), "channel count"),
    "superscript channel count": (small_bvh(channels="CHANNELS \u00b2 Xrotation Yrotation"), "channel count"),
    "too few channels in a row": (small_bvh(rows=["0 0 0 0 0"]), "5 numbers"),
    "too many channels in a row": (small_bvh(rows=["0 0 0 0 0 0 0"]), "7 numbers"),
    "NaN in a row": (small_bvh(rows=["0 0 nan 0 0 0"]), "not finite"),
    "inf in a row": (small_bvh(rows=["0 0 0 0 0 -inf"]), "not finite"),
    "1e308 in a row": (small_bvh(rows=["0 1e308 0 0 0 0"]), "beyond"),
    "1e308 offset": (small_bvh(offset="0 -1e308 -1e308"), "beyond"),
    "NaN offset": (small_bvh(offset="0 nan 0"), "not finite"),
    "frame time 0": (small_bvh(frame_time="0"), "frame time"),
    "frame time 1e-320": (small_bvh(frame_time="1e-320"), "frame time"),
    "frame time 1e300": (small_bvh(frame_time="1e300"), "frame time"),
    "frame time NaN": (small_bvh(frame_time="nan"), "frame time"),
    "channel-less joints by the thousand": (joint_chain(3_000, "CHANNELS 0", rows=22_400), "joint-frames"),
}


@pytest.mark.parametrize("name", sorted(BAD_BVH))
def test_worst_bvh_files(workdir, tried, name):
    text, words = BAD_BVH[name]
    path, _ = write_pair(workdir, "worst", text.encode(), None)
    error = attempt(tried, "bvh worst", path)
    assert isinstance(error, MotionFileError) and words in str(error)


def test_a_deep_bvh_hierarchy_reads(workdir, tried):
    """2000 joints nested 2000 deep: no recursion limit."""
    motion = attempt(tried, "bvh worst", write_pair(workdir, "deep", joint_chain(2000).encode(), None)[0])
    must_read(motion, [f"J{j}" for j in range(2000)], 2)
    assert motion.parents[-1] == 1998


ASF_HEAD = """:units
  length 1
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
"""


def asf_bones(names, dofs="rx"):
    return "".join(f"begin\nname {n}\ndirection 0 1 0\nlength 1\naxis 0 0 0 XYZ\n"
                   + (f"dof {dofs}\n" if dofs else "") + "end\n" for n in names)


def asf_text(hierarchy, names=("a", "b"), dofs="rx", length="1"):
    return (ASF_HEAD.replace("length 1", f"length {length}") + asf_bones(names, dofs)
            + ":hierarchy\nbegin\n" + hierarchy + "end\n")


def amc_text(frames=1, bones=("a", "b"), values="0", root="0 0 0 0 0 0", first=1):
    return ":DEGREES\n" + "".join(f"{k}\nroot {root}\n" + "".join(f"{b} {values}\n" for b in bones)
                                  for k in range(first, first + frames))


GOOD_ASF = asf_text("root a\na b\n")
BAD_ASF_AMC = {  # name: (ASF text, AMC text, words of the message)
    "empty ASF": ("", amc_text(), "empty"),
    "empty AMC": (GOOD_ASF, "", "empty"),
    "AMC without frames": (GOOD_ASF, ":FULLY-SPECIFIED\n:DEGREES\n", "no frames"),
    "cycle": (asf_text("root a\nb c\nc b\n", ("a", "b", "c")), amc_text(), "form a cycle"),
    "bone its own parent": (asf_text("root a\nb b\n"), amc_text(), "cycle"),
    "bone outside the hierarchy": (asf_text("root a\n"), amc_text(), "not in the :hierarchy"),
    "second parent": (asf_text("root a b\na b\n"), amc_text(), "second parent"),
    "ASF cut short": (GOOD_ASF[:GOOD_ASF.index("end")], amc_text(), "no end"),
    "length unit 1e-300": (asf_text("root a\na b\n", length="1e-300"), amc_text(), "length unit"),
    "bone length 1e308": (GOOD_ASF.replace("length 1\naxis", "length 1e308\naxis", 1), amc_text(), "beyond"),
    "NaN direction": (GOOD_ASF.replace("direction 0 1 0", "direction nan 1 0", 1), amc_text(), "not finite"),
    "NaN in a frame": (GOOD_ASF, amc_text(3, values="nan"), "not finite"),
    "inf root": (GOOD_ASF, amc_text(2, root="0 inf 0 0 0 0"), "not finite"),
    "1e308 in a frame": (GOOD_ASF, amc_text(2, values="1e308"), "beyond"),
    "too many values": (GOOD_ASF, amc_text(2, values="0 0"), "has 2 values"),
    "bone missing from a frame": (GOOD_ASF, amc_text(2, bones=("a",)), "missing"),
    "unknown bone": (GOOD_ASF, amc_text(2, bones=("a", "b", "z")), "'z' is not in"),
    "5000-digit frame number": (GOOD_ASF, amc_text(2).replace("\n2\n", f"\n{'9' * 5000}\n"), "frame number"),
    "frames a billion apart": (GOOD_ASF, amc_text(1) + amc_text(1, first=10**9).replace(":DEGREES\n", ""),
                               "missing"),
    "AMC cut in a frame": (GOOD_ASF, amc_text(3)[:-4], "missing"),
    "dof-less bones by the thousand": (asf_text("root " + " ".join(f"n{k}" for k in range(3_000)) + "\n",
                                                [f"n{k}" for k in range(3_000)], dofs=""),
                                       amc_text(22_400, bones=()), "joint-frames"),
}


@pytest.mark.parametrize("name", sorted(BAD_ASF_AMC))
def test_worst_asf_amc_files(workdir, tried, name):
    asf, amc, words = BAD_ASF_AMC[name]
    error = attempt(tried, "asf/amc worst", *write_pair(workdir, "worst", amc.encode(), asf.encode()))
    assert isinstance(error, MotionFileError) and words in str(error)


def test_a_deep_asf_hierarchy_reads(workdir, tried):
    names = [f"b{k}" for k in range(1000)]
    asf = asf_text("root b0\n" + "".join(f"b{k} b{k + 1}\n" for k in range(999)), names)
    files = write_pair(workdir, "deep", amc_text(2, names).encode(), asf.encode())
    motion = attempt(tried, "asf/amc worst", *files)
    must_read(motion, ["root"] + names, 2)


@pytest.mark.parametrize("suffix", [".bvh", ".asf"])
def test_a_lone_carriage_return_ends_a_line(workdir, tried, suffix):
    """b'\\r F' (once found by the fuzzer): old Mac line ends, so the error is on line 2 of 2."""
    path = workdir / f"cr{suffix}"
    path.write_bytes(b"\r F")
    amc = workdir / "cr.amc"
    amc.write_bytes(b":DEGREES\n1\n")
    error = attempt(tried, "line ends", *((path,) if suffix == ".bvh" else (amc, path)))
    assert isinstance(error, MotionFileError) and error.line == 2 == editor_lines(path.read_bytes())
