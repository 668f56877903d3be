"""Keypose in Blender: the fast sampler against `frame_set`, one hour of 120 fps mocap end to
end, and our reduce against Blender's Graph Editor Decimate.

    <bpy venv>/bin/python bench/bench_blender.py [--frames 432000]

Run with a Python that has the `bpy` module. The extension is built and installed into a
throw-away Blender user folder, as the tests do. Measured in one run:

1. sampling CMU 131_01 (Blender's BVH importer, 994 frames, 31 bones): `api.sample(exact=True)`
   (frame_set per frame) against `exact=False` (the action's F-curves and the armature's forward
   kinematics in numpy), each timed best of several runs, and how far apart they are; and the
   time to read the action's keys alone (as the sampler reads them), the floor of any sampler from
   the action;
2. `api.reduce` against `bpy.ops.graph.decimate` (RATIO, to the same number of keys, run in a
   Graph Editor area of the bpy module's window) on the same 131_01 action;
3. the clip's keys tiled (bulk foreach_set) to `--frames` frames, one key per frame and channel,
   then `api.detect` + `api.add_markers` + `api.reduce` timed end to end, and the process's peak
   memory (ru_maxrss). The reduce writes a new action, as it does by default, which holds only
   the reduced keys (the hour's own keys are 3 GB of Blender's keyframes, most of the peak).

Prints a table; exits 1 if a target is missed.
"""

import argparse
import importlib
import os
import pathlib
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = "bl_ext.user_default.keypose"
CLIP = "cmu_bvh/cgspeed_max_131_01.bvh"
CLIP_UNITS = 0.0254 / 0.45  # metres per cgspeed BVH unit
TARGET_SAMPLER_RATIO = 100.0
TARGET_HOUR_SECONDS = 15.0
TARGET_PEAK_BYTES = 4 * 10 ** 9  # 4 GB (3.73 GiB), the stricter reading
TARGET_DECIMATE_RATIO = 20.0


def mocap_root():
    return pathlib.Path(os.environ.get("KEYPOSE_DATA") or REPO.parent / "shared" / "mocap")


def install_extension():
    """The installed extension's modules (bpy is imported here, after its user folder is set)."""
    user = tempfile.mkdtemp(prefix="keypose-bench-")
    os.environ["BLENDER_USER_RESOURCES"] = user
    built = subprocess.run([sys.executable, str(REPO / "scripts" / "build.py"), "--output-dir", user],
                           capture_output=True, text=True, check=True)
    import bpy

    result = bpy.ops.extensions.package_install_files(filepath=built.stdout.strip().splitlines()[-1],
                                                      repo="user_default", enable_on_install=True)
    assert result == {'FINISHED'}, result
    return bpy, user, {name: importlib.import_module(f"{PACKAGE}.{name}")
                       for name in ("keypose_addon.api", "keypose_addon.actions", "keypose_addon.writing")}


def best_time(run, repeat):
    """The fastest of `repeat` runs (the others pay for other processes and cold caches)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def import_clip(bpy, path):
    bpy.ops.wm.read_homefile(use_empty=True)  # keeps the preferences, so the extension stays on
    result = bpy.ops.import_anim.bvh(filepath=str(path), global_scale=CLIP_UNITS, update_scene_fps=True,
                                     update_scene_duration=True)
    assert result == {'FINISHED'}, result
    return bpy.context.active_object


def bench_sampler(bpy, kp, path):
    api = kp["keypose_addon.api"]
    obj = import_clip(bpy, path)
    start, end = api.frame_range(obj)
    exact = api.sample(obj, start, end, exact=True)
    fast = api.sample(obj, start, end, exact=False)
    height = np.ptp(exact.positions.reshape(-1, 3), axis=0).max()
    error = np.abs(fast.positions - exact.positions).max() / height
    exact_s = best_time(lambda: api.sample(obj, start, end, exact=True), 3)
    fast_s = best_time(lambda: api.sample(obj, start, end, exact=False), 15)
    actions = kp["keypose_addon.actions"]
    fcurves = actions.action_fcurves(*actions.object_action(obj))

    read_co = importlib.import_module(f"{PACKAGE}.keypose_addon.sampling").read_co

    def read_keys():  # what any sampler from the action must do at least: read every key (as ours does)
        for fc in fcurves:
            read_co(fc)
    keys_s = best_time(read_keys, 15)
    return {"frames": end - start + 1, "exact_s": exact_s, "fast_s": fast_s, "keys_s": keys_s,
            "n_keys": sum(len(fc.keyframe_points) for fc in fcurves), "error": error}


def graph_editor(bpy):
    """(window, screen, area, region) of a Graph Editor: the window's biggest area turned into one."""
    window = bpy.context.window_manager.windows[0]
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    area.ui_type = 'FCURVES'
    area.spaces.active.dopesheet.show_only_selected = False
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return {"window": window, "screen": window.screen, "area": area, "region": region}


def bench_decimate(bpy, kp, path):
    api, actions, writing = kp["keypose_addon.api"], kp["keypose_addon.actions"], kp["keypose_addon.writing"]
    obj = import_clip(bpy, path)
    action, slot = actions.object_action(obj)
    keyposes = api.detect(obj)
    ours_s = time.perf_counter()
    report = api.reduce(obj, keyposes)
    ours_s = time.perf_counter() - ours_s
    actions.assign_action(obj, action, slot)  # Blender's decimate works on the original
    keep = report["keys_after"] / report["keys_before"]
    with bpy.context.temp_override(**graph_editor(bpy)):
        assert bpy.ops.graph.decimate.poll(), "no Graph Editor context for bpy.ops.graph.decimate"
        bpy.ops.graph.select_all(action='SELECT')
        blender_s = time.perf_counter()
        assert bpy.ops.graph.decimate(mode='RATIO', factor=1.0 - keep) == {'FINISHED'}
        blender_s = time.perf_counter() - blender_s
    return {"ours_s": ours_s, "blender_s": blender_s, "keys_before": report["keys_before"],
            "ours_keys": report["keys_after"],
            "blender_keys": writing.key_count(actions.action_fcurves(action, slot)),
            "ours_max_cm": report["max_error_cm"]}


def tile_action(kp, obj, n_frames):
    """Every F-curve of `obj`'s action keyed on frames 1..n_frames with its clip repeated."""
    actions = kp["keypose_addon.actions"]
    frames = np.arange(1, n_frames + 1, dtype=np.float32)
    for fc in actions.action_fcurves(*actions.object_action(obj)):
        points = fc.keyframe_points
        co = np.empty(2 * len(points), dtype=np.float32)
        points.foreach_get("co", co)
        ipo = np.empty(len(points), dtype=np.int32)
        points.foreach_get("interpolation", ipo)
        values = np.resize(co[1::2], n_frames)
        points.clear()
        points.add(n_frames)
        tiled = np.empty((n_frames, 2), dtype=np.float32)
        tiled[:, 0], tiled[:, 1] = frames, values
        for name in ("co", "handle_left", "handle_right"):
            points.foreach_set(name, tiled.ravel())
        points.foreach_set("interpolation", np.resize(ipo, n_frames))
        fc.update()


def bench_hour(bpy, kp, path, n_frames):
    api, actions, writing = kp["keypose_addon.api"], kp["keypose_addon.actions"], kp["keypose_addon.writing"]
    obj = import_clip(bpy, path)
    build_s = time.perf_counter()
    tile_action(kp, obj, n_frames)
    bpy.context.scene.frame_end = n_frames
    build_s = time.perf_counter() - build_s
    keys = writing.key_count(actions.action_fcurves(*actions.object_action(obj)))
    sample_s = best_time(lambda: api.sample(obj, 1, n_frames, exact=False), 1)
    steps = {"sample_s": sample_s, "error": None, "warnings": [], "max_cm": float("nan")}
    start = time.perf_counter()
    keyposes = api.detect(obj, frame_start=1, frame_end=n_frames)
    steps["detect_s"] = time.perf_counter() - start
    api.add_markers(obj, keyposes)
    steps["markers_s"] = time.perf_counter() - start - steps["detect_s"]
    try:
        report = api.reduce(obj, keyposes)
        steps["warnings"], steps["max_cm"] = report["warnings"], report["max_error_cm"]
    except Exception as error:  # reported as a missed target, with what went wrong
        steps["error"] = f"{type(error).__name__}: {error}"
    total = time.perf_counter() - start
    steps["reduce_s"] = total - steps["detect_s"] - steps["markers_s"]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kilobytes on Linux
    return {"frames": n_frames, "keys": keys, "build_s": build_s, "total_s": total, "peak": peak,
            "keyposes": len(keyposes.frames), **steps, "warnings": keyposes.warnings + steps["warnings"]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=432_000,
                        help="frames of the long action (one hour at 120 fps)")
    args = parser.parse_args()
    path = mocap_root() / CLIP
    if not path.is_file():
        sys.exit(f"bench_blender: {path} not found (set KEYPOSE_DATA)")
    bpy, user, kp = install_extension()
    try:
        sampler = bench_sampler(bpy, kp, path)
        decimate = bench_decimate(bpy, kp, path)
        hour = bench_hour(bpy, kp, path, args.frames)
    finally:
        shutil.rmtree(user, ignore_errors=True)
    sampler_ratio = sampler["exact_s"] / sampler["fast_s"]
    decimate_ratio = decimate["blender_s"] / decimate["ours_s"]
    rows = [
        (f"sample 131_01 ({sampler['frames']} frames), frame_set", f"{sampler['exact_s'] * 1e3:.1f} ms", ""),
        ("sample 131_01, fast (max difference "
         f"{sampler['error']:.1e} of height)", f"{sampler['fast_s'] * 1e3:.2f} ms",
         f"{sampler_ratio:.0f}× (target ≥ {TARGET_SAMPLER_RATIO:.0f}×)"),
        (f"  of which reading its {sampler['n_keys']} keys (as the sampler does: the least any "
         "sampler from the action does)", f"{sampler['keys_s'] * 1e3:.2f} ms",
         f"at most {sampler['exact_s'] / sampler['keys_s']:.0f}× for any such sampler"),
        (f"reduce 131_01: ours ({decimate['keys_before']} → {decimate['ours_keys']} keys, "
         f"max {decimate['ours_max_cm']:.1f} cm)", f"{decimate['ours_s'] * 1e3:.0f} ms", ""),
        (f"reduce 131_01: Blender's Decimate (→ {decimate['blender_keys']} keys)",
         f"{decimate['blender_s'] * 1e3:.0f} ms",
         f"{decimate_ratio:.0f}× (target ≥ {TARGET_DECIMATE_RATIO:.0f}×)"),
        (f"build {hour['frames']} frames ({hour['keys']} keys, not timed below)",
         f"{hour['build_s']:.1f} s", ""),
        ("sample the long action (fast sampler alone)", f"{hour['sample_s']:.1f} s", ""),
        (f"detect ({hour['keyposes']} key poses; samples it again)", f"{hour['detect_s']:.1f} s", ""),
        ("markers", f"{hour['markers_s']:.2f} s", ""),
        (f"reduce (max {hour['max_cm']:.1f} cm)", f"{hour['reduce_s']:.1f} s",
         f"FAILED {hour['error'][:200]}" if hour["error"] else ""),
        ("detect + markers + reduce", f"{hour['total_s']:.1f} s", f"target < {TARGET_HOUR_SECONDS:.0f} s"),
        ("peak memory (ru_maxrss)", f"{hour['peak'] / 1e9:.2f} GB",
         f"target < {TARGET_PEAK_BYTES / 1e9:.0f} GB ({hour['peak'] / 1024 ** 3:.2f} GiB)"),
    ]
    width = max(len(r[0]) for r in rows)
    import bpy as blender
    print(f"Blender {blender.app.version_string}, numpy {np.__version__}, {os.cpu_count()} CPUs")
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:>10}  {note}")
    for warning in hour["warnings"]:
        print("warning:", warning)
    missed = [name for name, ok in (
        ("sampler ratio", sampler_ratio >= TARGET_SAMPLER_RATIO),
        ("fast sampler exact", sampler["error"] <= 1e-5),
        ("one hour end to end", hour["total_s"] < TARGET_HOUR_SECONDS and not hour["error"]),
        ("peak memory", hour["peak"] < TARGET_PEAK_BYTES),
        ("reduce vs decimate", decimate_ratio >= TARGET_DECIMATE_RATIO),
    ) if not ok]
    finish(missed)


def finish(missed):
    """Say which targets were missed, and exit 1 if any was."""
    if missed:
        print("MISSED:", "; ".join(missed))
        sys.exit(1)
    print("all targets met")


if __name__ == "__main__":
    main()
