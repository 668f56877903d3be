"""The ASF/AMC reader: hand-checked geometry, a frame-by-frame reference, real files, bad input."""


import numpy as np
import pytest

from core.errors import MotionFileError
from core.io import asfamc, find_asf, read_motion, read_rig
from core.io.asfamc import read_amc_rig, read_asf, read_asf_amc

ASF = """# AST/ASF file generated using VICON BodyLanguage\r
:version 1.10
:name VICON
:units
  mass 1.0
  length {length}
  angle {angle}
:documentation
   Bodybuilder m\xe9lange
:root
   order {root_order}
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name up
     direction 0 1 0
     length 2
     axis 0 0 0  XYZ
    dof rx ry rz
    limits (-160.0 20.0)\r
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name arm
     direction 1 0 0
     length 1
     axis 0 0 90   XYZ
    dof rx
    limits (-10.0 170.0)
  end
  begin
     id 3
     name hand
     direction 1 0 0
     length 0.5
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root up
    up arm
    arm hand
  end
"""


ROOT_ORDER = "TX TY TZ RX RY RZ"


def rot(axis, degrees):
    """A rotation matrix written out here, independent of core.rotations."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis.lower()]


def z_up(p):
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def bone_lengths(motion):
    p = motion.positions
    return np.linalg.norm(p[:, 1:] - p[:, list(motion.parents[1:])], axis=2)


def amc(frames, header=":FULLY-SPECIFIED\n:DEGREES\n", start=1):
    """AMC text; `frames` is a list of {bone: values} (dict order is line order)."""
    lines = ["#!OML:ASF F:\\f\xfcr\\x.ASF", header.rstrip("\n")]
    for number, frame in enumerate(frames, start):
        lines.append(str(number))
        lines += [" ".join([bone, *map(str, values)]) for bone, values in frame.items()]
    return "\r\n".join(lines) + "\n"


def frame(root=(0, 0, 0, 0, 0, 0), up=(0, 0, 0), arm=(0,)):
    return {"root": root, "up": up, "arm": arm}


@pytest.fixture
def files(tmp_path):
    """write(asf_text=None, amc_text) -> (asf path, amc path)"""
    def write(amc_text, asf_text=None, name="take"):
        asf = tmp_path / "skeleton.asf"
        asf.write_bytes((asf_text or ASF.format(length=1, angle="deg", root_order=ROOT_ORDER))
                        .encode("latin-1"))
        path = tmp_path / f"{name}.amc"
        path.write_bytes(amc_text.encode("latin-1"))
        return asf, path
    return write


def test_skeleton_joints_and_rest_pose(files):
    asf, path = files(amc([frame()]))
    skeleton = read_asf(asf)
    assert skeleton.names == ("root", "up", "arm", "hand") and skeleton.parents == (-1, 0, 1, 2)
    rig = read_amc_rig(asf, path, units=1.0)
    np.testing.assert_allclose(rig.rest_heads, z_up([[0, 0, 0], [0, 0, 0], [0, 2, 0], [1, 2, 0]]))
    np.testing.assert_allclose(rig.rest_tails[1:], z_up([[0, 2, 0], [1, 2, 0], [1.5, 2, 0]]))
    np.testing.assert_allclose(rig.motion().positions[0], rig.rest_heads, atol=1e-12)


def test_dofs_turn_about_the_bone_axis(files):
    # arm's axis is Rz(90): its rx turns about the global y axis, swinging (1, 0, 0) to (0, 0, -1)
    asf, path = files(amc([frame(root=(1, 2, 3, 0, 0, 0), arm=(90,)), frame(up=(0, 0, 90))]))
    p = read_asf_amc(asf, path, units=1.0).positions
    np.testing.assert_allclose(p[0], z_up([[1, 2, 3], [1, 2, 3], [1, 4, 3], [1, 4, 2]]), atol=1e-6)
    # up's rz turns the whole arm: up now points along -x
    np.testing.assert_allclose(p[1], z_up([[0, 0, 0], [0, 0, 0], [-2, 0, 0], [-2, 1, 0]]), atol=1e-6)


def reference_positions(skeleton_spec, rows):
    """Acclaim FK frame by frame: world = parent @ C @ M @ C^-1, M from the dofs in order.

    `skeleton_spec`: (name, None or (parent, parent's direction, parent's length), axis, order, dofs).
    """
    out = []
    for row in rows:
        worlds, heads, at = {}, {}, 0
        for name, parent, axis, order, dofs in skeleton_spec:
            values = row[at:at + len(dofs)]
            at += len(dofs)
            c = np.eye(3)
            for angle, letter in zip(axis, order, strict=True):
                c = rot(letter, angle) @ c
            m = np.eye(3)
            for value, dof in zip(values, dofs, strict=True):
                if dof[0] == "r":
                    m = rot(dof[1], value) @ m
            if parent is None:
                shift = np.zeros(3)
                for value, dof in zip(values, dofs, strict=True):
                    if dof[0] == "t":
                        shift["xyz".index(dof[1])] = value
                heads[name], worlds[name] = shift, c @ m @ c.T
            else:
                p_name, p_dir, p_len = parent
                heads[name] = heads[p_name] + worlds[p_name] @ (np.array(p_dir) * p_len)
                worlds[name] = worlds[p_name] @ c @ m @ c.T
        out.append([heads[s[0]] for s in skeleton_spec])
    return z_up(np.array(out))


def test_matches_a_frame_by_frame_reference_with_odd_orders(files):
    rng = np.random.default_rng(3)
    bones = [("up", "root", (0.3, 0.9, 0.1), 2.0, (10, -20, 30), "ZXY", ("rz", "rx", "ry")),
             ("arm", "up", (1, 0, 0), 1.0, (-90, 45, 0), "YZX", ("ry", "rx")),
             ("hand", "arm", (0, 0, 1), 0.5, (5, 6, 7), "XYZ", ("rx",))]
    text = ASF.split(":bonedata")[0].format(length=1, angle="deg", root_order="RZ TX RY TY RX TZ")
    text += ":bonedata\n" + "".join(
        f"begin\nname {n}\ndirection {' '.join(map(str, d))}\nlength {ln}\naxis {' '.join(map(str, a))} {o}\n"
        f"dof {' '.join(dofs)}\nend\n" for n, _, d, ln, a, o, dofs in bones)
    text += ":hierarchy\nbegin\nroot up\nup arm\narm hand\nend\n"
    rows = rng.uniform(-200, 200, (30, 6 + 3 + 2 + 1)).round(4)
    frames = [{"root": r[:6], "up": r[6:9], "arm": r[9:11], "hand": r[11:]} for r in rows]
    asf, path = files(amc(frames), text)
    spec = [("root", None, (0, 0, 0), "XYZ", ("rz", "tx", "ry", "ty", "rx", "tz"))]
    lookup = {b[0]: b for b in bones}
    for name, parent, _, _, axis, order, dofs in bones:
        up = lookup.get(parent)
        spec.append((name, (parent, up[2] / np.linalg.norm(up[2]), up[3]) if up else (parent, (0, 0, 0), 0),
                     axis, order, dofs))
    np.testing.assert_allclose(read_asf_amc(asf, path, units=1.0).positions, reference_positions(spec, rows),
                               atol=1e-5)


def test_bones_in_any_order_give_the_same_motion(files):
    frames = [frame(root=(0, 1, 0, 10, 20, 30), up=(5, 6, 7), arm=(40,)), frame(up=(1, 2, 3), arm=(-30,))]
    asf, fixed = files(amc(frames), name="fixed")
    shuffled = [frames[0], {"arm": (-30,), "root": (0, 0, 0, 0, 0, 0), "up": (1, 2, 3)}]
    _, varying = files(amc(shuffled), name="varying")
    np.testing.assert_array_equal(read_asf_amc(asf, fixed).positions, read_asf_amc(asf, varying).positions)


def test_units_radians_and_huge_root_angles(files):
    asf, degrees = files(amc([frame(root=(1, 2, 3, 540, -400, 30), up=(10, 20, 30), arm=(45,))]),
                         name="degrees")
    reference = read_asf_amc(asf, degrees, units=0.01).positions
    reduced = files(amc([frame(root=(1, 2, 3, 180, -40, 30), up=(10, 20, 30), arm=(45,))]), name="reduced")[1]
    np.testing.assert_allclose(read_asf_amc(asf, reduced, units=0.01).positions, reference, atol=1e-8)
    radians = [frame(root=(1, 2, 3, *np.radians((540, -400, 30))), up=np.radians((10, 20, 30)),
                     arm=np.radians((45,)))]
    _, path = files(amc(radians, header=":FULLY-SPECIFIED\n:RADIANS\n"), name="radians")
    np.testing.assert_allclose(read_asf_amc(asf, path, units=0.01).positions, reference, atol=1e-8)
    scaled = ASF.format(length=0.45, angle="deg", root_order=ROOT_ORDER)
    asf_045, path = files(amc([frame(root=(1, 2, 3, 540, -400, 30), up=(10, 20, 30), arm=(45,))]), scaled)
    rig = read_amc_rig(asf_045, path)
    assert rig.units == 1.0  # the 2-unit skeleton is nearest 1.7 m in metres, even with `length 0.45`
    np.testing.assert_allclose(rig.motion().positions, reference / 0.01 * rig.units, atol=1e-8)


def test_stature_from_the_asf_length_unit(mocap):
    for asf, amc_name in (("hdm05/HDM_bd.asf", "hdm05/HDM_bd_squat1Reps_001_120.amc"),
                          ("hdm05/HDM_bk.asf", "hdm05/HDM_bk_squat1Reps_013_120.amc"),
                          ("cmu_mocap6/asf/13.asf", "cmu_mocap6/amc/13_29_first600.amc")):
        rig = read_amc_rig(mocap / asf, mocap / amc_name)
        assert rig.units == pytest.approx(0.0254 / 0.45) and "1/0.45 inch" in rig.warnings[0]
        stature = np.ptp(np.concatenate([rig.rest_heads, rig.rest_tails])[:, 2])  # toes to top of head
        assert 1.55 < stature < 1.9, asf  # bd 1.59 m, bk 1.76 m, CMU 13 1.63 m


def test_every_hdm05_clip_reads_as_a_person(mocap):
    clips = sorted((mocap / "hdm05").glob("*.amc"))
    assert len(clips) == 6 and {p.name[4:6] for p in clips} == {"bd", "bk"}
    for path in clips:
        motion = read_motion(path)  # finds HDM_bd.asf / HDM_bk.asf by the clip's name
        assert motion.fps == 120.0 and motion.n_frames > 50 and len(motion.names) == 31
        assert np.ptp(bone_lengths(motion), axis=0).max() < 1e-6, path.name
        feet = np.minimum(motion.joint("ltoes")[:, 2], motion.joint("rtoes")[:, 2])
        assert -0.05 < np.percentile(feet, 5) < 0.15, path.name
        if "squat" in path.name or "grab" in path.name:
            z = [np.median(motion.joint(j)[:, 2]) for j in ("head", "root", "lfoot")]
            assert z[0] > z[1] > z[2] and z[0] > 1.2, path.name


def test_cmu_sessions_read(mocap):
    for name, frames in (("13_29_first600", 600),):
        motion = read_motion(mocap / "cmu_mocap6" / "amc" / f"{name}.amc",
                             asf=mocap / "cmu_mocap6" / "asf" / "13.asf")
        assert motion.n_frames == frames
        assert np.ptp(bone_lengths(motion), axis=0).max() < 1e-6
        assert np.median(motion.joint("head")[:, 2]) > np.median(motion.joint("root")[:, 2]) > 0.7


def test_read_rig_and_motion_agree(files):
    asf, path = files(amc([frame(root=(0, 1, 0, 10, 20, 30), up=(5, 6, 7), arm=(40,))] * 3))
    rig = read_rig(path, units=1.0, fps=60)
    assert rig.fps == 60.0 and rig.n_frames == 3 and rig.units == 1.0
    np.testing.assert_allclose(rig.motion().positions, read_motion(path, units=1.0).positions, atol=1e-12)


def test_finding_the_skeleton(tmp_path, files):
    asf, path = files(amc([frame()]), name="actor_take")
    assert find_asf(path) == asf
    (tmp_path / "other.asf").write_text(asf.read_text(encoding="latin-1"), encoding="latin-1")
    with pytest.raises(MotionFileError, match="--asf"):
        find_asf(path)
    (tmp_path / "actor.asf").write_text(asf.read_text(encoding="latin-1"), encoding="latin-1")
    assert find_asf(path).name == "actor.asf"  # the one whose name starts the motion's
    with pytest.raises(MotionFileError, match="only a skeleton"):
        read_motion(asf)


def good_frames():
    return [frame(), frame(arm=(10,)), frame(arm=(20,))]


def drop(frames, k, bone):
    frames[k] = {b: v for b, v in frames[k].items() if b != bone}
    return frames


@pytest.mark.parametrize("frames, start, line, frame_number, words", [
    (drop(good_frames(), 1, "arm"), 1, 8, 2, "bone 'arm' is missing"),
    (good_frames()[:1] + [{**frame(), "leg": (1, 2)}], 1, 12, 2, "bone 'leg' is not in skeleton.asf"),
    ([frame(), {**frame(), "arm": (1, 2)}], 1, 11, 2, "'arm' has 2 values"),
    ([frame(), frame(arm=("nan",))], 1, 11, 2, "not finite"),
    ([frame(), frame(arm=("1e999",))], 1, 11, 2, "not finite"),
    ([frame(), frame(arm=("abc",))], 1, 11, 2, "'abc' is not a number"),
])
def test_bad_frames_name_line_frame_and_bone(files, frames, start, line, frame_number, words):
    asf, path = files(amc(frames, start=start), name="bad")
    with pytest.raises(MotionFileError, match=words) as caught:
        read_asf_amc(asf, path)
    assert "bad.amc" in str(caught.value)
    assert (caught.value.line, caught.value.frame) == (line, frame_number)


@pytest.mark.parametrize("numbers, words", [
    ((1, 2, 4), "frame 3 missing"), ((1, 2, 5), "frames 3-4 missing"), ((1, 2, 2), "frame 2 appears twice"),
    ((3, 2), "frame 2 comes after frame 3"),
])
def test_frames_must_count_up_by_one(files, numbers, words):
    text = amc([frame()] * len(numbers))
    for k, number in enumerate(numbers, 1):
        text = text.replace(f"\r\n{k}\r\n", f"\r\n@{number}\r\n", 1)
    asf, path = files(text.replace("@", ""), name="gaps")
    with pytest.raises(MotionFileError, match=words) as caught:
        read_asf_amc(asf, path)
    assert "gaps.amc" in str(caught.value) and caught.value.frame is not None


@pytest.mark.parametrize("change, line, words", [
    (lambda t: t.replace("dof rx\n", "dof rw\n"), 33, "dof 'rw' is unknown"),
    (lambda t: t.replace("dof rx\n", "dof tx\n"), 33, "not supported"),
    (lambda t: t.replace("root up\n", "root up arm\n"), 46, "second parent"),
    (lambda t: t.replace("root up\n    up arm\n    arm hand\n", "root up\n    arm hand\n    hand arm\n"),
     47, "form a cycle"),
    (lambda t: t.replace("arm hand\n", "arm hand foot\n"), 47, "'foot', which :bonedata does not"),
    (lambda t: t.replace("     length 0.5\n", ""), 36, "'hand' has no length"),
    (lambda t: t.split("  end\n  begin\n     id 3")[0], 27, "no end"),
    (lambda t: t.replace("angle deg", "angle grad"), 7, "deg or rad"),
    (lambda t: t.replace("order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RQ"), 11, "root order"),
    (lambda t: t.replace("axis 0 0 90   XYZ", "axis 0 0 90 XXZ"), 32, "not an order of X, Y, Z"),
    (lambda t: "hello\n" + t, 1, "not an ASF file"),
])
def test_bad_skeletons_name_file_and_line(files, change, line, words):
    asf, path = files(amc([frame()]), change(ASF.format(length=1, angle="deg", root_order=ROOT_ORDER)))
    with pytest.raises(MotionFileError, match=words) as caught:
        read_asf_amc(asf, path)
    assert "skeleton.asf" in str(caught.value) and caught.value.line == line


def test_empty_and_frameless_files(files, tmp_path):
    asf, path = files("")
    with pytest.raises(MotionFileError, match="empty"):
        read_asf_amc(asf, path)
    _, path = files(":FULLY-SPECIFIED\n:DEGREES\n", name="frameless")
    with pytest.raises(MotionFileError, match="no frames"):
        read_asf_amc(asf, path)
    _, path = files(":DEGREES\nroot 0 0 0 0 0 0\n1\nroot 0 0 0 0 0 0\n", name="early")
    with pytest.raises(MotionFileError, match="before the first frame") as caught:
        read_asf_amc(asf, path)
    assert caught.value.line == 2


def test_duplicate_bone_names(files):
    text = ASF.format(length=1, angle="deg", root_order=ROOT_ORDER).replace("name hand", "name arm")
    asf, path = files(amc([frame()]), text)
    with pytest.raises(MotionFileError, match="'arm' is used twice") as caught:
        read_asf(asf)
    assert caught.value.line == 38


def test_bulk_and_line_by_line_parsing_agree_across_chunks(mocap, monkeypatch):
    asf = read_asf(mocap / "hdm05" / "HDM_bd.asf")
    path = mocap / "hdm05" / "HDM_bd_kickLFront1Reps_001_120.amc"
    data = asfamc.read_bytes(path)
    start = asfamc._FIRST_FRAME.search(data).start()
    by_line = asfamc._line_values(path, data, start, 1, asf)
    for chunk in (1, 20_000, 1 << 22):  # every chunk boundary lands somewhere else in a frame
        monkeypatch.setattr(asfamc, "CHUNK_BYTES", chunk)
        bulk = asfamc._bulk_values(data, start, asf)
        assert bulk is not None and np.array_equal(bulk, by_line)
