"""Time the detectors on one hour of 120 fps motion (432,000 frames, 31 joints).

The motion tiles `core.synth.keypose_motion` with white noise (2 mm) on every joint, and adds
12 joints (clavicles, hands, fingers, thumbs, hip joints, as a CMU skeleton has) so that it has
the 31 of a CMU or HDM05 rig. Each method runs once untraced for its time and once under
tracemalloc for its peak memory (numpy reports its buffers to tracemalloc); the motion itself
is built before tracing starts. Prints a table and exits 1 if a method misses its target.
`semantic`, the default, has no target of its own; it is timed because the Blender run of an
hour (bench_blender.py) detects with it.

    python3 bench/bench_detectors.py [--minutes 60]
"""

import argparse
import pathlib
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from core.detectors import detect  # noqa: E402
from core.motion import Motion  # noqa: E402
from core.synth import keypose_motion  # noqa: E402

FPS = 120.0
NOISE = 0.002  # metres
TARGET_SECONDS = {"energy": 0.5, "gong": 0.5, "xiao": 2.0, "assa": 30.0, "uniform": None, "semantic": None}
TARGET_PEAK_BYTES = {"assa": 2 * 1024 ** 3}
# extra joints: name, parent, offset from the parent (metres)
EXTRA_JOINTS = (
    ("LHipJoint", "Hips", (0.05, 0.0, -0.03)), ("RHipJoint", "Hips", (-0.05, 0.0, -0.03)),
    ("LeftCollar", "Chest", (0.08, 0.0, 0.12)), ("RightCollar", "Chest", (-0.08, 0.0, 0.12)),
    ("lhand", "LeftWrist", (0.06, 0.0, 0.0)), ("rhand", "RightWrist", (-0.06, 0.0, 0.0)),
    ("LFingers", "LeftWrist", (0.1, 0.0, 0.0)), ("RFingers", "RightWrist", (-0.1, 0.0, 0.0)),
    ("LThumb", "LeftWrist", (0.05, -0.03, 0.0)), ("RThumb", "RightWrist", (-0.05, -0.03, 0.0)),
    ("Chest2", "Chest", (0.0, 0.0, 0.1)), ("lowerneck", "Chest", (0.0, 0.0, 0.18)),
)


def long_motion(n_frames, seed=0):
    """A noisy 31-joint motion of `n_frames` frames, tiled from a synthetic one."""
    base, _ = keypose_motion(n_keyposes=12, fps=FPS, seed=seed)
    names, parents = list(base.names), list(base.parents)
    pos = [base.positions[:, j] for j in range(base.n_joints)]
    for name, parent, offset in EXTRA_JOINTS:
        p = names.index(parent)
        names.append(name)
        parents.append(p)
        pos.append(pos[p] + np.asarray(offset))
    clip = np.stack(pos, axis=1)
    reps = -(-n_frames // clip.shape[0])
    tiled = np.tile(clip, (reps, 1, 1))[:n_frames]
    tiled += np.random.default_rng(seed).normal(0.0, NOISE, tiled.shape)
    return Motion(tiled, names, parents, FPS, f"bench({n_frames} frames)")


def measure(motion, method):
    start = time.perf_counter()
    result = detect(motion, method)
    seconds = time.perf_counter() - start
    tracemalloc.start()
    tracemalloc.reset_peak()
    detect(motion, method)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return seconds, peak, len(result.frames)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="length of the motion (default 60)")
    args = parser.parse_args(argv)
    motion = long_motion(int(round(args.minutes * 60 * FPS)))
    print(f"motion: {motion.n_frames} frames, {motion.n_joints} joints, {FPS:g} fps, "
          f"{motion.positions.nbytes / 2 ** 20:.0f} MiB of positions")
    print(f"{'method':<8} {'seconds':>8} {'target':>7} {'peak MiB':>9} {'key poses':>10}  verdict")
    scale = args.minutes / 60.0  # targets are for one hour
    failed = []
    for method, target in TARGET_SECONDS.items():
        seconds, peak, found = measure(motion, method)
        limit = None if target is None else target * scale
        bad = (limit is not None and seconds > limit) or peak > TARGET_PEAK_BYTES.get(method, np.inf) * scale
        if bad:
            failed.append(method)
        shown = "-" if limit is None else f"{limit:.2f}"
        print(f"{method:<8} {seconds:8.2f} {shown:>7} {peak / 2 ** 20:9.0f} {found:10d}  "
              f"{'MISSED' if bad else 'ok'}")
    if failed:
        print("missed targets: " + ", ".join(failed))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
