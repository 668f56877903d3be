"""Reading one big file in several processes: forked, each poses its own block of frames into
memory they all share, so that a file is read as fast as the machine's cores allow.

Only where `fork` is the way processes start (Linux): the children then see the file's bytes
and the reader's state without copying them. A reader tries the parallel path first for a big
file and, when any block fails, reads the whole file again in one process: that one says what
is wrong, naming the line and frame, and reads what the blocks could not (a blank line, a
frame number out of step).
"""

import mmap
import multiprocessing
import os
import sys

import numpy as np

from . import count_lines, line_end

MIN_BLOCK_BYTES = 1 << 24  # 16 MB of text per process at least: below that, forking costs more than it saves


def block_count(workers, n_bytes):
    """How many processes read n_bytes of text when the caller allows `workers` (None: one per CPU)."""
    if sys.platform != "linux":
        return 1
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    return max(1, min(workers, n_bytes // MIN_BLOCK_BYTES))


def shared_empty(shape):
    """An uninitialised float64 array that processes forked after this call write into and all see."""
    n_bytes = max(1, int(np.prod(shape)) * 8)
    return np.frombuffer(mmap.mmap(-1, n_bytes), np.float64, int(np.prod(shape))).reshape(shape)


def fork_map(task, items):
    """[task(item) for item in items], each item in its own process (the first in this one).

    A task returns something small (its big results go into a `shared_empty` array made before);
    a task that raises, or whose process dies, gives None.
    """
    context = multiprocessing.get_context("fork")
    children = []
    try:
        for item in items[1:]:
            receive, send = context.Pipe(duplex=False)
            child = context.Process(target=_send, args=(task, item, send), daemon=True)
            child.start()
            send.close()
            children.append((child, receive))
        results = [_result(task, item) for item in items[:1]]
        return results + [_received(receive) for _, receive in children]
    except BaseException:  # interrupted: the children's work is wasted
        for child, _ in children:
            child.terminate()
        raise
    finally:
        for child, receive in children:
            child.join()
            receive.close()


def _received(receive):
    try:
        return receive.recv()
    except EOFError:  # the child died
        return None


def _result(task, item):
    try:
        return task(item)
    except Exception:  # the one-process reread reports it, with its line and frame
        return None


def _send(task, item, send):
    send.send(_result(task, item))
    send.close()


def line_blocks(data, start, end, parts, lines_per_block=1):
    """`parts` blocks (start, stop, first line, line after) of data[start:end], about equal in bytes,
    each a whole number of lines and of `lines_per_block` lines; lines are counted from 0.

    `end` is the `text_end`: the last line has no line end there. Blocks may be empty when
    lines are few.
    """
    bounds, firsts = [start], [0]
    for k in range(1, parts):
        at = max(bounds[-1], line_end(data, start + (end - start) * k // parts, end))
        lines = firsts[-1] + count_lines(data, bounds[-1], at)
        while lines % lines_per_block and at < end:
            at, lines = line_end(data, at, end), lines + 1
        bounds.append(at)
        firsts.append(lines)
    bounds.append(end)
    firsts.append(firsts[-1] + count_lines(data, bounds[-2], end) + (end > bounds[-2]))
    return [(bounds[k], bounds[k + 1], firsts[k], firsts[k + 1]) for k in range(parts)]
