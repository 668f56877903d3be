"""The extension as a user gets it: built, installed into a throw-away Blender user directory,
enabled, and driven through `bpy`. One pytest process per Blender version (the user directory
is read when bpy is imported, so it is set here, before anything imports bpy).

The tests use the INSTALLED package `bl_ext.user_default.keypose` (and its `core`), never the
repository's modules.
"""

import atexit
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import types

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
USER_DIR = tempfile.mkdtemp(prefix="keypose-blender-user-")
os.environ["BLENDER_USER_RESOURCES"] = USER_DIR
atexit.register(shutil.rmtree, USER_DIR, ignore_errors=True)
PACKAGE = "bl_ext.user_default.keypose"


@pytest.fixture(scope="session")
def bpy():
    try:
        import bpy
    except ImportError as error:
        pytest.fail(f"the bpy module is not importable here ({error}); use a venv with `pip install bpy`")
    return bpy


@pytest.fixture(scope="session")
def built_zip(tmp_path_factory):
    """dist zip built by scripts/build.py (which also runs Blender's validate)."""
    out = tmp_path_factory.mktemp("dist")
    build = os.path.join(ROOT, "scripts", "build.py")
    done = subprocess.run([sys.executable, build, "--output-dir", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="session")
def keypose(bpy, built_zip):
    """The installed, enabled extension package."""
    result = bpy.ops.extensions.package_install_files(filepath=built_zip, repo="user_default",
                                                      enable_on_install=True)
    assert result == {'FINISHED'}
    assert PACKAGE in bpy.context.preferences.addons
    return importlib.import_module(PACKAGE)


MODULES = {
    "api": "keypose_addon.api", "importer": "keypose_addon.importer", "writing": "keypose_addon.writing",
    "actions": "keypose_addon.actions", "detectors": "core.detectors", "synth": "core.synth",
    "metrics": "core.metrics", "skeleton": "core.skeleton", "errors": "core.errors", "io": "core.io",
}


@pytest.fixture(scope="session")
def kp(keypose):
    """The installed package's modules: kp.api, kp.importer, kp.detectors ..."""
    return types.SimpleNamespace(**{k: importlib.import_module(f"{PACKAGE}.{v}") for k, v in MODULES.items()})


@pytest.fixture
def scene(bpy, keypose):
    """An empty scene at 24 fps with no markers, and empty data (objects, armatures, actions)."""
    for collection in (bpy.data.objects, bpy.data.armatures, bpy.data.actions, bpy.data.meshes):
        for item in list(collection):
            collection.remove(item)
    sc = bpy.context.scene
    sc.timeline_markers.clear()
    sc.render.fps, sc.render.fps_base = 24, 1.0
    sc.frame_start, sc.frame_end = 1, 250
    sc.frame_set(1)
    return sc


@pytest.fixture(scope="session")
def mocap():
    """The folder of real clips in the repository (tests/data; ../shared is for benchmarks only)."""
    return os.path.join(ROOT, "tests", "data")


@pytest.fixture(scope="session")
def cmu_bvh(mocap):
    """CMU 131_03 (start, hop, stop): its path and metres per file unit (cgspeed: 1/0.45 inch)."""
    return os.path.join(mocap, "cmu_bvh", "cgspeed_max_131_03.bvh"), 0.0254 / 0.45


@pytest.fixture
def bvh_armature(bpy, scene, cmu_bvh):
    """The CMU clip through Blender's own BVH importer, in metres, at the file's 120 fps."""
    path, units = cmu_bvh
    result = bpy.ops.import_anim.bvh(filepath=path, global_scale=units, update_scene_fps=True,
                                     update_scene_duration=True)
    assert result == {'FINISHED'}
    return bpy.context.active_object


@pytest.fixture
def synthetic(bpy, scene, kp):
    """The synthetic performer built by the importer: (object, rig, key-pose frames 0-based)."""
    rig, truth = kp.synth.keypose_rig(n_keyposes=4, seed=1)
    return kp.importer.build_armature(bpy.context, rig, "Synthetic"), rig, truth
