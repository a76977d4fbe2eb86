"""Ctrl-C that always stops the command.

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

# Plain module flags, not a threading.Event: the handler runs on top of whatever the main thread was doing, and
# Event.set takes a non-reentrant lock, so a second Ctrl-C arriving inside the first's Event.set deadlocked.
_active = False  # inside catching(): only then is a Ctrl-C recorded
_hit = False  # Ctrl-C pressed since catching() began


def _handler(signum, frame):
    global _hit
    if _active:
        _hit = True
    raise KeyboardInterrupt


def _unraisable(previous):
    def hook(unraisable):
        global _hit
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _hit = _hit or _active  # swallowed inside a callback: checkpoint() raises it where it can be handled
            return
        previous(unraisable)

    return hook


def checkpoint() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed since :func:`catching` began, even if it was swallowed."""
    if _hit:
        raise KeyboardInterrupt


@contextmanager
def catching():
    """Within the block, SIGINT is recorded as well as raised (main thread only; elsewhere a no-op). Not
    reentrant: a nested block clears the outer one's record when it ends."""
    global _active, _hit
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):  # e.g. `nohup`: whoever ignored it means it
        yield
        return
    previous_handler, previous_hook = signal.getsignal(signal.SIGINT), sys.unraisablehook
    try:  # the set-up too: a Ctrl-C during it must still undo it
        _hit, _active = False, True
        signal.signal(signal.SIGINT, _handler)
        sys.unraisablehook = _unraisable(previous_hook)
        yield
    except Exception as exc:
        if _hit:  # C code turned the Ctrl-C into its own error (a pybind11 module's import: ImportError)
            raise KeyboardInterrupt from exc
        raise
    finally:
        # First, with no call before it (Python runs signal handlers only at calls and loop jumps): a second
        # Ctrl-C below is raised but not recorded, so no stale record can stop a later run of this process.
        _active = _hit = False
        try:  # the hook here and again below: an interrupt at either line still leaves it restored
            sys.unraisablehook = previous_hook
            signal.signal(signal.SIGINT, previous_handler)
        finally:  # a pending Ctrl-C runs (and raises) before signal.signal changes anything: change it then
            sys.unraisablehook = previous_hook
            if signal.getsignal(signal.SIGINT) is _handler:
                signal.signal(signal.SIGINT, previous_handler)


@contextmanager
def held():
    """Within the block, Ctrl-C is ignored (main thread only; elsewhere a no-op): for a clean-up, or a commit of
    a few renames, that must not be cut short. A Ctrl-C pending when the block begins raises before it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
