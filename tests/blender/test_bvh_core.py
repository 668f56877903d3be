"""The core's BVH reader and Blender's BVH importer see the same motion."""

import importlib

import numpy as np
import pytest


def test_core_bvh_positions_equal_blenders(kp, keypose, bvh_armature, cmu_bvh):
    read_motion = importlib.import_module(keypose.__name__ + ".core.io").read_motion
    path, units = cmu_bvh
    core = read_motion(path, units=units)
    blender = kp.api.sample(bvh_armature)
    assert blender.n_frames == core.n_frames
    assert blender.fps == pytest.approx(core.fps, rel=1e-4)
    order = [blender.names.index(name) for name in core.names]
    height = core.body_height()
    assert np.abs(blender.positions[:, order] - core.positions).max() < 1e-5 * height
