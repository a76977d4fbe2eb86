"""Sobol indices of a campaign: which uncertain parameter explains how much of each controller's variance.

Design: ``[sampling] method = "saltelli"`` draws SALib's Saltelli extension of a scrambled Sobol' sequence
(Saltelli 2002, without second-order terms): ``N`` base points give ``N (D + 2)`` draws, in SALib's order
``A_j, AB_1j .. AB_Dj, B_j`` for each base point ``j``. The unit-cube points go through each parameter's quantile
function, as every other method does, so a draw is still a function of the campaign file and the draw index.

Analysis (:func:`sobol_indices`, from the store alone): SALib's estimators (Saltelli 2010's first-order, Jansen's
total) with bootstrap 95 % intervals over the base points (a fixed bootstrap seed, so a report is reproducible).

Diverged runs: a variance needs finite outputs, and a diverged run's error is +inf. ``success`` is the indicator
(1 for status ok, 0 otherwise) and needs no treatment. For ``final_error``, ``rms_error`` and ``max_abs_voltage``
a diverged run gets the largest value the controller's runs that reached t_final show (a capped error): it ranks
with the worst finished run, and the indices say which parameters move the error among runs that finish. How many
runs were capped is reported beside the indices; when many are, read ``success`` instead.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .. import metric_table
from .distributions import CampaignError
from .store import open_store

# The metrics analysed, with their labels (the metric table's; success is the run's status as 1 or 0).
METRICS = {**{name: metric_table.metric(name).summary_label()
              for name in ("final_error", "rms_error", "max_abs_voltage")},
           "success": "success (1 ok, 0 otherwise)"}
INDEX_KEYS = ("S1", "S1_conf", "ST", "ST_conf")
CONF_LEVEL = 0.95
RESAMPLES = 200  # bootstrap resamples of the base points: the interval's own error is a few % of its width
TREATMENT = ("success is the indicator of status ok; for the error and voltage metrics a diverged run takes the "
             "largest value among the controller's runs that reached t_final (a capped error)")


def _salib(what: str):
    try:
        if what == "sample":
            from SALib.sample import sobol as module
        else:
            from SALib.analyze import sobol as module
    except ImportError:
        raise CampaignError("[sampling] method = \"saltelli\" and Sobol indices need SALib: "
                            "pip install 'omniadapt[sensitivity]'") from None
    return module


def check_saltelli_runs(runs: int, n_parameters: int) -> None:
    """A Saltelli design has N (D + 2) draws for N base points: refuse any other runs, saying which fit."""
    if n_parameters == 0:
        raise CampaignError("[sampling] method = \"saltelli\": needs at least one [uncertain] parameter")
    per = n_parameters + 2
    if runs % per or runs < 2 * per:
        base = max(2, round(runs / per))
        raise CampaignError(f"runs = {runs}: a saltelli design has N x (D + 2) draws for N base points and D = "
                            f"{n_parameters} parameters; use runs = {base * per} (N = {base}), ideally with N a "
                            "power of 2")


def _seed(seed: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(2,)).generate_state(1, np.uint32)[0])


def saltelli_unit_design(n_parameters: int, n_base: int, seed: int) -> np.ndarray:
    """(n_base (D + 2), D) points of the unit cube in SALib's Saltelli order; a function of the arguments alone."""
    sample = _salib("sample")
    problem = {"num_vars": n_parameters, "names": [f"x{j}" for j in range(n_parameters)],
               "bounds": [[0.0, 1.0]] * n_parameters}
    with warnings.catch_warnings():  # SALib warns when N is not a power of 2; the design is still valid
        warnings.simplefilter("ignore")
        return sample.sample(problem, n_base, calc_second_order=False, scramble=True, seed=_seed(seed))


def indices_from_outputs(Y, names, seed: int = 0) -> dict[str, dict[str, float]]:
    """{parameter: {"S1", "S1_conf", "ST", "ST_conf"}} of the outputs ``Y`` (one per draw of a Saltelli design,
    in its order); ``*_conf`` is the half-width of the bootstrap 95 % interval. NaN for outputs without variance
    (every index is 0/0 there)."""
    Y = np.asarray(Y, dtype=float)
    names = list(names)
    if len(Y) % (len(names) + 2) or not np.all(np.isfinite(Y)):
        raise ValueError(f"Y: needs N x (D + 2) = multiple of {len(names) + 2} finite outputs, got {len(Y)}")
    if np.ptp(Y) == 0:
        return {n: dict.fromkeys(INDEX_KEYS, math.nan) for n in names}
    analyze = _salib("analyze")
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = analyze.analyze(problem, Y, calc_second_order=False, num_resamples=RESAMPLES, conf_level=CONF_LEVEL,
                              seed=_seed(seed))
    return {n: {k: float(res[k][j]) for k in INDEX_KEYS} for j, n in enumerate(names)}


def _outputs(rows: list[dict], metric: str) -> tuple[np.ndarray, int]:
    """One controller's outputs in draw order, and how many diverged runs were capped (see the module text)."""
    if metric == "success":
        return np.array([1.0 if r["status"] == "ok" else 0.0 for r in rows]), 0

    def value(r):
        v = r[metric]
        return max(v) if isinstance(v, (tuple, list)) else v

    finished = [value(r) for r in rows if r["status"] != "diverged" and value(r) is not None]
    cap = max(finished, default=0.0)
    y = np.array([cap if r["status"] == "diverged" or value(r) is None else value(r) for r in rows], dtype=float)
    return y, sum(r["status"] == "diverged" for r in rows)


def analyse_store(store, metric: str = "final_error", rows: list[dict] | None = None) -> tuple[dict, dict[str, int]]:
    """(indices {controller: {parameter: {...}}}, capped runs {controller: n}) of a complete saltelli store
    (``rows``: its ``runs()``, if already read)."""
    if metric not in METRICS:
        raise CampaignError(f"metric = {metric!r}: accepted: {', '.join(METRICS)}")
    campaign = store.campaign
    if campaign.method != "saltelli":
        raise CampaignError(f"{store.path}: Sobol indices need a [sampling] method = \"saltelli\" campaign; this one "
                            f"is {campaign.method!r}")
    rows = store.runs() if rows is None else rows
    bad = sum(r["status"] == "error" for r in rows)
    if len(rows) != campaign.n_runs or bad:
        raise CampaignError(f"{store.path}: {campaign.n_runs - len(rows) + bad} of {campaign.n_runs} runs have no "
                            "result; a Saltelli design needs every draw: run `omniadapt campaign run ... --resume`")
    indices, capped = {}, {}
    for ctrl in campaign.controllers:
        y, capped[ctrl] = _outputs([r for r in rows if r["controller"] == ctrl], metric)
        indices[ctrl] = indices_from_outputs(y, campaign.parameter_names, campaign.seed)
    return indices, capped


def sobol_indices(out_dir: str | Path, metric: str = "final_error") -> dict[str, dict[str, dict[str, float]]]:
    """First-order and total Sobol indices, with bootstrap 95 % half-widths, of each uncertain parameter on
    ``metric`` (final_error, rms_error, max_abs_voltage or success), per controller:
    ``{controller: {parameter: {"S1", "S1_conf", "ST", "ST_conf"}}}``. Reads the store in ``out_dir`` only.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a campaign run with ``[sampling] method = "saltelli"``.
    metric : str
        "final_error", "rms_error", "max_abs_voltage" or "success".

    Returns
    -------
    dict
        ``{controller: {parameter: {"S1", "S1_conf", "ST", "ST_conf"}}}``.
    """
    with open_store(out_dir) as store:
        return analyse_store(store, metric)[0]


def verdict(indices: dict[str, dict[str, float]]) -> str:
    """One sentence: which parameters explain most of the variance, and whether the intervals are narrow enough to
    say so: the smallest leading group (by total index) whose ST intervals all lie above every other parameter's,
    and whether every half-width is below 0.1 (enough to size the indices, not only to rank them)."""
    live = {n: v for n, v in indices.items() if not math.isnan(v["ST"])}
    if not live:
        return "no variance: every run has the same value"
    ranked = sorted(live, key=lambda n: -live[n]["ST"])
    total = sum(max(v["S1"], 0.0) for v in live.values())
    lead = [n for n in ranked if live[n]["ST"] >= 0.1][:3] or ranked[:1]
    text = ", ".join(f"{n} (ST {live[n]['ST']:.2f} ± {live[n]['ST_conf']:.2f})" for n in lead)
    low = lambda n: live[n]["ST"] - live[n]["ST_conf"]
    high = lambda n: live[n]["ST"] + live[n]["ST_conf"]
    group = next((ranked[:k] for k in range(1, len(ranked)) if min(map(low, ranked[:k])) > max(map(high, ranked[k:]))),
                 None if len(ranked) > 1 else ranked)
    narrow = all(v["S1_conf"] < 0.1 and v["ST_conf"] < 0.1 for v in live.values())
    if group is None:
        ok = "too wide to single out any parameter: add base points"
    else:
        who = ", ".join(group)
        ok = (f"narrow enough to say so ({who} clear of the rest)" if narrow else
              f"narrow enough to single out {who}, too wide to size every index (more base points)")
    return f"most variance from {text}; first-order indices sum to {total:.2f}; intervals {ok}"
