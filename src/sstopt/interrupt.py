"""One interrupt contract for every command: SIGINT and SIGTERM stop the work quietly.

The ``sstopt`` command (:func:`sstopt._entry.main`, before it imports the
command line) and :func:`sstopt.cli.main` call :func:`install` first thing:
both signals then raise :class:`Interrupted` (a :class:`KeyboardInterrupt`,
so every ``except KeyboardInterrupt`` and ``finally`` already does the right
thing) in the main process; ``main`` catches it, prints one line
(:func:`stopped`, :data:`MESSAGE`) and exits with :func:`exit_status` (130
for SIGINT, 143 for SIGTERM, the shell's convention 128 + signal number).

Worker processes (the process pool of ``reproduce --jobs N``, the Dask
workers of ``sweep run``) call :func:`quiet_worker`: they ignore SIGINT (a
terminal's Ctrl-C goes to the whole process group; the main process decides)
and die silently on SIGTERM, which the main process sends them when it stops.

IPOPT catches the interrupt inside CasADi and returns; the collocation layer
turns that return into a ``KeyboardInterrupt`` again, so an interrupted solve
is never reported as "not converged".  Elsewhere (CVODES) CasADi turns it into
a ``RuntimeError``; :func:`check`, called by the solver driver after every
solve and where such errors are caught, raises it again.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from typing import TextIO

__all__ = ["MESSAGE", "Interrupted", "check", "exit_status", "filter_stderr", "install",
           "quiet_worker", "received", "reset", "stopped"]

#: The one line an interrupted command prints on stderr.
MESSAGE = "sstopt: interrupted"

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: int | None = None
_installed = False


class Interrupted(KeyboardInterrupt):
    """Raised in the main process by SIGINT or SIGTERM; ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _handler(signum: int, frame: object) -> None:
    global _received
    if _received is None:
        _received = signum
    raise Interrupted(signum)


def install() -> Callable[[], None]:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` (main thread only; else a no-op).

    Returns a function that restores the previous handlers (and ``sys.stderr``
    if :func:`filter_stderr` replaced it), so that calling the command line
    from Python (tests, notebooks) leaves the caller's signal handling as it was.
    """
    global _received, _installed
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    _received = None
    _installed = True
    previous = {sig: signal.getsignal(sig) for sig in _SIGNALS}
    stderr = sys.stderr
    for sig in _SIGNALS:
        signal.signal(sig, _handler)

    def restore() -> None:
        global _installed
        _installed = False
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        if isinstance(sys.stderr, _QuietStderr) and sys.stderr._stream is stderr:
            sys.stderr = stderr

    return restore


def received() -> int | None:
    """The first signal received since :func:`install` (or :func:`reset`), or None."""
    return _received


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived since :func:`install`.

    A C library can swallow the interrupt: CasADi turns the exception our
    handler raises inside CVODES into a ``RuntimeError``, which a caller may
    take for a failed integration.  The solver driver calls this after every
    solve and wherever such an error is caught, so the work still stops.  A
    no-op when :func:`install` is not in force (library use).
    """
    if _installed and _received is not None:
        raise Interrupted(_received)


def reset() -> None:
    """Forget a received signal (tests)."""
    global _received
    _received = None


def exit_status(exc: BaseException | None = None) -> int:
    """130 for SIGINT (or a plain KeyboardInterrupt), 143 for SIGTERM."""
    signum = getattr(exc, "signum", None) or _received or signal.SIGINT
    return 128 + int(signum)


def stopped(exc: BaseException | None = None) -> int:
    """End an interrupted command: ignore further signals, print :data:`MESSAGE` on stderr.

    Returns the exit status (:func:`exit_status`).
    """
    ignore_further()
    print(MESSAGE, file=sys.stderr, flush=True)
    return exit_status(exc)


def ignore_further() -> None:
    """Ignore further SIGINT/SIGTERM while the process cleans up and exits."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in _SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def quiet_worker() -> None:
    """Signal dispositions of a worker process: ignore SIGINT, die silently on SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class _QuietStderr:
    """``sys.stderr`` without CasADi's "KeyboardInterruptException" warning line.

    CasADi prints that warning (through ``sys.stderr``) when an interrupt stops
    IPOPT; the command line's own "interrupted" line says it once.
    """

    _MARK = "KeyboardInterruptException"

    def __init__(self, stream: TextIO):
        self._stream = stream
        self._held = ""

    def write(self, text: str) -> int:
        if self._held or (text.startswith("CasADi - ") and "\n" not in text):
            self._held += text
            if "\n" not in self._held:
                return len(text)
            text, self._held = self._held, ""
        if self._MARK in text and text.lstrip().startswith("CasADi"):
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def filter_stderr() -> None:
    """Drop CasADi's interrupt warning from ``sys.stderr`` (the command line calls it)."""
    if not isinstance(sys.stderr, _QuietStderr) and sys.stderr is not None:
        sys.stderr = _QuietStderr(sys.stderr)
