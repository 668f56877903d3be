"""Mutation testing of the modules whose mistakes would change a user's result (`./keypose mutate`).

For each module below, mutmut plants one small bug at a time (an operator, a constant, a
comparison...) and runs the core tests that reach the mutated function; a mutant is killed when a
test fails (or it hangs past mutmut's time limit). Each module runs in its own scratch copy under
out/mutate/<module>/ with only the test files listed for it, so a run stays tractable on two cores.
Mutants that no input can tell apart from the original are listed, each with its reason, in
bench/mutants_equivalent.txt and left out of the counts; an entry names the mutated line, so an
entry that no longer matches any mutant is reported, not silently applied. Prints one line per
module, `MODULE: K of N mutants killed (P %)`, then the total in the same form, and writes every
survivor's diff to out/mutate/survivors.txt.

    python bench/mutate.py [--workers 2] [MODULE-SUBSTRING ...]   (run by ./keypose mutate)
"""

import argparse
import ast
import difflib
import json
import os
import pathlib
import shutil
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
OUT = REPO / "out" / "mutate"
EQUIVALENT = REPO / "bench" / "mutants_equivalent.txt"

# test_boundaries.py is never listed: it forbids core/ any import but numpy, and a mutated file
# imports mutmut's trampoline.
# The one place to change what is mutated: module -> the tests/core files (globs) that check it.
# A module that does not exist (yet, or any more) is skipped; new test files matching a glob join.
MODULES = {
    "core/metrics.py": ["test_metrics_*.py", "test_foundation.py"],
    "core/peaks.py": ["test_peaks*.py", "test_semantic.py"],
    "core/detectors/base.py": ["test_detector_base*.py", "test_foundation.py", "test_rigs_edge.py", "test_trust.py"],
    "core/detectors/energy.py": ["test_energy*.py", "test_foundation.py"],
    "core/detectors/semantic.py": ["test_semantic*.py", "test_foundation.py"],
    "core/detectors/uniform.py": ["test_uniform*.py", "test_foundation.py"],
    "core/detectors/gong.py": ["test_gong*.py", "test_baselines.py"],
    "core/detectors/xiao.py": ["test_xiao*.py", "test_baselines.py"],
    "core/rotations.py": ["test_rotations*.py", "test_posefk.py"],
    "core/detectors/assa.py": ["test_assa_*.py"],  # the fast ones; test_baselines.py runs in the suite
    "core/skeleton.py": ["test_skeleton*.py", "test_rigs_edge.py", "test_foundation.py"],
    "core/structure.py": ["test_structure*.py", "test_rigs_edge.py"],
    "core/posefk.py": ["test_posefk*.py"],
    "core/io/bvh.py": ["test_io_bvh*.py"],
    "core/io/asfamc.py": ["test_io_asfamc*.py"],
    "core/reduce.py": ["test_reduce_*.py"],  # the fast ones; test_reduce.py (the big rig) runs in the suite
    "core/compress.py": ["test_compress*.py"],
}
KILLED = {1, 3, 36, -24, 24, 152, 255}  # a test failed, or the mutant ran past mutmut's time limit
TIMEOUT = {36, -24, 24, 152, 255}


def test_files(patterns):
    found = []
    for pattern in patterns:
        found += sorted(str(p.relative_to(REPO)) for p in (REPO / "tests" / "core").glob(pattern))
    return list(dict.fromkeys(found))


def config(module, tests):
    """The repository's pyproject.toml plus a [tool.mutmut] section for this one module."""
    return (REPO / "pyproject.toml").read_text() + "\n[tool.mutmut]\n" + "\n".join([
        'source_paths = ["core"]',
        'also_copy = ["bench"]',
        f"only_mutate = {json.dumps([module])}",
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}",
        "use_git_change_detection = false",
    ]) + "\n"


def run_module(module, workers, python):
    """Mutate one module in a fresh scratch copy; returns {mutant name: exit code}, the workdir."""
    work = OUT / module.replace("/", "_").removesuffix(".py")
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    shutil.copytree(REPO / "core", work / "core", ignore=shutil.ignore_patterns("__pycache__"))
    for part in ("core", "data"):  # the core tests read the clips of tests/data
        shutil.copytree(REPO / "tests" / part, work / "tests" / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "bench", work / "bench", ignore=shutil.ignore_patterns("__pycache__"))  # reference oracles
    tests = test_files(MODULES[module])
    (work / "pyproject.toml").write_text(config(module, tests))
    # one array thread, and one BLAS thread: on a busy machine threads
    # made each small eigendecomposition of the tests several times slower
    env = dict(os.environ, KEYPOSE_THREADS="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    with open(work / "mutmut.log", "w") as log:
        subprocess.run([python, "-m", "mutmut", "run", "--max-children", str(workers)],
                       cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT, check=False)
    meta = work / "mutants" / (module + ".meta")
    if not meta.exists():
        sys.exit(f"mutate: mutmut did not run {module}; see {work / 'mutmut.log'}")
    codes = json.loads(meta.read_text())["exit_code_by_key"]
    if all(code is None for code in codes.values()):
        sys.exit(f"mutate: the clean tests of {module} did not pass under mutmut; see {work / 'mutmut.log'}")
    return codes, work


def functions(path):
    """{name: source lines} of every function and method in a mutated file."""
    source = path.read_text()
    lines = source.splitlines()
    found = {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef):
            found[node.name] = lines[node.lineno - 1:node.end_lineno]
    return found


def describe(name, defs):
    """(function, removed lines, added lines) of one mutant, from its copy beside the original's."""
    local = name.rpartition(".")[2]
    base = local.rpartition("__mutmut_")[0]
    orig = base + "__mutmut_orig"
    before, after = defs[orig], [text.replace(local, orig) for text in defs[local]]
    diff = list(difflib.unified_diff(before, after, lineterm="", n=0))
    removed = " / ".join(d[1:].strip() for d in diff if d.startswith("-") and not d.startswith("---"))
    added = " / ".join(d[1:].strip() for d in diff if d.startswith("+") and not d.startswith("+++"))
    function = base.removeprefix("x_").replace("x\u01c1", "").replace("\u01c1", ".")
    return function, removed, added


def load_equivalent():
    """{(module, function, removed, added): reason} from bench/mutants_equivalent.txt (tab-separated)."""
    entries = {}
    for line in EQUIVALENT.read_text().splitlines() if EQUIVALENT.exists() else []:
        if line.strip() and not line.startswith("#"):
            module, function, removed, added, reason = line.split("\t")
            entries[(module, function, removed, added)] = reason
    return entries


def line(name, killed, total):
    percent = 100.0 * killed / total if total else 100.0
    return f"{name}: {killed} of {total} mutants killed ({percent:.1f} %)"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="run only the modules whose path contains one of these")
    parser.add_argument("--workers", type=int, default=int(os.environ.get("KEYPOSE_MUTATE_WORKERS", "2")))
    args = parser.parse_args()
    modules = [m for m in MODULES if (REPO / m).exists() and (not args.only or any(s in m for s in args.only))]
    if not modules:
        sys.exit(f"mutate: no module matches {args.only}; the modules are {', '.join(MODULES)}")
    equivalent, used = load_equivalent(), set()
    OUT.mkdir(parents=True, exist_ok=True)
    start, totals, survivors, summary = time.monotonic(), [0, 0, 0], [], {}
    for module in modules:
        began = time.monotonic()
        codes, work = run_module(module, args.workers, sys.executable)
        defs = functions(work / "mutants" / module)
        killed = total = excluded = timeouts = 0
        mine = []
        for name, code in sorted(codes.items()):
            function, removed, added = describe(name, defs)
            key = (module, function, removed, added)
            if key in equivalent and code not in KILLED:
                used.add(key)
                excluded += 1
                continue
            total += 1
            killed += code in KILLED
            timeouts += code in TIMEOUT
            if code not in KILLED:
                mine.append(f"{module}\t{function}\t{removed}\t{added}\t(exit {code}, {name})\n")
        (work / "survivors.txt").write_text("".join(mine))
        survivors += mine
        print(line(module, killed, total), flush=True)
        summary[module] = dict(killed=killed, total=total, equivalent=excluded, timeouts=timeouts,
                              seconds=round(time.monotonic() - began))
        totals = [totals[0] + killed, totals[1] + total, totals[2] + excluded]
        (OUT / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")  # after each module
    print(line("total", totals[0], totals[1]))
    print(f"left out as equivalent: {totals[2]} (bench/mutants_equivalent.txt); "
          f"survivors: out/mutate/survivors.txt (and per module beside its log); {time.monotonic() - start:.0f} s")
    for key in sorted(set(equivalent) - used):
        if key[0] in modules:
            print(f"mutate: equivalent entry matches no surviving mutant (stale?): {' | '.join(key)}")
    (OUT / "survivors.txt").write_text("".join(survivors))


if __name__ == "__main__":
    main()
