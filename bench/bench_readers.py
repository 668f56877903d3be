"""Time the BVH and AMC readers on one hour of 120 fps mocap (432,000 frames, 31 joints).

The files are written into a temporary folder by tiling real clips of the shared mocap
(CMU 131_01 as BVH, HDM05 bd squat 001 as AMC, frames renumbered). Each is read to a Motion
(as `python -m core` and Blender read it), `--repeat` times (the best time counts: the first
run also pays for fresh memory pages). The peak memory is measured in a fresh process that
reads the file once. Prints frames/s and peak memory, and exits 1 if a reader peaks above
2 GB. It also times numpy's own text parser (np.loadtxt, the fastest numpy has) alone on the
hour's BVH rows: the floor of a reader that parses with numpy.

    python3 bench/bench_readers.py [--frames 432000] [--repeat 2]
"""

import argparse
import io
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from core.io import read_motion  # noqa: E402

TARGET_PEAK_BYTES = 2 * 1024 ** 3
BVH_CLIP = "cmu_bvh/cgspeed_max_131_01.bvh"
AMC_CLIP, ASF = "hdm05/HDM_bd_squat1Reps_001_120.amc", "hdm05/HDM_bd.asf"


def mocap_root():
    return pathlib.Path(os.environ.get("KEYPOSE_DATA") or REPO.parent / "shared" / "mocap")


def write_bvh(source, target, n_frames):
    """The clip's hierarchy with its frames repeated to `n_frames` rows."""
    text = source.read_bytes()
    header, rows = re.split(rb"(?m)^[ \t]*Frame Time:[^\n]*\n", text, maxsplit=1)
    header = re.sub(rb"Frames:[ \t]*\d+", b"Frames: %d" % n_frames, header)
    rows = rows.rstrip(b"\r\n").split(b"\n")
    with open(target, "wb") as out:
        out.write(header + b"Frame Time: .0083333\n")
        for start in range(0, n_frames, len(rows)):
            out.write(b"\n".join(rows[:n_frames - start]) + b"\n")


def write_amc(source, target, n_frames):
    """The clip's header, then its frames over and over, numbered 1 to `n_frames`."""
    text = source.read_bytes()
    first = re.search(rb"(?m)^\d+[ \t]*\r?$", text).start()
    frames = re.split(rb"(?m)^(?=\d+[ \t]*\r?$)", text[first:])
    frames = [re.sub(rb"^\d+", b"", f, count=1) for f in frames if f]
    with open(target, "wb") as out:
        out.write(text[:first])
        for start in range(0, n_frames, len(frames)):
            out.write(b"".join(b"%d" % (start + k + 1) + body
                               for k, body in enumerate(frames[:n_frames - start])))


def parse_only(path, repeat):
    """Rows per second of np.loadtxt alone on the rows of numbers of a BVH file."""
    text = path.read_bytes()
    rows = re.split(rb"(?m)^[ \t]*Frame Time:[^\n]*\n", text, maxsplit=1)[1]
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        n_rows = len(np.loadtxt(io.BytesIO(rows), ndmin=2, comments=None))
        best = min(best, time.perf_counter() - start)
    return n_rows / best


def measure(path, asf, repeat):
    """(best seconds, frames) of read_motion on `path`."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        n_frames = read_motion(path, asf=asf).n_frames
        best = min(best, time.perf_counter() - start)
    return best, n_frames


PEAK = """
import resource, sys
sys.path.insert(0, sys.argv[1])
from core.io import read_motion
read_motion(sys.argv[2], asf=sys.argv[3] if sys.argv[3] != "None" else None)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def peak_bytes(path, asf):
    """Peak resident bytes of a fresh process reading `path`."""
    done = subprocess.run([sys.executable, "-c", PEAK, str(REPO), str(path), str(asf)],
                          check=True, capture_output=True, text=True)
    return int(done.stdout.split()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=432_000)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    root = mocap_root()
    if not (root / BVH_CLIP).is_file():
        sys.exit(f"real mocap not found at {root} (set KEYPOSE_DATA)")
    failed = False
    with tempfile.TemporaryDirectory(prefix="keypose-bench-") as folder:
        jobs = (("BVH", write_bvh, root / BVH_CLIP, "hour.bvh", None),
                ("AMC", write_amc, root / AMC_CLIP, "hour.amc", root / ASF))
        print(f"{'format':8s}{'frames':>10s}{'MB':>8s}{'seconds':>10s}{'frames/s':>12s}{'peak MB':>10s}")
        for label, writer, source, name, asf in jobs:
            path = pathlib.Path(folder) / name
            writer(source, path, args.frames)
            seconds, n_frames = measure(path, asf, args.repeat)
            peak, rate = peak_bytes(path, asf), n_frames / seconds
            big = peak > TARGET_PEAK_BYTES
            failed |= big or n_frames != args.frames
            print(f"{label:8s}{n_frames:10d}{path.stat().st_size / 1e6:8.0f}{seconds:10.2f}"
                  f"{rate:12,.0f}{peak / 1e6:10.0f}{'  too big' if big else ''}")
            if label == "BVH":
                ceiling = f"np.loadtxt alone on the same rows: {parse_only(path, args.repeat):,.0f} rows/s"
            path.unlink()
    print(ceiling)
    print(f"target: peak <= {TARGET_PEAK_BYTES / 1e6:.0f} MB")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
