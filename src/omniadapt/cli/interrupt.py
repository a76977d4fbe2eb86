"""Ctrl-C that always stops the command.

Python raises KeyboardInterrupt wherever the main thread happens to be when SIGINT arrives. If that is a
finalizer or a weakref callback (the garbage collector runs them at any time), the exception is "ignored": a
traceback is printed and the run carries on as if nothing happened. So the handler also records the interrupt,
:func:`checkpoint` (called before every output file) raises it again, and the unraisable hook drops the printout.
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
