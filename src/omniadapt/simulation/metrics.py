"""Performance metrics of a run: errors, settling, effort, chattering, divergence."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Metrics:
    """Metrics of one run. Errors per axis are [x, y, theta] in [m, m, rad].

    final_error is max_i |e_i| over the last ``final_window`` seconds (the whole run if shorter);
    settling_time the first time after which max_i |e_i| stays below ``settle_tol`` (None if never);
    control_energy = int ||u||^2 dt [V^2 s]; total_variation = sum_k ||u_k+1 - u_k||_1 [V] (chattering).
    """

    status: str
    diverged_at: float | None
    rms_error: tuple[float, float, float]
    max_error: tuple[float, float, float]
    final_error: float
    final_error_axes: tuple[float, float, float]
    settling_time: float | None
    control_energy: float
    max_abs_voltage: float
    total_variation: float

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def compute_metrics(result, *, final_window: float = 10.0, settle_tol: float = 0.01) -> Metrics:
    """Metrics of a :class:`SimResult` (on its output grid)."""
    t, e, u = result.t, result.e, result.u
    if len(t) == 0:
        nan3 = (float("nan"),) * 3
        return Metrics(result.status, result.diverged_at, nan3, nan3, float("nan"), nan3, None, 0.0, 0.0, 0.0)
    abs_e = np.abs(e)
    last = t >= t[-1] - final_window
    final_axes = tuple(float(v) for v in abs_e[last].max(axis=0))
    worst = abs_e.max(axis=1)
    above = np.nonzero(worst >= settle_tol)[0]
    if len(above) == 0:
        settling = float(t[0])
    elif above[-1] == len(t) - 1:
        settling = None
    else:
        settling = float(t[above[-1] + 1])
    sq = np.sum(u * u, axis=1)
    energy = float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    return Metrics(
        status=result.status,
        diverged_at=result.diverged_at,
        rms_error=tuple(float(v) for v in np.sqrt(np.mean(e * e, axis=0))),
        max_error=tuple(float(v) for v in abs_e.max(axis=0)),
        final_error=max(final_axes),
        final_error_axes=final_axes,
        settling_time=settling,
        control_energy=energy,
        max_abs_voltage=float(np.max(np.abs(u))),
        total_variation=float(np.sum(np.abs(np.diff(u, axis=0)))),
    )
