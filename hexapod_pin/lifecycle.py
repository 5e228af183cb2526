"""Process lifecycle of a command-line run: termination signals as exceptions, children that die with us.

A run writes into a staging folder and starts child processes (plot workers, the live meshcat
server). Python's default for SIGTERM and SIGHUP kills the process without running ``finally``
blocks or ``except`` clauses, which would leave the staging folder and orphaned children behind.
:func:`terminating_signals_raise` turns SIGINT, SIGTERM and SIGHUP into a :class:`Terminated`
exception (a ``KeyboardInterrupt``, so no ``except Exception`` swallows it) for the block, and
:func:`signals_deferred` holds them back while a few files are moved into place, so the output
is either the old run or the new one. :func:`die_with_parent` (Linux) makes a child process get
SIGTERM when its parent dies, even by SIGKILL.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal
import threading
from collections.abc import Iterator
from types import FrameType

#: The signals a run handles: Ctrl-C, ``kill``, a closed terminal.
HANDLED_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when a handled signal arrives; ``signum`` is the signal number."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"terminated by {signal.Signals(signum).name}")

    @property
    def exit_status(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + its number."""
        return 128 + self.signum


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def terminating_signals_raise() -> Iterator[None]:
    """Within the block, SIGINT / SIGTERM / SIGHUP raise :class:`Terminated` in the main thread
    (explicitly for SIGINT too: a process started in the background inherits it ignored).
    Outside the main thread this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _raise) for sig in HANDLED_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold the handled signals back for the block; one that arrived meanwhile is delivered at its end.

    Two mechanisms, because a process-directed signal goes to any thread that does not block it:
    the signals are blocked in this (the main) thread (so a child forked in the block starts with
    them blocked), and their Python handlers are replaced by one that records them, since a signal
    the kernel delivers to another thread (a library's worker thread) still runs its Python handler
    in the main thread at once. At the end the handlers and the mask are restored, then a recorded
    signal is raised again."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        held.append(signum)

    handlers = {sig: signal.signal(sig, hold) for sig in HANDLED_SIGNALS}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        yield
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # a signal pending on this thread runs here
        for signum in dict.fromkeys(held):
            signal.raise_signal(signum)


def reset_signals_in_child() -> None:
    """In a forked child: default handlers (the parent's raising ones would run cleanup twice), and
    SIGTERM when the parent dies."""
    for sig in HANDLED_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, HANDLED_SIGNALS)
    die_with_parent()


def die_with_parent(signum: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``signum`` to this process when its parent exits (Linux ``prctl``);
    returns whether that was possible. Safe in a ``preexec_fn``."""
    try:  # the process's own symbols, libc's among them (ctypes.util.find_library runs ldconfig: not here)
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(signum), 0, 0, 0)) == 0
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return False
