"""A small progress bar on stderr for long runs (only on a terminal, so logs and pipes stay clean)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("thd-sweep", total) as bar: bar.update(k)``; draws at most ten times a second."""

    def __init__(self, label: str, total: float, stream=None, enabled: bool | None = None, width: int = 30):
        self.label, self.total, self.width = label, float(total), width
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.start = time.perf_counter()
        self.last = 0.0
        self.done = 0.0

    def update(self, done: float, force: bool = False) -> None:
        self.done = done
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.1):
            return
        self.last = now
        frac = 0.0 if self.total <= 0 else min(1.0, done / self.total)
        filled = int(round(frac * self.width))
        elapsed = now - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                          f"{100 * frac:5.1f} %  {elapsed:6.1f} s elapsed, {eta:6.1f} s left ")
        self.stream.flush()

    def fraction(self, frac: float) -> None:
        """For callers that report a fraction of the work done."""
        self.update(frac * self.total)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled:
            self.update(self.done, force=True)
            self.stream.write("\n")
            self.stream.flush()
