"""The scores behind the README's tables: one-to-one matching, the tolerance edge, and
`python -m core evaluate` recomputed here from the detectors and a matcher of the test's own."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.detectors import detect
from core.io import read_motion
from core.metrics import match

REPO = Path(__file__).resolve().parents[2]


def maximum_matching(detected, truth, tolerance):
    """Hits of a maximum one-to-one matching, by augmenting paths (Kuhn): each truth takes a
    detection within ±tolerance frames, inclusive, or one whose truth can move to another."""
    owner = {}  # detection index -> truth index

    def place(t, seen):
        for d, frame in enumerate(detected):
            if abs(frame - truth[t]) <= tolerance and d not in seen:
                seen.add(d)
                if d not in owner or place(owner[d], seen):
                    owner[d] = t
                    return True
        return False

    return sum(place(t, set()) for t in range(len(truth)))


def test_one_detection_hits_only_one_of_two_truths_near_it():
    m = match([5], [4, 6], 10)
    assert (m.hits, m.n_detected, m.n_truth) == (1, 1, 2)
    assert m.precision == 1.0 and m.recall == 0.5


def test_two_detections_near_one_truth_hit_it_once():
    m = match([4, 6], [5], 10)
    assert m.hits == 1 and m.precision == 0.5 and m.recall == 1.0


@pytest.mark.parametrize("offset", [-10, 10])
def test_a_detection_exactly_at_the_tolerance_hits(offset):
    """The rule is |detection - truth| <= tolerance (DESIGN §5: "within ±10 frames")."""
    assert match([100 + offset], [100], 10).hits == 1


@pytest.mark.parametrize("offset", [-11, 11])
def test_a_detection_one_frame_past_the_tolerance_misses(offset):
    assert match([100 + offset], [100], 10).hits == 0


@pytest.mark.parametrize("seed", range(200))
def test_matching_is_maximal_and_one_to_one_on_random_cases(seed):
    rng = np.random.default_rng(seed)
    tolerance = int(rng.integers(0, 6))
    detected = sorted(rng.integers(0, 40, rng.integers(0, 8)).tolist())
    truth = sorted(rng.integers(0, 40, rng.integers(0, 8)).tolist())
    m = match(detected, truth, tolerance)
    assert m.hits == maximum_matching(detected, truth, tolerance), (detected, truth, tolerance)
    assert (m.n_detected, m.n_truth) == (len(detected), len(truth))


# ------------------------------------------------------------------ python -m core evaluate

METHODS = ("semantic", "uniform")


@pytest.fixture(scope="module")
def evaluated(mocap, tmp_path_factory):
    """The JSON table and the HTML report of `python -m core evaluate` on tests/data."""
    html = tmp_path_factory.mktemp("evaluate") / "table.html"
    clips = mocap / "hdm05"
    run = subprocess.run([sys.executable, "-m", "core", "evaluate", str(clips), "--truth", str(clips / "keyposes.json"),
                          "--methods", ",".join(METHODS), "--json", "--html", str(html)],
                         cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout), html.read_text(encoding="utf-8")


def recomputed(clips, method):
    """{"all" | actor: (hits, detected, truth)} from the detector and `maximum_matching`."""
    truth = json.loads((clips / "keyposes.json").read_text(encoding="utf-8"))
    tolerance, counts = truth["tolerance_frames"], {}
    for name, entry in truth["clips"].items():
        frames = detect(read_motion(clips / name), method).frames.tolist()
        hits = maximum_matching(frames, entry["keyposes"], tolerance)
        for group in ("all", entry["actor"]):
            h, d, t = counts.get(group, (0, 0, 0))
            counts[group] = (h + hits, d + len(frames), t + len(entry["keyposes"]))
    return counts


def scores(hits, detected, truth):
    recall, precision = 100 * hits / truth, 100 * hits / detected
    f = 2 * recall * precision / (recall + precision) if hits else 0.0
    return {"recall": recall, "precision": precision, "f_measure": f, "ratio": 100 * detected / truth,
            "hits": hits, "detected": detected, "truth": truth}


def test_evaluate_lists_the_methods_asked_for_and_the_truth(evaluated):
    table, _ = evaluated
    assert list(table) == [*METHODS, "truth"]
    assert table["truth"]["all"]["recall"] == table["truth"]["all"]["precision"] == 100.0
    assert all(row["clips"] == 6 and row["tolerance"] == 10 for row in table.values())


@pytest.mark.parametrize("method", METHODS)
def test_evaluate_json_scores_are_the_detections_matched_one_to_one(evaluated, mocap, method):
    table, _ = evaluated
    counts = recomputed(mocap / "hdm05", method)
    assert set(table[method]["actors"]) == {"bd", "bk"}
    for group, row in [("all", table[method]["all"])] + list(table[method]["actors"].items()):
        expected = scores(*counts[group])
        assert row == pytest.approx(expected), group


def test_evaluate_html_shows_the_json_figures(evaluated):
    table, html = evaluated
    for method, row in table.items():
        a = row["all"]
        cells = "".join(f"<td>{a[k]:.1f}</td>" for k in ("recall", "precision", "f_measure", "ratio"))
        assert f"<td>{method}</td>{cells}" in html
