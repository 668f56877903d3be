"""`python -m core detect|positions|evaluate|report|propagate ...` — the core without Blender.

Bad input exits with status 2 and one line on stderr that names the file and what is wrong.
Many files go to --jobs worker processes or to a Dask cluster (--scheduler), see `pool`: the
output is the same, in the order of the files (`detect --json`: a JSON line per file); a bad
file gets its line on stderr, the others go on, and the status is 2 at the end.
"""

import argparse
import functools
import json
import os
import sys
from pathlib import Path

import numpy as np

from . import library, pool, report
from . import propagate as propagation
from .detectors import DEFAULT_METHOD, DETECTORS, given_params, param_help, params_by_name
from .errors import KeyposeError
from .evaluate import evaluate_dir, format_table, table_sections
from .io import read_motion


def _add_input(p):
    p.add_argument("file", nargs="+", help="a .bvh, or an .amc (with --asf, or the matching .asf beside it); "
                   "or several")
    p.add_argument("--asf", help="the ASF skeleton of an AMC file")
    p.add_argument("--units", type=float, help="metres per file unit (default: detected)")
    p.add_argument("--fps", type=float, help="frame rate of an AMC file (default 120)")
    _add_pool(p)


def _add_pool(p):
    p.add_argument("--jobs", type=_positive_int, help="processes for many files, this one among them (default: "
                   "one per CPU; 1: one after another in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786: each file "
                   "is one task on its workers")


def _positive_int(text):
    if not (text.isdigit() and int(text) > 0):
        raise argparse.ArgumentTypeError(f"expected a whole number > 0, not {text!r}")
    return int(text)


def _add_params(p):
    for name, owners in params_by_name().items():
        p.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, help=param_help(owners))


def _params_for(method, args):
    return given_params(method, lambda name: getattr(args, name, None))


def _parser():
    ap = argparse.ArgumentParser(prog="python -m core", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    d = sub.add_parser("detect", help="key poses of one motion",
                       description="Key poses of one motion. Frames are 0-based indices into the file's "
                                   "frames (the first frame of the motion is 0), here, in --json and in "
                                   "`report`; Blender numbers the same frame from the action's first frame.")
    _add_input(d)
    d.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    _add_params(d)
    d.add_argument("--json", action="store_true", help="print one JSON object per file, a line each "
                   "(frames are 0-based indices)")

    p = sub.add_parser("positions", help="world joint positions to an .npz")
    _add_input(p)
    p.add_argument("--out", required=True, help="the .npz to write (several files: a folder for one .npz each)")

    e = sub.add_parser("evaluate", help="the seed's table against ground truth")
    e.add_argument("dir", help="a folder of motion files")
    e.add_argument("--truth", required=True, help="keyposes.json")
    e.add_argument("--methods", default=",".join(m for m in DETECTORS),
                   help="comma-separated methods (default: all)")
    e.add_argument("--json", action="store_true", help="print the table as JSON")
    e.add_argument("--html", help="also write the tables as an HTML report")
    _add_pool(e)

    r = sub.add_parser("report", help="an HTML report of the key poses of motions")
    r.add_argument("files", nargs="+", help=".bvh or .amc files")
    r.add_argument("--asf", help="the ASF skeleton of the AMC files")
    r.add_argument("--units", type=float, help="metres per file unit (default: detected)")
    r.add_argument("--fps", type=float, help="frame rate of AMC files (default 120)")
    _add_pool(r)
    r.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    _add_params(r)
    r.add_argument("--out", required=True, help="the .html to write")

    g = sub.add_parser("propagate", help="carry key poses of a reference take to other takes")
    g.add_argument("reference", help="the take whose key poses are given (.bvh or .amc)")
    g.add_argument("targets", nargs="+", help="takes of the same movement to carry them to")
    g.add_argument("--frames", required=True, help="the reference's key poses: 0-based frames, "
                   "comma-separated, as detect --json gives them")
    g.add_argument("--asf", help="the ASF skeleton of an AMC reference")
    g.add_argument("--target-asf", help="the ASF skeleton of AMC targets")
    g.add_argument("--json", action="store_true", help="print one JSON object per target")
    return ap


def _each(task, args, files, then=None):
    """pool.run of `task` over the files, with the command's options."""
    options = {"asf": getattr(args, "asf", None), "units": getattr(args, "units", None),
               "fps": getattr(args, "fps", None)}
    if hasattr(args, "method"):
        options.update(method=args.method, params=_params_for(args.method, args))
    return pool.run(functools.partial(task, options), files, args.jobs, args.scheduler, then=then)


def _status(results):
    return 2 if any(error for _value, error in results) else 0


def _detect(args):
    results = _each(library.detect_file, args, args.file)
    for out, _error in results:
        if out is None:
            continue
        if args.json:
            print(json.dumps(out), flush=True)
            continue
        print(f"{out['file']}: {len(out['frames'])} key poses ({out['method']}, {out['n_frames']} frames at "
              f"{out['fps']:g} fps)")
        for f, s in zip(out["frames"], out["scores"]):
            print(f"  frame {f:6d}  t={f / out['fps']:8.3f} s  score {s:.4f}")
        for w in out["warnings"]:
            print(f"warning: {w}", file=sys.stderr)
    return _status(results)


def _npz_paths(out, files):
    """--out itself for one file, else <folder --out>/<name>.npz per file."""
    if len(files) == 1:
        return {files[0]: out}
    names = [Path(out) / (Path(f).stem + ".npz") for f in files]
    clash = next((n for n in names if names.count(n) > 1), None)
    if clash:
        raise KeyposeError(f"two files would both be saved as {clash}: rename one")
    os.makedirs(out, exist_ok=True)
    return dict(zip(files, names))


def _positions(args):
    paths = _npz_paths(args.out, args.file)

    def save(path, arrays):
        with pool.replacing(paths[path], "wb") as fh:
            np.savez_compressed(fh, positions=arrays["positions"], names=np.array(arrays["names"]),
                                parents=np.array(arrays["parents"]), fps=arrays["fps"])
        frames, joints, _ = arrays["positions"].shape
        return f"{paths[path]}: {frames} frames, {joints} joints, {arrays['fps']:g} fps"

    results = _each(library.positions_file, args, args.file, then=save)
    for line, _error in results:
        if line:
            print(line)
    return _status(results)


def _evaluate(args):
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in DETECTORS]
    if unknown:
        raise KeyposeError(f"unknown method {', '.join(unknown)}; choose from {', '.join(DETECTORS)}")

    def mapper(task, items, what):
        results = pool.run(task, items, args.jobs, args.scheduler, what=what, errors=False)
        failed = [error for _value, error in results if error]
        if failed:
            raise KeyposeError(failed[0])
        return [value for value, _error in results]

    table = evaluate_dir(Path(args.dir), Path(args.truth), methods, mapper=mapper)
    print(json.dumps(table, indent=1) if args.json else format_table(table))
    if args.html:
        report.write(args.html, f"Keypose evaluation: {args.dir}", table_sections(table))


def _report(args):
    results = _each(library.report_section, args, args.files)
    sections = [section for section, _error in results if section is not None]
    report.write(args.out, "Keypose report", sections)
    print(f"{args.out}: {len(sections)} motions")
    return _status(results)


def _propagate(args):
    frames = propagation.parse_frames(args.frames)
    reference = read_motion(args.reference, asf=args.asf)
    propagation.check_frames(frames, reference.n_frames, args.reference)
    targets = [(path, read_motion(path, asf=args.target_asf)) for path in args.targets]
    for path, target in targets:
        result = propagation.propagate(reference, frames, target)
        if args.json:
            print(json.dumps({"file": str(path), "frames": result.frames.tolist(), "n_frames": target.n_frames,
                              "fps": target.fps, "cost": round(result.cost, 4),
                              "unmatched": result.unmatched.tolist(), "warnings": result.warnings}))
        else:
            print(f"{path}: {len(result.frames)} key poses (cost {result.cost:.2f}): "
                  + ", ".join(str(f) for f in result.frames))
        for w in result.warnings:
            print(f"warning: {w}", file=sys.stderr)


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return {"detect": _detect, "positions": _positions, "evaluate": _evaluate, "report": _report,
                "propagate": _propagate}[args.command](args) or 0
    except KeyboardInterrupt:
        print("error: interrupted; nothing half-written is left", file=sys.stderr)
        return 130
    except KeyposeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
