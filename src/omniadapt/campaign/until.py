"""Stopping on confidence: add draws to a campaign until every controller's interval is narrow enough.

``omniadapt campaign run FILE --out DIR --until "success_ci < 0.01" [--max-runs N]``

The rule (a small grammar, parsed by a regular expression, never evaluated as Python)::

    rule     := clause ("and" clause)*
    clause   := quantity ("<" | "<=") number
    quantity := "success_ci"                     width of the Wilson 95 % interval of the success rate
              | "p" Q "_ci"                      width of the 95 % interval of the final error's Q-th percentile
              | METRIC "_p" Q "_ci"              the same for METRIC = final_error | rms_error | max_abs_voltage

``Q`` is a whole number from 1 to 99. A percentile's interval is distribution-free, from order statistics: the
pair of sorted values ``[x_(l), x_(u)]`` that holds the Q-th percentile with probability >= 95 % (binomial
counts; e.g. Hahn & Meeker, *Statistical Intervals*, 2.5). Its width is in the metric's unit, and infinite while
there are too few runs for such a pair, or when its upper end is a divergence (final error +inf, as in the
report). Every clause must hold for every controller.

Draws: the campaign's ``runs`` is the budget unless ``--max-runs`` replaces it; the store is the campaign with
``runs = max_runs``, run over a prefix of draws. The rule is checked after ``first_look(max_runs)`` draws, then
after each new batch of draws, sized from the widest ratio of width to target (an interval narrows like
1 / sqrt(n)). Each look depends only on the rows of the draws below it, and draws are a function of the file and
the draw index, so the store holds exactly the first rows of the fixed-N campaign, and a resumed search makes
the same looks. A design whose first rows depend on N (lhs, grid, saltelli) is refused.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
from scipy import stats

from .distributions import CampaignError
from .spec import MAX_RUNS, Campaign, from_normalized, load_campaign
from .stats import wilson
from .summary import final_error

STATE_NAME = "until.json"
PREFIX_METHODS = ("random", "sobol")  # designs whose first k rows do not depend on the number of draws
QUANTILE_METRICS = ("final_error", "rms_error", "max_abs_voltage")
FIRST_LOOK = 100  # draws before the first look (fewer if the budget is smaller)
MAX_GROWTH = 4.0  # a look adds at most 3x the draws so far: the 1 / sqrt(n) forecast is rough
MIN_GROWTH = 1.25
CONFIDENCE = 0.95
_CLAUSE = re.compile(r"^\s*(?P<q>[a-z_0-9]+)\s*(?P<op><=|<)\s*(?P<v>[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*$")
_QUANTITY = re.compile(r"^(?:(?P<metric>[a-z_]+)_)?p(?P<q>[0-9]{1,2})_ci$")
GRAMMAR = ("success_ci < W, p95_ci < W or <metric>_p<Q>_ci < W (metric: final_error, rms_error, max_abs_voltage; "
           "Q from 1 to 99), joined by 'and'")


@dataclasses.dataclass(frozen=True)
class Clause:
    """``quantity op target``: ``metric`` is "success" for success_ci, else a metric with its percentile ``q``."""

    text: str
    metric: str
    q: int | None
    inclusive: bool
    target: float

    def met(self, width: float) -> bool:
        return width <= self.target if self.inclusive else width < self.target


def parse_rule(text: str) -> tuple[Clause, ...]:
    """The clauses of an --until rule; CampaignError (one line, with the grammar) for anything else."""
    if not isinstance(text, str) or not text.strip():
        raise CampaignError(f"--until {text!r}: empty; give e.g. \"success_ci < 0.01\" ({GRAMMAR})")
    out = []
    for part in re.split(r"\band\b", text):
        m = _CLAUSE.match(part)
        if m is None:
            raise CampaignError(f"--until {text!r}: cannot read {part.strip()!r}; accepted: {GRAMMAR}")
        name, target = m["q"], float(m["v"])
        if not 0.0 < target < math.inf:
            raise CampaignError(f"--until {text!r}: the target of {name} must be a positive number")
        if name == "success_ci":
            metric, q = "success", None
        else:
            mq = _QUANTITY.match(name)
            metric = None if mq is None else (mq["metric"] or "final_error")
            if mq is None or metric not in QUANTILE_METRICS or not 1 <= int(mq["q"]) <= 99:
                raise CampaignError(f"--until {text!r}: unknown quantity {name!r}; accepted: {GRAMMAR}")
            q = int(mq["q"])
        out.append(Clause(part.strip(), metric, q, m["op"] == "<=", target))
    return tuple(out)


def quantile_interval(values, q: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Distribution-free interval [x_(l), x_(u)] (1-based order statistics) for the q-th percentile: the
    narrowest pair symmetric in binomial probability with P(l <= B < u) >= confidence, B ~ Binomial(n, q/100).
    (nan, inf) when n is too small for such a pair."""
    x = np.sort(np.asarray(values, dtype=float))
    x = x[~np.isnan(x)]
    n, p = len(x), q / 100.0
    if n == 0:
        return math.nan, math.inf
    tail = (1.0 - confidence) / 2.0
    # l: the largest with P(B <= l - 1) <= tail; u: the smallest with P(B >= u) <= tail (B counts values below)
    lo = int(stats.binom.ppf(tail, n, p))  # P(B <= lo) >= tail
    if stats.binom.cdf(lo, n, p) > tail:
        lo -= 1
    hi = int(stats.binom.ppf(1.0 - tail, n, p)) + 1
    if lo < 0 or hi > n:
        return (x[lo] if lo >= 0 else math.nan), math.inf
    return float(x[lo]), float(x[hi - 1])  # x_(lo + 1) and x_(hi), 0-based


def widths(rows: list[dict], clauses, controllers) -> dict[str, dict[str, float]]:
    """{controller: {clause text: interval width}} over ``rows``."""
    out = {}
    for ctrl in controllers:
        sub = [r for r in rows if r["controller"] == ctrl and r["status"] != "error"]
        w = {}
        for c in clauses:
            if c.metric == "success":
                lo, hi = wilson(sum(r["status"] == "ok" for r in sub), len(sub))
                w[c.text] = hi - lo if len(sub) else math.inf
                continue
            if c.metric == "final_error":
                vals = [final_error(r) for r in sub]
            else:  # as the report: over runs that reached t_final
                vals = [max(r[c.metric]) if isinstance(r[c.metric], (tuple, list)) else r[c.metric]
                        for r in sub if r["status"] in ("ok", "lost_track") and r[c.metric] is not None]
            lo, hi = quantile_interval(vals, c.q)
            w[c.text] = hi - lo if math.isfinite(hi) and math.isfinite(lo) else math.inf
        out[ctrl] = w
    return out


def first_look(max_runs: int) -> int:
    return min(FIRST_LOOK, max_runs)


def next_look(draws: int, width: dict[str, dict[str, float]], clauses, max_runs: int) -> int:
    """Draws at the next look: the 1 / sqrt(n) forecast of the widest clause, between MIN_GROWTH and MAX_GROWTH
    times the draws so far, within the budget."""
    ratio = max((width[c][cl.text] / cl.target for c in width for cl in clauses), default=1.0)
    grow = MAX_GROWTH if not math.isfinite(ratio) else min(max(ratio * ratio, MIN_GROWTH), MAX_GROWTH)
    return min(max_runs, max(draws + 1, math.ceil(draws * grow)))


def budget_campaign(campaign: Campaign, max_runs: int | None) -> Campaign:
    """The campaign with ``runs = max_runs`` (its budget), refused if its design is not prefix-stable."""
    if campaign.method not in PREFIX_METHODS:
        raise CampaignError(f"--until: [sampling] method = \"{campaign.method}\" changes its first draws with their "
                            f"number; use method = {' or '.join(repr(m) for m in PREFIX_METHODS)}")
    if max_runs is None:
        return campaign
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or not 1 <= max_runs <= MAX_RUNS:
        raise CampaignError(f"--max-runs {max_runs!r}: must be a whole number from 1 to {MAX_RUNS:,}")
    return from_normalized({**campaign.normalized, "runs": max_runs}, campaign.source)


def run_until(campaign: Campaign | str | Path, out_dir: str | Path, until: str, *, max_runs: int | None = None,
              resume: bool = False, **run_options) -> dict:
    """Run draws of ``campaign`` into ``out_dir`` until ``until`` holds for every controller or ``max_runs`` draws
    (default: the campaign's runs) are stored. Returns the state written to ``out_dir/until.json``:
    the rule, the looks (draws, widths, met) and whether the rule was met.

    Parameters
    ----------
    campaign : Campaign, str or Path
        The campaign, or the path of its file (a random or sobol design: its first rows do not depend on N).
    out_dir : str or Path
        The folder of the store and ``until.json``.
    until : str
        The stopping rule, e.g. ``"success_ci < 0.01 and p95_ci < 0.002"`` (module text: the grammar).
    max_runs : int, optional
        The most draws run; default: the campaign's runs.
    resume : bool
        Continue the store in ``out_dir``.
    **run_options
        Passed to :func:`run_campaign` (``executor``, ``chunk``, ``progress``, ...).

    Returns
    -------
    dict
        What ``until.json`` holds.
    """
    from .runner import run_campaign

    clauses = parse_rule(until)
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    campaign = budget_campaign(campaign, max_runs)
    budget = campaign.runs
    draws, looks = first_look(budget), []
    while True:
        run_campaign(campaign, out_dir, resume=resume or bool(looks), draws=draws, **run_options).close()
        from .store import open_store

        with open_store(out_dir) as store:
            rows = [r for r in store.runs() if r["draw"] < draws]
        width = widths(rows, clauses, campaign.controllers)
        met = all(cl.met(width[c][cl.text]) for c in width for cl in clauses)
        looks.append({"draws": draws, "widths": width, "met": met})
        if met or draws >= budget:
            break
        draws = next_look(draws, width, clauses, budget)
    state = {"rule": until, "clauses": [cl.text for cl in clauses], "max_runs": budget, "draws": draws,
             "met": met, "looks": looks}
    write_state(out_dir, state)
    return state


def write_state(out_dir: str | Path, state: dict) -> None:
    from .report import write_whole
    from .summary import json_safe

    write_whole(Path(out_dir) / STATE_NAME, json.dumps(json_safe(state), indent=2, allow_nan=False) + "\n")


def read_state(out_dir: str | Path) -> dict | None:
    path = Path(out_dir) / STATE_NAME
    return json.loads(path.read_text()) if path.exists() else None
