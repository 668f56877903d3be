"""Shared fixtures: the real mocap shipped with the tests (tests/data, see its README)."""

from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="session")
def mocap():
    """The folder of real clips in the repository (the big ../shared set is for benchmarks only)."""
    return DATA
