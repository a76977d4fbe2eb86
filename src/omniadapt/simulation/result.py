"""The immutable result of a closed-loop run: what was run, next to what came out."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._interrupt import checkpoint
from ..model import Robot

CSV_BLOCK = 10_000  # rows of run.csv formatted at a time (~5 MB of text for the proposed law's 51 columns)


@dataclass(frozen=True, eq=False)
class SimResult:
    """One closed-loop run.

    Arrays are read-only and sampled on the output grid ``t`` (n,). States are the true plant's.

    Parameters
    ----------
    t : (n,) ndarray
        Time [s]. N below is the robot's number of wheels.
    x : (n, 6) ndarray
        True state [xi, xi_dot] [m, m, rad, m/s, m/s, rad/s].
    xc : (n, n_states) ndarray
        Controller states (theta_hat, a_hat for the adaptive laws).
    u : (n, N) ndarray
        Voltages applied to the motors (after saturation, and the actuation chain if any) [V].
    u_cmd : (n, N) ndarray
        Voltages the controller asked for [V].
    xi_d, xi_d_dot, xi_d_ddot : (n, 3) ndarray
        Reference and its derivatives.
    diagnostics : dict of str to (n, 3) or (n, N) ndarray
        The controller's internal signals (rho_bar, u_a, u_r, ...).
    V : (n,) ndarray or None
        Lyapunov function (31) with the true parameters, or None for a controller it does not apply to.
    status : str
        "ok", "diverged" or "lost_track".
    message : str
        Why the run has that status.
    diverged_at : float or None
        The time the run diverged [s] (it stops there), else None.
    robot : Robot
        The robot the plant realises.
    controller : Controller
        The controller that was run.
    reference : callable
        The reference that was tracked.
    options : dict
        The options of the run, as plain values.
    plant : Plant
        The plant that was driven (an AnalyticPlant for a Robot).
    stats : dict
        Solver counters (rhs_evaluations, steps), the plant's own summary ("plant"), "peak_voltage".
    backend : str
        "numba" or "numpy".
    backend_reason : str
        Why the NumPy path ran ("" if asked for or compiled).
    lost_track_at : float or None
        The first time its error passed the lost-track bound [s] (it runs on), else None.
    loop_metrics : Metrics or None
        The Metrics a compiled loop accumulated sample by sample, when they are the run's record (a campaign row
        replayed: ``metrics()`` then returns the stored bits, not a recomputation from the arrays, which differs in
        the last bits); None otherwise.
    """

    t: np.ndarray
    x: np.ndarray
    xc: np.ndarray
    u: np.ndarray
    u_cmd: np.ndarray
    xi_d: np.ndarray
    xi_d_dot: np.ndarray
    xi_d_ddot: np.ndarray
    diagnostics: dict[str, np.ndarray]
    V: np.ndarray | None
    status: str
    message: str
    diverged_at: float | None
    robot: Robot
    controller: Any
    reference: Any
    options: dict[str, Any] = field(default_factory=dict)
    plant: Any = None
    stats: dict[str, Any] = field(default_factory=dict)
    backend: str = "numpy"
    backend_reason: str = ""
    lost_track_at: float | None = None
    loop_metrics: Any = None

    def __post_init__(self) -> None:
        for name in ("t", "x", "xc", "u", "u_cmd", "xi_d", "xi_d_dot", "xi_d_ddot", "V"):
            arr = getattr(self, name)
            if arr is not None:
                arr = np.array(arr, dtype=float)
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)
        diags = {}
        for k, v in self.diagnostics.items():
            v = np.array(v, dtype=float)
            v.setflags(write=False)
            diags[k] = v
        object.__setattr__(self, "diagnostics", diags)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def xi(self) -> np.ndarray:
        return self.x[:, :3]

    @property
    def xi_dot(self) -> np.ndarray:
        return self.x[:, 3:]

    @property
    def e(self) -> np.ndarray:
        """Tracking error e = xi - xi_d (21), (n, 3)."""
        return self.xi - self.xi_d

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the controller states (the columns of ``xc``), from the controller's STATE_NAMES."""
        return tuple(self.controller.STATE_NAMES)

    def _states(self, prefix: str) -> np.ndarray | None:
        idx = [i for i, name in enumerate(self.state_names) if name.startswith(prefix)]
        return self.xc[:, idx] if idx else None

    @property
    def theta_hat(self) -> np.ndarray | None:
        """Estimates of theta (23), (n, 4 + N): the states named theta_hat_*, or None."""
        return self._states("theta_hat_")

    @property
    def a_hat(self) -> np.ndarray | None:
        """Estimates of the motor constants a, (n, N): the states named a_hat_*, or None."""
        return self._states("a_hat_")

    def metrics(self, **kwargs: Any):
        """Performance metrics of this run: see :func:`omniadapt.simulation.metrics.compute_metrics` (with no
        arguments, ``loop_metrics`` when the run carries them)."""
        if not kwargs and self.loop_metrics is not None:
            return self.loop_metrics
        from .metrics import compute_metrics

        return compute_metrics(self, **kwargs)

    def columns(self) -> dict[str, np.ndarray]:
        """The time series as named 1-D columns (the CSV layout)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        e = self.e  # computed once: it is a new (n, 3) array
        for i, name in enumerate(("x", "y", "theta")):
            cols[name] = self.xi[:, i]
            cols[f"{name}_dot"] = self.xi_dot[:, i]
            cols[f"{name}_d"] = self.xi_d[:, i]
            cols[f"e_{name}"] = e[:, i]
        for i in range(self.u.shape[1]):
            cols[f"u{i + 1}"] = self.u[:, i]
            cols[f"u_cmd{i + 1}"] = self.u_cmd[:, i]
        for i, name in enumerate(self.state_names):
            cols[name] = self.xc[:, i]
        for k, v in self.diagnostics.items():
            for i in range(v.shape[1]):
                cols[f"{k}{i + 1}"] = v[:, i]
        if self.V is not None:
            cols["V"] = self.V
        return cols

    def to_dict(self) -> dict[str, Any]:
        """A pandas-free dict: the arrays, the diagnostics, the status and a plain description of the run."""
        return {
            "t": self.t, "x": self.x, "xc": self.xc, "u": self.u, "u_cmd": self.u_cmd, "xi_d": self.xi_d,
            "xi_d_dot": self.xi_d_dot, "xi_d_ddot": self.xi_d_ddot, "e": self.e, "V": self.V,
            "diagnostics": dict(self.diagnostics), "status": self.status, "message": self.message,
            "diverged_at": self.diverged_at, "options": dict(self.options), "stats": dict(self.stats),
            "backend": self.backend, "backend_reason": self.backend_reason,
        }

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series to ``path`` (one row per output time, a header line of column names).

        Rows are formatted and written CSV_BLOCK at a time, so the writer holds one block of text, never the
        whole table (2e6 rows are ~1 GB of text)."""
        path = Path(path)
        named = self.columns()
        cols = list(named.values())
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(named)
            for lo in range(0, len(self.t), CSV_BLOCK):
                checkpoint()
                block = np.column_stack([c[lo:lo + CSV_BLOCK] for c in cols]).tolist()
                writer.writerows([[f"{v:.10g}" for v in row] for row in block])
        return path

    def plot(self, kind: str = "errors", title: str | None = None):
        """A Matplotlib figure of this run: ``omniadapt.plots.plot_result(self, kind, title)``.

        Kept as a method because the README and the tutorials promise ``res.plot("errors")``. The plotting lives in
        the presentation layer (:mod:`omniadapt.plots`), imported here only when called, so that the simulation
        layer neither loads Matplotlib nor depends on plots at import time.

        Parameters
        ----------
        kind : str
            "errors", "voltages" or "path".
        title : str, optional
            The figure's title; by default one naming the run's controller.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .. import plots  # the one upward import of the simulation layer, at call time (see above)

        return plots.plot_result(self, kind, title)
