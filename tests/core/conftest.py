"""Shared fixtures: where the real mocap lives (read in place, never copied)."""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def mocap_root():
    return Path(os.environ.get("KEYPOSE_DATA") or REPO.parent / "shared" / "mocap")


@pytest.fixture(scope="session")
def mocap():
    """The folder of real mocap; skipped with a reason when absent, a failure in CI."""
    root = mocap_root()
    if not (root / "hdm05").is_dir():
        message = f"real mocap not found at {root} (set KEYPOSE_DATA)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return root


@pytest.fixture(scope="session")
def cmu_clip(mocap):
    """300 frames of a real CMU BVH (CGSpeed conversion): renamed into other rigs' conventions by
    the rig tests."""
    from core.io import read_motion

    path = mocap / "cmu_bvh" / "cgspeed_max_131_01.bvh"
    if not path.is_file():
        pytest.fail(f"{path} is missing")
    return read_motion(path).frames(0, 300)
