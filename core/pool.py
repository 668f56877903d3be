"""Many files at once: one after another here, in worker processes, or as tasks of a Dask cluster.

`run(task, items, jobs, scheduler)` calls `task(item)` for every item and returns, in the items'
order, (value, None) or (None, the one-line error it raised): a bad file never stops the others.
The CLI's tasks are picklable functions run in spawned worker processes (standard library only,
the same on every platform). The batch job's task is `Servers`: a long-lived worker process per
thread (a Blender) that answers one request line with one reply line (`serve` is its other end),
so a worker starts once, not once a file. With a scheduler address each item is one Dask task
(Dask is imported only then). Ctrl-C terminates the workers; the callers write their outputs
only at the end, whole (`replacing`), so an interrupted run leaves no half-written file.
"""

import contextlib
import functools
import json
import multiprocessing
import operator
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

from .errors import KeyposeError
from .threads import THREADS_VARIABLE, cpu_count

DASK_HINT = 'pip install "dask[distributed]"'
MARKER = "\x1ekeypose-reply\x1e"  # starts a reply on a worker's stdout, among whatever else it prints
PLUGIN = "keypose-servers"


def default_jobs():
    """Worker processes when --jobs is not given: one per CPU."""
    return cpu_count()


def run(task, items, jobs=None, scheduler=None, what="files", then=None, errors=True, failed=None, stream=None):
    """[(task(item), None) or (None, error)] in the order of `items`, in `jobs` worker processes
    (None: one per CPU) or on the Dask cluster at `scheduler`. `then(item, value)`, if given, runs
    here as each value arrives (to write it out) and its result is kept instead. Errors are printed
    as they come (unless not `errors`), a progress bar on a terminal, and a summary line at the end
    when there are several items; `failed(value)` gives the error of a value that is a failure
    (the batch job reports a bad file as a value), for the count."""
    items = list(items)
    jobs = min(jobs or default_jobs(), max(len(items), 1))
    results = [None] * len(items)
    progress = Progress(len(items), what, stream, errors)
    if scheduler:
        source = _dask(task, items, scheduler)
    elif jobs == 1 or len(items) < 2:
        source = ((i, _attempt(task, item)) for i, item in enumerate(items))
    elif isinstance(task, Servers):
        source = _threads(task, items, jobs)
    else:
        source = _processes(task, items, jobs)
    try:
        with contextlib.closing(source):
            for index, outcome in source:
                if then and outcome[1] is None:
                    outcome = _attempt(functools.partial(then, items[index]), outcome[0])
                results[index] = outcome
                progress.step(outcome[1] if outcome[1] or not failed else failed(outcome[0]))
    except BaseException:
        progress.stream.write("\n" if progress.live else "")
        raise
    finally:
        if isinstance(task, Servers):
            task.close()
    progress.finish()
    return results


def describe(error):
    """One line on an error: the core's own as it says it, a file's with its name, else its type."""
    if any(cls.__name__ == "KeyposeError" for cls in type(error).__mro__):  # by name: see _dask
        return str(error)
    if isinstance(error, OSError) and error.filename:
        return f"{error.filename}: {error.strerror or error}"
    return f"{type(error).__name__}: {error}"


def _attempt(task, item):
    try:
        return task(item), None
    except Exception as error:  # any failure is this item's: reported, the others go on
        return None, describe(error)


def _indexed(job):
    task, index, item = job
    return index, _attempt(task, item)


def _quiet_worker():
    """A worker leaves Ctrl-C to its parent (which terminates it) and array work to one thread,
    as the other workers keep the other CPUs busy."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault(THREADS_VARIABLE, "1")


def _processes(task, items, jobs):
    pool = multiprocessing.get_context("spawn").Pool(jobs, initializer=_quiet_worker)
    finished = False
    try:
        yield from pool.imap_unordered(_indexed, [(task, i, item) for i, item in enumerate(items)])
        finished = True
    finally:
        pool.close() if finished else pool.terminate()
        pool.join()


def _threads(servers, items, jobs):
    executor = ThreadPoolExecutor(jobs, thread_name_prefix="keypose-worker")
    futures = {executor.submit(_attempt, servers, item): i for i, item in enumerate(items)}
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    except BaseException:
        for future in futures:
            future.cancel()
        servers.close(kill=True)  # the threads waiting on their worker's reply get its end of file
        raise
    finally:
        executor.shutdown(wait=True)


def _import_dask():
    try:
        import cloudpickle
        import distributed
    except ImportError:
        raise KeyposeError(f"--scheduler needs Dask: {DASK_HINT}") from None
    return distributed, cloudpickle


def _dask(task, items, scheduler):
    """Each item a task on the cluster at `scheduler`. The scheduler unpickles the task graph, so
    it gets the task as bytes, and only the standard library's and cloudpickle's callables; this
    module goes to the workers by value (the batch job's copy lives in a package only Blender can
    import), so its code there names no other module of Keypose."""
    distributed, cloudpickle = _import_dask()
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        client = distributed.Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as error:
        raise KeyposeError(f"--scheduler {scheduler}: no Dask scheduler answers there ({error})") from None
    futures, plugin = [], isinstance(task, Servers)
    try:
        if plugin:
            client.register_plugin(_servers_plugin(distributed, task), name=PLUGIN)
        packed = cloudpickle.dumps(functools.partial(_attempt, _ask_plugin if plugin else task))
        function = client.submit(cloudpickle.loads, packed, pure=False)
        futures = [client.submit(operator.call, function, item, pure=False) for item in items]
        index = {future.key: i for i, future in enumerate(futures)}
        for future in distributed.as_completed(futures):
            try:
                yield index[future.key], future.result()
            except Exception as error:  # e.g. a worker where Keypose's `core` is not importable
                yield index[future.key], (None, describe(error))
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        if plugin:
            with contextlib.suppress(Exception):
                client.unregister_worker_plugin(PLUGIN)
        client.close()


def _servers_plugin(distributed, servers):
    class ServersPlugin(distributed.WorkerPlugin):
        """The worker processes of one job on a Dask worker, closed with the job."""

        def __init__(self, servers):
            self.servers = servers

        def teardown(self, worker):
            self.servers.close()

    return ServersPlugin(servers)


def _ask_plugin(request):
    import distributed

    return distributed.get_worker().plugins[PLUGIN].servers(request)


class Servers:
    """`servers(request)`: the reply of this thread's worker process, started on first use with
    `argv` (None as its first item: this Python). A worker that dies is started afresh for the
    next request."""

    def __init__(self, argv):
        self.argv = list(argv)
        self._local, self._lock, self._all = threading.local(), threading.Lock(), []

    def __getstate__(self):  # to a Dask worker: the command only
        return {"argv": self.argv}

    def __setstate__(self, state):
        self.__init__(state["argv"])

    def __call__(self, request):
        worker = getattr(self._local, "worker", None)
        if worker is None:
            worker = self._start()
        worker.stdin.write(json.dumps(request) + "\n")
        worker.stdin.flush()
        for line in worker.stdout:
            _, marker, reply = line.partition(MARKER)
            if marker:
                return json.loads(reply)
        self._local.worker = None
        raise RuntimeError(f"the worker process stopped (status {worker.wait()}) before it replied")

    def _start(self):
        argv = [self.argv[0] or sys.executable] + self.argv[1:]
        env = dict(os.environ)
        env.setdefault(THREADS_VARIABLE, "1")
        worker = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True,
                                  encoding="utf-8", errors="replace")
        with self._lock:
            self._all.append(worker)
        self._local.worker = worker
        return worker

    def close(self, kill=False):
        """End every worker: at the end of its input (or at once, with `kill`)."""
        with self._lock:
            workers, self._all = self._all, []
        for worker in workers:
            if kill:
                worker.kill()
            with contextlib.suppress(OSError):
                worker.stdin.close()
        for worker in workers:
            worker.wait()


def serve(handle):
    """The worker's end of `Servers`: a reply `handle(request)` to every request line on stdin,
    until its end. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for line in sys.stdin:
        reply = handle(json.loads(line))
        sys.stdout.write("\n" + MARKER + json.dumps(reply) + "\n")
        sys.stdout.flush()


@contextlib.contextmanager
def replacing(path, mode="w"):
    """A file to write `path` through: a temporary one beside it, renamed to `path` once it is
    complete, removed if the writing fails or is interrupted."""
    path = os.path.abspath(path)
    temporary = os.path.join(os.path.dirname(path), f".{os.path.basename(path)}.{secrets.token_hex(4)}.part")
    file = open(temporary, "x" + mode.replace("w", ""), **({} if "b" in mode else {"encoding": "utf-8"}))
    try:
        with file:
            yield file
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


class Progress:
    """Items done, failed and time left on one redrawn line (on a terminal, for several items),
    errors above it, then a summary line (for several items)."""

    WIDTH = 30

    def __init__(self, total, what="files", stream=None, errors=True):
        self.total, self.what, self.done, self.failed, self.errors = total, what, 0, 0, errors
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty() and total > 1
        self.start = time.monotonic()

    def step(self, error=None):
        self.done += 1
        self.failed += error is not None
        if error is not None and self.errors:
            self._clear()
            self.stream.write(f"error: {error}\n")
        if self.live:
            self.stream.write("\r" + self.bar())
        self.stream.flush()

    def _clear(self):
        if self.live:
            self.stream.write("\r" + " " * len(self.bar()) + "\r")

    def bar(self):
        filled = self.WIDTH * self.done // max(self.total, 1)
        elapsed = time.monotonic() - self.start
        left = elapsed / self.done * (self.total - self.done) if self.done else 0.0
        return (f"[{'#' * filled}{'.' * (self.WIDTH - filled)}] {self.done}/{self.total} {self.what}, "
                f"{self.failed} failed, {_clock(left)} left ")

    def finish(self):
        if self.total < 2:
            return
        self._clear()
        self.stream.write(f"keypose: {self.done} {self.what} in {_clock(time.monotonic() - self.start)}: "
                          f"{self.done - self.failed} done, {self.failed} failed\n")
        self.stream.flush()


def _clock(seconds):
    minutes, seconds = divmod(int(round(seconds)), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{seconds:02d}" if minutes >= 60 else f"{minutes}:{seconds:02d}"
