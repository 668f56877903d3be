"""Many files at once: one after another here, in worker processes, or as tasks of a Dask cluster.

`run(task, items, jobs, scheduler)` calls `task(item)` for every item and returns, in the items'
order, (value, None) or (None, the one-line error it raised): a bad file never stops the others.
With `jobs` N, this process and N - 1 workers take the items in turn from one queue (`_shared`),
so this one works while they start. The CLI's tasks are picklable functions, run in spawned
worker processes (`Spawned`: the standard library's way, the same on every platform). The batch
job's task is `Servers`: a long-lived worker process (a Blender) that answers one request line
with one reply line (`serve` is its other end), so a worker starts once, not once a file. With a
scheduler address the items are Dask tasks, small files a few to a task (Dask is imported only
then). Ctrl-C terminates the workers; the callers write their outputs only at the end, whole
(`replacing`), so an interrupted run leaves no half-written file.
"""

import collections
import contextlib
import functools
import json
import multiprocessing
import operator
import os
import queue
import secrets
import signal
import subprocess
import sys
import threading

from .errors import KeyposeError
from .progress import Progress
from .threads import THREADS_VARIABLE, cpu_count, one_thread

DASK_HINT = 'pip install "dask[distributed]"'
MARKER = "\x1ekeypose-reply\x1e"  # starts a reply on a worker's stdout, among whatever else it prints
PLUGIN = "keypose-servers"
TASK_BYTES = 1 << 20  # of mocap text, about 0.2 s to read and detect: a Dask task's worth
BATCHES_PER_THREAD = 4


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
        source = _servers(task, items, jobs)
    else:
        source = _processes(task, items, jobs)
    try:
        with contextlib.closing(source), _remembering_ctrl_c() as interrupted:
            for index, outcome in source:
                if interrupted():
                    raise KeyboardInterrupt
                if then and outcome[1] is None:
                    outcome = _attempt(functools.partial(then, items[index]), outcome[0])
                results[index] = outcome
                progress.step(outcome[1] if outcome[1] or not failed else failed(outcome[0]))
    except BaseException:
        progress.stream.write("\n" if progress.live else "")
        raise
    progress.finish()
    return results


@contextlib.contextmanager
def _remembering_ctrl_c():
    """`interrupted()`: whether Ctrl-C came meanwhile. It raises KeyboardInterrupt as ever, and a
    task here that swallows it (Blender's operators turn it into their own error) still stops the
    run once it returns."""
    seen = []

    def remember(signum, frame):
        seen.append(signum)
        signal.default_int_handler(signum, frame)

    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, remember)
        try:
            yield lambda: bool(seen)
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    else:  # another thread, or a handler that is not Python's own: left as it is
        yield lambda: False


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


def _shared(task, items, jobs, helper_outcome, stop):
    """(index, outcome) of every item as it is done, by `jobs` processes: this one (`task` here)
    and jobs - 1 workers, each fed by a thread of its own (`helper_outcome(item)` there). All take
    the items in turn from one queue, so none waits while an item does, this one included, which
    works from the start while the workers start; a worker that cannot start leaves its items to
    the others. `stop(kill)` ends the workers."""
    pending, done = collections.deque(enumerate(items)), queue.SimpleQueue()

    def helper():
        if hasattr(signal, "pthread_sigmask"):  # Ctrl-C to the main thread, to end a read it waits in
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        while True:
            try:
                index, item = pending.popleft()
            except IndexError:
                return
            try:
                outcome = helper_outcome(item)
            except Exception as error:  # its worker cannot start: the item goes back, the others go on
                pending.appendleft((index, item))
                print(f"keypose: a worker process could not start ({describe(error)}); going on without it",
                      file=sys.stderr, flush=True)
                done.put(None)  # wakes this process, should it wait for that item
                return
            done.put((index, outcome))

    helpers = [threading.Thread(target=helper, name="keypose-worker", daemon=True) for _ in range(jobs - 1)]
    finished = False
    try:
        with one_thread():  # for this process's array work, and inherited by the workers it starts
            for thread in helpers:
                thread.start()
            left = len(items)
            while left:
                if done.empty() and pending:
                    try:
                        index, item = pending.popleft()
                    except IndexError:  # a helper took the last one meanwhile
                        continue
                    outcome = index, _attempt(task, item)
                else:
                    outcome = done.get()
                    if outcome is None:  # a helper gave its item back
                        continue
                left -= 1
                yield outcome
        finished = True
    finally:
        pending.clear()
        stop(kill=not finished)  # a helper waiting on its worker's reply gets its end of file
        for thread in helpers:
            thread.join()


def _processes(task, items, jobs):
    workers = Spawned()
    return _shared(task, items, jobs, functools.partial(workers.outcome, task), workers.close)


def _servers(servers, items, jobs):
    def outcome(request):
        servers.worker()  # one that cannot start raises here, not as the request's error
        return _attempt(servers, request)

    return _shared(servers.here, items, jobs, outcome, servers.close)


class Spawned:
    """`spawned.outcome(task, item)`: `_attempt(task, item)` in this thread's spawned worker process
    (started on first use; the standard library's way, the same on every platform). A worker that
    dies is started afresh for the next item."""

    def __init__(self):
        self._local, self._lock, self._all = threading.local(), threading.Lock(), []

    def outcome(self, task, item):
        if getattr(self._local, "worker", None) is None:
            context = multiprocessing.get_context("spawn")
            self._local.connection, theirs = context.Pipe()
            self._local.worker = context.Process(target=_answer, args=(theirs,), daemon=True)
            self._local.worker.start()
            theirs.close()
            with self._lock:
                self._all.append((self._local.worker, self._local.connection))
        try:
            self._local.connection.send((task, item))
            return self._local.connection.recv()
        except (EOFError, OSError):
            worker, self._local.worker = self._local.worker, None
            worker.join()
            return None, f"the worker process stopped (status {worker.exitcode}) before it replied"

    def close(self, kill=False):
        """End every worker: at the end of its input (or at once, with `kill`)."""
        with self._lock:
            workers, self._all = self._all, []
        for worker, connection in workers:
            if kill:
                worker.kill()
            connection.close()
        for worker, _connection in workers:
            worker.join()


def _answer(connection):
    """A spawned worker: the outcome of every (task, item) its parent sends, until it closes the
    pipe. Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            job = connection.recv()
        except EOFError:
            return
        connection.send(_attempt(*job))


def _import_dask():
    try:
        import cloudpickle
        import distributed
    except ImportError:
        raise KeyposeError(f"--scheduler needs Dask: {DASK_HINT}") from None
    return distributed, cloudpickle


def _dask(task, items, scheduler):
    """The items as tasks on the cluster at `scheduler`, small files several to a task (`_batches`).
    The scheduler unpickles the task graph, so it gets the task as bytes, and only the standard
    library's and cloudpickle's callables; this module goes to the workers by value (the batch
    job's copy lives in a package only Blender can import), so its code there names no other
    module of Keypose."""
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
        packed = cloudpickle.dumps(functools.partial(_attempts, _ask_plugin if plugin else task))
        function = client.submit(cloudpickle.loads, packed, pure=False)
        batches = _batches(items, sum(client.nthreads().values()))
        futures = client.map(operator.call, [function] * len(batches),
                             [[items[i] for i in batch] for batch in batches], pure=False)
        batch_of = {future.key: batch for batch, future in zip(batches, futures)}
        for future, outcomes in distributed.as_completed(futures, with_results=True, raise_errors=False):
            batch = batch_of[future.key]
            if future.status == "error":  # e.g. a worker where Keypose's `core` is not importable
                outcomes = [(None, describe(future.exception()))] * len(batch)
            yield from zip(batch, outcomes)
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        if plugin:
            with contextlib.suppress(Exception):
                client.unregister_worker_plugin(PLUGIN)
        client.close()


def _attempts(task, items):
    return [_attempt(task, item) for item in items]


def _batches(items, threads):
    """The items' indices in runs of consecutive items, one Dask task each: files smaller than
    TASK_BYTES together up to that size (Dask's own advice is tasks of 100 ms or more, as each
    costs some milliseconds of its own), in at least BATCHES_PER_THREAD runs per worker thread
    so that none waits for the last; anything else (a request, a file this process cannot see)
    alone."""
    sizes = [os.path.getsize(item) if isinstance(item, str) and os.path.isfile(item) else TASK_BYTES
             for item in items]
    limit = min(TASK_BYTES, sum(sizes) / max(1, BATCHES_PER_THREAD * threads))
    batches, size = [], 0
    for index, item_size in enumerate(sizes):
        if not batches or size + item_size > limit:
            batches.append([])
            size = 0
        batches[-1].append(index)
        size += item_size
    return batches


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
    `argv` (None as its first item: this Python); `here(request)`, the same reply in this process,
    which works beside its workers. A worker that dies is started afresh for the next request."""

    def __init__(self, argv, here=None):
        self.argv, self.here = list(argv), here
        self._local, self._lock, self._all = threading.local(), threading.Lock(), []

    def __getstate__(self):  # to a Dask worker: the command only
        return {"argv": self.argv}

    def __setstate__(self, state):
        self.__init__(state["argv"])

    def __call__(self, request):
        worker = self.worker()
        with contextlib.suppress(OSError):  # a worker that is gone: its end of file, below
            worker.stdin.write(json.dumps(request) + "\n")
            worker.stdin.flush()
        for line in worker.stdout:
            _, marker, reply = line.partition(MARKER)
            if marker:
                return json.loads(reply)
        self._local.worker = None
        raise RuntimeError(f"the worker process stopped (status {worker.wait()}) before it replied")

    def worker(self):
        """This thread's worker process, started if it has none."""
        return getattr(self._local, "worker", None) or self._start()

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
