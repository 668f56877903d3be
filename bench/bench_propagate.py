"""Carrying key poses between HDM05 takes of one class by different actors, and its speed.

For every pair of takes of one class by actors bd and bk in ../shared/mocap/hdm05, the key poses
of one (its ground truth, or the `semantic` detector's own) are carried onto the other by
`core.propagate` and scored against the other's ground truth (±10 frames, one to one; counts
pooled over pairs, as `python -m core evaluate` pools clips). Reported per direction: the
alignment's parameters were chosen on bd -> bk, so bk -> bd is the held-out direction.

The warning threshold (`SAME_MOVEMENT_COST`) is checked on every bd x bk pair: how many pairs of
one class it warns about, and how many pairs of different classes it lets pass, on the half of
the classes it was chosen on (the 1st, 3rd, ... in alphabetical order) and on the other half.

Last, two one-minute takes at 120 fps (core.synth, different timing) are aligned; the time is
the best of three. Exits 1 if F (ground truth, both directions) < 80 or the alignment takes >= 1 s.

    python3 bench/bench_propagate.py [--data ../shared/mocap]
"""

import argparse
import os
import pathlib
import sys
import time
import tracemalloc

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from core import synth  # noqa: E402
from core.detectors import detect  # noqa: E402
from core.evaluate import cross_actor_pairs, load_clips  # noqa: E402
from core.metrics import Match, match  # noqa: E402
from core.propagate import SAME_MOVEMENT_COST, Alignment, propagate  # noqa: E402

F_GOAL = 80.0
SECONDS_GOAL = 1.0


def carried_scores(clips, alignments, keys, tolerance):
    """{direction: Match} and {class: Match} of `keys` ({clip: frames}) carried along each pair,
    and {direction: (key poses reported unmatched, how many of them would have hit if carried)}."""
    by_direction, by_class, unmatched = {}, {}, {}
    for (i, j), alignment in alignments.items():
        for al, src, dst in ((alignment, i, j), (alignment.reversed(), j, i)):
            (name, entry, motion), (_, target_entry, target) = clips[src], clips[dst]
            result = propagate(motion, keys[name], target, alignment=al)
            m = match(result.frames, target_entry["keyposes"], tolerance)
            direction = f"{entry['actor']} -> {target_entry['actor']}"
            lost_hits = match(al.carry(result.unmatched), target_entry["keyposes"], tolerance).hits
            n, hits = unmatched.get(direction, (0, 0))
            unmatched[direction] = (n + len(result.unmatched), hits + lost_hits)
            by_direction[direction] = by_direction.get(direction, Match(0, 0, 0)) + m
            by_class[entry["class"]] = by_class.get(entry["class"], Match(0, 0, 0)) + m
    return by_direction, by_class, unmatched


def warning_rates(clips):
    """{half: (same-class pairs warned %, different-class pairs passed %, counts)} over bd x bk."""
    classes = sorted({e["class"] for _, e, _ in clips})
    halves = {"chosen on": set(classes[0::2]), "held out": set(classes[1::2])}
    costs = {h: ([], []) for h in halves}
    for _, a, ma in clips:
        for _, b, mb in clips:
            if a["actor"] != "bd" or b["actor"] != "bk":
                continue
            for half, members in halves.items():
                if a["class"] in members and b["class"] in members:
                    costs[half][a["class"] != b["class"]].append(Alignment.of(ma, mb).cost)
    rates = {}
    for half, (same, other) in costs.items():
        same, other = np.array(same), np.array(other)
        rates[half] = (100 * (same > SAME_MOVEMENT_COST).mean(), 100 * (other <= SAME_MOVEMENT_COST).mean(),
                       len(same), len(other))
    return rates


def minute_alignment():
    """(best seconds of three, peak MiB) to align two one-minute 120 fps takes, and their cost."""
    a, _ = synth.keypose_motion(n_keyposes=36, seed=1)
    b, _ = synth.keypose_motion(n_keyposes=36, seed=1, swing_s=1.1, rest_s=0.6)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        alignment = Alignment.of(a, b)
        best = min(best, time.perf_counter() - start)
    tracemalloc.start()
    Alignment.of(a, b)
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    return best, peak, alignment.cost, a.n_frames / a.fps, b.n_frames / b.fps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("KEYPOSE_DATA") or REPO.parent / "shared" / "mocap")
    args = ap.parse_args()
    hdm = pathlib.Path(args.data) / "hdm05"
    clips, tolerance = load_clips(hdm, hdm / "keyposes.json")
    pairs = cross_actor_pairs(clips)
    alignments = {(i, j): Alignment.of(clips[i][2], clips[j][2]) for i, j in pairs}
    truth = {name: entry["keyposes"] for name, entry, _ in clips}
    semantic = {name: detect(motion, "semantic").frames for name, _, motion in clips}
    print(f"{len(pairs)} pairs of takes of one class by different actors, carried both ways, ±{tolerance} frames")
    print(f"{'reference key poses':<22} {'direction':<10} {'Recall':>7} {'Precision':>9} {'F':>6} {'hits':>5} "
          f"{'carried':>7} {'truth':>6}")
    per_class, unmatched, overall = {}, {}, None
    for label, keys in (("ground truth", truth), ("semantic detector", semantic)):
        by_direction, per_class[label], unmatched[label] = carried_scores(clips, alignments, keys, tolerance)
        by_direction["both"] = sum(by_direction.values(), Match(0, 0, 0))
        overall = overall or by_direction["both"]
        for direction, m in by_direction.items():
            print(f"{label:<22} {direction:<10} {100 * m.recall:7.1f} {100 * m.precision:9.1f} "
                  f"{100 * m.f_measure:6.1f} {m.hits:5d} {m.n_detected:7d} {m.n_truth:6d}")
    print("\nKey poses reported unmatched (outside the target), and how many would have hit if carried:")
    for label, rows in unmatched.items():
        print(f"  {label:<22} " + "; ".join(f"{d} {n} ({hits} would hit)" for d, (n, hits) in rows.items()))
    print("\nF per class (%):")
    for cls in sorted(per_class["ground truth"]):
        print(f"  {cls:<30} truth {100 * per_class['ground truth'][cls].f_measure:5.1f}   "
              f"semantic {100 * per_class['semantic detector'][cls].f_measure:5.1f}")
    print(f"\nWarning above cost {SAME_MOVEMENT_COST:g}, every bd x bk pair within one half of the classes:")
    for half, (warned, passed, n_same, n_other) in warning_rates(clips).items():
        print(f"  {half:<10} same class warned {warned:5.1f} % of {n_same}; "
              f"different classes not warned {passed:5.1f} % of {n_other}")
    seconds, peak, cost, da, db = minute_alignment()
    print(f"\nAligning two takes of {da:.0f} s and {db:.0f} s at 120 fps: {seconds:.3f} s (best of 3), "
          f"peak {peak:.1f} MiB, cost {cost:.2f}")
    ok = 100 * overall.f_measure >= F_GOAL and seconds < SECONDS_GOAL
    print("OK" if ok else f"FAILED: goal F >= {F_GOAL:g} and < {SECONDS_GOAL:g} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
