"""`pool.run` with --jobs: this process works beside its workers, a worker that dies costs only
the item it had, and a Ctrl-C that a task swallows still stops the run."""

import functools
import multiprocessing
import os
import signal
import threading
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


def test_a_worker_command_that_cannot_start_leaves_every_item_to_this_process(tmp_path, capfd):
    missing = str(tmp_path / "no-such-blender")
    def here(item):
        time.sleep(0.1)  # long enough for both helpers to take an item
        return "here", item

    servers = pool.Servers([missing, "--serve"], here=here)
    results = _within(60, lambda: pool.run(servers, range(6), jobs=3, errors=False))
    assert results == [(("here", item), None) for item in range(6)]
    warnings = [line for line in capfd.readouterr().err.splitlines() if "could not start" in line]
    assert 1 <= len(warnings) <= 2  # one for each worker that could not start, naming why
    assert all(missing in line for line in warnings)


def test_a_worker_that_cannot_start_while_this_process_waits_still_ends_the_run():
    """This process is waiting for the helper's item when the helper gives it back."""
    taken = threading.Event()

    def cannot_start(item):
        taken.set()
        time.sleep(0.2)  # this process meanwhile finds the queue empty and waits
        raise OSError(24, "Too many open files")

    def here(item):
        taken.wait(10)
        return item

    stopped = []
    source = pool._shared(here, [0, 1], 2, cannot_start, lambda kill: stopped.append(kill))
    assert sorted(_within(10, lambda: list(source))) == [(0, (0, None)), (1, (1, None))]
    assert stopped == [False]


def _within(seconds, make):
    results = []
    thread = threading.Thread(target=lambda: results.append(make()), daemon=True)
    thread.start()
    thread.join(seconds)
    assert results, f"did not return within {seconds} s"
    return results[0]


def _files(tmp_path, sizes):
    paths = []
    for number, size in enumerate(sizes):
        path = tmp_path / f"take{number}.bvh"
        path.write_bytes(b"x" * size)
        paths.append(str(path))
    return paths


def test_dask_batches_join_consecutive_small_files_up_to_a_tasks_worth(tmp_path, monkeypatch):
    monkeypatch.setattr(pool, "TASK_BYTES", 250)
    items = _files(tmp_path, [100, 100, 100, 400, 100]) + ["a request, not a file"]
    assert pool._batches(items, threads=0) == [[0, 1], [2], [3], [4], [5]]


def test_dask_batches_are_enough_to_keep_every_worker_thread_busy(tmp_path):
    items = _files(tmp_path, [10] * 40)
    batches = pool._batches(items, threads=2)
    assert len(batches) == pool.BATCHES_PER_THREAD * 2 and sum(batches, []) == list(range(40))
    assert pool._batches(items[:1], threads=2) == [[0]]
