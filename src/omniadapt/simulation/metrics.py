"""Performance metrics of a run: errors, settling, effort, chattering, divergence.

:func:`compute_metrics` is the one implementation; the compiled batch accumulates the same quantities row by
row (fast/loops.metrics_add) and is tested against it.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, field, make_dataclass

import numpy as np

from .. import metric_table

FINAL_WINDOW = 10.0  # [s] final_error is taken over the last FINAL_WINDOW seconds
SETTLE_TOL = 0.01  # [m or rad] settling: max_i |e_i| stays below this


def _metrics_class(table) -> type:
    """The frozen dataclass of a run's metrics: ``status``, ``diverged_at``, then one field per row of ``table``
    (omniadapt.metric_table.METRICS), its docstring from the rows."""
    lines = ["Metrics of one run. Errors per axis are [x, y, theta] in [m, m, rad]. A field that means nothing for the",
             "run is None: the final error and settling time of a diverged run, everything of a run with no rows.",
             "Errors and effort of a diverged run cover only the time before it diverged. The fields are those of",
             "omniadapt.metric_table.METRICS, in its order.", "", "Parameters", "----------",
             "status : str", '    "ok", "diverged" or "lost_track".',
             "diverged_at : float or None", "    Time the run diverged [s], else None."]
    fields_ = [("status", str), ("diverged_at", float | None, field(default=None))]
    for m in table:
        lines += [f"{m.name} : {'(x, y, theta)' if m.per_axis else 'float'} or None", f"    {m.doc} [{m.unit}]"]
        fields_.append((m.name, tuple[float, float, float] | None if m.per_axis else float | None,
                        field(default=None)))
    cls = make_dataclass("Metrics", fields_, frozen=True, namespace={
        "__doc__": "\n".join(lines) + "\n", "as_dict": lambda self: asdict(self)})
    cls.__module__ = __name__  # pickled and documented as omniadapt.simulation.metrics.Metrics
    return cls


Metrics = _metrics_class(metric_table.METRICS)


def compute_metrics(result, *, final_window: float = FINAL_WINDOW, settle_tol: float = SETTLE_TOL) -> Metrics:
    """Metrics of a :class:`SimResult` (on its output grid).

    Parameters
    ----------
    result : SimResult
        The run.
    final_window : float
        Length of the final window of ``final_error`` [s].
    settle_tol : float
        Settling tolerance on ``max_i |e_i|`` [m or rad].

    Returns
    -------
    Metrics
    """
    return metrics_from_arrays(result.t, result.e, result.u, result.status, result.diverged_at,
                               peak_voltage=getattr(result, "stats", {}).get("peak_voltage"), final_window=final_window,
                               settle_tol=settle_tol, lost_track_at=getattr(result, "lost_track_at", None),
                               u_max=getattr(result, "options", {}).get("u_max"))


def metrics_from_arrays(t, e, u, status: str, diverged_at: float | None, *, peak_voltage: float | None = None,
                        final_window: float = FINAL_WINDOW, settle_tol: float = SETTLE_TOL,
                        lost_track_at: float | None = None, u_max: float | None = None) -> Metrics:
    """Metrics of recorded rows: times t (n,), errors e (n, 3), applied voltages u (n, 3) (saturated at u_max,
    if the run had one)."""
    if len(t) == 0:
        return Metrics(status, diverged_at, max_abs_voltage=peak_voltage, lost_track_at=lost_track_at)
    abs_e = np.abs(e)
    final_axes = settling = None
    if status != "diverged":
        last = t >= t[-1] - final_window
        final_axes = tuple(float(v) for v in abs_e[last].max(axis=0))
        worst = row_max(abs_e)
        above = np.nonzero(worst >= settle_tol)[0]
        if len(above) == 0:
            settling = float(t[0])
        elif above[-1] < len(t) - 1:
            settling = float(t[above[-1] + 1])
    sq = np.sum(u * u, axis=1)
    energy = float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    peak = float(np.max(np.abs(u)))
    if peak_voltage is not None:
        peak = max(peak, float(peak_voltage))
    tv = float(np.sum(np.abs(np.diff(u, axis=0))))
    span = float(t[-1] - t[0])
    return Metrics(
        status=status,
        diverged_at=diverged_at,
        rms_error=tuple(float(v) for v in np.sqrt(np.mean(e * e, axis=0))),
        max_error=tuple(float(v) for v in abs_e.max(axis=0)),
        final_error=None if final_axes is None else max(final_axes),
        final_error_axes=final_axes,
        settling_time=settling,
        control_energy=energy,
        max_abs_voltage=peak,
        total_variation=tv,
        lost_track_at=lost_track_at,
        tv_per_second=tv / span if span > 0.0 else None,
        saturation_fraction=None if u_max is None else float(np.mean(row_max(np.abs(u)) >= u_max)),
    )


def row_max(a: np.ndarray) -> np.ndarray:
    """max over the columns of an (n, 3) array, one column at a time: np.max(axis=1) costs ~35 ns a row (about
    5 % of a 60-s continuous simulate), np.maximum ~1 ns; the same values, and both propagate NaN."""
    return functools.reduce(np.maximum, a.T)


def lost_track_at(t: np.ndarray, e: np.ndarray, bound: float) -> float | None:
    """The first recorded time at which ``max_i |e_i|`` passes ``bound`` (None if never)."""
    if len(t) == 0:
        return None
    worst = row_max(np.abs(e))
    over = np.nonzero(~(worst <= bound))[0]
    return float(t[over[0]]) if len(over) else None


def off_track_at(final_error: float, t_first: float, t_last: float, track: float,
                 final_window: float = FINAL_WINDOW) -> float | None:
    """A finite run that ends off the path has lost track too, even within the bound that lets a run starting far
    away close in (twice its initial error): when its final error (max_i |e_i| over the last ``final_window`` s)
    is above ``track``, the start of that window (its lost_track_at), else None."""
    return max(float(t_first), float(t_last) - final_window) if final_error > track else None
