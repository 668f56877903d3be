"""The BVH reader's header: each malformed hierarchy or MOTION header gives the one error, word for
word, that names the file and the line at fault; the header's accepted forms read alike."""

import numpy as np
import pytest

import core.io.text
from core.errors import MotionFileError
from core.io.bvh import read_bvh, read_bvh_rig

# A small valid file, one entry per line (line k of the file is GOOD[k - 1]).
GOOD = [
    "HIERARCHY",                                    # 1
    "ROOT Hips",                                    # 2
    "{",                                            # 3
    "OFFSET 0 0 0",                                 # 4
    "CHANNELS 3 Zrotation Xrotation Yrotation",     # 5
    "JOINT Knee",                                   # 6
    "{",                                            # 7
    "OFFSET 0 -1 0",                                # 8
    "CHANNELS 1 Xrotation",                         # 9
    "End Site",                                     # 10
    "{",                                            # 11
    "OFFSET 0 -1 0",                                # 12
    "}",                                            # 13
    "}",                                            # 14
    "}",                                            # 15
    "MOTION",                                       # 16
    "Frames: 1",                                    # 17
    "Frame Time: 0.01",                             # 18
    "0 0 0 90",                                     # 19
]


def edited(replace=None, insert=None, lines=GOOD):
    """GOOD with {line number: new text} replaced and {line number: [lines]} inserted before it."""
    out = []
    for number, text in enumerate(lines, 1):
        out += (insert or {}).get(number, [])
        out.append((replace or {}).get(number, text))
    return "\n".join(out) + "\n"


def write(tmp_path, text, name="bad.bvh"):
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    return path


def failure(read, path):
    with pytest.raises(MotionFileError) as caught:
        read(path)
    return caught.value


LONG_OFFSET = "Offset: 0.000000 -1.000000 0.000000 # the knee"  # 46 characters, quoted up to the 40th
AFTER_ROOT = "} one closing brace too many, and a comment"  # 43 characters
NOT_BVH = "HIERARCHIES of bones, written by a tool we do not know"


@pytest.mark.parametrize("text, line, reason", [
    (edited({5: "CHANNELS"}), 5, "CHANNELS must give their count first"),
    (edited({5: "CHANNELS x Zrotation"}), 5, "bad channel count 'x': expected a whole number"),
    (edited({9: "CHANNELS 2 Xrotation xROTATION"}), 9, "a channel is listed twice"),
    (edited({9: "JOINT Foot"}), 9, "expected CHANNELS, found 'JOINT Foot'"),
    (edited({8: LONG_OFFSET}), 8, f"expected OFFSET, found {LONG_OFFSET[:40]!r}"),
    (edited({8: "OFFSET 0 -1"}), 8, "OFFSET needs 3 numbers, found 2"),
    (edited({12: "OFFSET 0 -1 0 0"}), 12, "OFFSET needs 3 numbers, found 4"),
    (edited({12: "Offset 0 -1 0 0"}), 12, "OFFSET needs 3 numbers, found 4"),  # keywords in any case
    (edited({8: "OFFSET 0 one 0"}), 8, "'one' is not a number"),
    (edited({10: "Foo bar baz"}), 10, "unexpected 'Foo bar baz' in the hierarchy"),
    (edited({10: AFTER_ROOT[2:]}), 10, f"unexpected {AFTER_ROOT[2:42]!r} in the hierarchy"),
    (edited({2: "}"}), 2, "unexpected '}' in the hierarchy"),
    (edited({6: "JOINT {"}), 6, "JOINT without a name"),
    (edited({6: "ROOT Knee"}), 6, "a ROOT cannot be inside a joint"),
    (edited({2: "JOINT Hips"}), 2, "a JOINT must be inside the ROOT"),
    (edited({6: "JOINT Hips"}), 6, "joint name 'Hips' is used twice"),
    (edited(insert={16: ["ROOT Other"]}), 16, "only one ROOT is supported"),
    (edited(insert={16: ["root other"]}), 16, "only one ROOT is supported"),
    (edited(insert={16: [AFTER_ROOT]}), 16,
     f"unexpected {AFTER_ROOT[:40]!r} after the ROOT's closing brace"),
    ("\n".join(GOOD[:3] + GOOD[15:]), 3, "the hierarchy ends before OFFSET (truncated file?)"),
    ("\n".join(GOOD[:9] + GOOD[15:]), 9, "the hierarchy ends before the end of the hierarchy (truncated file?)"),
    ("\n".join(GOOD[:15]) + "\n", 15, "no MOTION section after the hierarchy (truncated file?)"),
    (edited({1: NOT_BVH}), 1, f"not a BVH file: it must start with HIERARCHY, not {NOT_BVH[:40]!r}"),
    ("\n".join(GOOD[15:]) + "\n", 1, "not a BVH file: it must start with HIERARCHY, not ''"),
    ("\n\n" + "\n".join(GOOD[1:]) + "\n", 3, "not a BVH file: it must start with HIERARCHY, not 'ROOT Hips'"),
])
def test_a_bad_hierarchy_gives_its_error_and_line(tmp_path, text, line, reason):
    path = write(tmp_path, text)
    for read in (read_bvh, read_bvh_rig):
        error = failure(read, path)
        assert (error.path, error.line, error.frame, error.reason) == (str(path), line, None, reason)


TINY = "0." + "0" * 50 + "1"  # a frame time below 1e-5 s, quoted up to its 40th character


@pytest.mark.parametrize("replace, line, reason", [
    ({17: "Frames 1"}, 17, "expected Frames: N here, after MOTION"),
    ({18: "Frame Time 0.01"}, 18, "expected Frame Time: T here, after MOTION"),
    ({17: "Frames: x"}, 17, "bad frame count 'x': expected a whole number"),
    ({18: "Frame Time: fast"}, 18, "bad frame time 'fast': the frame time must be > 0"),
    ({18: "Frame Time: -0.01"}, 18, "bad frame time '-0.01': the frame time must be > 0"),
    ({18: "Frame Time: 0.0000099"}, 18, "bad frame time '0.0000099': the frame time must be from 1e-05 to 1000 s"),
    ({18: "Frame Time: 0.5e-6"}, 18, "bad frame time '0.5e-6': the frame time must be from 1e-05 to 1000 s"),
    ({18: "Frame Time: 1000.5"}, 18, "bad frame time '1000.5': the frame time must be from 1e-05 to 1000 s"),
    ({18: f"Frame Time: {TINY}"}, 18,
     f"bad frame time {TINY[:40]!r}: the frame time must be from 1e-05 to 1000 s"),
    ({5: "CHANNELS 0", 9: "CHANNELS 0"}, 16, "the hierarchy has no channels"),
])
def test_a_bad_motion_header_gives_its_error_and_line(tmp_path, replace, line, reason):
    path = write(tmp_path, edited(replace))
    for read in (read_bvh, read_bvh_rig):
        error = failure(read, path)
        assert (error.path, error.line, error.frame, error.reason) == (str(path), line, None, reason)


def test_lines_are_counted_from_the_first_line_even_when_it_is_blank(tmp_path):
    error = failure(read_bvh, write(tmp_path, "\n" + edited({17: "Frames: x"})))
    assert error.line == 18 and error.reason == "bad frame count 'x': expected a whole number"


@pytest.mark.parametrize("frame_time, fps", [("0.00001", 100000.0), ("1000", 0.001), ("1e3", 0.001)])
def test_the_frame_time_range_includes_its_ends(tmp_path, frame_time, fps):
    motion = read_bvh(write(tmp_path, edited({18: f"Frame Time: {frame_time}"})), units=1.0)
    assert motion.fps == fps and motion.n_frames == 1


def test_a_take_too_big_for_the_reader_is_refused_at_its_frame_count(tmp_path, monkeypatch):
    monkeypatch.setattr(core.io.text, "MAX_JOINT_FRAMES", 5)  # 3 frames of 2 joints are 6
    path = write(tmp_path, edited({17: "Frames: 3"}, insert={19: ["0 0 0 0", "0 0 0 0"]}))
    error = failure(read_bvh, path)
    assert (error.path, error.line) == (str(path), 17)
    assert error.reason == ("3 frames of 2 joints are more than this reader takes (5 joint-frames): "
                            "cut the take into parts")


def test_braces_on_the_keyword_line_read_as_on_their_own(tmp_path):
    apart = read_bvh_rig(write(tmp_path, edited({6: "JOINT Left Knee"}), "apart.bvh"), units=1.0)
    joined = "\n".join(GOOD[:2]) + " {\n" + "\n".join(GOOD[3:5]) + "\nJOINT Left Knee {\n" + "\n".join(GOOD[7:9])
    joined += "\nEnd Site {\n" + "\n".join(GOOD[11:]) + "\n"
    together = read_bvh_rig(write(tmp_path, joined, "together.bvh"), units=1.0)
    assert together.names == apart.names == ["Hips", "Left_Knee"]
    np.testing.assert_array_equal(together.rest_tails, apart.rest_tails)
    np.testing.assert_array_equal(together.local_rotations, apart.local_rotations)
    # the knee turned 90 degrees about X: its End Site (0, -1, 0) points along -Z (file), +Y in Blender
    np.testing.assert_allclose(together.motion().positions[0, 1], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(together.world_rotations()[0, 1] @ [0, 0, -1], [0, 1, 0], atol=1e-6)


@pytest.mark.parametrize("ending", ["", "\n", "\n\n  \n"])
def test_an_empty_take_reads_as_no_frames(tmp_path, ending):
    text = edited({17: "Frames: 0", 9: "CHANNELS 3 Xposition Yposition Zposition"})
    path = write(tmp_path, "\n".join(text.split("\n")[:18]) + ending)
    rig = read_bvh_rig(path, units=1.0)
    assert rig.n_frames == 0 and rig.warnings == [] and read_bvh(path, units=1.0).n_frames == 0


def test_one_channel_is_enough(tmp_path):
    path = write(tmp_path, edited({5: "CHANNELS 0", 19: "90"}))
    p = read_bvh(path, units=1.0).positions[0]
    np.testing.assert_allclose(p, [[0, 0, 0], [0, 0, -1]], atol=1e-12)  # the knee hangs at rest
    np.testing.assert_allclose(read_bvh_rig(path, units=1.0).local_rotations[0, 1],
                               [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-6)  # Rx(90), Z up
