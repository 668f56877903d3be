"""The batch job that `batch.py` launches: import, detect, mark, reduce, save, report.

Per armature it calls the same API as the operators. The JSON report is a list with one entry
per armature: file (the input it came from, null without --input), object, action, method,
params, frames (scene frames of the key poses), n_frames (frames searched), fps, keys_before,
keys_after, mean_error_cm, max_error_cm, frames_kept (the scene frames that carry a key; these
four null without --reduce), reduced_action, reference_action (what the error is measured
against: the original mocap, also when the action was reduced before) and reference_is_reduced
(true where that is itself a reduction whose original is lost), warnings and seconds.

Many inputs (--input repeated, or a folder: its .bvh and .amc files): each is imported into
its own fresh file, the file the job started from (--blend, else the .blend Blender opened,
else a new file), so that no take sees another's armatures or markers and the memory of a long
take is freed before the next; with --output a folder, each is saved there as <input name>.blend.
A file that cannot be read or processed does not stop the job: it gets an entry with file (and
object) and error, and a line on stderr; at the end the job exits with status 2 if anything
failed (as the core's command line does for an error), else 0. A mistake in the arguments
stops it at once, with status 2.

With several inputs, --jobs N processes (default: one per CPU) take them in turn: this one and
N - 1 workers, or each input is a task on the Dask cluster at --scheduler. A worker is a Blender
process (`blender -b` under Blender, this Python with `bpy` else) that serves one input at a time
(`serve_input`, which this process runs too), in the same fresh file; the report is the same as
one after another (--jobs 1, in this process).
"""

import argparse
import json
import os
import sys
import tempfile
import time
import traceback

import bpy
from bpy_extras.wm_utils.progress_report import ProgressReport

from ..core import pool
from ..core.detectors import DETECTORS, given_params, param_help, params_by_name
from ..core.errors import KeyposeError, MotionFileError
from ..core.io import read_rig
from ..core.skeleton import BODY_POINTS
from ..core.synth import keypose_rig
from . import api, importer, reporting, writing
from .actions import action_fcurves, object_action
from .props import DEFAULT_METHOD


def parser():
    ap = argparse.ArgumentParser(prog="keypose_addon/batch.py --", description=__doc__.splitlines()[0])
    ap.add_argument("--blend", help="open this .blend first (Blender itself opens a FILE.blend given before "
                                    "--python)")
    ap.add_argument("--input", action="append", default=[],
                    help="a motion to import: .bvh (Blender's importer) or .amc (Keypose's), or a folder of "
                         "them; repeatable: each in its own fresh file")
    ap.add_argument("--asf", help="the skeleton of an .amc (default: the .asf beside it)")
    ap.add_argument("--units", type=float, help="metres per file unit (default: the core guesses it)")
    ap.add_argument("--objects", help="comma-separated armatures (default: the imported one, else every "
                                      "armature with an action)")
    ap.add_argument("--method", default=DEFAULT_METHOD, choices=sorted(DETECTORS))
    for name, owners in params_by_name().items():
        ap.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, help=param_help(owners))
    ap.add_argument("--map", action="append", default=[], metavar="POINT=BONE",
                    help="body-point override, e.g. hand_l=lhand (repeatable); points: "
                    + ", ".join(BODY_POINTS))
    ap.add_argument("--frame-start", type=int, help="first frame searched (default: the action's)")
    ap.add_argument("--frame-end", type=int, help="last frame searched (default: the action's)")
    ap.add_argument("--markers", action="store_true", help="mark the key poses")
    ap.add_argument("--target", choices=["SCENE", "ACTION"], default="SCENE",
                    help="where markers go: the scene's timeline (one for all armatures: the last one's "
                         "markers stay) or each action's pose markers")
    ap.add_argument("--reduce", action="store_true", help="reduce each action to its key poses")
    ap.add_argument("--in-place", action="store_true", help="reduce the action itself, not a copy")
    keep = ap.add_mutually_exclusive_group()
    keep.add_argument("--max-error-cm", type=float,
                      help="with --reduce: more frames until no joint is off by more than this (cm)")
    keep.add_argument("--frames", dest="reduce_frames", type=int, metavar="N",
                      help="with --reduce: key poses, then the frames of largest error until N are kept")
    keep.add_argument("--ratio", dest="reduce_ratio", type=float, metavar="R",
                      help="with --reduce: as --frames, N being this share of the frames")
    ap.add_argument("--keep-contacts", action="store_true",
                    help="with --reduce: keep the start and end of every foot contact")
    ap.add_argument("--output", help="save the .blend here (with several inputs: a folder for one .blend "
                                     "per input)")
    ap.add_argument("--report", help="write the JSON report here")
    ap.add_argument("--report-html", help="write an HTML report here: each armature's curve, key poses as "
                                          "stick figures, and its numbers")
    ap.add_argument("--demo", action="store_true",
                    help="no input: a synthetic performer with 8 key poses, marked and reduced")
    ap.add_argument("--jobs", type=int, help="processes for several inputs, this one among them (default: one "
                                             "per CPU; 1: one after another in this process)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786: each input "
                                                           "is one task on its workers (which need bpy)")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)  # a worker: see serve_input
    return ap


def _body_map(pairs):
    body_map = {}
    for pair in pairs:
        point, sep, bone = pair.partition("=")
        if not sep:
            raise KeyposeError(f"--map {pair!r}: write POINT=BONE, e.g. hand_l=lhand")
        body_map[point.strip()] = bone.strip()
    return body_map


def _bvh_scale(path, units):
    """Metres per unit of a BVH file: --units, else the core's guess (the importer needs a scale).

    The file is read by the core either way, so a broken one fails with the line at fault before
    Blender's importer sees it; the core reads a file of no frames, where the importer fails
    with an IndexError."""
    rig = read_rig(path, units=units)
    if rig.n_frames == 0:
        raise MotionFileError(path, "Frames: 0: the file holds no motion to import")
    for note in rig.warnings:
        print(f"keypose: {note}", file=sys.stderr)
    return rig.units


MOTION_SUFFIXES = (".bvh", ".amc")


def input_files(values):
    """The motions --input names: files as given, folders as their .bvh and .amc files, sorted."""
    found = []
    for value in values:
        if not os.path.isdir(value):
            found.append(value)
            continue
        inside = sorted(os.path.join(value, name) for name in os.listdir(value)
                        if name.lower().endswith(MOTION_SUFFIXES))
        if not inside:
            raise KeyposeError(f"{value}: no .bvh or .amc files in this folder")
        found += inside
    return found


def save_paths(output, inputs):
    """Where each input's file is saved: --output itself for one input, else one .blend per input in
    the folder --output (made if need be); None without --output."""
    if not output:
        return [None] * max(1, len(inputs))
    if len(inputs) <= 1:
        return [os.path.abspath(output)]
    if output.lower().endswith(".blend"):
        raise KeyposeError(f"--output {output}: with {len(inputs)} inputs, give a folder (one .blend per "
                           "input)")
    paths = [os.path.join(os.path.abspath(output), os.path.splitext(os.path.basename(p))[0] + ".blend")
             for p in inputs]
    clash = next((p for p in paths if paths.count(p) > 1), None)
    if clash:
        raise KeyposeError(f"two inputs would both be saved as {clash}: rename one")
    return paths


def check_writable(flag, path, folder=False):
    """A KeyposeError, before any work, if the file `path` (the folder, with `folder`) cannot be
    written: a file's folder must exist, a folder's nearest existing parent must be a folder, and
    it must take a new file (tried with a temporary file, removed at once: permissions alone do
    not tell, e.g. for root or on a read-only disk). Nothing is made here."""
    path = os.path.abspath(path)
    kind = "folder" if folder else "file"
    if os.path.exists(path) and os.path.isdir(path) != folder:
        raise KeyposeError(f"{flag} {path}: this is a {'file' if folder else 'folder'}, not a {kind}")
    there = path if folder else os.path.dirname(path)
    while folder and not os.path.exists(there):
        there = os.path.dirname(there)
    if not os.path.isdir(there):
        what = "is a file" if os.path.exists(there) else "does not exist"
        raise KeyposeError(f"{flag} {path}: the {kind} cannot be made, {there} {what}")
    try:
        tempfile.TemporaryFile(dir=there).close()
    except OSError as error:
        raise KeyposeError(f"{flag} {path}: cannot be written in {there} ({error.strerror})") from None
    if not folder and os.path.exists(path) and not os.access(path, os.W_OK):
        raise KeyposeError(f"{flag} {path}: the file is read-only")


def check_outputs(args, outputs):
    """Every file the job will write can be written (see `check_writable`); then the output folder
    of several inputs is made."""
    several = len(outputs) > 1 and outputs[0] is not None
    if args.output:
        check_writable("--output", args.output, folder=several)
    for flag, path in (("--report", args.report), ("--report-html", args.report_html)):
        if path:
            check_writable(flag, path)
    if several:
        try:
            os.makedirs(args.output, exist_ok=True)
        except OSError as error:
            raise KeyposeError(f"--output {args.output}: cannot be made ({error.strerror})") from None


def import_input(args, path):
    """Import `path` (or build the demo performer); the new armature, or None."""
    context = bpy.context
    if args.demo:
        rig, _ = keypose_rig(n_keyposes=8, seed=0)
        return importer.build_armature(context, rig, "KeyposeDemo")
    if path is None:
        return None
    if not os.path.isfile(path):
        raise KeyposeError(f"{path}: no such file")
    if path.lower().endswith(".bvh"):
        bpy.ops.import_anim.bvh(filepath=os.path.abspath(path), global_scale=_bvh_scale(path, args.units),
                                update_scene_fps=True, update_scene_duration=True)
        return context.active_object
    if path.lower().endswith(".amc"):
        obj, warnings = importer.import_amc(context, path, args.asf, units=args.units)
        for warning in warnings:
            print(f"keypose: warning: {warning}", file=sys.stderr)
        return obj
    raise KeyposeError(f"{path}: not a .bvh or .amc file")


def armatures(args, imported):
    """The armatures to work on, by --objects, else the imported one, else all with an action."""
    if args.objects:
        names = [n.strip() for n in args.objects.split(",") if n.strip()]
        missing = [n for n in names if bpy.data.objects.get(n) is None]
        if missing:
            raise KeyposeError("no object named " + ", ".join(missing))
        return [bpy.data.objects[n] for n in names]
    if imported is not None:
        return [imported]
    found = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE' and object_action(o)[0]]
    if not found:
        raise KeyposeError("no armature with an action in the scene (give --input or --objects)")
    return found


def process(obj, args, progress, sections):
    """Detect (and mark, and reduce) on one armature; its report entry (and HTML section, if asked)."""
    start = time.perf_counter()
    params = given_params(args.method, lambda name: getattr(args, name))
    keyposes = api.detect(obj, args.method, args.frame_start, args.frame_end, body_map=_body_map(args.map),
                          progress=progress, **params)
    if args.markers or args.demo:
        api.add_markers(obj, keyposes, args.target)
    # for the HTML report, the motion as found (before a reduction replaces the action)
    motion = api.sample(obj, args.frame_start, args.frame_end) if args.report_html else None
    entry = {
        "object": obj.name, "action": obj.keypose.action, "method": keyposes.method,
        "params": keyposes.params,
        "frames": api.scene_frames(keyposes), "n_frames": keyposes.n_frames, "fps": keyposes.fps,
        "keys_before": writing.key_count(action_fcurves(*object_action(obj))), "keys_after": None,
        "mean_error_cm": None, "max_error_cm": None, "frames_kept": None, "reduced_action": None,
        "reference_action": None, "reference_is_reduced": None, "warnings": list(keyposes.warnings),
    }
    if args.reduce or args.demo:
        reduced = api.reduce(obj, keyposes, in_place=args.in_place, max_error_cm=args.max_error_cm,
                             n_frames=args.reduce_frames, ratio=args.reduce_ratio,
                             keep_contacts=args.keep_contacts, progress=progress)
        entry.update({k: reduced[k] for k in ("keys_before", "keys_after", "mean_error_cm", "max_error_cm",
                                              "frames_kept", "reference_action", "reference_is_reduced")})
        entry["reduced_action"] = reduced["action"]
        entry["warnings"] += reduced["warnings"]
    entry["seconds"] = round(time.perf_counter() - start, 3)
    if motion is not None:
        sections.append(reporting.section(obj, motion, keyposes, entry["seconds"],
                                          reduced if args.reduce or args.demo else None))
    return entry


def run_input(args, path, save_as, sections):
    """Import `path` (None: work on the open file) and process its armatures; their entries.

    An armature that fails gets an entry with its error and the others go on; the file is saved
    (to `save_as`, if any) when at least one armature was done."""
    objects = armatures(args, import_input(args, path))
    entries = []
    with ProgressReport() as progress:
        progress.enter_substeps(len(objects), f"keypose: {len(objects)} armature(s), method {args.method}")
        for obj in objects:
            try:
                entry = process(obj, args, progress, sections)
            except KeyposeError as error:
                entry = {"object": obj.name, "error": str(error)}
            entries.append({"file": path, **entry})
            progress.step(summary(entry))
        progress.leave_substeps()
    if save_as and any("error" not in entry for entry in entries):
        bpy.ops.wm.save_as_mainfile(filepath=save_as)
    return entries


def fresh_file(path):
    """Start the next input from the file the job started from (`path`), or from a new file."""
    if path:
        bpy.ops.wm.open_mainfile(filepath=path)
    else:
        bpy.ops.wm.read_homefile()


def guarded_input(args, path, save_as, sections):
    """run_input, with any failure (an importer's too) an entry of its own."""
    try:
        return run_input(args, path, save_as, sections)
    except Exception as error:
        if not isinstance(error, KeyposeError):
            traceback.print_exc()
        return [{"file": path, "error": pool.describe(error)}]


def reply(args, path, save_as):
    """What one input gives: its report entries and HTML sections."""
    sections = []
    return {"entries": guarded_input(args, path, save_as, sections), "sections": sections}


def _failure(reply):
    """The error of an input none of whose armatures was done (for the progress bar), else None."""
    errors = [entry["error"] for entry in reply["entries"] if "error" in entry]
    return errors[0] if len(errors) == len(reply["entries"]) else None


def serve_input(request):
    """A worker's reply to one input, from a fresh start file."""
    fresh_file(request["start"])
    return reply(argparse.Namespace(**request["args"]), request["input"], request["output"])


def in_turn(args, inputs, outputs, start):
    """The replies of every input, one after another in this process."""
    opened = [bool(args.blend)]  # the first input works in the file Blender opened, unless --blend

    def one(job):
        if opened[0]:
            fresh_file(start)
        opened[0] = True
        return reply(args, *job)

    return pool.run(one, list(zip(inputs or [None], outputs)), jobs=1, errors=False, failed=_failure)


def in_workers(args, inputs, outputs, start):
    """The replies of every input, each served by a worker (see the docstring)."""
    settings = {**vars(args), "input": [], "output": None, "report": None, "blend": None,
                "asf": args.asf and os.path.abspath(args.asf)}
    requests = [{"args": settings, "start": start, "input": path, "output": save_as}
                for path, save_as in zip(inputs, outputs)]
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "batch.py")
    under_blender = bool(bpy.app.binary_path) and not args.scheduler  # a cluster's workers run their Python
    head = [bpy.app.binary_path, "-b", "--python-exit-code", "1", "--python"] if under_blender else [None]
    try:
        servers = pool.Servers(head + [script, "--", "--serve"], here=serve_input)
        return pool.run(servers, requests, args.jobs, args.scheduler, errors=False, failed=_failure)
    except KeyboardInterrupt:
        for save_as in outputs:  # what Blender saves through (FILE.blend@) when a worker stopped mid-save
            if save_as and os.path.exists(save_as + "@"):
                os.remove(save_as + "@")
        raise


def run(args):
    """Every input, each in a fresh file; the report entries of them all (see the docstring)."""
    _body_map(args.map)  # a mistake in the arguments stops the job at once, not once per file
    given_params(args.method, lambda name: getattr(args, name))  # a bad parameter stops the job at once
    if args.jobs is not None and args.jobs < 1:
        raise KeyposeError(f"--jobs {args.jobs}: give 1 or more worker processes")
    if args.serve:
        pool.serve(serve_input)
        return [], []
    inputs = input_files(args.input)
    outputs = save_paths(args.output, inputs)
    check_outputs(args, outputs)
    start = os.path.abspath(args.blend) if args.blend else bpy.data.filepath
    parallel = len(inputs) > 1 and (args.scheduler or (args.jobs or pool.default_jobs()) > 1)
    entries, sections = [], []
    for path, (done, error) in zip(inputs or [None], (in_workers if parallel else in_turn)(args, inputs, outputs,
                                                                                          start)):
        entries += done["entries"] if done else [{"file": path, "error": error}]  # a worker that died
        sections += done["sections"] if done else []
    if args.report:
        with pool.replacing(args.report) as fh:
            json.dump(entries, fh, indent=2)
    if args.report_html:
        reporting.write(args.report_html, sections, "Keypose batch report")
    failed = [entry for entry in entries if "error" in entry]
    for entry in sorted(entries, key=lambda entry: "error" in entry):  # the failures last, where one looks
        print(summary(entry), file=sys.stderr)
    return entries, failed


def summary(entry):
    """One line on a report entry: where (file, object) and how many key poses, or the error."""
    names = [str(entry[key]) for key in ("file", "object") if entry.get(key)]
    if "error" in entry:
        error = entry["error"]
        return "keypose: error: " + ": ".join([name for name in names if name not in error] + [error])
    return "keypose: " + ": ".join(names + [f"{len(entry['frames'])} key poses"])


def main(argv):
    args = parser().parse_args(argv)
    try:
        _, failed = run(args)
    except KeyboardInterrupt:
        print("keypose: interrupted; nothing half-written is left", file=sys.stderr)
        return 130
    except KeyposeError as error:
        print(f"keypose: error: {error}", file=sys.stderr)
        return 2
    return 2 if failed else 0
