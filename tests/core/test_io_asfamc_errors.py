"""The AMC reader's errors, word for word with the file, line and frame they name (in the first
frame, which decides the bulk layout, as in later ones), its header (angle unit, size limit) and
what both readers pass on: units given by hand, their notes, their source."""

import math
import re

import numpy as np
import pytest

import core.io.text
from core.errors import MotionFileError
from core.io.asfamc import read_amc_rig, read_asf_amc
from tests.core.test_io_asfamc import ASF, ROOT_ORDER, amc, frame, z_up

# amc(THREE): line 1 '#!OML...', 2 ':FULLY-SPECIFIED', 3 ':DEGREES', then frame k's number on line
# 4k, its root, up and arm on the three lines after it
THREE = [frame(), frame(arm=(10,)), frame(arm=(20,))]
ALIEN = "left_upper_arm_segment_from_another_skeleton"  # 44 characters, quoted up to the 40th


def write(tmp_path, text, asf_text=None):
    asf = tmp_path / "skeleton.asf"
    asf.write_text(asf_text or ASF.format(length=1, angle="deg", root_order=ROOT_ORDER), encoding="latin-1")
    path = tmp_path / "bad.amc"
    path.write_bytes(text.encode("latin-1"))
    return asf, path


def with_frame(k, bones):
    frames = list(THREE)
    frames[k - 1] = bones
    return amc(frames)


def failure(asf, path):
    with pytest.raises(MotionFileError) as caught:
        read_asf_amc(asf, path)
    return caught.value


@pytest.mark.parametrize("text, line, frame_number, reason", [
    # the first frame, alone or with every frame laid out as it (the bulk layout: it must refuse it)
    (with_frame(1, {"root": (0,) * 6, "up": (0, 0, 0)}), 4, 1, "bone 'arm' is missing from this frame"),
    (amc([{"root": (0,) * 6, "up": (0, 0, 0)}] * 3), 4, 1, "bone 'arm' is missing from this frame"),
    (with_frame(1, {**frame(), "arm": (1, 2)}), 7, 1, "bone 'arm' has 2 values, its dofs (rx) need 1"),
    (amc([{**frame(), "arm": (1, 2)}] * 3), 7, 1, "bone 'arm' has 2 values, its dofs (rx) need 1"),
    (amc(THREE).replace("arm 0\r\n2", "arm 0\r\nup 1 2 3\r\n2"), 8, 1, "bone 'up' appears twice in this frame"),
    (re.sub(r"(arm \d+)", r"\1\r\nup 1 2 3", amc(THREE)), 8, 1, "bone 'up' appears twice in this frame"),
    # a later frame
    (amc(THREE).replace("arm 10\r\n", "arm 10\r\nup 1 2 3\r\n"), 12, 2, "bone 'up' appears twice in this frame"),
    (with_frame(2, {**frame(), "hand": (1,)}), 12, 2, "bone 'hand' has 1 values, its dofs (none) need 0"),
    (with_frame(2, {**frame(), "up": (1, 2)}), 10, 2, "bone 'up' has 2 values, its dofs (rx ry rz) need 3"),
    (with_frame(2, {**frame(), "arm": (10, "#note")}), 11, 2, "bone 'arm' has 2 values, its dofs (rx) need 1"),
    (with_frame(2, {**frame(), ALIEN: (1,)}), 12, 2, f"bone {ALIEN[:40]!r} is not in skeleton.asf"),
    (with_frame(2, {**frame(), "root": ("1e999", 0, 0, 0, 0, 0)}), 9, 2, "'1e999' is not finite"),
    (with_frame(2, {**frame(), "root": ("nan", 0, 0, 0, 0, 0)}), 9, 2, "'nan' is not finite"),
    (amc(THREE).replace("\r\n2\r\n", "\r\n2 x\r\n"), 8, 2, "a frame number line holds more than the number"),
    (amc(THREE).replace("\r\n3\r\n", "\r\n1234567890123\r\n"), 12, None,
     "bad frame number '1234567890123': expected a whole number"),
    (amc(THREE).replace("\r\n3\r\n", "\r\n5\r\n"), 12, 5, "frames 3-4 missing: frame 2 is followed by frame 5"),
    (amc(THREE).replace("\r\n3\r\n", "\r\n2\r\n"), 12, 2, "frame 2 appears twice"),
    # the last frame, checked after the loop over lines; a file cut short in its last line
    (amc(THREE).replace("arm 20\n", "a\n"), 15, 3, "bone 'a' is not in skeleton.asf"),
    (with_frame(3, {"root": (0,) * 6, "up": (0, 0, 0)}), 12, 3, "bone 'arm' is missing from this frame"),
])
def test_a_bad_frame_gives_its_error_file_line_and_frame(tmp_path, text, line, frame_number, reason):
    asf, path = write(tmp_path, text)
    error = failure(asf, path)
    assert (error.path, error.line, error.frame, error.reason) == (str(path), line, frame_number, reason)
    with pytest.raises(MotionFileError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        read_amc_rig(asf, path)


def test_lines_are_counted_from_a_blank_first_line(tmp_path):
    asf, path = write(tmp_path, "\n" + with_frame(2, {**frame(), "up": (1, 2)}))
    assert failure(asf, path).line == 11


NOT_A_KEYWORD = "this line is neither a keyword nor a comment"  # 44 characters


@pytest.mark.parametrize("text, line, reason", [
    (amc(THREE, header=f":DEGREES\n{NOT_A_KEYWORD}\n"), 3, f"{NOT_A_KEYWORD[:40]!r} before the first frame number"),
    (":FULLY-SPECIFIED\n:DEGREES\n\n", 2, "no frames: no line holds just a frame number"),
])
def test_a_bad_header_gives_its_error_and_line(tmp_path, text, line, reason):
    asf, path = write(tmp_path, text)
    error = failure(asf, path)
    assert (error.path, error.line, error.frame, error.reason) == (str(path), line, None, reason)


QUARTER = math.pi / 2


@pytest.mark.parametrize("asf_angle, header, arm", [
    ("deg", "", 90), ("rad", "", QUARTER),  # no header: the ASF's unit
    ("rad", ":DEGREES", 90), ("deg", ":RADIANS", QUARTER), ("rad", ":degrees", 90),  # the AMC's header wins
])
def test_angles_are_in_the_amc_headers_unit_else_the_asfs(tmp_path, asf_angle, header, arm):
    # arm's axis is Rz(90): its rx of a quarter turn swings the hand from (1, 2, 0) to (0, 2, -1) from it
    text = amc([frame(root=(1, 2, 3, 0, 0, 0), arm=(arm,))], header=f":FULLY-SPECIFIED\n{header}\n")
    skeleton = ASF.format(length=1, angle=asf_angle, root_order=ROOT_ORDER)
    if asf_angle == "rad":  # the ASF's own angles (the arm's axis) are in its unit
        skeleton = skeleton.replace("axis 0 0 90   XYZ", f"axis 0 0 {QUARTER!r} XYZ")
    asf, path = write(tmp_path, text, skeleton)
    np.testing.assert_allclose(read_asf_amc(asf, path, units=1.0).positions[0],
                               z_up([[1, 2, 3], [1, 2, 3], [1, 4, 3], [1, 4, 2]]), atol=1e-6)


@pytest.mark.parametrize("limit, refused", [(19, True), (20, False)])
def test_a_take_over_the_size_limit_is_refused_at_its_first_frame(tmp_path, monkeypatch, limit, refused):
    monkeypatch.setattr(core.io.text, "MAX_JOINT_FRAMES", limit)  # 5 frames of 4 joints are 20
    text = amc([frame()] * 5)
    asf, path = write(tmp_path, text)
    if not refused:
        assert read_asf_amc(asf, path).n_frames == 5
        return
    error = failure(asf, path)
    assert (error.path, error.line) == (str(path), 4)
    assert error.reason == (f"5 frames of 4 joints are more than this reader takes ({limit} joint-frames): "
                            "cut the take into parts")


def test_units_given_by_hand_scale_the_rig(tmp_path):
    asf, path = write(tmp_path, amc([frame(root=(1, 2, 3, 0, 0, 0))]))
    rig = read_amc_rig(asf, path, units=0.5)
    assert rig.units == 0.5 and rig.warnings == []
    np.testing.assert_allclose(rig.rest_heads, z_up([[0, 0, 0], [0, 0, 0], [0, 2, 0], [1, 2, 0]]) * 0.5)
    np.testing.assert_allclose(rig.root_positions, z_up([[1, 2, 3]]) * 0.5)


def test_both_readers_pass_on_their_notes_and_name_their_source(tmp_path):
    asf, path = write(tmp_path, amc(THREE))
    motion_notes, rig_notes = [], ["earlier note"]
    motion = read_asf_amc(asf, path, warnings=motion_notes)
    rig = read_amc_rig(asf, path, warnings=rig_notes)
    assert len(motion_notes) == 1 and motion_notes[0].startswith("length unit: m (1 m per file unit)")
    assert rig.warnings == motion_notes and rig_notes == ["earlier note"] + motion_notes
    assert motion.source == rig.source == str(path)
