"""The BVH reader: geometry checked by hand, every rotation order, units, real files, bad input."""

import itertools
import tracemalloc

import numpy as np
import pytest

import core.io.text
from core.errors import MotionFileError, ParameterError
from core.io import read_motion, read_rig
from core.io.bvh import read_bvh, read_bvh_rig
from core.io.text import frame_rate
from core.skeleton import body_size, map_body_points


def rot(axis, degrees):
    """A rotation matrix written out here, independent of core.rotations."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def z_up(p):
    """Y up (file) to Blender's Z up: (x, y, z) -> (x, -z, y)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def chain_bvh(rows, root_channels="Xposition Yposition Zposition Zrotation Yrotation Xrotation",
              knee_channels="Zrotation Xrotation Yrotation", frame_time="0.0083333", frames=None,
              newline="\n", knee_name="Knee", scale=1.0):
    """Hips -> Knee -> Foot (End Site), offsets 1 and 0.5 units straight down, times `scale`."""
    n_root, n_knee = len(root_channels.split()), len(knee_channels.split())
    text = f"""HIERARCHY
ROOT Hips
{{
\tOFFSET 0 0 0
\tCHANNELS {n_root} {root_channels}
\tJOINT {knee_name}
\t{{
\t\tOFFSET 0 {-1.0 * scale} 0
\t\tCHANNELS {n_knee} {knee_channels}
\t\tJOINT Foot
\t\t{{
\t\t\tOFFSET 0 {-1.0 * scale} 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{{
\t\t\t\tOFFSET 0 {-0.5 * scale} 0
\t\t\t}}
\t\t}}
\t}}
}}
MOTION
Frames: {len(rows) if frames is None else frames}
Frame Time: {frame_time}
"""
    text += "".join(" ".join(str(v) for v in row) + "\n" for row in rows)
    return text.replace("\n", newline)


def bone_lengths(motion):
    """(frames, joints - 1) distances from each non-root joint to its parent."""
    p = motion.positions
    return np.linalg.norm(p[:, 1:] - p[:, list(motion.parents[1:])], axis=2)


def write(tmp_path, text, name="take.bvh", encoding="latin-1"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return path


def test_two_joint_chain_rotated_90_degrees(tmp_path):
    # root at (1, 2, 3) turned 90 deg about Z: the leg that hung along -Y now points along +X
    path = write(tmp_path, chain_bvh([[1, 2, 3, 90, 0, 0, 0, 0, 0, 0, 0, 0]]))
    motion = read_bvh(path, units=1.0)
    assert motion.names == ("Hips", "Knee", "Foot")
    assert motion.parents == (-1, 0, 1)
    expected = z_up([[1, 2, 3], [2, 2, 3], [3, 2, 3]])
    np.testing.assert_allclose(motion.positions[0], expected, atol=1e-6)


def test_knee_bend_moves_only_the_foot(tmp_path):
    path = write(tmp_path, chain_bvh([[0, 0, 0, 0, 0, 0, 0, 90, 0, 0, 0, 0]]))
    p = read_bvh(path, units=1.0).positions[0]
    np.testing.assert_allclose(p[1], z_up([0, -1, 0]), atol=1e-6)
    np.testing.assert_allclose(p[2], z_up([0, -1, -1]), atol=1e-6)  # Rx(90) @ (0, -1, 0)


@pytest.mark.parametrize("order", ["".join(o) for o in itertools.permutations("XYZ")])
def test_every_rotation_order_is_first_channel_outermost(tmp_path, order):
    angles = (30.0, -50.0, 70.0)
    channels = " ".join(f"{axis}rotation" for axis in order)
    row = [0, 0, 0, 0, 0, 0, *angles, 0, 0, 0]
    motion = read_bvh(write(tmp_path, chain_bvh([row], knee_channels=channels)), units=1.0)
    knee_rotation = rot(order[0], angles[0]) @ rot(order[1], angles[1]) @ rot(order[2], angles[2])
    foot = np.array([0, -1, 0]) + knee_rotation @ [0, -1, 0]
    np.testing.assert_allclose(motion.positions[0, 2], z_up(foot), atol=1e-6)


def test_matches_a_frame_by_frame_reference(tmp_path):
    rng = np.random.default_rng(1)
    rows = np.column_stack([rng.normal(0, 5, (40, 3)), rng.uniform(-400, 400, (40, 9))])
    motion = read_bvh(write(tmp_path, chain_bvh(rows.round(4))), units=0.01)
    offsets = np.array([[0, -1, 0], [0, -1, 0]])
    for t, row in enumerate(rows.round(4)):
        root = rot("Z", row[3]) @ rot("Y", row[4]) @ rot("X", row[5])
        knee = root @ rot("Z", row[6]) @ rot("X", row[7]) @ rot("Y", row[8])
        heads = [row[:3], row[:3] + root @ offsets[0]]
        heads.append(heads[1] + knee @ offsets[1])
        np.testing.assert_allclose(motion.positions[t], z_up(np.array(heads) * 0.01), atol=1e-8)


def test_position_channels_on_a_joint_replace_its_offset(tmp_path):
    # Blender's importer: a joint with position channels sits at parent_world @ (channels)
    knee = "Xposition Yposition Zposition Zrotation Xrotation Yrotation"
    as_offset = read_bvh(write(tmp_path, chain_bvh([[0] * 3 + [90, 0, 0] + [0, -1, 0] + [0] * 6],
                                                   knee_channels=knee)), units=1.0)
    plain = read_bvh(write(tmp_path, chain_bvh([[0] * 3 + [90, 0, 0] + [0] * 6]), "plain.bvh"), units=1.0)
    np.testing.assert_allclose(as_offset.positions, plain.positions, atol=1e-6)
    moved = read_bvh(write(tmp_path, chain_bvh([[0] * 3 + [90, 0, 0] + [0, -2, 0.5] + [0] * 6],
                                               knee_channels=knee), "moved.bvh"), units=1.0)
    np.testing.assert_allclose(moved.positions[0, 1], z_up(rot("Z", 90) @ [0, -2, 0.5]), atol=1e-6)


def test_six_channels_everywhere_and_the_rig_warns_about_moved_joints(tmp_path):
    six = "Xposition Yposition Zposition Zrotation Yrotation Xrotation"
    text = chain_bvh([[0, 1, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0]], knee_channels=six)
    text = text.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 6 " + six)
    rig = read_bvh_rig(write(tmp_path, text), units=1.0)
    np.testing.assert_allclose(rig.motion().positions, read_bvh(write(tmp_path, text), units=1.0).positions,
                               atol=1e-9)
    assert not any("OFFSET" in w for w in rig.warnings)
    moved = text.replace("0 -1 0 0 0 0 0 -1 0 0 0 0\n", "0 -3 0 0 0 0 0 -1 0 0 0 0\n")
    assert any("Knee" in w for w in read_bvh_rig(write(tmp_path, moved), units=1.0).warnings)


def test_units_are_guessed_and_metres_agree(tmp_path):
    rows = [[10, 95, 3, 20, 10, 5, 30, 40, 10, 5, 5, 5]]
    metres = read_rig(write(tmp_path, chain_bvh([[v / 100 if k < 3 else v for k, v in enumerate(rows[0])]],
                                                 scale=0.85), "m.bvh"))
    centimetres = read_rig(write(tmp_path, chain_bvh(rows, scale=85.0), "cm.bvh"))
    assert metres.units == 1.0 and centimetres.units == 0.01
    assert "cm" in centimetres.warnings[0]
    np.testing.assert_allclose(metres.motion().positions, centimetres.motion().positions, atol=1e-9)
    np.testing.assert_allclose(read_bvh(tmp_path / "cm.bvh", units=0.01).positions,
                               read_bvh(tmp_path / "m.bvh").positions, atol=1e-9)
    notes = []
    read_motion(tmp_path / "cm.bvh", warnings=notes)
    assert notes and "0.01" in notes[0]


def test_crlf_tabs_latin1_name_and_frame_time(tmp_path):
    rows = [[0] * 12, [0, 0, 0, 0, 0, 0, 0, 45, 0, 0, 0, 0]]
    lf = read_bvh(write(tmp_path, chain_bvh(rows, knee_name="Kn\xe9e"), "lf.bvh"), units=1.0)
    crlf = read_bvh(write(tmp_path, chain_bvh(rows, knee_name="Kn\xe9e", newline="\r\n"), "crlf.bvh"),
                    units=1.0)
    assert crlf.names[1] == "Kn\xe9e"
    np.testing.assert_array_equal(lf.positions, crlf.positions)
    assert crlf.fps == 120.0 and lf.n_frames == 2


@pytest.mark.parametrize("frame_time, fps", [(".0083333", 120.0), ("0.033333", 30.0), ("0.0416667", 24.0),
                                             ("0.01", 100.0), ("0.0123", 81.301)])
def test_frame_rate_is_rounded_sensibly(frame_time, fps):
    assert frame_rate(float(frame_time)) == fps


def test_spaces_in_names_become_underscores_and_tails_follow_blender(tmp_path):
    text = chain_bvh([[0] * 12]).replace("JOINT Foot", "JOINT Left Foot")
    rig = read_bvh_rig(write(tmp_path, text), units=1.0)
    assert rig.names[2] == "Left_Foot"
    np.testing.assert_allclose(rig.rest_tails[0], rig.rest_heads[1])  # the only child's head
    np.testing.assert_allclose(rig.rest_tails[2], rig.rest_heads[2] + z_up([0, -0.5, 0]))  # End Site


def test_cmu_bvh_files_read_plausibly(mocap):
    for name, frames in (("cgspeed_max_131_01.bvh", 994), ("cgspeed_max_131_03.bvh", 1102)):
        path = mocap / "cmu_bvh" / name
        notes = []
        motion = read_bvh(path, warnings=notes)
        assert motion.n_frames == frames and motion.fps == 120.0 and len(motion.names) == 31
        assert "1/0.45 inch" in notes[0]
        z = {name: motion.joint(name)[:, 2] for name in ("Head", "Hips", "LeftToe", "RightToe")}
        assert np.median(z["Head"]) > np.median(z["Hips"]) > np.median(z["LeftToe"])
        feet = np.minimum(z["LeftToe"], z["RightToe"])
        assert -0.05 < np.percentile(feet, 5) < 0.1
        rig = read_bvh_rig(path)
        stature = np.ptp(np.concatenate([rig.rest_heads, rig.rest_tails])[:, 2])
        assert 1.3 < stature < 1.9  # subject 131 stands about 1.4 m tall
        assert 1.0 < body_size(motion, map_body_points(motion.names, motion.parents)) < stature
        assert np.ptp(bone_lengths(motion), axis=0).max() < 1e-6
        assert np.abs(rig.motion().positions - motion.positions).max() < 1e-9


@pytest.mark.parametrize("text, line, words", [
    ("", 1, "empty"),
    ("ROOT Hips\n{\n", 1, "HIERARCHY"),
    ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xrotation\n}\n", 5, "lists 1"),
    ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 1 Wrotation\n}\n", 5, "unknown channel"),
    ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0\n", 4, "3 numbers"),
    ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 1 Xrotation\n\tJOINT Hips\n", 6, "twice"),
    ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 1 Xrotation\n\tJOINT Leg\n", 6, "truncated"),
    ("HIERARCHY\nJOINT Leg\n{\n", 2, "inside the ROOT"),
])
def test_bad_hierarchies_name_file_and_line(tmp_path, text, line, words):
    path = write(tmp_path, text, "bad.bvh")
    with pytest.raises(MotionFileError, match=words) as caught:
        read_bvh(path)
    assert "bad.bvh" in str(caught.value) and caught.value.line == line


ZEROS = [0] * 12


@pytest.mark.parametrize("rows, line, frame, words", [
    ([ZEROS, ZEROS[:11], ZEROS], 25, 2, "11 numbers"),
    ([ZEROS, ZEROS, ZEROS + [7]], 26, 3, "13 numbers"),
    ([ZEROS, ZEROS, ZEROS[:11] + ["x"]], 26, 3, "'x' is not a number"),
    ([ZEROS, ["nan"] + ZEROS[1:], ZEROS], 25, 2, "not finite"),
    ([ZEROS, ZEROS, ZEROS[:5] + ["-inf"] + ZEROS[6:]], 26, 3, "not finite"),
])
def test_bad_rows_name_line_and_frame(tmp_path, rows, line, frame, words):
    with pytest.raises(MotionFileError, match=words) as caught:
        read_bvh(write(tmp_path, chain_bvh(rows), "bad.bvh"))
    assert "bad.bvh" in str(caught.value) and f":{line} (frame {frame})" in str(caught.value)
    assert (caught.value.line, caught.value.frame) == (line, frame)


@pytest.mark.parametrize("change, line, words", [
    (lambda t: t.replace("Frames: 3", "Frames: 1000000000"), 22, "holds 3 rows"),
    (lambda t: t.replace("Frames: 3", "Frames: 5"), 22, "holds 3 rows"),
    (lambda t: t.replace("Frames: 3", "Frames: 2"), 22, "holds 3 rows"),
    (lambda t: t.replace("Frame Time: 0.0083333\n", ""), 23, "Frame Time"),
    (lambda t: t.replace("Frame Time: 0.0083333", "Frame Time: 0"), 23, "frame time must be > 0"),
    (lambda t: t.replace("Frames: 3", "Frames: many"), 22, "frame count"),
    (lambda t: t.replace("MOTION", "MOTIONS"), 21, "unexpected 'MOTIONS'"),
    (lambda t: t[:t.index("MOTION")], 20, "no MOTION"),
])
def test_bad_motion_headers_fail_without_allocating(tmp_path, change, line, words):
    path = write(tmp_path, change(chain_bvh([ZEROS] * 3)), "bad.bvh")
    tracemalloc.start()
    with pytest.raises(MotionFileError, match=words) as caught:
        read_bvh(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6
    assert "bad.bvh" in str(caught.value) and caught.value.line == line


def test_missing_binary_and_foreign_files(tmp_path):
    with pytest.raises(MotionFileError, match="no such file"):
        read_motion(tmp_path / "nothing.bvh")
    with pytest.raises(MotionFileError, match="not a text file"):
        read_bvh(write(tmp_path, b"HIERARCHY\n\x00\x01\x02", "binary.bvh"))
    with pytest.raises(MotionFileError, match="unknown motion file type"):
        read_motion(write(tmp_path, "x", "take.fbx"))
    with pytest.raises(MotionFileError, match="is a folder"):
        read_bvh(tmp_path)


def test_units_and_fps_given_by_hand(tmp_path):
    path = write(tmp_path, chain_bvh([[0] * 12] * 2))
    with pytest.raises(ParameterError, match="units"):
        read_bvh(path, units=-1)
    motion = read_motion(path, units=0.5, fps=30)
    assert motion.fps == 30.0
    np.testing.assert_allclose(motion.positions[0, 2], z_up([0, -1, 0]))
    assert read_rig(path, units=0.5, fps=30).fps == 30.0


def test_small_chunks_give_the_same_rows_and_lines(tmp_path, monkeypatch):
    rng = np.random.default_rng(2)
    rows = rng.uniform(-90, 90, (300, 12)).round(3)
    path = write(tmp_path, chain_bvh(rows))
    whole = read_bvh(path, units=1.0).positions
    monkeypatch.setattr(core.io.text, "CHUNK_BYTES", 500)
    np.testing.assert_array_equal(read_bvh(path, units=1.0).positions, whole)
    bad = [list(r) for r in rows]
    bad[250][4] = "oops"
    with pytest.raises(MotionFileError, match="'oops'") as caught:
        read_bvh(write(tmp_path, chain_bvh(bad), "bad.bvh"))
    assert (caught.value.line, caught.value.frame) == (23 + 251, 251)
