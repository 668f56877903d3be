"""`python -m core`: its JSON, its files, and status 2 with one line naming the file on bad input."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.__main__ import main
from core.detectors import detect
from core.io import read_motion

REPO = Path(__file__).resolve().parents[2]
CLIP = "cmu_bvh/cgspeed_max_131_01.bvh"


def test_detect_json_as_the_issue_lists_it(mocap):
    run = subprocess.run([sys.executable, "-m", "core", "detect", str(mocap / CLIP), "--method", "energy",
                          "--tau", "0.2", "--json"], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    expected = detect(read_motion(mocap / CLIP), "energy", tau=0.2)
    assert out["frames"] == sorted(out["frames"]) == [int(f) for f in expected.frames]
    assert (out["n_frames"], out["fps"], out["method"], out["params"]["tau"]) == (994, 120.0, "energy", 0.2)
    assert len(out["scores"]) == len(out["frames"]) and {"hand_l", "foot_r"} <= set(out["body_points"])


def test_positions_to_npz(mocap, tmp_path, capsys):
    out = tmp_path / "p.npz"
    assert main(["positions", str(mocap / CLIP), "--out", str(out)]) == 0
    saved, motion = np.load(out), read_motion(mocap / CLIP)
    np.testing.assert_array_equal(saved["positions"], motion.positions)
    assert list(saved["names"]) == list(motion.names) and float(saved["fps"]) == motion.fps
    assert "994 frames, 31 joints" in capsys.readouterr().out


@pytest.mark.parametrize("argv, words", [
    (["detect", "{tmp}/missing.bvh"], "missing.bvh: no such file"),
    (["detect", "{tmp}/bad.bvh"], "bad.bvh:1: not a BVH file"),
    (["detect", "{clip}", "--method", "energy", "--tau", "-1"], "tau = -1 is outside [0, 10]"),
    (["detect", "{clip}", "--method", "uniform", "--tau", "0.1"], "method 'uniform' has no parameter tau"),
    (["positions", "{tmp}/take.fbx", "--out", "{tmp}/x.npz"], "unknown motion file type"),
])
def test_bad_input_is_status_2_and_one_line(mocap, tmp_path, capsys, argv, words):
    (tmp_path / "bad.bvh").write_text("HIERARCH\nROOT x\n")
    (tmp_path / "take.fbx").write_text("x")
    assert main([a.format(tmp=tmp_path, clip=mocap / CLIP) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err

