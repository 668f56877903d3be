"""A mocap library on every core, and on a Dask cluster: HDM05's takes (read in place) through
`python -m core detect` and the batch job, one after another (--jobs 1) against two processes
(--jobs 2: the command's own and a worker) and a two-worker Dask LocalCluster on the loopback
address (--scheduler).

    <bpy venv>/bin/python bench/bench_library.py [--times 4] [--batch-clips 127] [--rounds 3]

Run with a Python that has the `bpy` module and dask[distributed]. Each command is run as a user
runs it, a fresh process timed from start to end (worker start-up included), the three ways side
by side in every round; the best round of each counts. The CPU seconds of --jobs 1 and 2 (the
command and its workers) show what starting the workers costs, whatever else loads the machine.
The cluster is started before the timing, as a cluster already runs. The ceiling column is what
two CPUs give at the moment: the takes split in two halves, each a --jobs 1 run, both at once
(on this shared machine two busy processes sometimes each run far slower than one alone).

`detect` runs twice: over the 127 takes, and over a library of --times as many (the 127 listed
that many times over), as a command's start-up is paid once however many files it has. The
targets are checked on the library rows: `detect` over the larger library, the batch job over
every take (it marks and reduces each, --markers --reduce, the extension installed into a
throw-away Blender user folder, as the tests do). Prints a table; exits 1 if a target is missed.
"""

import argparse
import logging
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
TARGET_JOBS = 1.6  # --jobs 2 against --jobs 1 on two cores
TARGET_DASK = 1.4  # two Dask workers against --jobs 1


def mocap_root():
    return pathlib.Path(os.environ.get("KEYPOSE_DATA") or REPO.parent / "shared" / "mocap")


def install_extension():
    """A throw-away Blender user folder with the extension built and installed; its path."""
    user = tempfile.mkdtemp(prefix="keypose-bench-library-")
    env = dict(os.environ, BLENDER_USER_RESOURCES=user)
    built = subprocess.run([sys.executable, str(REPO / "scripts" / "build.py"), "--output-dir", user],
                           capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
    code = (f"import bpy; r = bpy.ops.extensions.package_install_files(filepath={built!r}, "
            "repo='user_default', enable_on_install=True); assert r == {'FINISHED'}")
    subprocess.run([sys.executable, "-c", code], capture_output=True, check=True, env=env)
    return user


def timed(command):
    """Wall seconds, CPU seconds of the command and its worker processes (not a cluster's), stdout."""
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=REPO)
    seconds, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"bench: {' '.join(command[:4])} ... failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, done.stdout


def timed_together(commands):
    """Wall seconds of the commands run at once, until the last ends."""
    start = time.perf_counter()
    jobs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO) for c in commands]
    if any(job.wait() != 0 for job in jobs):
        sys.exit(f"bench: {' '.join(commands[0][:4])} ... failed")
    return time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", type=int, help="takes for python -m core detect (default: all, 127)")
    ap.add_argument("--times", type=int, default=4, help="the library for detect: the takes this many times over")
    ap.add_argument("--batch-clips", type=int, help="takes for the batch job (default: all)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the three ways (the best counts)")
    args = ap.parse_args()
    import distributed

    takes = sorted(str(p) for p in (mocap_root() / "hdm05").glob("*.amc"))
    args.clips, args.batch_clips = args.clips or len(takes), args.batch_clips or len(takes)
    if len(takes) < max(args.clips, args.batch_clips, 40):
        sys.exit(f"bench: {len(takes)} HDM05 takes in {mocap_root() / 'hdm05'}, fewer than asked for")
    os.environ["BLENDER_USER_RESOURCES"] = install_extension()  # for the cluster's workers too
    sys.path.insert(0, str(REPO))  # the cluster's workers import `core`, as in the folder a user runs it
    def detect(chosen):
        return [sys.executable, "-m", "core", "detect", *chosen, "--json"]

    def batch(chosen):
        return [sys.executable, str(REPO / "keypose_addon" / "batch.py"), "--",
                *[a for take in chosen for a in ("--input", take)], "--markers", "--reduce"]

    library = f"detect, takes x{args.times}"
    rows = {"python -m core detect": (detect, takes[:args.clips]), library: (detect, takes[:args.clips] * args.times),
            "batch job": (batch, takes[:args.batch_clips])}
    checked = {library, "batch job"}
    best = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=logging.CRITICAL) as cluster:
        ways = {"jobs 1": ["--jobs", "1"], "jobs 2": ["--jobs", "2"],
                "dask": ["--scheduler", cluster.scheduler_address]}
        for round_ in range(args.rounds):
            for name, (build, chosen) in rows.items():
                outputs = set()
                for way, extra in list(ways.items())[::1 if round_ % 2 == 0 else -1]:  # order alternated
                    seconds, cpu, out = timed(build(chosen) + extra)
                    outputs.add(out)
                    if seconds < best.get((name, way), (float("inf"),))[0]:
                        best[name, way] = seconds, cpu
                    print(f"round {round_ + 1}: {name}, {way}: {seconds:.1f} s ({cpu:.1f} CPU s)", file=sys.stderr)
                # what two CPUs give at this moment: two independent --jobs 1 runs of half the takes at once
                seconds = timed_together([build(chosen[0::2]) + ["--jobs", "1"], build(chosen[1::2]) + ["--jobs", "1"]])
                best[name, "halves"] = min(seconds, best.get((name, "halves"), float("inf")))
                print(f"round {round_ + 1}: {name}, two halves at once: {seconds:.1f} s", file=sys.stderr)
                if build is detect:  # the same key poses every way (less the timings)
                    assert len({"".join(line.split('"seconds"')[0] for line in out.splitlines())
                                for out in outputs}) == 1
    missed = False
    print(f"{'':<22} {'takes':>5} {'--jobs 1':>9} {'--jobs 2':>9} {'speed-up':>8} {'Dask x2':>8} {'speed-up':>8}"
          f" {'halves':>7} {'ceiling':>7}   CPU s --jobs 1 / 2")
    for name, (_build, chosen) in rows.items():
        (one, cpu1), (two, cpu2), (dask, _) = (best[name, way] for way in ways)
        halves = best[name, "halves"]
        missed |= name in checked and (one / two < TARGET_JOBS or one / dask < TARGET_DASK)
        label = name if name in checked else name + " *"
        print(f"{label:<22} {len(chosen):>5} {one:>8.1f}s {two:>8.1f}s {one / two:>7.2f}x {dask:>7.1f}s "
              f"{one / dask:>7.2f}x {halves:>6.1f}s {one / halves:>6.2f}x   {cpu1:6.1f} / {cpu2:.1f}")
    print(f"(targets: --jobs 2 {TARGET_JOBS}x, Dask {TARGET_DASK}x, * not checked; best of {args.rounds} rounds; "
          f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f}; ceiling: --jobs 1 against its takes "
          "split in two independent --jobs 1 runs at once, what the two CPUs give at the time)")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
