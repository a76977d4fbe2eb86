"""Performance metrics of a run: errors, settling, effort, chattering, divergence.

:func:`compute_metrics` is the one implementation; the compiled batch accumulates the same quantities row by
row (fast/loops.metrics_add) and is tested against it.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np

FINAL_WINDOW = 10.0  # [s] final_error is taken over the last FINAL_WINDOW seconds
SETTLE_TOL = 0.01  # [m or rad] settling: max_i |e_i| stays below this


@dataclass(frozen=True)
class Metrics:
    """Metrics of one run. Errors per axis are [x, y, theta] in [m, m, rad]. A field that means nothing for the
    run is None: the final error and settling time of a diverged run, everything of a run with no rows.
    Errors and effort of a diverged run cover only the time before it diverged.

    Parameters
    ----------
    status : str
        "ok", "diverged" or "lost_track".
    diverged_at : float or None
        Time the run diverged [s], else None.
    rms_error : (x, y, theta) or None
        Root-mean-square error per axis [m, m, rad].
    max_error : (x, y, theta) or None
        Largest ``|e_i|`` per axis [m, m, rad].
    final_error : float or None
        ``max_i |e_i|`` over the last ``final_window`` seconds (the whole run if shorter) [m or rad].
    final_error_axes : (x, y, theta) or None
        The same per axis [m, m, rad].
    settling_time : float or None
        The first time after which ``max_i |e_i|`` stays below ``settle_tol`` [s] (None if never).
    control_energy : float or None
        int ||u||^2 dt [V^2 s].
    max_abs_voltage : float or None
        The peak ``|u_i|`` applied [V], or, for a run stopped by the voltage limit, the ``|u|`` that tripped it.
    total_variation : float or None
        sum_k ||u_k+1 - u_k||_1 [V] (chattering). It is taken over the recorded rows, so it depends on the output
        grid: a grid coarser than the sample time sees only part of a sample-to-sample chatter.
    lost_track_at : float or None
        The first time the error passed the lost-track bound [s] (status "lost_track"), else None.
    tv_per_second : float or None
        total_variation / (t_last - t_first) [V/s], the chattering per second of run (None with a single row).
    saturation_fraction : float or None
        The fraction of rows at which some ``|u_i|`` is at the limit u_max (None when the run had no u_max).
    """

    status: str
    diverged_at: float | None
    rms_error: tuple[float, float, float] | None
    max_error: tuple[float, float, float] | None
    final_error: float | None
    final_error_axes: tuple[float, float, float] | None
    settling_time: float | None
    control_energy: float | None
    max_abs_voltage: float | None
    total_variation: float | None
    lost_track_at: float | None = None
    tv_per_second: float | None = None
    saturation_fraction: float | None = None

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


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
        return Metrics(status, diverged_at, None, None, None, None, None, None, peak_voltage, None, lost_track_at)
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
