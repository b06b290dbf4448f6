"""SIGINT (Ctrl-C) where Python code runs inside FMUs.

pythonfmu turns an exception raised in a slave's callback into ``fmi2Fatal``, so a
:class:`KeyboardInterrupt` that Python raises while a slave steps would be reported as a failure of
that FMU and would end the instance. Inside :func:`deferred`, SIGINT only sets a flag; the
co-simulation master checks it between steps (:meth:`Deferred.check`) and stops there with
:class:`Interrupted`, which carries what was computed so far. Outside, SIGINT raises
:class:`KeyboardInterrupt` as usual. The command line turns both into exit status 130 and the line
``conedea: interrupted``.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Any, Iterator


class Interrupted(KeyboardInterrupt):
    """SIGINT, raised where a run could stop cleanly; ``result`` holds what was computed so far."""

    def __init__(self, message: str = "interrupted", result: Any = None, time: float | None = None):
        super().__init__(message)
        self.result, self.time = result, time


class Deferred:
    """The flag that a deferred SIGINT sets."""

    def __init__(self) -> None:
        self.requested = False
        self.blocks = 0  # blocks of steps done under this deferral (the master counts them)

    def _handler(self, signum, frame) -> None:
        self.requested = True

    def check(self, result: Any = None, time: float | None = None) -> None:
        """Raise :class:`Interrupted` (with ``result``) if SIGINT arrived; count a block done."""
        self.blocks += 1
        if self.requested:
            raise Interrupted("interrupted" if time is None else f"interrupted at t = {time:.6g} s", result, time)


_active: Deferred | None = None


@contextlib.contextmanager
def deferred() -> Iterator[Deferred]:
    """SIGINT sets a flag for the block instead of raising (main thread only; nested blocks share
    one flag). On leaving, the previous handler is restored, and a SIGINT that arrived and was not
    acted on raises :class:`Interrupted` then."""
    global _active
    if _active is not None:
        yield _active
        return
    state = Deferred()
    if threading.current_thread() is not threading.main_thread():
        yield state  # signals are only delivered to the main thread: nothing to defer
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        yield state
        return
    signal.signal(signal.SIGINT, state._handler)
    _active = state
    try:
        yield state
    finally:
        _active = None
        signal.signal(signal.SIGINT, previous)
    state.check()  # a SIGINT that the block did not act on is not lost
