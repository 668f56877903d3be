"""Big arrays without huge-page stalls, for the length of one Keypose call.

numpy asks Linux to back every buffer of 4 MB or more with transparent huge pages. Where the
kernel's THP defrag setting is `madvise` (Ubuntu's default) and no huge page is free, each first
touch of such a buffer then waits on memory compaction (numpy issue 31590): on this project's
machine, the first write to a fresh 320 MB array took 0.8 s with the advice and 0.1 s without.
Keypose allocates and frees arrays of hundreds of MB over and over, so `small_pages` turns the
advice off while Keypose runs and restores numpy's setting after.

Work in threads (core/threads.py) allocates from a malloc arena per thread, and glibc keeps what
is freed there, up to tens of MB an arena after numpy's big temporaries: `give_back` returns it
to the system once the threads are done (on glibc; elsewhere it does nothing).
"""

import contextlib
import ctypes
import importlib
import sys


def _advice_switch():
    """numpy's own switch of the advice (private, but stable since numpy 1.16), or None."""
    for name in ("numpy._core.multiarray", "numpy.core.multiarray"):
        try:
            return importlib.import_module(name)._set_madvise_hugepage
        except (ImportError, AttributeError):
            continue
    return None


@contextlib.contextmanager
def small_pages():
    """Within: numpy's new buffers get no huge-page advice. Usable as a decorator; nests."""
    switch = _advice_switch()
    if switch is None:
        yield
        return
    before = switch(False)
    try:
        yield
    finally:
        switch(before)


def _malloc_trim():
    """glibc's malloc_trim, or None (another C library, another system)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError):
        return None


_TRIM = _malloc_trim()


def give_back():
    """Return the memory freed in every malloc arena to the system."""
    if _TRIM is not None:
        _TRIM(0)
