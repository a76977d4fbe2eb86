"""A minimal progress bar on stderr: drawn only on a terminal, and only once a job has run for a second."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, *, stream=None, delay: float = 1.0) -> None:
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start, self.delay, self.drawn = time.monotonic(), delay, False

    def advance(self, label: str = "") -> None:
        self.done += 1
        if self.enabled and time.monotonic() - self.start >= self.delay:
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} {label:<24}")
            self.stream.flush()
            self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
