"""Progress on stderr for long runs: a bar on a terminal, plain lines elsewhere (logs and pipes).

On a terminal the bar is redrawn in place at most ten times a second. Elsewhere a plain line
``label: 40 % (12 s elapsed, about 18 s left)`` is written when the run has taken ``first`` seconds
and then every ``interval`` seconds, so that a short run writes nothing and a long one shows it
is alive. The time left is shown only once there is something to estimate it from.
``CONEDEA_PROGRESS=0`` in the environment turns progress off.
:class:`Heartbeat` is the same for work whose fraction is not known (a figure of the report).
"""

from __future__ import annotations

import os
import sys
import threading
import time


def _left(since: float, frac: float, frac_mark: float) -> str:
    """The time left at the rate since the first progress (``frac_mark`` done ``since`` seconds
    ago): the start-up before the first piece of work (imports, compiling, starting workers) is not
    taken for the pace of the work."""
    if frac >= 1.0:
        return "done"
    if frac <= frac_mark or since <= 0.0:
        return "estimating the time left"
    return f"about {since * (1.0 - frac) / (frac - frac_mark):.0f} s left"


class Progress:
    """``with Progress("thd-sweep", total) as bar: bar.update(k)``."""

    def __init__(self, label: str, total: float, stream=None, enabled: bool | None = None, width: int = 30,
                 first: float = 5.0, interval: float = 10.0):
        self.label, self.total, self.width = label, float(total), width
        self.stream = stream or sys.stderr
        self.enabled = os.environ.get("CONEDEA_PROGRESS", "1") != "0" if enabled is None else enabled
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self.first, self.interval = first, interval
        self.start = time.perf_counter()
        self.last = 0.0
        self.next_line = self.start + first
        self.done = 0.0
        self.drawn = False
        self.mark: tuple[float, float] | None = None  # (time, fraction) of the first progress

    def _frac(self, done: float) -> float:
        return 0.0 if self.total <= 0 else min(1.0, max(0.0, done / self.total))

    def update(self, done: float, force: bool = False) -> None:
        self.done = done
        if not self.enabled:
            return
        now = time.perf_counter()
        frac, elapsed = self._frac(done), now - self.start
        if self.mark is None and frac > 0.0:
            self.mark = (now, frac)
        left = "estimating the time left" if self.mark is None else _left(now - self.mark[0], frac, self.mark[1])
        if self.tty:
            if not force and now - self.last < 0.1:
                return
            self.last = now
            filled = int(round(frac * self.width))
            self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                              f"{100 * frac:5.1f} %  {elapsed:6.1f} s elapsed, {left} ")
            self.drawn = True
        else:
            if now < self.next_line and not (force and self.drawn):
                return
            self.next_line = now + self.interval
            self.stream.write(f"{self.label}: {100 * frac:.0f} % ({elapsed:.0f} s elapsed, {left})\n")
            self.drawn = True
        self.stream.flush()

    def fraction(self, frac: float) -> None:
        """For callers that report a fraction of the work done."""
        self.update(frac * self.total)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self.drawn:
            self.update(self.done, force=True)
            if self.tty:
                self.stream.write("\n")
            self.stream.flush()


class Heartbeat:
    """``with Heartbeat("paper: fig5"):`` -- a line every ``interval`` seconds while the block runs
    (after ``first`` seconds), for work that reports no fraction."""

    def __init__(self, label: str, stream=None, enabled: bool = True, first: float = 5.0, interval: float = 10.0):
        self.label, self.stream = label, stream or sys.stderr
        self.enabled = enabled and os.environ.get("CONEDEA_PROGRESS", "1") != "0"
        self.first, self.interval = first, interval
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _beat(self) -> None:
        start = time.perf_counter()
        wait = self.first
        while not self._stop.wait(wait):
            self.stream.write(f"{self.label}: running, {time.perf_counter() - start:.0f} s\n")
            self.stream.flush()
            wait = self.interval

    def __enter__(self) -> "Heartbeat":
        if self.enabled:
            self._thread = threading.Thread(target=self._beat, name="conedea-heartbeat", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
