"""Scoring detectors against ground-truth key poses (DESIGN §5), pooled as in the seed's table."""

import functools
import json
from pathlib import Path

import numpy as np

from . import report
from .consistency import Alignment, pair_consistency
from .detectors import detect
from .errors import KeyposeError
from .io import read_motion
from .metrics import Match, match

SEED_FIGURES = {  # Balážia et al. 2014, Table 1: recall, precision, F-measure, ratio (%)
    "energy": (52.2, 46.5, 49.2, 112.1),
    "assa": (35.2, 39.2, 37.1, 89.7),
    "gong": (92.1, 4.6, 8.7, 2040.8),
    "xiao": (30.7, 45.3, 36.6, 67.7),
}


def load_truth(path):
    """The clips of a keyposes.json: {file name: entry}, and the tolerance in frames."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return data["clips"], int(data.get("tolerance_frames", 10))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise KeyposeError(f"{path}: not a key-pose ground-truth file ({exc})") from None


def load_clips(directory, truth_path):
    """[(name, entry, Motion)] for every clip of the truth file, read from `directory`."""
    clips, tolerance = load_truth(truth_path)
    directory = Path(directory)
    loaded = []
    for name, entry in sorted(clips.items()):
        loaded.append((name, entry, read_motion(directory / name)))
    return loaded, tolerance


def detections(clips, method, **params):
    """{clip name: key-pose frames} of one method."""
    return {name: detect(motion, method, **params).frames for name, _entry, motion in clips}


def score(clips, tolerance, keys):
    """Pooled Match of detections `keys` ({clip: frames}) over loaded clips, and per actor."""
    total, by_actor = Match(0, 0, 0), {}
    for name, entry, _motion in clips:
        m = match(keys[name], entry["keyposes"], tolerance)
        total = total + m
        actor = entry.get("actor", "")
        by_actor[actor] = by_actor.get(actor, Match(0, 0, 0)) + m
    return total, by_actor


def cross_actor_pairs(clips):
    """(i, j) of clips of one class by different actors, each unordered pair once."""
    return [(i, j) for i, (_, a, _) in enumerate(clips) for j, (_, b, _) in enumerate(clips)
            if i < j and a["class"] == b["class"] and a.get("actor") != b.get("actor")]


def align_pairs(clips):
    """{(i, j): Alignment} for every cross-actor pair; the costly part, done once."""
    return {(i, j): Alignment.of(clips[i][2], clips[j][2]) for i, j in cross_actor_pairs(clips)}


def consistency(clips, alignments, keys, tolerance):
    """{"all": row, "classes": {class: row}}: key poses carried both ways along each pair.

    A row has consistency and chance in % of carried key poses, and the lift in points.
    """
    sums = {}
    for (i, j), alignment in alignments.items():
        ka, kb = keys[clips[i][0]], keys[clips[j][0]]
        for al, src, dst in ((alignment, ka, kb), (alignment.reversed(), kb, ka)):
            hit, chance, n = pair_consistency(al, src, dst, tolerance, seed=i * 1000 + j)
            for group in ("all", clips[i][1]["class"]):
                acc = sums.setdefault(group, [0.0, 0.0, 0])
                acc[0] += hit
                acc[1] += chance
                acc[2] += n

    def row(acc):
        n = max(acc[2], 1)
        return {"consistency": 100 * acc[0] / n, "chance": 100 * acc[1] / n,
                "lift": 100 * (acc[0] - acc[1]) / n, "carried": acc[2]}

    return {"all": row(sums.get("all", [0, 0, 0])),
            "classes": {c: row(v) for c, v in sorted(sums.items()) if c != "all"}}


def _row(m):
    return {"recall": 100 * m.recall, "precision": 100 * m.precision, "f_measure": 100 * m.f_measure,
            "ratio": 100 * m.ratio, "hits": m.hits, "detected": m.n_detected, "truth": m.n_truth}


def clip_detections(directory, methods, name):
    """{method: key-pose frames} of one clip, read from `directory`."""
    motion = read_motion(Path(directory) / name)
    return {method: detect(motion, method).frames for method in methods}


def pair_alignment(directory, names):
    """The Alignment of two clips (a pair of names), read from `directory`."""
    return Alignment.of(*(read_motion(Path(directory) / name) for name in names))


def _in_turn(task, items, what):
    return [task(item) for item in items]


def evaluate_dir(directory, truth_path, methods, with_consistency=True, mapper=_in_turn):
    """{method: {"all", "actors", "consistency", "seed", ...}} for each method at its defaults.

    The ground truth itself is scored too (as "truth") for the consistency it reaches. The clips
    and the pairs are read and worked on one at a time, each by `mapper(task, items, what)`
    ([task(item) for item in items], or the same in worker processes).
    """
    truth, tolerance = load_truth(truth_path)
    names = sorted(truth)
    found = mapper(functools.partial(clip_detections, directory, methods), names, "clips")
    clips = [(name, truth[name], None) for name in names]  # scoring needs no motion
    pairs = cross_actor_pairs(clips) if with_consistency else []
    aligned = mapper(functools.partial(pair_alignment, directory), [(names[i], names[j]) for i, j in pairs],
                     "pairs")
    alignments = dict(zip(pairs, aligned))
    table = {}
    runs = [(m, {name: keys[m] for name, keys in zip(names, found)}) for m in methods]
    if with_consistency:
        runs.append(("truth", {name: np.asarray(e["keyposes"]) for name, e, _ in clips}))
    for method, keys in runs:
        total, by_actor = score(clips, tolerance, keys)
        table[method] = {"all": _row(total), "actors": {a: _row(m) for a, m in sorted(by_actor.items())},
                         "seed": SEED_FIGURES.get(method), "clips": len(clips), "tolerance": tolerance,
                         "pairs": len(alignments)}
        if with_consistency:
            table[method]["consistency"] = consistency(clips, alignments, keys, tolerance)
    return table


def format_table(table):
    head = (f"{'method':<10} {'Recall':>7} {'Precision':>9} {'F-measure':>9} {'Ratio':>7} "
            f"{'Consist.':>8} {'Chance':>6} {'Lift':>5}   seed R/P/F/Ratio")
    lines = [head, "-" * len(head)]
    for method, row in table.items():
        a = row["all"]
        c = row.get("consistency", {}).get("all")
        cons = f"{c['consistency']:8.1f} {c['chance']:6.1f} {c['lift']:5.1f}" if c else f"{'-':>8} {'-':>6} {'-':>5}"
        seed = "/".join(f"{v:g}" for v in row["seed"]) if row["seed"] else "-"
        lines.append(f"{method:<10} {a['recall']:7.1f} {a['precision']:9.1f} {a['f_measure']:9.1f} "
                     f"{a['ratio']:7.1f} {cons}   {seed}")
    classes = sorted({c for row in table.values() for c in row.get("consistency", {}).get("classes", {})})
    if classes:
        short = [c[:10] for c in classes]
        lines += ["", "Consistency lift over chance per class (points):",
                  f"{'method':<10} " + " ".join(f"{c:>10}" for c in short)]
        for method, row in table.items():
            lifts = row["consistency"]["classes"]
            lines.append(f"{method:<10} " + " ".join(f"{lifts[c]['lift']:10.1f}" if c in lifts else f"{'-':>10}"
                                                      for c in classes))
    any_row = next(iter(table.values()), None)
    if any_row:
        lines.append(f"({any_row['clips']} clips, ±{any_row['tolerance']} frames, one-to-one; % pooled over "
                     f"clips; consistency over {any_row['pairs']} cross-actor pairs, both ways, in points)")
    return "\n".join(lines)


def table_sections(table):
    """The evaluation as report sections: the seed's table, then consistency per class."""
    rows = []
    for method, row in table.items():
        a, c = row["all"], row.get("consistency", {}).get("all", {})
        seed = "/".join(f"{v:g}" for v in row["seed"]) if row["seed"] else ""
        rows.append([method, a["recall"], a["precision"], a["f_measure"], a["ratio"],
                     c.get("consistency", ""), c.get("chance", ""), c.get("lift", ""), seed])
    sections = ["<section><h2>Against ground truth</h2>" + report.table_html(
        ["method", "Recall %", "Precision %", "F %", "Ratio %", "Consistency %", "Chance %", "Lift",
         "seed R/P/F/Ratio"], rows) + "</section>"]
    classes = sorted({c for row in table.values() for c in row.get("consistency", {}).get("classes", {})})
    if classes:
        lift = [[m] + [row["consistency"]["classes"].get(c, {}).get("lift", "") for c in classes]
                for m, row in table.items()]
        sections.append("<section><h2>Consistency lift over chance, per class (points)</h2>"
                        + report.table_html(["method"] + classes, lift) + "</section>")
    return sections
