"""`python -m core` over many files: --jobs and a Dask cluster give what one after another gives,
a bad file is reported and the others go on, and Ctrl-C leaves no half-written output."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core import pool
from core.__main__ import main
from core.progress import Progress

REPO = Path(__file__).resolve().parents[2]
BAD = "HIERARCH\nROOT x\n"


@pytest.fixture
def clips(mocap, tmp_path):
    """Four real HDM05 clips of two classes and, third, a file that is not a BVH."""
    hdm05 = sorted((mocap / "hdm05").glob("HDM_b?_squat1Reps_*_120.amc"))[:2] + \
        sorted((mocap / "hdm05").glob("HDM_b?_kickLFront1Reps_*_120.amc"))[:2]
    (tmp_path / "bad.bvh").write_text(BAD)
    return [str(p) for p in hdm05[:2]] + [str(tmp_path / "bad.bvh")] + [str(p) for p in hdm05[2:]]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "core", *args], capture_output=True, text=True, cwd=REPO,
                          timeout=300)


def without_seconds(lines):
    """The JSON objects of `lines`, less their timing (the one thing that differs run to run)."""
    objects = [json.loads(line) for line in lines]
    for obj in objects:
        assert obj.pop("seconds") >= 0
    return objects


def test_detect_jobs_2_prints_what_jobs_1_does_a_json_line_per_file(clips):
    one, two = (cli("detect", *clips, "--json", "--jobs", jobs) for jobs in ("1", "2"))
    assert one.returncode == two.returncode == 2  # the bad file
    lines = one.stdout.splitlines()
    assert [json.loads(line)["file"] for line in lines] == [c for c in clips if not c.endswith("bad.bvh")]
    assert without_seconds(lines) == without_seconds(two.stdout.splitlines())
    for run in (one, two):
        errors = [line for line in run.stderr.splitlines() if line.startswith("error: ")]
        assert errors == [f"error: {clips[2]}:1: not a BVH file: it must start with HIERARCHY, not 'HIERARCH'"]
        assert run.stderr.splitlines()[-1].startswith("keypose: 5 files in ")
        assert run.stderr.splitlines()[-1].endswith(": 4 done, 1 failed")


def test_report_and_positions_with_jobs_match_one_after_another(clips, tmp_path, capsys):
    for jobs in ("1", "2"):
        assert main(["report", *clips, "--out", str(tmp_path / f"r{jobs}.html"), "--jobs", jobs]) == 2
        assert main(["positions", *clips, "--out", str(tmp_path / f"p{jobs}"), "--jobs", jobs]) == 2
    pages = [(tmp_path / f"r{jobs}.html").read_text(encoding="utf-8") for jobs in ("1", "2")]
    untimed = [page.split("<b>seconds</b>") for page in pages]
    assert len(untimed[0]) == 5 and [part[part.index("</li>"):] for part in untimed[0][1:]] == \
        [part[part.index("</li>"):] for part in untimed[1][1:]]
    names = sorted(p.name for p in (tmp_path / "p1").iterdir())
    assert names == sorted(Path(c).stem + ".npz" for c in clips if not c.endswith("bad.bvh"))
    assert names == sorted(p.name for p in (tmp_path / "p2").iterdir())
    for name in names:
        assert (tmp_path / "p1" / name).read_bytes() == (tmp_path / "p2" / name).read_bytes()


def test_evaluate_with_jobs_matches_one_after_another(mocap, tmp_path):
    truth = json.loads((mocap / "hdm05" / "keyposes.json").read_text(encoding="utf-8"))
    squats = {name: clip for name, clip in truth["clips"].items() if clip["class"] == truth["clips"][
        "HDM_bd_squat1Reps_001_120.amc"]["class"]}
    actors = {clip.get("actor") for clip in squats.values()}
    assert len(actors) > 1  # so that there are cross-actor pairs to align
    few = dict(sorted(squats.items())[:2] + sorted(squats.items())[-2:])
    (tmp_path / "truth.json").write_text(json.dumps({**truth, "clips": few}))
    runs = [cli("evaluate", str(mocap / "hdm05"), "--truth", str(tmp_path / "truth.json"), "--methods",
                "energy,semantic", "--json", "--jobs", jobs) for jobs in ("1", "2")]
    assert [run.returncode for run in runs] == [0, 0], runs[1].stderr
    tables = [json.loads(run.stdout) for run in runs]
    assert tables[0] == tables[1] and tables[0]["semantic"]["pairs"] > 0


@pytest.fixture
def cluster():
    """A Dask cluster on the loopback address: two workers, threads of this process."""
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as local:
        yield local.scheduler_address


def test_a_dask_cluster_gives_what_one_after_another_gives(clips, cluster, capsys):
    assert main(["detect", *clips, "--json", "--jobs", "1"]) == 2
    alone = capsys.readouterr()
    assert main(["detect", *clips, "--json", "--scheduler", cluster]) == 2
    spread = capsys.readouterr()
    assert without_seconds(alone.out.splitlines()) == without_seconds(spread.out.splitlines())
    assert f"error: {clips[2]}:1: not a BVH file" in spread.err and "4 done, 1 failed" in spread.err


class LoadsNowhere:
    """A task that no worker can load (as where Keypose is not installed)."""

    def __reduce__(self):
        return _cannot_load, ()


def _cannot_load():
    raise ImportError("no module named 'keypose' here")


def test_a_task_the_workers_cannot_load_is_each_items_error(cluster):
    results = pool.run(LoadsNowhere(), ["a", "b", "c"], scheduler=cluster, errors=False)
    assert results == [(None, "ImportError: no module named 'keypose' here")] * 3


def length_unless_bad(path):
    text = Path(path).read_text()
    if text == "bad":
        raise ValueError(f"{path}: bad")
    return len(text)


def test_small_files_share_a_task_and_keep_their_own_outcomes(cluster, tmp_path):
    files = []
    for number in range(24):
        files.append(tmp_path / f"take{number}.bvh")
        files[-1].write_text("bad" if number in (5, 17) else "x" * (number + 1))
    files = [str(path) for path in files]
    assert len(pool._batches(files, threads=2)) < len(files)  # so some tasks carry several files
    spread = pool.run(length_unless_bad, files, scheduler=cluster, errors=False)
    assert spread == pool.run(length_unless_bad, files, jobs=1, errors=False)
    assert spread[5] == (None, f"ValueError: {files[5]}: bad") and spread[6] == (7, None)
    assert pool.run(LoadsNowhere(), files, scheduler=cluster, errors=False) == \
        [(None, "ImportError: no module named 'keypose' here")] * len(files)


def test_without_dask_the_scheduler_says_how_to_install_it(clips, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    assert main(["detect", *clips, "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert capsys.readouterr().err == 'error: --scheduler needs Dask: pip install "dask[distributed]"\n'


def test_no_scheduler_there_is_one_line(clips, capsys):
    assert main(["detect", *clips, "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: --scheduler tcp://127.0.0.1:9: no Dask scheduler")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="a named pipe holds a worker; POSIX has them")
def test_ctrl_c_stops_the_workers_and_leaves_no_half_written_report(clips, tmp_path):
    """A job reading a named pipe that never ends is busy until it is stopped: Ctrl-C then, and the
    command returns (its workers terminated, not waited for), and no report is left."""
    fifo = tmp_path / "endless.bvh"
    os.mkfifo(fifo)
    out = tmp_path / "report.html"
    # the pipe goes to a worker or to the command itself (one of the two jobs)
    run = subprocess.Popen([sys.executable, "-m", "core", "report", *clips[:2], str(fifo), "--out", str(out),
                            "--jobs", "2"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    writer = None
    try:
        deadline = time.monotonic() + 120
        while writer is None and time.monotonic() < deadline:
            try:  # succeeds once a worker opened the pipe to read it
                writer = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            except OSError:
                time.sleep(0.05)
        assert writer is not None, "no worker read the pipe"
        os.write(writer, b"HIERARCHY\n")
        run.send_signal(signal.SIGINT)
        time.sleep(0.5)
        os.close(writer)  # a read in the command itself ends, as a file's does, and the interrupt is honoured
        writer = None
        _, err = run.communicate(timeout=60)
    finally:
        run.kill()
        if writer is not None:
            os.close(writer)
    assert run.returncode == 130 and "interrupted" in err.splitlines()[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh", "endless.bvh"]


def test_replacing_writes_whole_or_not_at_all(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with pool.replacing(target) as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["out.json"]
    with pool.replacing(target) as fh:
        fh.write("new")
    assert target.read_text() == "new" and os.listdir(tmp_path) == ["out.json"]


def test_progress_bar_counts_files_failures_and_time_left():
    class Terminal:
        text = ""

        def isatty(self):
            return True

        def write(self, text):
            self.text += text

        def flush(self):
            pass

    screen = Terminal()
    progress = Progress(4, stream=screen)
    progress.step()
    progress.step("a.bvh: broken")
    assert screen.text.endswith("\r[###############...............] 2/4 files, 1 failed, 0:00 left ")
    assert "error: a.bvh: broken\n" in screen.text
    progress.step()
    progress.step()
    progress.finish()
    assert screen.text.splitlines()[-1].strip().startswith("keypose: 4 files in 0:0")
    assert screen.text.endswith(": 3 done, 1 failed\n")
