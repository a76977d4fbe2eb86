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
  per controller; the two parameters with the largest |Spearman| over all controllers draw the failure map.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import numpy as np

from .chunk import METRIC_NAMES
from .stats import percentiles, prcc, spearman, wilson

STATUSES = ("ok", "lost_track", "diverged", "error")
WORST = 10
# Metrics summarised by percentiles over the runs that reached t_final: (label, getter).
EFFORT = {
    "rms_error": ("RMS error, max over axes", lambda r: max(r["rms_error"]) if r["rms_error"] else None),
    "max_abs_voltage": ("peak |u|", lambda r: r["max_abs_voltage"]),
    "control_energy": ("control energy", lambda r: r["control_energy"]),
    "total_variation": ("total variation of u", lambda r: r["total_variation"]),
    "saturation_fraction": ("time in saturation", lambda r: r["saturation_fraction"]),
}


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
    """Worst first: divergences (earliest first), then the largest final errors; ties by draw."""
    scored = [r for r in rows if r["status"] != "error"]
    return sorted(scored, key=lambda r: (r["status"] != "diverged", r["diverged_at"] or 0.0,
                                         -final_error(r) if r["status"] != "diverged" else 0.0, r["draw"]))[:n]


def summarize(store, out_dir: str | Path | None = None) -> dict:
    """The summary of a store: counts, rates, percentiles, sensitivity, worst runs, manifest."""
    campaign = store.campaign
    out_dir = Path(out_dir) if out_dir is not None else store.out_dir
    rows = store.runs()
    names = list(campaign.parameter_names)
    u_max_set = "u_max" in campaign.normalized["simulation"] or "u_max" in names
    effort = {k: v for k, v in EFFORT.items() if k in METRIC_NAMES and (k != "saturation_fraction" or u_max_set)}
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
        scored = [r for r in sub if r["status"] != "error"]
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
        "manifest": {"hash": m["hash"], "versions": m["versions"], "campaign": m["campaign"]},
    }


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
