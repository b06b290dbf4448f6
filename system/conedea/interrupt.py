"""SIGINT (Ctrl-C) and SIGTERM where Python code runs inside FMUs.

pythonfmu turns an exception raised in a slave's callback into ``fmi2Fatal``, so a
:class:`KeyboardInterrupt` that Python raises while a slave steps would be reported as a failure of
that FMU and would end the instance. Inside :func:`deferred`, SIGINT only sets a flag; the
co-simulation master checks it between steps (:meth:`Deferred.check`) and stops there with
:class:`Interrupted`, which carries what was computed so far. Outside, SIGINT raises
:class:`KeyboardInterrupt` as usual. The command line turns both into exit status 130 and the line
``conedea: interrupted``.

SIGTERM (``kill PID``, a batch system's time limit) is handled the same way once the command line
entered :func:`terminate_as_interrupt`: it raises :class:`Terminated`, a
:class:`KeyboardInterrupt` too, so that every path that keeps what was computed on SIGINT (the
rows and WAV so far, the points of a sweep, the figures of ``paper``, worker processes ended)
runs for it as well; the command line ends it with status 143 (128 + 15). Without this, Python
dies at once on SIGTERM: temporary files stay behind, the samples computed are lost and the
workers of a process pool are orphaned.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Any, Iterator


#: the signals a run stops on cleanly (SIGINT always; SIGTERM inside :func:`terminate_as_interrupt`)
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """SIGINT, raised where a run could stop cleanly; ``result`` holds what was computed so far."""

    def __init__(self, message: str = "interrupted", result: Any = None, time: float | None = None,
                 signum: int = signal.SIGINT):
        super().__init__(message)
        self.result, self.time, self.signum = result, time, signum


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised by the handler :func:`terminate_as_interrupt` installs."""

    signum = signal.SIGTERM


def _raise_terminated(signum, frame) -> None:
    raise Terminated("terminated")


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` in the block (main thread only; a SIGTERM the process
    ignores or handles itself is left alone); the previous handler is restored on leaving."""
    previous = signal.getsignal(signal.SIGTERM)
    if threading.current_thread() is not threading.main_thread() or previous is not signal.SIG_DFL:
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def signal_number(exc: BaseException) -> int:
    """The signal that ``exc`` (a :class:`KeyboardInterrupt`) stands for."""
    return int(getattr(exc, "signum", signal.SIGINT))


class Deferred:
    """The flag that a deferred SIGINT sets."""

    def __init__(self) -> None:
        self.requested = False
        self.signum = signal.SIGINT  # the signal that arrived
        self.blocks = 0  # blocks of steps done under this deferral (the master counts them)

    def _handler(self, signum, frame) -> None:
        self.requested = True
        self.signum = signum

    def check(self, result: Any = None, time: float | None = None) -> None:
        """Raise :class:`Interrupted` (with ``result``) if SIGINT arrived; count a block done."""
        self.blocks += 1
        if self.requested:
            raise Interrupted("interrupted" if time is None else f"interrupted at t = {time:.6g} s", result, time,
                              self.signum)


_active: Deferred | None = None


@contextlib.contextmanager
def deferred() -> Iterator[Deferred]:
    """SIGINT sets a flag for the block instead of raising (main thread only; nested blocks share
    one flag), and so does SIGTERM where it would raise :class:`Terminated`. On leaving, the
    previous handlers are restored, and a signal that arrived and was not acted on raises
    :class:`Interrupted` then."""
    global _active
    if _active is not None:
        yield _active
        return
    state = Deferred()
    if threading.current_thread() is not threading.main_thread():
        yield state  # signals are only delivered to the main thread: nothing to defer
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    # SIGINT unless the process ignores it (a background job of a shell, nohup: where SIGTERM is the
    # way to stop a run, so SIGTERM is deferred all the same), SIGTERM where it would raise Terminated
    deferred_here = [s for s in SIGNALS if (previous[s] not in (signal.SIG_IGN, None) if s == signal.SIGINT
                                             else previous[s] is _raise_terminated)]
    if not deferred_here:
        yield state
        return
    for s in deferred_here:
        signal.signal(s, state._handler)
    _active = state
    try:
        yield state
    finally:
        _active = None
        for s in deferred_here:
            signal.signal(s, previous[s])
    state.check()  # a SIGINT that the block did not act on is not lost
