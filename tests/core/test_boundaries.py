"""The core's promise: numpy only, relative imports, importable and usable with no Blender."""

import ast
import subprocess
import sys
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "core"
FORBIDDEN = {"bpy", "mathutils", "bmesh", "bpy_extras", "gpu", "gpu_extras", "scipy", "addon_utils"}
BLOCKED = FORBIDDEN | {"distributed", "dask", "cloudpickle"}  # the optional Dask too: core works without it
ALLOWED_THIRD_PARTY = {"numpy"}
OPTIONAL = {"pool.py": {"distributed", "cloudpickle"}}  # Dask, for --scheduler only: inside a function


def imports(path):
    """(module, level, imported when the module is) of each import in `path`."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name.split(".")[0], 0, node in tree.body) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield (node.module or "").split(".")[0], node.level, node in tree.body


def test_core_imports_only_numpy_and_itself_relatively():
    stdlib = set(sys.stdlib_module_names)
    for path in sorted(CORE.rglob("*.py")):
        for module, level, at_import in imports(path):
            if level:
                continue  # relative: the core itself
            if module in OPTIONAL.get(path.name, ()) and not at_import:
                continue
            assert module not in FORBIDDEN, f"{path.relative_to(CORE)} imports {module}"
            assert module in stdlib or module in ALLOWED_THIRD_PARTY, f"{path.relative_to(CORE)} imports {module}"
            assert module != "core", f"{path.relative_to(CORE)} imports core absolutely; use a relative import"


def test_core_runs_where_blender_cannot_be_imported(tmp_path):
    """Every module imports, and a detection runs, with bpy and scipy made unimportable."""
    blocker = tmp_path / "sitecustomize.py"
    blocker.write_text(f"import sys\nfor name in {sorted(BLOCKED)!r}:\n    sys.modules[name] = None\n")
    code = ("import pkgutil, importlib, core\n"
            "for m in pkgutil.walk_packages(core.__path__, 'core.'):\n"
            "    importlib.import_module(m.name)\n"
            "from core import synth\nfrom core.detectors import DETECTORS, detect\n"
            "m, _ = synth.keypose_motion(n_keyposes=2)\n"
            "print(sorted(DETECTORS), len(detect(m, 'semantic').frames))\n")
    env = {"PYTHONPATH": f"{tmp_path}:{CORE.parent}", "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "semantic" in run.stdout
