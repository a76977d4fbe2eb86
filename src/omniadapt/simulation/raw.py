"""The record every backend returns to :func:`omniadapt.simulation.simulate.assemble`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .status import Stop


@dataclass
class RawRun:
    """What a runner recorded: times t (n,), true states x (n, 6), controller states xc (n, n_states), why it
    stopped and when; u_cmd (n, N) and diag (name -> (n, 3) or (n, N)) when the runner recorded them (sampled mode: from
    the measured state), else None (recomputed from the states); solver counters in stats."""

    t: np.ndarray
    x: np.ndarray
    xc: np.ndarray
    stop: Stop
    t_stop: float | None
    u_cmd: np.ndarray | None = None
    diag: dict[str, np.ndarray] | None = None
    stats: dict = field(default_factory=dict)
    u_applied: np.ndarray | None = None  # (n, N) the voltage the plant received, when an actuation chain shaped it


def split_diagnostics(D: np.ndarray, names, sizes) -> dict[str, np.ndarray]:
    """The recorded diagnostic columns D (n, sum(sizes)) as {name: (n, size)}, in order (a compiled law writes its
    diagnostics one after another: 3 entries, or N for a per-wheel one)."""
    out, at = {}, 0
    for name, size in zip(names, sizes, strict=True):
        out[name] = D[:, at:at + size]
        at += size
    return out


def as_rows(values, n_rows: int) -> np.ndarray:
    """Recorded vectors as an (n_rows, width) array, the width that of the vectors (u has N entries, a diagnostic
    3 or N); no rows: shape (0, 3), whose width nothing reads.

    Parameters
    ----------
    values : sequence of (width,) arrays, or an array
        One vector per row.
    n_rows : int
        The number of rows.

    Returns
    -------
    (n_rows, width) ndarray
    """
    arr = np.array(values, dtype=float)
    return arr.reshape(n_rows, -1) if n_rows else np.zeros((0, 3))
