"""The record every backend returns to :func:`omniadapt.simulation.simulate.assemble`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .status import Stop


@dataclass
class RawRun:
    """What a runner recorded: times t (n,), true states x (n, 6), controller states xc (n, n_states), why it
    stopped and when; u_cmd (n, 3) and diag (name -> (n, 3)) when the runner recorded them (sampled mode: from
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
