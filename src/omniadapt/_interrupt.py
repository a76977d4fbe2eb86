"""Ctrl-C and SIGTERM that always stop the command.

SIGTERM (what ``timeout``, systemd and batch schedulers send) is handled as Ctrl-C is: it raises
:class:`Terminated`, a KeyboardInterrupt, so every roll-back that honours Ctrl-C honours it too; only the exit
status differs (143, not 130: :func:`exit_status`).

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives, and some places
lose it: a finalizer or a weakref callback (importlib's module locks have one; the garbage collector runs them
at any time) prints "Exception ignored" and carries on, and C code that clears errors drops it silently. Both
were seen while NumPy and Numba import. So the handler also records the interrupt, and :func:`checkpoint` raises
it again: the simulation loops call it between chunks, the output folder before every file. The unraisable hook
drops the printout, and an error that leaves the block after a Ctrl-C (C code can turn the interrupt into its
own) is raised as the interrupt. Outside :func:`catching` nothing is recorded; :func:`checkpoint` costs one flag
test.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

#: The signals that stop a command: Ctrl-C, and the polite request to terminate.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

# Plain module flags, not a threading.Event: the handler runs on top of whatever the main thread was doing, and
# Event.set takes a non-reentrant lock, so a second Ctrl-C arriving inside the first's Event.set deadlocked.
_active = False  # inside catching(): only then is a Ctrl-C recorded
_hit = 0  # the first stop signal received since catching() began (0: none)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises KeyboardInterrupt (so the same roll-backs run)."""


def interrupt_for(signum: int) -> KeyboardInterrupt:
    """The exception a stop signal raises: :class:`Terminated` for SIGTERM, KeyboardInterrupt for Ctrl-C."""
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def exit_status(exc: BaseException) -> int:
    """The shell's status for an interrupt: 128 + the signal's number (130 for Ctrl-C, 143 for SIGTERM)."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def stop_word(exc: BaseException, ctrl_c: str = "interrupted") -> str:
    """How a command's last line names the interrupt: ``ctrl_c`` for Ctrl-C, "terminated (SIGTERM)" for SIGTERM."""
    return "terminated (SIGTERM)" if isinstance(exc, Terminated) else ctrl_c


def _handler(signum, frame):
    global _hit
    if _active:
        _hit = _hit or signum
    raise interrupt_for(signum)


def _unraisable(previous):
    def hook(unraisable):
        global _hit
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            if _active and not _hit:  # swallowed inside a callback: checkpoint() raises it where it can be handled
                _hit = signal.SIGTERM if isinstance(unraisable.exc_value, Terminated) else signal.SIGINT
            return
        previous(unraisable)

    return hook


def checkpoint() -> None:
    """Raise the interrupt if Ctrl-C (or SIGTERM) came since :func:`catching` began, even if it was swallowed."""
    if _hit:
        raise interrupt_for(_hit)


def honoured_signals() -> tuple[int, ...]:
    """The stop signals this process does not ignore (whoever ignored one, e.g. `nohup`, means it)."""
    return tuple(s for s in STOP_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN)


@contextmanager
def catching():
    """Within the block, SIGINT and SIGTERM are recorded as well as raised (main thread only; elsewhere a no-op).
    Not reentrant: a nested block clears the outer one's record when it ends."""
    global _active, _hit
    if threading.current_thread() is not threading.main_thread() or not honoured_signals():
        yield
        return
    previous_handlers, previous_hook = {s: signal.getsignal(s) for s in honoured_signals()}, sys.unraisablehook
    try:  # the set-up too: a Ctrl-C during it must still undo it
        _hit, _active = 0, True
        for signum in previous_handlers:
            signal.signal(signum, _handler)
        sys.unraisablehook = _unraisable(previous_hook)
        yield
    except Exception as exc:
        if _hit:  # C code turned the Ctrl-C into its own error (a pybind11 module's import: ImportError)
            raise interrupt_for(_hit) from exc
        raise
    finally:
        # First, with no call before it (Python runs signal handlers only at calls and loop jumps): a second
        # Ctrl-C below is raised but not recorded, so no stale record can stop a later run of this process.
        _active, _hit = False, 0
        try:  # the hook here and again below: an interrupt at either line still leaves it restored
            sys.unraisablehook = previous_hook
            _restore(previous_handlers)
        finally:  # a pending Ctrl-C runs (and raises) before signal.signal changes anything: change it then
            sys.unraisablehook = previous_hook
            _restore(previous_handlers)


def _restore(previous: dict) -> None:
    """Put back the handlers that catching() replaced (those still its own: an interrupted first pass is
    completed by the second)."""
    for signum, handler in previous.items():
        if signal.getsignal(signum) is _handler:
            signal.signal(signum, handler)


@contextmanager
def held():
    """Within the block, Ctrl-C and SIGTERM are ignored (main thread only; elsewhere a no-op): for a clean-up, or
    a commit of a few renames, that must not be cut short. A signal pending when the block begins raises before
    it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for signum in STOP_SIGNALS:
            previous[signum] = signal.signal(signum, signal.SIG_IGN)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
