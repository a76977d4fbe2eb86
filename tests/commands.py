"""Starting ``python -m omniadapt`` for tests that signal it: default signal dispositions, a readiness mark.

A test runner started in the background (a shell's ``&``) runs with SIGINT ignored, and children inherit that
disposition across exec: Python then installs no KeyboardInterrupt handler and the command (rightly) keeps
ignoring Ctrl-C. So every child that a test signals starts with SIGINT and SIGTERM at their defaults, and a test
waits for the mark the command makes once its own handlers are in place (``OMNIADAPT_READY_FILE``), never for a
guessed delay.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import omniadapt

SRC = str(Path(omniadapt.__file__).resolve().parents[1])  # the subprocesses run this very code
ENV = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
HANG = 120.0  # seconds: a guard against a hang, never a measure of speed


def default_signals() -> None:
    """In the child, before exec: SIGINT and SIGTERM as a terminal's foreground job has them."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


def start(args: list[str], cwd: Path, *, python: list[str] | None = None, env: dict | None = None
          ) -> tuple[subprocess.Popen, Path]:
    """Start the command ``omniadapt *args`` in ``cwd``; return it and the path of its readiness mark."""
    ready = Path(cwd) / f".ready-{os.getpid()}-{time.monotonic_ns()}"
    proc = subprocess.Popen([*(python or [sys.executable, "-m", "omniadapt"]), *args], cwd=cwd,
                            env={**ENV, **(env or {}), "OMNIADAPT_READY_FILE": str(ready)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)
    return proc, ready


def wait_for(proc: subprocess.Popen, *paths: Path) -> bool:
    """Wait until every path exists (True) or the process has ended (False)."""
    deadline = time.monotonic() + HANG
    while not all(p.exists() for p in paths):
        if proc.poll() is not None:
            return all(p.exists() for p in paths)
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"{[str(p) for p in paths]} did not appear within {HANG} s")
        time.sleep(0.005)
    return True


def finish(proc: subprocess.Popen) -> tuple[int, str, str]:
    """(status, stdout, stderr) of a process that was told to stop; killed (and the test failed) on a hang."""
    try:
        out, err = proc.communicate(timeout=HANG)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"still running {HANG} s after the signal:\n{err[-4000:]}") from None
    return proc.returncode, out, err
