"""Compression: Keypose's reduction against Blender's Graph Editor Decimate and the optimal
reference, on real mocap, in Blender.

    <bpy venv>/bin/python bench/bench_compression.py [--clips N]

Run with a Python that has the `bpy` module; the extension is built and installed into a
throw-away Blender user folder, as the tests do. The clips: the first take of each HDM05 class
for each of its two actors (22 clips, our ASF/AMC importer), both CMU BVH clips (Blender's BVH
importer) and the first 1200 frames (10 s) of CMU 13_29 (our importer), all at 120 fps.
`--clips N` takes the first N of those (a quick look; the targets are for the whole set).

The error of a reduction is the joint-position error (bone heads) in cm of the reduced action
as Blender plays it, against the original, mean and max over joints and frames (the fast
sampler, exact for these rigs: no constraints or drivers). For each clip:

- ours: `api.reduce` with the key poses of the default method: key poses only (the default), and with a max
  error of 1 cm and of 2 cm; seconds are the whole call (it samples, refines, writes, and
  samples the written action to check the bound);
- Blender's Decimate (`bpy.ops.graph.decimate` in a Graph Editor area of the bpy module's window,
  on every key of every curve): mode RATIO to the total key count ours has at 1 cm and at 2 cm,
  and mode ERROR with the largest error margin whose result stays within 1 cm and 2 cm (found by
  bisection on the margin, 8 runs per bound; the seconds are those of the run that is kept);
- naive: every channel keyed on the frames ours keeps at 1 cm, automatic handles
  (`Bench.naive_keys`), to show what choosing frames alone gives;
- optimal (clips of at most 240 frames): `bench/optimal_reference.py`, the best frames by
  dynamic programming with every channel keyed on them and the same fitted curves: the fewest
  frames within 1 cm and 2 cm, and the least max error with as many frames as ours keeps.

Columns: total keys, distinct frames that carry a key, mean and max error (cm), seconds.

Targets (exit status 1 if one is missed):
1. key poses only: every key on at most 10 % of the frames (Decimate at the same key count, for
   comparison, needs most frames);
2. at the same total key count (ours at 1 and 2 cm, Decimate RATIO), our mean error is lower on
   at least 80 % of (clip, bound) pairs;
3. within the same max error (1 and 2 cm), our total keys are at most 1.5 times Decimate's
   (ERROR mode), summed over the clips;
4. ours within 1.25 times the optimal reference, on the short clips:
   (a) frames: the frames ours keeps for a bound, against the fewest that meet it and keep the
   same key poses, as ours must (they are where the motion's meaning is);
   (b) error: at the same total number of keys (the compression), our max error against the
   least the reference has, with every channel keyed on as many frames as those keys make.
   Printed as well, not targets: (a) against the reference over any frames, and (c) the max
   error of our frames keyed as the reference keys (every channel on every kept frame, the same
   fitted curves) against the least as many frames can have. (c) judges frames chosen for
   keys that are thinned afterwards as if they were not, so it flatters the reference;
5. ours at least 20 times faster than Decimate (RATIO, same keys), summed over the clips.
"""

import argparse
import importlib
import os
import pathlib
import shutil
import sys
import time

import numpy as np

sys.path[:0] = [str(pathlib.Path(__file__).resolve().parent), str(pathlib.Path(__file__).resolve().parents[1])]
from bench_blender import PACKAGE, finish, graph_editor, install_extension  # noqa: E402
from optimal_reference import OptimalReference  # noqa: E402

HDM05_CLASSES = ("depositFloorR", "elbowToKnee1RepsLelbowStart", "grabHighR", "hopBothLegs1hops",
                 "jogLeftCircle4StepsRstart", "kickLFront1Reps", "lieDownFloor",
                 "rotateArmsBothBackward1Reps", "sneak2StepsLStart", "squat1Reps", "throwBasketball")
BVH_UNITS = 0.0254 / 0.45  # metres per cgspeed BVH unit
EXCERPT_FRAMES = 1200
BOUNDS = (1.0, 2.0)
SHORT_CLIP = 240  # frames: the optimal reference runs on clips this short
MARGIN_RUNS = 8  # Decimate ERROR runs per bound, bisecting the margin
TARGET_KEYPOSE_FRAMES = 0.10
TARGET_MEAN_WINS = 0.80
TARGET_KEYS_RATIO = 1.5
TARGET_OPTIMAL_RATIO = 1.25
TARGET_SPEEDUP = 20.0


def mocap_root():
    return pathlib.Path(os.environ.get("KEYPOSE_DATA") or pathlib.Path(__file__).resolve().parents[2]
                        / "shared" / "mocap")


def clips(root):
    """(name, loader kind, path) of the clips, in order."""
    found = []
    for cls in HDM05_CLASSES:
        for actor in ("bd", "bk"):
            path = sorted((root / "hdm05").glob(f"HDM_{actor}_{cls}_*.amc"))[0]
            found.append((path.stem.replace("HDM_", "").replace("_120", ""), "amc", path))
    for path in sorted((root / "cmu_bvh").glob("*.bvh")):
        found.append((path.stem.replace("cgspeed_max_", "cmu "), "bvh", path))
    found.append((f"cmu 13_29 [1-{EXCERPT_FRAMES}]", "excerpt", root / "cmu_mocap6" / "amc" / "13_29.amc"))
    return found


def asf_of(path):
    """The skeleton of an AMC clip: None where the importer finds it beside the clip (HDM05), else
    the one in ../asf/ (CMU)."""
    if any(path.parent.glob("*.asf")):
        return None
    return next(iter(sorted((path.parent.parent / "asf").glob("*.asf"))), None)


class Bench:
    def __init__(self, bpy, modules):
        self.bpy = bpy
        self.api, self.actions, self.writing = (modules[k] for k in ("api", "actions", "writing"))
        self.importer, self.compression = modules["importer"], modules["compression"]
        self.sampling = modules["sampling"]

    # -- the scene

    def load(self, kind, path):
        bpy = self.bpy
        bpy.ops.wm.read_homefile(use_empty=True)
        if kind == "bvh":
            bpy.ops.import_anim.bvh(filepath=str(path), global_scale=BVH_UNITS, update_scene_fps=True,
                                    update_scene_duration=True)
            obj = bpy.context.active_object
        else:
            asf = asf_of(path)
            obj, _ = self.importer.import_amc(bpy.context, str(path), None if asf is None else str(asf))
        if kind == "excerpt":
            self.trim(obj, EXCERPT_FRAMES)
        return obj

    def trim(self, obj, last_frame):
        """Drop every key after `last_frame` (the keys are one per frame, linear)."""
        for fc in self.fcurves(obj):
            co = self.sampling.read_co(fc)
            keep = co[co[:, 0] <= last_frame]
            fc.keyframe_points.clear()
            self.writing.rekey(fc, keep[:, 0], keep[:, 1], interpolation='LINEAR')

    def fcurves(self, obj):
        return self.actions.action_fcurves(*self.actions.object_action(obj))

    def measure(self, obj, original, first, last, seconds):
        """keys, frames, mean_cm, max_cm, seconds of what `obj` plays now."""
        fcurves = self.fcurves(obj)
        frames = set()
        for fc in fcurves:
            frames.update(np.round(self.sampling.read_co(fc)[:, 0]).astype(int).tolist())
        played = self.api.sample(obj, first, last, exact=False)
        error = np.linalg.norm(played.positions - original.positions, axis=2) * 100.0
        return {"keys": self.writing.key_count(fcurves), "frames": len(frames), "mean": float(error.mean()),
                "max": float(error.max()), "seconds": seconds}

    def on_a_copy(self, obj, source, run):
        """Run `run()` on a copy of `source` that `obj` plays; (its result, seconds); then the copy goes."""
        slot = self.actions.object_action(obj)[1]
        copy = source.copy()
        self.actions.assign_action(obj, copy, slot)
        start = time.perf_counter()
        result = run()
        seconds = time.perf_counter() - start
        return copy, result, seconds

    def restore(self, obj, source, copy):
        self.actions.assign_action(obj, source, self.actions.object_action(obj)[1])
        self.bpy.data.actions.remove(copy)

    # -- the methods

    def ours(self, obj, source, keyposes, original, first, last, **kwargs):
        def run():
            return self.api.reduce(obj, keyposes, in_place=True, **kwargs)

        copy, report, seconds = self.on_a_copy(obj, source, run)
        row = self.measure(obj, original, first, last, seconds)
        row["frames_kept"] = report["frames_kept"]
        self.restore(obj, source, copy)
        return row

    def decimate(self, obj, source, original, first, last, **kwargs):
        bpy = self.bpy

        def run():
            with bpy.context.temp_override(**graph_editor(bpy)):
                bpy.ops.graph.select_all(action='SELECT')
                assert bpy.ops.graph.decimate(**kwargs) == {'FINISHED'}

        copy, _, seconds = self.on_a_copy(obj, source, run)
        row = self.measure(obj, original, first, last, seconds)
        self.restore(obj, source, copy)
        return row

    def decimate_to_bound(self, obj, source, original, first, last, bound):
        """Decimate ERROR with the largest margin (of MARGIN_RUNS bisection steps, on a log scale)
        whose max error stays within `bound`."""
        low, high = 1e-6, 1.0  # margins: within the bound / not (checked below)
        best = self.decimate(obj, source, original, first, last, mode='ERROR', remove_error_margin=low)
        for _ in range(MARGIN_RUNS):
            margin = float(np.sqrt(low * high))
            row = self.decimate(obj, source, original, first, last, mode='ERROR', remove_error_margin=margin)
            if row["max"] <= bound:
                low, best = margin, row
            else:
                high = margin
        best["margin"] = low
        return best

    def naive_keys(self, obj, frames):
        """Key every animated F-curve on exactly `frames` (sorted, whole frames), with the values
        the curves have there now and automatic handles: the naive reduction."""
        frames = np.asarray(frames, dtype=np.int64)
        first, last = int(frames[0]), int(frames[-1])
        animated = [fc for fc in self.fcurves(obj) if len(fc.keyframe_points)]
        values = self.sampling.continuous_samples(animated, np.arange(first, last + 1))[frames - first]
        for fc, column in zip(animated, values.T, strict=True):
            self.writing.rekey(fc, frames, column)

    def naive(self, obj, source, original, first, last, frames):
        copy, _, seconds = self.on_a_copy(obj, source, lambda: self.naive_keys(obj, frames))
        row = self.measure(obj, original, first, last, seconds)
        self.restore(obj, source, copy)
        return row

    def optimal(self, obj, first, last, ours, keyposes):
        """The optimal reference: any frames, and frames that keep the key poses (as ours must)."""
        whole_frames = self.compression.subframes.Timeline(first, 1, last - first + 1)
        _, channels = self.compression.read_channels(obj, whole_frames)
        start = time.perf_counter()
        reference = OptimalReference(channels.values, channels.positions)
        rows = {"seconds": time.perf_counter() - start}
        for bound in BOUNDS:
            kept = [f - first for f in ours[bound]["frames_kept"]]
            k = len(kept)
            same_keys = max(2, ours[bound]["keys"] // channels.values.shape[1])  # frames of every channel
            rows[bound] = {"k": k, "ours_cm": reference.error_cm(kept),  # our frames, keyed as the reference keys
                           "same_keys": same_keys,
                           "same_keys_cm": reference.error_cm(reference.frames(same_keys, "max"))}
            for name, required in (("any", ()), ("keyposes", keyposes.frames)):
                fewest = reference.fewest(bound, required)
                rows[bound][name] = {"fewest": len(fewest), "fewest_cm": reference.error_cm(fewest),
                                     "at_k_cm": reference.error_cm(reference.frames(k, "max", required))}
        return rows

    def clip(self, kind, path):
        obj = self.load(kind, path)
        source = obj.animation_data.action
        source.use_fake_user = True
        first, last = self.api.frame_range(obj)
        original = self.api.sample(obj, first, last, exact=False)
        keyposes = self.api.detect(obj)
        result = {"T": last - first + 1, "channels": len(self.fcurves(obj)),
                  "keys": self.writing.key_count(self.fcurves(obj))}
        result["keyposes"] = self.ours(obj, source, keyposes, original, first, last)
        result["ours"] = {b: self.ours(obj, source, keyposes, original, first, last, max_error_cm=b)
                          for b in BOUNDS}
        result["ratio"] = {b: self.decimate(obj, source, original, first, last, mode='RATIO',
                                            factor=1.0 - result["ours"][b]["keys"] / result["keys"])
                           for b in BOUNDS}
        result["error"] = {b: self.decimate_to_bound(obj, source, original, first, last, b) for b in BOUNDS}
        result["naive"] = self.naive(obj, source, original, first, last, result["ours"][1.0]["frames_kept"])
        if result["T"] <= SHORT_CLIP:
            result["optimal"] = self.optimal(obj, first, last, result["ours"], keyposes)
        return result


def row_text(name, row):
    return (f"  {name:<30} {row['keys']:>7} {row['frames']:>6} {row['mean']:>7.3f} {row['max']:>7.2f} "
            f"{row['seconds']:>8.3f}")


HEADER = f"  {'':<30} {'keys':>7} {'frames':>6} {'mean cm':>7} {'max cm':>7} {'seconds':>8}"


def print_clip(name, r):
    """The clip's rows of the table."""
    print(f"{name}: {r['T']} frames, {r['channels']} curves, {r['keys']} keys")
    print(row_text("ours, key poses only", r["keyposes"]))
    for b in BOUNDS:
        print(row_text(f"ours, max {b:g} cm", r["ours"][b]))
        print(row_text("Decimate RATIO, ours' keys", r["ratio"][b]))
        print(row_text(f"Decimate ERROR {r['error'][b]['margin']:.2g} (≤{b:g})", r["error"][b]))
    print(row_text("naive, ours' 1 cm frames", r["naive"]))
    for b in BOUNDS if "optimal" in r else ():
        for name, label in (("any", "any frames"), ("keyposes", "with the key poses")):
            o, k = r["optimal"][b][name], r["optimal"][b]["k"]
            print(f"  optimal ≤{b:g} cm, {label}: fewest {o['fewest']} frames "
                  f"(max {o['fewest_cm'][1]:.2f} cm); best {k} (as many as ours): max {o['at_k_cm'][1]:.2f} cm "
                  f"against ours' {r['optimal'][b]['ours_cm'][1]:.2f} cm, keyed alike")
        o = r["optimal"][b]
        print(f"  optimal at ours' {r['ours'][b]['keys']} keys ({o['same_keys']} frames of every channel): "
              f"max {o['same_keys_cm'][1]:.2f} cm, mean {o['same_keys_cm'][0]:.3f} cm")
    sys.stdout.flush()


def report(results):
    """Print the targets; the names of those missed."""
    rs = list(results.values())
    keypose_share = [r["keyposes"]["frames"] / r["T"] for r in rs]
    ratio_share = [r["ratio"][1.0]["frames"] / r["T"] for r in rs]
    wins = [r["ours"][b]["mean"] < r["ratio"][b]["mean"] for r in rs for b in BOUNDS]
    keys_ratio = {b: sum(r["ours"][b]["keys"] for r in rs) / sum(r["error"][b]["keys"] for r in rs)
                  for b in BOUNDS}
    short = [r for r in rs if "optimal" in r]

    def optimal_ratios(name):
        frames = [r["optimal"][b]["k"] / r["optimal"][b][name]["fewest"] for r in short for b in BOUNDS]
        error = [r["optimal"][b]["ours_cm"][1] / r["optimal"][b][name]["at_k_cm"][1] for r in short for b in BOUNDS]
        return frames, error

    def optimal_check(label, ratios):
        ok = bool(short) and max(ratios) <= TARGET_OPTIMAL_RATIO
        detail = (f"{len(short)} short clips: median {np.median(ratios):.2f}×, worst {max(ratios):.2f}×"
                  if short else "no short clip")
        return label, ok, detail

    frames_ratio, error_ratio = optimal_ratios("any")
    frames_kp, error_kp = optimal_ratios("keyposes")
    same_keys_ratio = [r["ours"][b]["max"] / r["optimal"][b]["same_keys_cm"][1] for r in short for b in BOUNDS]
    speedup = (sum(r["ratio"][b]["seconds"] for r in rs for b in BOUNDS)
               / sum(r["ours"][b]["seconds"] for r in rs for b in BOUNDS))
    checks = [
        ("key poses only: keys on ≤ 10 % of frames", max(keypose_share) <= TARGET_KEYPOSE_FRAMES,
         f"ours at most {max(keypose_share):.1%} of frames (median {np.median(keypose_share):.1%}); Decimate "
         f"RATIO at ours' 1 cm keys: median {np.median(ratio_share):.0%} of frames"),
        ("same keys: our mean error lower on ≥ 80 %", np.mean(wins) >= TARGET_MEAN_WINS,
         f"{sum(wins)} of {len(wins)} (clip, bound) pairs ({np.mean(wins):.0%})"),
        ("same bound: our keys ≤ 1.5 × Decimate's", max(keys_ratio.values()) <= TARGET_KEYS_RATIO,
         ", ".join(f"{b:g} cm: {v:.2f}×" for b, v in keys_ratio.items())),
        optimal_check("optimal (a): our frames ≤ 1.25 × the fewest that keep the key poses", frames_kp),
        optimal_check("optimal (b): at the same total keys, our max error ≤ 1.25 × the reference's",
                      same_keys_ratio),
        ("≥ 20 × faster than Decimate", speedup >= TARGET_SPEEDUP, f"{speedup:.1f}×"),
    ]
    print()
    for name, ok, detail in checks:
        print(f"{'met ' if ok else 'MISSED'}  {name}: {detail}")
    for label, ratios in (("(a) frames, against the reference over any frames", frames_ratio),
                          ("(c) our frames keyed as the reference keys, max error against the best as many "
                           "keeping the key poses", error_kp),
                          ("(c) the same against the best as many over any frames", error_ratio)) if short else ():
        print(f"        {label}: median {np.median(ratios):.2f}×, worst {max(ratios):.2f}×")
    return [name for name, ok, _ in checks if not ok]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clips", type=int, help="only the first N clips (a quick look)")
    args = parser.parse_args()
    root = mocap_root()
    if not (root / "hdm05").is_dir():
        sys.exit(f"bench_compression: no mocap at {root} (set KEYPOSE_DATA)")
    bpy, user, _ = install_extension()
    names = {"api": "keypose_addon.api", "actions": "keypose_addon.actions",
             "writing": "keypose_addon.writing", "importer": "keypose_addon.importer",
             "compression": "keypose_addon.compression", "sampling": "keypose_addon.sampling"}
    bench = Bench(bpy, {k: importlib.import_module(f"{PACKAGE}.{v}") for k, v in names.items()})
    results = {}
    print(f"Blender {bpy.app.version_string}, numpy {np.__version__}")
    print(HEADER)
    try:
        for name, kind, path in clips(root)[:args.clips]:
            results[name] = bench.clip(kind, path)
            print_clip(name, results[name])
    finally:
        shutil.rmtree(user, ignore_errors=True)
    print(f"\n{len(results)} clips")
    finish(report(results))


if __name__ == "__main__":
    main()
