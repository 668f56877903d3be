"""`python -m core detect|positions|evaluate|report|propagate ...` — the core without Blender.

Bad input exits with status 2 and one line on stderr that names the file and what is wrong.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import propagate as propagation
from . import report
from .detectors import DEFAULT_METHOD, DETECTORS, detect, given_params, param_help, params_by_name
from .errors import KeyposeError
from .evaluate import evaluate_dir, format_table, table_sections
from .io import read_motion


def _add_input(p):
    p.add_argument("file", help="a .bvh, or an .amc (with --asf, or the matching .asf beside it)")
    p.add_argument("--asf", help="the ASF skeleton of an AMC file")
    p.add_argument("--units", type=float, help="metres per file unit (default: detected)")
    p.add_argument("--fps", type=float, help="frame rate of an AMC file (default 120)")


def _read(path, args):
    return read_motion(path, asf=args.asf, units=args.units, fps=args.fps)


def _add_params(p):
    for name, owners in params_by_name().items():
        p.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, help=param_help(owners))


def _params_for(method, args):
    return given_params(method, lambda name: getattr(args, name, None))


def _parser():
    ap = argparse.ArgumentParser(prog="python -m core", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    d = sub.add_parser("detect", help="key poses of one motion")
    _add_input(d)
    d.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    _add_params(d)
    d.add_argument("--json", action="store_true", help="print one JSON object")

    p = sub.add_parser("positions", help="world joint positions to an .npz")
    _add_input(p)
    p.add_argument("--out", required=True, help="the .npz to write")

    e = sub.add_parser("evaluate", help="the seed's table against ground truth")
    e.add_argument("dir", help="a folder of motion files")
    e.add_argument("--truth", required=True, help="keyposes.json")
    e.add_argument("--methods", default=",".join(m for m in DETECTORS),
                   help="comma-separated methods (default: all)")
    e.add_argument("--json", action="store_true", help="print the table as JSON")
    e.add_argument("--html", help="also write the tables as an HTML report")

    r = sub.add_parser("report", help="an HTML report of the key poses of motions")
    r.add_argument("files", nargs="+", help=".bvh or .amc files")
    r.add_argument("--asf", help="the ASF skeleton of the AMC files")
    r.add_argument("--units", type=float, help="metres per file unit (default: detected)")
    r.add_argument("--fps", type=float, help="frame rate of AMC files (default 120)")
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


def _timed_detect(path, args):
    motion = _read(path, args)
    start = time.perf_counter()
    kp = detect(motion, args.method, **_params_for(args.method, args))
    return motion, kp, time.perf_counter() - start


def _detect(args):
    _motion, kp, seconds = _timed_detect(args.file, args)
    if args.json:
        out = {"file": str(args.file), "frames": [int(f) for f in kp.frames],
               "scores": [round(float(s), 6) for s in kp.scores], "n_frames": kp.n_frames,
               "fps": kp.fps, "method": kp.method, "params": kp.params, "body_points": kp.body_points,
               "warnings": kp.warnings, "seconds": round(seconds, 4)}
        print(json.dumps(out))
    else:
        print(f"{args.file}: {len(kp.frames)} key poses ({kp.method}, {kp.n_frames} frames at {kp.fps:g} fps)")
        for f, s in zip(kp.frames, kp.scores):
            print(f"  frame {int(f):6d}  t={f / kp.fps:8.3f} s  score {s:.4f}")
        for w in kp.warnings:
            print(f"warning: {w}", file=sys.stderr)


def _positions(args):
    motion = _read(args.file, args)
    np.savez_compressed(args.out, positions=motion.positions, names=np.array(motion.names),
                        parents=np.array(motion.parents), fps=motion.fps)
    print(f"{args.out}: {motion.n_frames} frames, {motion.n_joints} joints, {motion.fps:g} fps")


def _evaluate(args):
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in DETECTORS]
    if unknown:
        raise KeyposeError(f"unknown method {', '.join(unknown)}; choose from {', '.join(DETECTORS)}")
    table = evaluate_dir(Path(args.dir), Path(args.truth), methods)
    print(json.dumps(table, indent=1) if args.json else format_table(table))
    if args.html:
        report.write(args.html, f"Keypose evaluation: {args.dir}", table_sections(table))


def _report(args):
    sections = []
    for path in args.files:
        motion, kp, seconds = _timed_detect(path, args)
        sections.append(report.motion_section(Path(path).name, motion, kp, {"seconds": round(seconds, 3)}))
    report.write(args.out, "Keypose report", sections)
    print(f"{args.out}: {len(sections)} motions")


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
        {"detect": _detect, "positions": _positions, "evaluate": _evaluate, "report": _report,
         "propagate": _propagate}[args.command](args)
    except KeyposeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
