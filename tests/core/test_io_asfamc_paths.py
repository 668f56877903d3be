"""The AMC reader's two paths to the numbers: the bulk parse (every frame laid out as the first)
and the line-by-line parse (any order of bones). On the same text both give the numbers written,
in the skeleton's column order; a well-formed file never needs the line-by-line parse."""

import numpy as np
import pytest

from core.io import asfamc
from core.io.asfamc import read_amc_rig, read_asf, read_asf_amc
from tests.core.test_io_asfamc import ASF, ROOT_ORDER, amc, frame, z_up

FRAMES = [frame(root=(k, 2 * k, 3, 10 * k, 0, -5), up=(k, 0, 7.5), arm=(15 * k,)) for k in range(1, 6)]
WRITTEN = np.array([[*f["root"], *f["up"], *f["arm"]] for f in FRAMES], dtype=float)  # skeleton order


def write(tmp_path, text, asf_text=None, name="take"):
    asf = tmp_path / f"{name}.asf"
    asf.write_text(asf_text or ASF.format(length=1, angle="deg", root_order=ROOT_ORDER), encoding="latin-1")
    path = tmp_path / f"{name}.amc"
    path.write_bytes(text.encode("latin-1"))
    return asf, path


def paths(asf, path):
    """(the bulk parse, the line-by-line parse) of one AMC file's frames."""
    amc_file = asfamc._Amc(path, read_asf(asf))
    bulk = asfamc._bulk_values(amc_file.data, amc_file.start, amc_file.skeleton)
    return bulk, asfamc._line_values(path, amc_file.data, amc_file.start, amc_file.line, amc_file.skeleton)


def no_line_path(*args):
    raise AssertionError("a well-formed file went through the line-by-line parser")


WITH_HAND = [{**f, "hand": ()} for f in FRAMES]  # a bone without dofs, listed with no numbers


@pytest.mark.parametrize("text", [
    amc(FRAMES),  # CRLF, the last line ending in LF
    amc(FRAMES).replace("\r\n", "\n"),
    amc(FRAMES).rstrip("\n"),  # no line end after the last line
    amc(FRAMES) + "\r\n\r\n\r\n",  # trailing blank lines
    amc(FRAMES).replace("\r\n", "\n") + "\n  \n\t\n\n",
    amc(FRAMES).replace(" ", "\t"),
    amc(WITH_HAND).replace("\r\n", "\n"),
], ids=["crlf", "lf", "no-final-line-end", "blank-lines-after", "blank-lf-after", "tabs", "dofless-bone"])
def test_both_paths_read_the_numbers_written(tmp_path, monkeypatch, text):
    asf, path = write(tmp_path, text)
    bulk, by_line = paths(asf, path)
    assert bulk is not None
    np.testing.assert_array_equal(bulk, WRITTEN)
    np.testing.assert_array_equal(by_line, WRITTEN)
    monkeypatch.setattr(asfamc, "_line_values", no_line_path)
    np.testing.assert_array_equal(asfamc._Amc(path, read_asf(asf)).values(), WRITTEN)


@pytest.mark.parametrize("chunk", [1, 50, 200])
def test_the_bulk_parse_gives_the_same_numbers_in_any_chunks(tmp_path, monkeypatch, chunk):
    asf, path = write(tmp_path, amc(FRAMES).replace("\r\n", "\n") + "\n\n\n")
    monkeypatch.setattr(asfamc, "CHUNK_BYTES", chunk)
    bulk, _ = paths(asf, path)
    assert bulk is not None
    np.testing.assert_array_equal(bulk, WRITTEN)


def test_the_line_parse_gives_the_same_numbers_in_any_blocks_of_frames(tmp_path, monkeypatch):
    shuffled = [dict(reversed(f.items())) if k % 2 else f for k, f in enumerate(FRAMES)]  # not one layout
    asf, path = write(tmp_path, amc(shuffled))
    monkeypatch.setattr(asfamc, "CHUNK_FRAMES", 2)  # blocks of 2, 2 and 1 frames
    np.testing.assert_array_equal(asfamc._Amc(path, read_asf(asf)).values(), WRITTEN)


def test_a_blank_line_between_frames_is_skipped(tmp_path):
    text = amc(FRAMES).replace("\r\n3\r\n", "\r\n\r\n3\r\n")
    asf, path = write(tmp_path, text)
    np.testing.assert_array_equal(asfamc._Amc(path, read_asf(asf)).values(), WRITTEN)
    assert read_asf_amc(asf, path).n_frames == 5


def bone(name, direction, dof=""):
    return f"begin\nname {name}\ndirection {direction}\nlength 1\naxis 0 0 0 XYZ\n{dof}end\n"


TWO_ARMS = (ASF.split(":bonedata")[0].format(length=1, angle="deg", root_order=ROOT_ORDER) + ":bonedata\n"
            + bone("larm", "1 0 0", "dof rz\n") + bone("rarm", "-1 0 0", "dof rz\n")
            + bone("lhand", "1 0 0") + bone("rhand", "-1 0 0")
            + ":hierarchy\nbegin\nroot larm rarm\nlarm lhand\nrarm rhand\nend\n")


def test_bones_are_read_by_name_when_a_later_frame_lists_them_in_another_order(tmp_path):
    # larm and rarm have names of one length and one dof each: only their names tell them apart
    still = (0, 0, 0, 0, 0, 0)
    frames = [{"root": still, "larm": (90,), "rarm": (0,)}, {"root": still, "rarm": (90,), "larm": (0,)}]
    asf, path = write(tmp_path, amc(frames), TWO_ARMS)
    motion = read_asf_amc(asf, path, units=1.0)
    assert motion.names == ("root", "larm", "lhand", "rarm", "rhand")  # depth first
    # Rz(90) swings larm's (1, 0, 0) to (0, 1, 0), and rarm's (-1, 0, 0) to (0, -1, 0)
    np.testing.assert_allclose(motion.positions[0, [2, 4]], z_up([[0, 1, 0], [-1, 0, 0]]), atol=1e-6)
    np.testing.assert_allclose(motion.positions[1, [2, 4]], z_up([[1, 0, 0], [0, -1, 0]]), atol=1e-6)


def test_a_skeleton_without_dofs_stands_at_rest(tmp_path):
    still = ASF.format(length=1, angle="deg", root_order="").replace("    dof rx ry rz\n", "")
    asf, path = write(tmp_path, ":DEGREES\n1\n2\n3\n", still.replace("    dof rx\n", ""))
    rig = read_amc_rig(asf, path, units=1.0)
    motion = read_asf_amc(asf, path, units=1.0)
    assert motion.n_frames == 3
    np.testing.assert_allclose(motion.positions, np.broadcast_to(rig.rest_heads, (3, 4, 3)), atol=1e-12)


def test_a_bone_without_dofs_never_turns(tmp_path):
    # the hand's axis is turned, but it has no dofs: C @ C^-1 is left out, so it is exactly the identity
    turned = ASF.format(length=1, angle="deg", root_order=ROOT_ORDER).replace(
        "     axis 0 0 0 XYZ\n  end\n:hierarchy", "     axis 10 20 30 XYZ\n  end\n:hierarchy")
    asf, path = write(tmp_path, amc(FRAMES), turned)
    rig = read_amc_rig(asf, path, units=1.0)
    assert rig.names[3] == "hand"
    assert np.array_equal(rig.local_rotations[:, 3], np.broadcast_to(np.eye(3), (5, 3, 3)))
