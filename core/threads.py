"""Array work split over a thread per CPU.

numpy lets go of the GIL inside its loops, so the chunks of one array computation (forward
kinematics of a long take, a few thousand frames a chunk) run on every core at once in threads,
inside Blender too; each chunk is computed as it would be alone, so the results are those of one
thread. At most MAX_THREADS, as each holds its chunk's temporaries; the environment variable
KEYPOSE_THREADS sets the number (1 for a batch job that already runs a clip per CPU).
"""

import contextlib
import os
from concurrent.futures import ThreadPoolExecutor

from .errors import ParameterError

MAX_THREADS = 8  # beyond this the GIL gives little more speed, and each thread holds its temporaries
THREADS_VARIABLE = "KEYPOSE_THREADS"


def cpu_count():
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def thread_count():
    """The threads array work runs in: KEYPOSE_THREADS if it is set, else one per CPU up to MAX_THREADS."""
    given = os.environ.get(THREADS_VARIABLE, "").strip()
    if not given:
        return min(cpu_count(), MAX_THREADS)
    if not given.isdigit() or int(given) < 1:
        raise ParameterError(f"{THREADS_VARIABLE} must be a whole number of threads >= 1, not {given!r}")
    return int(given)


@contextlib.contextmanager
def one_thread():
    """Array work in one thread meanwhile, unless KEYPOSE_THREADS says otherwise (this process is
    one of several busy workers; the processes it starts inherit the setting)."""
    if THREADS_VARIABLE in os.environ:
        yield
        return
    os.environ[THREADS_VARIABLE] = "1"
    try:
        yield
    finally:
        os.environ.pop(THREADS_VARIABLE, None)


def thread_map(task, items):
    """[task(item) for item in items], in `thread_count()` threads (here, with one item or one
    thread). The first exception a task raises is raised here, once the tasks started have
    finished."""
    items = list(items)
    threads = min(thread_count(), len(items))
    if threads < 2:
        return [task(item) for item in items]
    with ThreadPoolExecutor(threads, thread_name_prefix="keypose") as pool:
        return list(pool.map(task, items))


@contextlib.contextmanager
def background():
    """`submit(task, *args)` -> a future: a thread to run array work in while this one does what
    only it may (Blender's data is the main thread's)."""
    with ThreadPoolExecutor(1, thread_name_prefix="keypose") as pool:
        yield pool.submit
