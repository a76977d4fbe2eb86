"""The switching function rho of (26) and the ratio rho(x)/x, evaluated without dividing 0 by 0 (ERRATA 7)."""

from __future__ import annotations

import numpy as np

from ..conventions import SERIES_BELOW


def rho(x: np.ndarray | float, delta: float) -> np.ndarray:
    """rho(x) = 1 - exp(-(x/delta)^2) of (26), in [0, 1] (P3).

    Parameters
    ----------
    x : float or ndarray
        The argument, elementwise.
    delta : float
        Transition width delta > 0.

    Returns
    -------
    ndarray
        rho(x), of the shape of ``x``.
    """
    u = np.asarray(x, dtype=float) / delta
    with np.errstate(over="ignore"):
        return -np.expm1(-u * u)


def rho_over_x(x: np.ndarray | float, delta: float) -> np.ndarray:
    """rho(x)/x, finite everywhere: 0 at x = 0 (P4), at most 0.639/delta (P6), ~1/x for large ``|x|``.

    Parameters
    ----------
    x : float or ndarray
        The argument, elementwise.
    delta : float
        Transition width delta > 0 of rho (26).

    Returns
    -------
    ndarray
        rho(x)/x, of the shape of ``x``.
    """
    x = np.asarray(x, dtype=float)
    u = x / delta
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        direct = -np.expm1(-u * u) / x
        series = (u / delta) * (1.0 - u * u * (0.5 - u * u / 6.0))
    return np.where(np.abs(u) < SERIES_BELOW, series, direct)
