"""Array work in a thread per CPU (core/threads.py): the results are those of one thread."""

import threading

import pytest

from core import threads
from core.errors import ParameterError


def test_results_come_in_order_from_several_threads(monkeypatch):
    monkeypatch.setattr(threads, "cpu_count", lambda: 3)
    barrier = threading.Barrier(3, timeout=10)  # passes only if three tasks run at once

    def task(i):
        barrier.wait()
        return i * i, threading.get_ident()

    results = threads.thread_map(task, range(3))
    assert [r for r, _ in results] == [0, 1, 4]
    assert len({ident for _, ident in results}) == 3


def test_a_task_that_raises_raises_here(monkeypatch):
    monkeypatch.setattr(threads, "cpu_count", lambda: 2)

    def task(i):
        if i == 3:
            raise ValueError("frame 3 is bad")
        return i

    with pytest.raises(ValueError, match="frame 3"):
        threads.thread_map(task, range(6))


def test_one_cpu_runs_here(monkeypatch):
    monkeypatch.setattr(threads, "cpu_count", lambda: 1)
    assert threads.thread_map(lambda i: threading.get_ident(), range(4)) == [threading.get_ident()] * 4


def test_the_threads_are_capped_and_can_be_set(monkeypatch):
    monkeypatch.delenv(threads.THREADS_VARIABLE, raising=False)
    monkeypatch.setattr(threads, "cpu_count", lambda: 64)
    assert threads.thread_count() == threads.MAX_THREADS
    monkeypatch.setenv(threads.THREADS_VARIABLE, "1")
    assert threads.thread_map(lambda i: threading.get_ident(), range(4)) == [threading.get_ident()] * 4
    monkeypatch.setenv(threads.THREADS_VARIABLE, "3")
    assert threads.thread_count() == 3


@pytest.mark.parametrize("bad", ["0", "-2", "two", "1.5"])
def test_a_bad_thread_count_is_named(monkeypatch, bad):
    monkeypatch.setenv(threads.THREADS_VARIABLE, bad)
    with pytest.raises(ParameterError, match=f"KEYPOSE_THREADS.*{bad!r}"):
        threads.thread_map(abs, range(3))
