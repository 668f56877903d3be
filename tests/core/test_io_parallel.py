"""Reading a file in blocks, one forked process each: the same positions as one process, and the
same errors, named by the same line and frame."""

import os
import re
import sys

import numpy as np
import pytest

from core.errors import MotionFileError
from core.io import parallel, read_motion, text_end

needs_fork = pytest.mark.skipif(sys.platform != "linux", reason="blocks are read in parallel on Linux only")
BVH = "cmu_bvh/cgspeed_max_131_01.bvh"
AMC = "hdm05/HDM_bd_depositFloorR_004_120.amc"
SKELETONS = {AMC: "hdm05/HDM_bd.asf", "cmu_mocap6/amc/13_29.amc": "cmu_mocap6/asf/13.asf"}


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of a few kB, so that short real clips are read in several; records what each block said."""
    monkeypatch.setattr(parallel, "MIN_BLOCK_BYTES", 4096)
    said = []

    def recorded(task, items):
        results = fork_map(task, items)
        said.append(results)
        return results

    fork_map = parallel.fork_map
    monkeypatch.setattr(parallel, "fork_map", recorded)
    return said


@pytest.mark.parametrize("parts, per_block", [(1, 1), (2, 1), (3, 1), (4, 5), (7, 3), (40, 1)])
def test_blocks_are_whole_lines_and_count_them(parts, per_block):
    data = b"head\n" + b"".join(b"%d %s\n" % (k, b"x" * (k % 7)) for k in range(1, 61)) + b"last  \n\n"
    start, end = 5, text_end(data, 5)
    blocks = parallel.line_blocks(data, start, end, parts, per_block)
    assert len(blocks) == parts and blocks[0][0] == start and blocks[-1][1] == end
    lines = data[start:end].split(b"\n")
    for (a, b, first, after), following in zip(blocks, blocks[1:] + [(end,)]):
        assert b == following[0] and (b == end or data[b - 1:b] == b"\n")
        assert first % per_block == 0 and data[a:b].split(b"\n")[:after - first] == lines[first:after]
    assert [first for _, _, first, _ in blocks[1:]] == [after for _, _, _, after in blocks[:-1]]
    assert blocks[-1][3] == len(lines) == 61


def _read(mocap, clip, path=None, workers=1):
    skeleton = SKELETONS.get(clip)
    return read_motion(path or mocap / clip, asf=skeleton and mocap / skeleton, workers=workers)


@needs_fork
@pytest.mark.parametrize("clip", [BVH, *SKELETONS])
@pytest.mark.parametrize("workers", [2, 3, 5])
def test_blocks_give_the_positions_of_one_process(mocap, small_blocks, clip, workers):
    alone = _read(mocap, clip).positions
    together = _read(mocap, clip, workers=workers).positions
    assert len(small_blocks) == 1 and len(small_blocks[0]) == workers and all(small_blocks[0])
    np.testing.assert_array_equal(together, alone)


def _rewritten(mocap, tmp_path, clip, change):
    """A copy of the clip, in the test's own folder, changed by `change` (of its bytes)."""
    path = tmp_path / clip.split("/")[-1]
    path.write_bytes(change((mocap / clip).read_bytes()))
    return path


def _late(pattern, replacement):
    """A change of the first match of `pattern` in the last quarter of a file."""
    def change(text):
        found = re.compile(pattern).search(text, len(text) * 3 // 4)
        return text[:found.start()] + found.expand(replacement) + text[found.end():]
    return change


def _error(mocap, clip, path, workers):
    with pytest.raises(MotionFileError) as caught:
        _read(mocap, clip, path, workers)
    return str(caught.value), caught.value.line, caught.value.frame


@needs_fork
@pytest.mark.parametrize("clip, change, words", [
    (BVH, _late(rb"\n\S+ ", rb"\noops "), "'oops' is not a number"),
    (BVH, lambda t: t.rstrip() + b" 7\n", "97 numbers on this line"),
    (AMC, _late(rb"(?m)^(\d+)(\r?)$", rb"1\1\2"), "missing: frame"),
    (AMC, _late(rb"(?m)^rtibia \S+", rb"rtibia x"), "'x' is not a number"),
])
def test_an_error_in_any_block_is_named_as_by_one_process(mocap, tmp_path, small_blocks, clip, change, words):
    path = _rewritten(mocap, tmp_path, clip, change)
    error = _error(mocap, clip, path, workers=3)
    assert words in error[0] and error == _error(mocap, clip, path, workers=1)
    assert small_blocks and not all(small_blocks[0])


def _swap_two_bones(text):
    """The frame in the last quarter with its first two bone lines swapped (any order is valid)."""
    first = re.compile(rb"(?m)^\d+\r?\n([^\n]*\n)([^\n]*\n)").search(text, len(text) * 3 // 4)
    return text[:first.start(1)] + first.group(2) + first.group(1) + text[first.end(2):]


@needs_fork
@pytest.mark.parametrize("clip, change, forked", [
    (BVH, _late(rb"\n", rb"\n  \n"), False),  # a blank line: the lines are not the rows, seen before forking
    (AMC, _late(rb"\n", rb"\n\n"), False),
    (AMC, _swap_two_bones, True),  # its block fails the bulk parse
])
def test_what_blocks_cannot_read_one_process_does(mocap, tmp_path, small_blocks, clip, change, forked):
    path = _rewritten(mocap, tmp_path, clip, change)
    together = _read(mocap, clip, path, workers=3).positions
    assert len(small_blocks) == forked and not (forked and all(small_blocks[0]))
    np.testing.assert_array_equal(together, _read(mocap, clip, path).positions)


def test_how_many_blocks(monkeypatch):
    linux = sys.platform == "linux"
    assert parallel.block_count(4, 10 * parallel.MIN_BLOCK_BYTES) == (4 if linux else 1)
    assert parallel.block_count(4, parallel.MIN_BLOCK_BYTES * 3 // 2) == 1
    monkeypatch.setattr(parallel.os, "cpu_count", lambda: 2)
    assert parallel.block_count(None, 10 * parallel.MIN_BLOCK_BYTES) == (2 if linux else 1)
    monkeypatch.setattr(parallel.sys, "platform", "darwin")
    assert parallel.block_count(4, 10 * parallel.MIN_BLOCK_BYTES) == 1


@needs_fork
def test_a_block_that_raises_or_whose_process_dies_gives_none():
    def task(item):
        if item == 1:
            os._exit(3)  # the process dies without a word
        if item == 2:
            raise ValueError(item)
        return item * 10

    assert parallel.fork_map(task, [0, 1, 2, 3]) == [0, None, None, 30]
    assert parallel.fork_map(task, [2, 3]) == [None, 30]  # in this process too
