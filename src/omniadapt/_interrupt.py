"""Ctrl-C that always stops the command.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives, and some places
lose it: a finalizer or a weakref callback (importlib's module locks have one; the garbage collector runs them
at any time) prints "Exception ignored" and carries on, and C code that clears errors drops it silently. Both
were seen while NumPy and Numba import. So the handler also records the interrupt, and :func:`checkpoint` raises
it again: the simulation loops call it between chunks, the output folder before every file. The unraisable hook
drops the printout. Outside :func:`catching` nothing is recorded, and :func:`checkpoint` costs one flag test.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

_hit = threading.Event()


def _handler(signum, frame):
    _hit.set()
    raise KeyboardInterrupt


def _unraisable(previous):
    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _hit.set()  # swallowed inside a callback: checkpoint() raises it where it can be handled
            return
        previous(unraisable)

    return hook


def checkpoint() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed since :func:`catching` began, even if it was swallowed."""
    if _hit.is_set():
        raise KeyboardInterrupt


@contextmanager
def catching():
    """Within the block, SIGINT is recorded as well as raised (main thread only; elsewhere a no-op)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is signal.SIG_IGN):  # e.g. `nohup`: whoever ignored it means it
        yield
        return
    _hit.clear()
    previous_handler = signal.signal(signal.SIGINT, _handler)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = _unraisable(previous_hook)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        sys.unraisablehook = previous_hook
        _hit.clear()  # a stale record would stop the next run of this process
