"""The BVH Rig and what both readers promise around the numbers: units given by hand, the notes,
the warning about joints moved off their OFFSET, the source, and an impossible frame count that
fails before the reader allocates for it."""

import tracemalloc

import numpy as np
import pytest

from core.errors import MotionFileError
from core.io.bvh import read_bvh, read_bvh_rig


def z_up(p):
    """Y up (file) to Blender's Z up: (x, y, z) -> (x, -z, y)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def leg(knee_offset="0 -80 0", foot_offset="0 -85 0", knee="CHANNELS 3 Zrotation Xrotation Yrotation",
        foot="CHANNELS 1 Xrotation", rows=("0 90 0 0 0 0 0 0 0 0",), frames=None):
    """Hips (six channels) -> Knee -> Foot -> End Site 5 units below: a 170-unit leg (cm-like)."""
    text = f"""HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Knee
  {{
    OFFSET {knee_offset}
    {knee}
    JOINT Foot
    {{
      OFFSET {foot_offset}
      {foot}
      End Site
      {{
        OFFSET 0 -5 0
      }}
    }}
  }}
}}
MOTION
Frames: {len(rows) if frames is None else frames}
Frame Time: 0.01
"""
    return text + "".join(row + "\n" for row in rows)


def write(tmp_path, text, name="take.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_units_given_by_hand_scale_the_rig_not_the_guess(tmp_path):
    path = write(tmp_path, leg())
    guessed = read_bvh_rig(path)
    assert guessed.units == 0.01  # a 170-unit leg is a person in centimetres
    rig = read_bvh_rig(path, units=0.5)
    assert rig.units == 0.5 and rig.warnings == []
    np.testing.assert_allclose(rig.rest_heads, z_up([[0, 0, 0], [0, -80, 0], [0, -165, 0]]) * 0.5)
    np.testing.assert_allclose(rig.root_positions, z_up([[0, 90, 0]]) * 0.5)
    np.testing.assert_allclose(rig.motion().positions, read_bvh(path, units=0.5).positions, atol=1e-12)


def test_the_rigs_notes_go_to_the_callers_list_too(tmp_path):
    notes = ["earlier note"]
    rig = read_bvh_rig(write(tmp_path, leg()), warnings=notes)
    assert rig.warnings and notes == ["earlier note"] + rig.warnings
    assert rig.warnings[0].startswith("length unit: cm (0.01 m per file unit)")


def test_both_readers_name_their_source(tmp_path):
    path = write(tmp_path, leg())
    assert read_bvh(path).source == read_bvh_rig(path).source == str(path)


def test_the_rig_names_the_file_line_and_frame_of_a_bad_row(tmp_path):
    path = write(tmp_path, leg(rows=("0 90 0 0 0 0 0 0 0 0", "0 90 0 0 0 0 zero 0 0 0")), "bad.bvh")
    with pytest.raises(MotionFileError) as caught:
        read_bvh_rig(path)
    error = caught.value
    assert (error.path, error.line, error.frame, error.reason) == (str(path), 25, 2, "'zero' is not a number")


def test_a_bad_row_is_named_even_under_an_impossible_frame_count(tmp_path):
    path = write(tmp_path, leg(rows=("0 90 0 0 0 0 0 0 0 0", "0 90 0 0 0 0 zero 0 0 0"), frames=10**9), "bad.bvh")
    for read in (read_bvh, read_bvh_rig):
        with pytest.raises(MotionFileError) as caught:
            read(path)
        assert (caught.value.path, caught.value.line, caught.value.frame) == (str(path), 25, 2)


SIX = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"


def test_the_rig_warns_of_every_joint_its_position_channels_move(tmp_path):
    # the Knee's channels put it 81 units down instead of 80, the Foot's 86 instead of 85
    rows = ("0 90 0 0 0 0 " + "0 -81 0 0 0 0 " + "0 -86 0 0 0 0",)
    rig = read_bvh_rig(write(tmp_path, leg(knee=SIX, foot=SIX, rows=rows)), units=0.01)
    assert rig.warnings == ["position channels move joints Foot, Knee away from their OFFSET; the Rig keeps "
                            "the OFFSET (read_bvh gives the exact positions)"]


@pytest.mark.parametrize("knee_offset, knee_channels, moved", [
    ("0 0 0", "0.000001 0 0", False),  # within a millionth of (1 + the OFFSET's size): at the OFFSET
    ("0 0 0", "0.0000015 0 0", True),
    ("0 -45.1234567 0", "0 -45.123457 0", False),  # the OFFSET rounded to six decimals
    ("0 -45.1234567 0", "0 -45.12355 0", True),  # a micrometre off, if the file is in metres
])
def test_position_channels_at_the_offset_within_a_millionth_are_no_move(tmp_path, knee_offset, knee_channels,
                                                                         moved):
    rows = (f"0 90 0 0 0 0 {knee_channels} 0 0 0 0",)
    rig = read_bvh_rig(write(tmp_path, leg(knee_offset=knee_offset, knee=SIX, rows=rows)), units=0.01)
    assert any("Knee" in note for note in rig.warnings) == moved


def flat(n_joints, channels):
    """A ROOT with one rotation channel and n_joints - 1 children of `channels` rotation channels each."""
    names = " ".join(f"{axis}rotation" for axis in "ZXY"[:channels])
    children = "".join(f"JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS {channels} {names}\n}}\n" for k in range(1, n_joints))
    return f"HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n{children}}}\n"


@pytest.mark.parametrize("n_joints, channels", [(400, 0), (50, 3)])
def test_a_frame_count_the_file_cannot_hold_fails_before_allocating(tmp_path, n_joints, channels):
    # 3 rows claimed to be 3000 (400 joints: 29 MB of positions) or 20000 (50 joints: 24 MB)
    n_columns, claimed = 1 + channels * (n_joints - 1), {0: 3000, 3: 20000}[channels]
    header = flat(n_joints, channels) + f"MOTION\nFrames: {claimed}\nFrame Time: 0.01\n"
    path = write(tmp_path, header + ("0 " * n_columns + "\n") * 3)
    for read in (read_bvh, read_bvh_rig):
        tracemalloc.start()
        with pytest.raises(MotionFileError) as caught:
            read(path, units=1.0)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert caught.value.reason == f"the header says Frames: {claimed} but the file holds 3 rows of numbers"
        assert caught.value.line == header.count("\n") - 1
        assert peak < 10e6
