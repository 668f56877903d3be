"""The batch job as a user runs it: `python keypose_addon/batch.py -- ...` in a fresh process that
finds the installed extension (the throw-away user directory of this session)."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REPORT_KEYS = {"file", "object", "action", "method", "params", "frames", "n_frames", "fps", "keys_before",
               "keys_after", "mean_error_cm", "max_error_cm", "frames_kept", "reduced_action", "warnings",
               "seconds", "reference_action", "reference_is_reduced"}


def run_batch(*args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "keypose_addon", "batch.py"), "--", *args],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))


def test_batch_on_a_bvh_clip(bpy, kp, bvh_armature, cmu_bvh, tmp_path):
    path, units = cmu_bvh
    out, report = tmp_path / "out.blend", tmp_path / "report.json"
    done = run_batch("--input", path, "--units", repr(units), "--frame-end", "360", "--method", "energy",
                     "--tau", "0.1", "--markers", "--reduce", "--output", str(out), "--report", str(report))
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(report.read_text())
    assert set(entry) == REPORT_KEYS
    found = kp.detectors.detect(kp.api.sample(bvh_armature, 1, 360), "energy", tau=0.1)
    assert entry["frames"] == [int(f) + 1 for f in found.frames]
    assert (entry["n_frames"], entry["params"]["tau"], entry["action"]) == (360, 0.1, bvh_armature.name)
    assert entry["keys_after"] < entry["keys_before"] and entry["max_error_cm"] >= entry["mean_error_cm"] > 0

    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert sorted(m.frame for m in bpy.context.scene.timeline_markers if m.name.startswith("KP ")) == \
        entry["frames"]
    arm = bpy.data.objects[entry["object"]]
    assert arm.animation_data.action.name == entry["reduced_action"] == entry["action"] + ".keyposes"
    assert bpy.data.actions[entry["action"]].use_fake_user


def test_batch_demo(kp, tmp_path):
    report = tmp_path / "demo.json"
    done = run_batch("--demo", "--report", str(report))
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(report.read_text())
    rig, _ = kp.synth.keypose_rig(n_keyposes=8, seed=0)
    found = kp.detectors.detect(rig.motion(), kp.detectors.DEFAULT_METHOD)
    assert entry["object"] == "KeyposeDemo" and entry["reduced_action"] == "KeyposeDemo.keyposes"
    assert entry["frames"] == [int(f) + 1 for f in found.frames]
    assert entry["n_frames"] == rig.n_frames and entry["keys_after"] < entry["keys_before"]


def test_batch_on_asf_amc(kp, keypose, mocap, tmp_path):
    amc = os.path.join(mocap, "hdm05", "HDM_bd_squat1Reps_001_120.amc")
    report = tmp_path / "amc.json"
    done = run_batch("--input", amc, "--method", "uniform", "--interval", "0.25", "--report", str(report))
    assert done.returncode == 0, done.stderr
    (entry,) = json.loads(report.read_text())
    assert entry["method"] == "uniform" and entry["fps"] == pytest.approx(120.0)
    assert entry["keys_after"] is None and entry["reduced_action"] is None  # no --reduce
    step = round(0.25 * 120)
    assert entry["frames"] == [1 + f for f in range(step // 2, entry["n_frames"], step)]


def test_a_failed_batch_says_why_and_writes_nothing(mocap, tmp_path):
    amc = os.path.join(mocap, "hdm05", "HDM_bd_squat1Reps_001_120.amc")
    out = tmp_path / "never.blend"
    done = run_batch("--input", amc, "--map", "hand_l=NoSuchBone", "--markers", "--output", str(out))
    assert done.returncode == 2
    assert "NoSuchBone" in done.stderr.strip().splitlines()[-1]
    assert not out.exists()


def test_batch_writes_an_html_report(tmp_path):
    page = tmp_path / "demo.html"
    done = run_batch("--demo", "--report-html", str(page))
    assert done.returncode == 0, done.stderr
    text = page.read_text(encoding="utf-8")
    assert text.count("<svg") == 1 and "KeyposeDemo" in text and "error (cm)" in text and "<script" not in text
