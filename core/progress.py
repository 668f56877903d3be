"""A progress bar for many files on the terminal: files done, failed and time left, then a summary line."""

import sys
import time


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
