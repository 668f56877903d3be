"""The batch job over a folder of takes in Blender worker processes (--jobs) and on a Dask cluster
(--scheduler): the same report as one after another, a bad file among them, and Ctrl-C leaves no
report behind."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BATCH = os.path.join(ROOT, "keypose_addon", "batch.py")


@pytest.fixture(scope="module")
def takes(mocap, tmp_path_factory):
    """A folder of four real HDM05 takes (and their skeleton), and a broken BVH among them."""
    folder = tmp_path_factory.mktemp("takes")
    hdm05 = os.path.join(mocap, "hdm05")
    for name in ["HDM_bd.asf"] + [f"HDM_bd_squat1Reps_00{k}_120.amc" for k in (1, 2)] + \
            [f"HDM_bd_kickLFront1Reps_00{k}_120.amc" for k in (1, 2)]:
        shutil.copy(os.path.join(hdm05, name), folder / name)
    (folder / "HDM_bd_broken.bvh").write_text("HIERARCHY\nROOT hips\n{\n")
    return folder


def batch(*args, **popen):
    command = [sys.executable, BATCH, "--", *args]
    if popen:
        return subprocess.Popen(command, env=dict(os.environ), **popen)
    return subprocess.run(command, capture_output=True, text=True, timeout=600, env=dict(os.environ))


def untimed(report):
    entries = json.loads(report.read_text(encoding="utf-8"))
    for entry in entries:
        assert entry.pop("seconds", 0) >= 0
    return entries


def run_to(out, takes, *more):
    return batch("--input", str(takes), "--markers", "--reduce", "--output", str(out / "blends"),
                 "--report", str(out / "report.json"), "--report-html", str(out / "report.html"), *more)


@pytest.fixture(scope="module")
def in_turn(keypose, takes, tmp_path_factory):
    """The job with --jobs 1: the folder's takes one after another in one process."""
    out = tmp_path_factory.mktemp("jobs1")
    done = run_to(out, takes, "--jobs", "1")
    assert done.returncode == 2, done.stderr  # the broken file
    return out, untimed(out / "report.json")


def test_jobs_2_gives_the_report_of_jobs_1(in_turn, takes, tmp_path):
    out, entries = in_turn
    done = run_to(tmp_path, takes, "--jobs", "2")
    assert done.returncode == 2, done.stderr
    assert untimed(tmp_path / "report.json") == entries
    assert [e["file"] for e in entries] == sorted(str(takes / n) for n in os.listdir(takes) if n[-4:] != ".asf")
    (broken,) = [e for e in entries if "error" in e]
    assert broken["file"].endswith("HDM_bd_broken.bvh") and "HDM_bd_broken.bvh:" in broken["error"]
    assert all(e["keys_after"] < e["keys_before"] for e in entries if "error" not in e)
    assert sorted(os.listdir(tmp_path / "blends")) == sorted(os.listdir(out / "blends")) == \
        [n[:-4] + ".blend" for n in sorted(os.listdir(takes)) if n.endswith(".amc")]
    pages = [(folder / "report.html").read_text(encoding="utf-8").split("<b>seconds</b>") for folder in (out, tmp_path)]
    assert len(pages[0]) == 5 and [p[p.index("</li>"):] for p in pages[0][1:]] == \
        [p[p.index("</li>"):] for p in pages[1][1:]]
    assert done.stderr.splitlines()[-1].startswith("keypose: error: ") and \
        "keypose: 5 files in " in done.stderr and ": 4 done, 1 failed" in done.stderr


def test_a_dask_cluster_gives_the_report_of_jobs_1(in_turn, takes, tmp_path):
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        done = batch("--input", str(takes), "--markers", "--reduce", "--output", str(tmp_path / "blends"),
                     "--report", str(tmp_path / "report.json"), "--scheduler", cluster.scheduler_address)
    assert done.returncode == 2, done.stderr
    assert untimed(tmp_path / "report.json") == in_turn[1]
    assert sorted(os.listdir(tmp_path / "blends")) == sorted(os.listdir(in_turn[0] / "blends"))


def test_ctrl_c_stops_the_workers_and_leaves_no_report(keypose, takes, tmp_path):
    """Interrupted once the first take is saved: the job ends at once, with no report (nor any
    temporary file) written, and only whole .blend files."""
    blends = tmp_path / "blends"
    job = batch("--input", str(takes), "--markers", "--reduce", "--output", str(blends), "--report",
                str(tmp_path / "report.json"), "--report-html", str(tmp_path / "report.html"), "--jobs", "2",
                stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        deadline = time.monotonic() + 300
        while not (blends.is_dir() and any(n.endswith(".blend") for n in os.listdir(blends))):
            assert time.monotonic() < deadline and job.poll() is None, "no take was saved"
            time.sleep(0.05)
        job.send_signal(signal.SIGINT)
        _, err = job.communicate(timeout=60)
    finally:
        job.kill()
    assert job.returncode == 130 and "interrupted" in err.splitlines()[-1]
    assert sorted(os.listdir(tmp_path)) == ["blends"]
    saved = os.listdir(blends)
    assert 1 <= len(saved) < 4 and all(n.endswith(".blend") for n in saved)
