"""Issue 19 in the core: a rig lying in the world, a rig no method but `uniform` can read, and
frames numbered as the user reads them (0-based in the core, the scene's where a Motion says so)."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core import report, synth
from core.contacts import find_contacts
from core.detectors import detect
from core.errors import MappingError, MotionError
from core.motion import Motion, upright

REPO = Path(__file__).resolve().parents[2]
ABOUT_X = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # +90° about X: Z up becomes -Y
NO_TURN = np.eye(3)


def performer(turn=NO_TURN, shift=(0.0, 0.0, 0.0)):
    """The synthetic performer (with its rest pose) turned by `turn` and moved by `shift`."""
    rig, _ = synth.keypose_rig(n_keyposes=5, seed=3)
    motion = rig.motion()
    return Motion(motion.positions @ turn.T + shift, motion.names, motion.parents, motion.fps, "performer",
                  motion.rest @ turn.T + shift)


@pytest.mark.parametrize("turn", [ABOUT_X, ABOUT_X.T, ABOUT_X @ ABOUT_X], ids=["on its back", "on its face",
                                                                               "upside down"])
def test_a_rig_lying_in_the_world_gets_the_key_poses_it_gets_upright_and_a_note(turn):
    upright_kp = detect(performer(), "semantic")
    lying_kp = detect(performer(turn, shift=(0.3, -2.0, 5.0)), "semantic")
    assert len(upright_kp.frames) >= 3
    np.testing.assert_array_equal(lying_kp.frames, upright_kp.frames)
    np.testing.assert_allclose(lying_kp.curve, upright_kp.curve, atol=1e-9)
    assert not any("up" in w for w in upright_kp.warnings)
    assert any("from world Z" in w and "character's up" in w for w in lying_kp.warnings), lying_kp.warnings


def test_a_lying_rigs_foot_contacts_are_those_of_the_upright_one():
    upright_contacts = find_contacts(performer())
    lying = find_contacts(performer(ABOUT_X))
    assert upright_contacts and lying == upright_contacts


def test_a_leaning_rest_pose_and_a_motion_without_one_keep_world_z():
    leaning = performer(np.array([[1.0, 0.0, 0.0], [0.0, 0.9, -0.43589], [0.0, 0.43589, 0.9]]))  # 26°
    mapping = detect(leaning, "semantic").body_points
    assert upright(leaning, mapping["pelvis"], mapping["head"]) == (leaning, None)
    bare = performer(ABOUT_X)
    bare = Motion(bare.positions, bare.names, bare.parents, bare.fps)
    assert upright(bare, mapping["pelvis"], mapping["head"]) == (bare, None)
    turned, note = upright(performer(ABOUT_X), mapping["pelvis"], mapping["head"])
    np.testing.assert_allclose(turned.positions, performer().positions, atol=1e-9)
    assert "90°" in note


def test_a_rig_no_body_point_method_can_read_names_the_method_that_needs_none():
    chain = Motion(np.random.default_rng(0).normal(size=(40, 3, 3)), ("a", "b", "c"), (-1, 0, 1), 30.0, "chain")
    with pytest.raises(MappingError, match=r"cannot find body points .*; or use a method that needs no body "
                                           r"points: uniform$"):
        detect(chain, "semantic")
    assert len(detect(chain, "uniform").frames)


def test_frames_in_core_messages_count_from_the_motions_first_frame():
    motion = performer()
    positions = motion.positions.copy()
    positions[7, 2] = np.nan
    bad = Motion(positions, motion.names, motion.parents, motion.fps, "take", frame_start=101)
    with pytest.raises(MotionError, match=rf"{motion.names[2]!r} is not finite at frame 108$"):
        bad.require_finite()
    assert bad.frames(5, 20).frame_start == 106
    assert detect(bad.frames(10, 200), "uniform").frame_start == 111


@pytest.mark.parametrize("first", [0, 101])
def test_the_html_figure_labels_frames_as_the_key_poses_number_them(first):
    motion = performer()
    keyposes = detect(motion, "semantic")
    keyposes.frame_start = first
    html = report.motion_section("take", motion, keyposes)
    labelled = sorted({int(f) for f in re.findall(r"frame (\d+)", html)})
    assert labelled == [first + int(f) for f in keyposes.frames]


def test_the_cli_help_says_its_frames_are_0_based():
    run = subprocess.run([sys.executable, "-m", "core", "detect", "--help"], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert run.returncode == 0 and "0-based" in " ".join(run.stdout.split())


def test_the_html_figure_stands_a_lying_rig_up():
    keyposes = detect(performer(), "semantic")
    assert report.motion_svg(performer(ABOUT_X), keyposes) == report.motion_svg(performer(), keyposes)
