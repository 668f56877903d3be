"""`pool.run` with --jobs: this process works beside its workers, a worker that dies costs only
the item it had, and a Ctrl-C that a task swallows still stops the run."""

import functools
import multiprocessing
import os
import signal
import time

import pytest

from core import pool


def _in_a_worker():
    return multiprocessing.parent_process() is not None


def whose(flag, item):
    """The pid of the process that did `item`. Here, first wait for a worker to do one, so that
    both kinds of process surely take part, however slowly the worker starts."""
    if _in_a_worker():
        open(flag, "a").close()
    else:
        deadline = time.monotonic() + 120
        while not os.path.exists(flag) and time.monotonic() < deadline:
            time.sleep(0.01)
    return os.getpid()


def dies_in_a_worker(flag, item):
    """A worker process ends at once on any item (as on a crash); this process does its items."""
    if _in_a_worker():
        open(flag, "a").close()
        os._exit(3)
    return whose(flag, item)


def test_with_two_jobs_this_process_and_a_worker_both_take_items(tmp_path):
    results = pool.run(with_flag(whose, tmp_path), range(12), jobs=2)
    pids = {value for value, error in results}
    assert all(error is None for _, error in results) and os.getpid() in pids and len(pids) == 2


def test_a_worker_that_dies_costs_only_its_item_and_is_started_afresh(tmp_path):
    results = pool.run(with_flag(dies_in_a_worker, tmp_path), range(12), jobs=2, errors=False)
    errors = [error for _, error in results if error is not None]
    assert len(results) == 12 and errors
    assert all(error == "the worker process stopped (status 3) before it replied" for error in errors)
    assert all(value == os.getpid() for value, error in results if error is None)
    assert len(errors) < 12  # this process did the rest, once a worker had died


def swallows_ctrl_c(item):
    """As Blender's operators do: the interrupt becomes the task's own business."""
    if item == 1:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            return "swallowed"
    return item


def test_a_ctrl_c_that_a_task_swallows_still_stops_the_run():
    done = []
    with pytest.raises(KeyboardInterrupt):
        pool.run(swallows_ctrl_c, range(4), jobs=1, then=lambda item, value: done.append(value))
    assert done == [0]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def with_flag(task, tmp_path):
    """`task` with its flag file bound, picklable for a spawned worker."""
    return functools.partial(task, str(tmp_path / "a-worker-did-one"))
