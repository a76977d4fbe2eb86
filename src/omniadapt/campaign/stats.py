"""Statistics of a campaign's rows: rates with Wilson intervals, empirical percentiles, sensitivity rankings."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

Z95 = float(stats.norm.ppf(0.975))
PERCENTILES = (50, 95, 99)
# A rank correlation of magnitude below this is an exact zero seen through round-off (in a full grid, a parameter
# that does not act is orthogonal to the others: its PRCC is 0 up to a few ulps, e.g. -3.8e-17), and is reported as
# 0. Round-off of n ranks is about n * 2**-52 (2e-9 at 10^7 runs, MAX_RUNS); a real correlation measured over n
# runs is uncertain by about 1/sqrt(n) (3e-4 at 10^7), far above it.
CORRELATION_NOISE = 1e-8


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion k/n (Wilson 1927): honest near 0 and 1, where the normal
    approximation gives intervals outside [0, 1]. (nan, nan) when n = 0."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def percentiles(values, qs=PERCENTILES) -> dict[str, float]:
    """p<q> for each q and the max, as empirical quantiles (``inverted_cdf``: the smallest value with at least
    q % of the runs at or below it), so that an infinite value (a divergence) makes a percentile infinite instead
    of NaN. NaN for no values."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return {**{f"p{q}": math.nan for q in qs}, "max": math.nan}
    out = {f"p{q}": float(np.percentile(v, q, method="inverted_cdf")) for q in qs}
    out["max"] = float(v.max())
    return out


def _denoise(r: float) -> float:
    return 0.0 if abs(r) < CORRELATION_NOISE else r


def spearman(x, y) -> float:
    """Spearman's rank correlation (ties averaged; 0 below CORRELATION_NOISE); NaN if either side is constant or
    there are fewer than 3 points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or not x.min() < x.max() or len(np.unique(y)) < 2:
        return math.nan
    return _denoise(float(stats.spearmanr(x, y).statistic))


def prcc(X, y) -> np.ndarray:
    """Partial rank correlation coefficient of each column of X (n, d) with y (Marino et al. 2008): the
    correlation of the residuals of rank(x_j) and rank(y) after a linear regression on the ranks of the other
    columns (0 below CORRELATION_NOISE). NaN for a constant column, or when n <= d + 1 (too few runs to regress)."""
    X, y = np.asarray(X, float), np.asarray(y, float)
    n, d = X.shape
    out = np.full(d, math.nan)
    if n == 0:
        return out
    live = [j for j in range(d) if X[:, j].min() < X[:, j].max()]  # (np.ptp overflows at +-1e308)
    if n <= len(live) + 1 or len(np.unique(y)) < 2:
        return out
    R = np.column_stack([stats.rankdata(X[:, j]) for j in live]) if live else np.zeros((n, 0))
    ry = stats.rankdata(y)
    for i, j in enumerate(live):
        others = np.column_stack([np.ones(n), np.delete(R, i, axis=1)])
        res_x = R[:, i] - others @ np.linalg.lstsq(others, R[:, i], rcond=None)[0]
        res_y = ry - others @ np.linalg.lstsq(others, ry, rcond=None)[0]
        sx, sy = np.linalg.norm(res_x), np.linalg.norm(res_y)
        if sx > 0 and sy > 0:
            out[j] = _denoise(float(res_x @ res_y / (sx * sy)))
    return out


def bins(values, max_levels: int = 12, n_bins: int = 8) -> list[np.ndarray]:
    """Index sets of the bins of one parameter: one per distinct value when there are few (a grid or a choice),
    else ``n_bins`` bins of (nearly) equal counts."""
    v = np.asarray(values, float)
    levels = np.unique(v)
    if len(levels) <= max_levels:
        return [np.nonzero(v == lev)[0] for lev in levels]
    order = np.argsort(v, kind="stable")
    return [np.sort(part) for part in np.array_split(order, n_bins) if len(part)]
