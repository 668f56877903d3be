"""Shared fixtures: the real mocap shipped with the tests (tests/data, see its README)."""

from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="session")
def mocap():
    """The folder of real clips in the repository (the big ../shared set is for benchmarks only)."""
    return DATA


@pytest.fixture(scope="session")
def cmu_clip(mocap):
    """300 frames of a real CMU BVH (CGSpeed conversion): renamed into other rigs' conventions by
    the rig tests."""
    from core.io import read_motion

    return read_motion(mocap / "cmu_bvh" / "cgspeed_max_131_01.bvh").frames(0, 300)
