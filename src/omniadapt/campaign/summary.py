"""The numbers of a campaign report, from the store's rows alone (what ``summary.json`` holds).

Definitions (also printed in the report):

- success: status "ok" (reached t_final, tracking within bounds); its rate is over the runs that have a result
  (status ok, lost_track or diverged); "error" runs (a failure of the machinery, retried by ``--resume``) are
  counted apart and excluded.
- final error: max_i |e_i| over the last 10 s of the run (Metrics.final_error). A diverged run counts as +inf:
  it is the worst outcome, and it makes a percentile infinite once more runs than (100 - q) % diverge.
- the other metrics (RMS error, peak voltage, energy, total variation, ...) are summarised over the runs that
  reached t_final (ok or lost_track): a diverged run's totals stop at its divergence and mean nothing.
- sensitivity: Spearman's rank correlation and the PRCC of each parameter with the final error (diverged = +inf),
  per controller, over the runs with a final error; a magnitude below ``stats.CORRELATION_NOISE`` is round-off of
  an exact zero and reads 0. The two parameters with the largest |Spearman| over all controllers draw the failure
  map.
- grid (a grid design only): per cell (one combination of the parameters' values) and controller, the counts, the
  success rate and the p95 of the final error.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import numpy as np

from .. import metric_table
from .chunk import METRIC_NAMES
from .stats import percentiles, prcc, spearman, wilson

STATUSES = ("ok", "lost_track", "diverged", "error")
WORST = 10
GRID_CELLS_MAX = 10_000  # a larger grid's cells are left to the store (a table nobody reads, megabytes of HTML)


def _getter(m: metric_table.Metric):
    """A row's value of ``m``, one number: the largest axis of a per-axis metric."""
    return (lambda r: _max_over_axes(r[m.name])) if m.per_axis else (lambda r: r[m.name])


# Metrics summarised by percentiles over the runs that reached t_final (the table's summarised rows):
# name -> (label, getter).
EFFORT = {m.name: (m.summary_label(), _getter(m)) for m in metric_table.METRICS if m.summarised}


def _max_over_axes(values) -> float | None:
    """The largest of the axes' values that are known (a store holds NULL for an axis that means nothing)."""
    known = [v for v in values or () if v is not None]
    return max(known) if known else None


def final_error(row: dict) -> float:
    """The final error with a divergence as +inf (NaN for an error row)."""
    if row["status"] == "diverged":
        return math.inf
    if row["status"] == "error" or row["final_error"] is None:
        return math.nan
    return float(row["final_error"])


def replay_command(out_dir: str | Path, draw: int, controller: str) -> str:
    out = Path(out_dir)
    return (f"omniadapt campaign replay {shlex.quote(str(out))} --draw {draw} --controller {controller} "
            f"--out {shlex.quote(str(out / 'replay' / f'draw{draw}_{controller}'))}")


def worst_rows(rows: list[dict], n: int = WORST) -> list[dict]:
    """Worst first: divergences (earliest first), then the largest final errors (an unknown one last); ties by
    draw."""
    def badness(r):
        if r["status"] == "diverged":
            return (0, r["diverged_at"] or 0.0, r["draw"])
        fe = final_error(r)
        return (1, -fe if not math.isnan(fe) else math.inf, r["draw"])

    return sorted((r for r in rows if r["status"] != "error"), key=badness)[:n]


def summarize(store, out_dir: str | Path | None = None) -> dict:
    """The summary of a store: counts, rates, percentiles, sensitivity, worst runs, manifest."""
    campaign = store.campaign
    out_dir = Path(out_dir) if out_dir is not None else store.out_dir
    rows = store.runs()
    names = list(campaign.parameter_names)
    options = set(campaign.normalized["simulation"]) | set(names)  # a metric that needs an option: only with it
    effort = {k: v for k, v in EFFORT.items()
              if k in METRIC_NAMES and metric_table.metric(k).needs in (None, *options)}
    controllers, sensitivity, worst = {}, {}, {}
    for ctrl in campaign.controllers:
        sub = [r for r in rows if r["controller"] == ctrl]
        counts = {s: sum(r["status"] == s for r in sub) for s in STATUSES}
        n_result = counts["ok"] + counts["lost_track"] + counts["diverged"]
        lo, hi = wilson(counts["ok"], n_result)
        reached = [r for r in sub if r["status"] in ("ok", "lost_track")]
        entry = {"runs": len(sub), **counts, "success_rate": counts["ok"] / n_result if n_result else math.nan,
                 "success_ci95": [lo, hi], "final_error": percentiles([final_error(r) for r in sub])}
        for key, (_, get) in effort.items():
            entry[key] = percentiles([math.nan if get(r) is None else get(r) for r in reached])
        controllers[ctrl] = entry
        scored = [r for r in sub if not math.isnan(final_error(r))]
        y = np.array([final_error(r) for r in scored])
        X = np.array([[r["params"][n] for n in names] for r in scored]).reshape(len(scored), len(names))
        pr = prcc(X, y) if len(scored) else np.full(len(names), math.nan)
        sensitivity[ctrl] = {n: {"spearman": spearman(X[:, j], y) if len(scored) else math.nan,
                                 "prcc": float(pr[j])} for j, n in enumerate(names)}
        worst[ctrl] = [{"draw": r["draw"], "status": r["status"], "final_error": final_error(r),
                        "diverged_at": r["diverged_at"], "message": r["message"], "params": r["params"],
                        "replay": replay_command(out_dir, r["draw"], ctrl)} for r in worst_rows(sub)]
    influence = {n: max((abs(sensitivity[c][n]["spearman"]) for c in campaign.controllers
                         if not math.isnan(sensitivity[c][n]["spearman"])), default=0.0) for n in names}
    ranked = sorted(names, key=lambda n: (-influence[n], names.index(n)))
    m = store.manifest
    return {
        "campaign": {"description": campaign.normalized["description"], "hash": m["hash"], "runs": campaign.runs,
                     "controllers": list(campaign.controllers), "method": campaign.method, "seed": campaign.seed,
                     "parameters": [{"name": p.name, "unit": p.unit, **p.dist.as_dict()} for p in campaign.parameters]},
        "progress": {"stored": len(rows), "expected": campaign.n_runs, "complete": len(rows) == campaign.n_runs
                     and not any(r["status"] == "error" for r in rows)},
        "controllers": controllers,
        "effort_metrics": {k: v[0] for k, v in effort.items()},
        "sensitivity": sensitivity,
        "most_influential": ranked[:2],
        "worst": worst,
        "grid": grid_cells(campaign, rows) if campaign.method == "grid" else None,
        "manifest": {"hash": m["hash"], "versions": m["versions"], "campaign": m["campaign"]},
    }


def grid_cells(campaign, rows: list[dict]) -> dict:
    """The cells of a grid design in design order (the first parameter varies slowest): each cell's parameter
    values and, per controller, its status counts, success rate (ok over the runs with a result) and the p95 of
    the final error (a divergence +inf). ``cells`` is None beyond GRID_CELLS_MAX cells (``n_cells`` says how
    many)."""
    names = campaign.parameter_names
    n_cells = campaign.runs  # a grid's draws are its cells
    if n_cells > GRID_CELLS_MAX:
        return {"parameters": list(names), "n_cells": n_cells, "cells": None}
    by_cell: dict[tuple, dict[str, list[dict]]] = {}
    for r in rows:  # in draw order, so the cells come in design order
        key = tuple(r["params"][n] for n in names)
        by_cell.setdefault(key, {c: [] for c in campaign.controllers})[r["controller"]].append(r)
    cells = []
    for key, per_ctrl in by_cell.items():
        entry = {}
        for ctrl, sub in per_ctrl.items():
            counts = {s: sum(r["status"] == s for r in sub) for s in STATUSES}
            n_result = len(sub) - counts["error"]
            entry[ctrl] = {"runs": len(sub), **counts,
                           "success_rate": counts["ok"] / n_result if n_result else math.nan,
                           "final_error_p95": percentiles([final_error(r) for r in sub], qs=(95,))["p95"]}
        cells.append({"values": dict(zip(names, key, strict=True)), "controllers": entry})
    return {"parameters": list(names), "n_cells": n_cells, "cells": cells}


def json_safe(obj):
    """NaN -> null, +-inf -> "inf"/"-inf" (JSON has neither), tuples -> lists."""
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
        return obj
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj
