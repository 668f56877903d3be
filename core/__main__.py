"""`python -m core detect|positions|evaluate|report ...` — the core without Blender.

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
from .detectors import DEFAULT_METHOD, DETECTORS
from .errors import KeyposeError
from .evaluate import evaluate_dir, format_table, table_sections
from .memory import small_pages


def _add_input(p):
    p.add_argument("file", nargs="+", help="a .bvh, or an .amc (with --asf, or the matching .asf beside it); "
                   "or several")
    p.add_argument("--asf", help="the ASF skeleton of an AMC file")
    p.add_argument("--units", type=float, help="metres per file unit (default: detected)")
    p.add_argument("--fps", type=float, help="frame rate of an AMC file (default 120)")
    _add_workers(p)
    _add_pool(p)


def _add_pool(p):
    p.add_argument("--jobs", type=_positive_int, help="worker processes for many files (default: one per CPU; "
                   "1: one after another in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786: each file "
                   "is one task on its workers")


def _add_workers(p):
    p.add_argument("--workers", type=_positive_int, help="processes that read a big file (Linux; default: "
                   "one per CPU; 1 for batch jobs that already keep every CPU busy)")


def _positive_int(text):
    if not (text.isdigit() and int(text) > 0):
        raise argparse.ArgumentTypeError(f"expected a whole number > 0, not {text!r}")
    return int(text)


def _add_params(p):
    names = sorted({q.name for cls in DETECTORS.values() for q in cls.params})
    for name in names:
        helps = {q.description for cls in DETECTORS.values() for q in cls.params if q.name == name}
        p.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, help="; ".join(sorted(helps)))


def _params_for(method, args):
    return {q.name: getattr(args, q.name) for q in DETECTORS[method].params
            if getattr(args, q.name, None) is not None}


def _parser():
    ap = argparse.ArgumentParser(prog="python -m core", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    d = sub.add_parser("detect", help="key poses of one motion")
    _add_input(d)
    d.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    _add_params(d)
    d.add_argument("--json", action="store_true", help="print one JSON object per file, a line each")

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
    _add_workers(r)
    _add_pool(r)
    r.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    _add_params(r)
    r.add_argument("--out", required=True, help="the .html to write")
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


@small_pages()
def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return {"detect": _detect, "positions": _positions, "evaluate": _evaluate,
                "report": _report}[args.command](args) or 0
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
