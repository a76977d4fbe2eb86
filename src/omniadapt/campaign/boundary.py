"""Boundary search: the value of one parameter at which a controller's success rate crosses a target.

``omniadapt campaign boundary FILE --parameter sample_time --target 0.95 [--range a b] [--across d --levels 5]
--out DIR``

Over the campaign's other uncertainties: a probe at value ``x`` is the campaign with the parameter fixed to ``x``
(the other parameters keep their draws: the same rows of the same design at every probe, and the same noise
seeds, i.e. common random numbers), run into ``DIR/<controller>/<parameter>=<x>/`` as an ordinary campaign store.
Its success rate is ``k / n`` over its ``runs`` draws, with a Wilson 95 % interval; while that interval holds the
target, the probe doubles its draws (the next rows of the same design), up to ``max_draws``: a sequential test
that spends draws only where the rate is close to the target.

Method: bisection on the estimated success rate, with a significance test at each probe. The two ends of the range
are probed; if the target lies between their rates, each step probes the midpoint (geometric for a log-uniform
parameter) and keeps the half whose ends straddle the target, ``steps`` times. Why not a logistic fit or
probabilistic bisection: success against sample time (or friction, or an offset) is monotone but not logistic
(a law works, then chatters, then diverges), and a misspecified curve gives a confident wrong answer; plain
bisection assumes monotonicity only. The interval is distribution-free: if the success rate is monotone in the
parameter, the boundary lies between the nearest probe whose rate is significantly above the target (Wilson
lower bound above it) and the nearest one significantly below (upper bound below it), at >= 95 % confidence
(each one-sided test is at 97.5 %). The estimate is the linear interpolation of the rate at the target between the
last bracket. A side with no significant probe leaves the interval open to the end of the range.

``--across Q --levels L`` traces the boundary curve over two parameters: one search at each of L values of Q
(evenly spaced, geometric for a log-uniform Q), the rest as above. Every probe is a resumable store, and the
search is a function of their rows, so ``--resume`` repeats the same probes and runs only what is missing.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .distributions import CampaignError, LogUniform
from .spec import Campaign, from_normalized, load_campaign
from .stats import wilson
from .store import STORE_NAME, open_store

SETTINGS_NAME = "boundary_settings.json"
RESULT_NAME = "boundary.json"
STEPS = 6  # bisections: the bracket shrinks to 1/64 of the range
LEVELS = 5


@dataclasses.dataclass(frozen=True)
class Probe:
    """One tried value: ``ok`` of ``n`` runs with a result succeeded."""

    x: float
    ok: int
    n: int

    @property
    def rate(self) -> float:
        return self.ok / self.n if self.n else math.nan

    @property
    def ci(self) -> tuple[float, float]:
        return wilson(self.ok, self.n)


def _param(campaign: Campaign, name: str, flag: str):
    for p in campaign.parameters:
        if p.name == name:
            return p
    raise CampaignError(f"{flag} {name}: not an uncertain parameter of this campaign; uncertain: "
                        f"{', '.join(campaign.parameter_names) or 'none'}")


def _range(p, given, flag: str) -> tuple[float, float]:
    lo, hi = p.dist.support()
    if given is None:
        if not (math.isfinite(lo) and math.isfinite(hi)):
            option = "--across-range" if flag == "--across" else "--range"
            raise CampaignError(f"{flag} {p.name}: its distribution is unbounded; give {option} A B")
        return float(lo), float(hi)
    a, b = (float(v) for v in given)
    if not a < b:
        raise CampaignError(f"range {a:g} {b:g} of {p.name}: needs A < B")
    if a < lo or b > hi:
        raise CampaignError(f"range {a:g} {b:g} of {p.name}: outside its support [{lo:g}, {hi:g}] in the campaign "
                            "file; widen the distribution there, or narrow the range")
    return a, b


def _mid(a: float, b: float, log: bool) -> float:
    return math.sqrt(a * b) if log else 0.5 * (a + b)


def _levels(a: float, b: float, n: int, log: bool) -> list[float]:
    return (np.geomspace(a, b, n) if log else np.linspace(a, b, n)).tolist()


class _Searcher:
    """Runs probes into DIR/<controller>/<name=value...>/ and reads their rates. A probe whose Wilson interval
    holds the target gets twice the draws (the next ones of the same design), up to ``max_draws``."""

    def __init__(self, campaign: Campaign, out: Path, progress, chunk: int | None, target: float, max_draws: int):
        self.campaign, self.out, self.progress, self.chunk = campaign, out, progress, chunk
        self.target, self.max_draws = target, max_draws
        self.runs = 0  # runs the probe stores hold, summed over probes

    def probe(self, ctrl: str, fixed: dict[str, float]) -> Probe:
        from .runner import run_campaign

        n = self.campaign.normalized
        uncertain = {**n["uncertain"], **{k: {"dist": "choice", "values": [v]} for k, v in fixed.items()}}
        sub = from_normalized({**n, "controllers": [ctrl], "uncertain": uncertain, "runs": self.max_draws},
                              self.campaign.source)
        folder = self.out / ctrl / "_".join(f"{k}={v!r}" for k, v in fixed.items())
        draws = min(self.campaign.runs, self.max_draws)
        while True:
            run_campaign(sub, folder, resume=True, progress=self.progress, chunk=self.chunk, draws=draws).close()
            with open_store(folder) as store:
                rows = [r for r in store.runs() if r["draw"] < draws]
            ok = sum(r["status"] == "ok" for r in rows)
            probe = Probe(float(next(iter(fixed.values()))), ok, sum(r["status"] != "error" for r in rows))
            lo, hi = probe.ci
            if not lo <= self.target <= hi or draws >= self.max_draws:
                break
            draws = min(2 * draws, self.max_draws)
        self.runs += len(rows)
        return probe


def _search(probe, a: float, b: float, target: float, steps: int, log: bool) -> dict:
    """The bisection of one controller on [a, b] (see the module text)."""
    tried = {x: probe(x) for x in (a, b)}
    pa, pb = tried[a].rate, tried[b].rate
    if pa >= target and pb >= target:
        status = "above over the range"
    elif pa < target and pb < target:
        status = "below over the range"
    else:
        status = "crossed"
        good, bad = (a, b) if pa >= target else (b, a)
        for _ in range(steps):
            m = _mid(good, bad, log)
            tried[m] = probe(m)
            good, bad = (m, bad) if tried[m].rate >= target else (good, m)
    pts = sorted(tried.values(), key=lambda p: p.x)
    out = {"status": status, "points": [{"x": p.x, "ok": p.ok, "n": p.n, "rate": p.rate, "ci95": list(p.ci)}
                                        for p in pts]}
    if status != "crossed":
        out.update(boundary=None, interval=None)
        return out
    g, f = tried[good], tried[bad]
    t = (g.rate - target) / (g.rate - f.rate) if g.rate != f.rate else 0.5
    out["boundary"] = (math.exp(math.log(g.x) + t * (math.log(f.x) - math.log(g.x))) if log
                       else g.x + t * (f.x - g.x))
    success_low = good < bad  # the law succeeds at the low end of the range
    above = [p.x for p in pts if p.ci[0] > target]
    below = [p.x for p in pts if p.ci[1] < target]
    if success_low:
        lo, hi = max(above, default=a), min(below, default=b)
    else:
        lo, hi = max(below, default=a), min(above, default=b)
    out["interval"] = [lo, hi]
    out["open"] = [not (above if success_low else below), not (below if success_low else above)]
    out["success_side"] = "low" if success_low else "high"
    return out


def find_boundary(campaign: Campaign | str | Path, out_dir: str | Path, parameter: str, target: float = 0.95, *,
                  range: tuple[float, float] | None = None, across: str | None = None,
                  across_range: tuple[float, float] | None = None, levels: int = LEVELS, steps: int = STEPS,
                  max_draws: int | None = None, resume: bool = False, progress: bool | None = None,
                  chunk: int | None = None) -> dict:
    """The value of ``parameter`` at which each controller's success rate crosses ``target``, with a >= 95 %
    interval, over the campaign's other uncertainties (module text: the method and why); ``chunk`` goes to each
    probe's run_campaign. A probe starts with the campaign's ``runs`` draws and doubles them while its interval
    holds the target, up to ``max_draws`` (default 4 x runs for a random or sobol design, whose first rows do not
    depend on their number; runs otherwise). With ``across``, one
    search per level of that second parameter (the boundary curve). Writes ``out_dir/boundary.json`` and returns
    it: ``{"settings", "runs", "controllers": {controller: [search per level]}}``, a search being ``{"status",
    "boundary", "interval", "points", "level"}``.

    Parameters
    ----------
    campaign : Campaign, str or Path
        The campaign, or the path of its file; ``parameter`` (and ``across``) must be among its uncertain ones.
    out_dir : str or Path
        The search's folder: one store per probe, ``boundary.json``.
    parameter : str
        The uncertain parameter searched, e.g. "sample_time".
    target : float
        The success rate whose crossing is sought, in (0, 1).
    range : (float, float), optional
        The interval searched; default: the parameter's support in the campaign file.
    across : str, optional
        A second uncertain parameter: one search per level of it (the boundary curve).
    across_range : (float, float), optional
        The interval of ``across``; default: its support.
    levels : int
        The number of levels of ``across``.
    steps : int
        Bisection steps per search.
    max_draws : int, optional
        The most draws a probe may grow to (see above).
    resume : bool
        Continue the search in ``out_dir``; without it an existing search is refused.
    progress : bool, optional
        Show progress bars (default: when stderr is a terminal).
    chunk : int, optional
        Runs per chunk of each probe's campaign.

    Returns
    -------
    dict
        What ``boundary.json`` holds (above).
    """
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    if not (isinstance(target, (int, float)) and 0.0 < target < 1.0):
        raise CampaignError(f"--target {target!r}: must be a success rate strictly between 0 and 1")
    for name, value, lo in (("--steps", steps, 1), ("--levels", levels, 2)):
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= 50:
            raise CampaignError(f"{name} {value!r}: must be a whole number from {lo} to 50")
    if campaign.method == "grid":
        raise CampaignError("boundary search: [sampling] method = \"grid\" fixes every value; draw the other "
                            "uncertainties with method = random, sobol or lhs")
    p = _param(campaign, parameter, "--parameter")
    a, b = _range(p, range, "--parameter")
    log = isinstance(p.dist, LogUniform)
    grid = [None]
    if across is not None:
        if across == parameter:
            raise CampaignError(f"--across {across}: the same parameter as --parameter; choose another")
        q = _param(campaign, across, "--across")
        qa, qb = _range(q, across_range, "--across")
        grid = _levels(qa, qb, levels, isinstance(q.dist, LogUniform))
    elif across_range is not None:
        raise CampaignError("--across-range needs --across")
    from .until import PREFIX_METHODS

    prefix = campaign.method in PREFIX_METHODS
    if max_draws is None:
        max_draws = 4 * campaign.runs if prefix else campaign.runs
    if isinstance(max_draws, bool) or not isinstance(max_draws, int) or max_draws < campaign.runs:
        raise CampaignError(f"--max-draws {max_draws!r}: must be a whole number >= the file's runs = {campaign.runs}")
    if max_draws > campaign.runs and not prefix:
        raise CampaignError(f"--max-draws {max_draws}: adding draws to a probe needs [sampling] method = \"random\" "
                            f"or \"sobol\" (a {campaign.method} design changes its first rows with their number)")
    out = Path(out_dir)
    settings = {"campaign": campaign.hash, "parameter": parameter, "target": float(target), "range": [a, b],
                "across": across, "levels": grid, "steps": steps, "max_draws": max_draws}
    path = out / SETTINGS_NAME
    if path.exists():
        if not resume:
            raise CampaignError(f"{path} exists: add --resume to continue that search, or choose another --out")
        if json.loads(path.read_text()) != settings:
            raise CampaignError(f"{path} holds another search (campaign, parameter, target, range or levels "
                                "differ); use a new --out")
    elif (out / STORE_NAME).exists() or (out.exists() and any(out.iterdir()) and not resume):
        raise CampaignError(f"{out}: not empty and not a boundary search; choose another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        _write(path, settings)
    searcher = _Searcher(campaign, out, progress, chunk, float(target), max_draws)
    results = {}
    for ctrl in campaign.controllers:
        results[ctrl] = []
        for level in grid:
            def probe(x, c=ctrl, lev=level):
                return searcher.probe(c, {parameter: x, **({} if lev is None else {across: lev})})

            results[ctrl].append({"level": level, **_search(probe, a, b, float(target), steps, log)})
    summary = {"settings": {**settings, "runs_per_probe": campaign.runs, "unit": p.unit,
                            "across_unit": None if across is None else q.unit,
                            "controllers": list(campaign.controllers)},
               "runs": searcher.runs, "controllers": results}
    _write(out / RESULT_NAME, summary)
    return summary


def success_curve(campaign: Campaign | str | Path, out_dir: str | Path, parameter: str, values, *,
                  draws: int | None = None, progress: bool | None = None) -> dict[str, list[dict]]:
    """The success rate of each controller at every one of ``values`` of ``parameter``, over ``draws`` draws
    (default: the campaign's runs) of its other uncertainties, the same draws at every value: the dense grid a
    boundary search is checked against. Probes go to ``out_dir`` as in :func:`find_boundary` (so a second call
    resumes).

    Parameters
    ----------
    campaign : Campaign, str or Path
        The campaign, or the path of its file.
    out_dir : str or Path
        The folder of the probes' stores.
    parameter : str
        The uncertain parameter set to each value.
    values : sequence of float
        The values of ``parameter`` to run.
    draws : int, optional
        Draws of the other uncertainties at each value; default: the campaign's runs.
    progress : bool, optional
        Show progress bars (default: when stderr is a terminal).

    Returns
    -------
    dict
        ``{controller: [{"x", "ok", "n", "rate", "ci95"}, ...]}``.
    """
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    p = _param(campaign, parameter, "parameter")
    lo, hi = _range(p, None, "parameter")
    values = [float(v) for v in values]
    if not values or any(not lo <= v <= hi for v in values):
        raise CampaignError(f"values of {parameter}: give values within its support [{lo:g}, {hi:g}]")
    draws = campaign.runs if draws is None else int(draws)
    if draws != campaign.runs:
        campaign = from_normalized({**campaign.normalized, "runs": draws}, campaign.source)
    searcher = _Searcher(campaign, Path(out_dir), progress, None, target=math.inf, max_draws=draws)
    return {ctrl: [dataclasses.asdict(pr) | {"rate": pr.rate, "ci95": list(pr.ci)}
                   for pr in (searcher.probe(ctrl, {parameter: v}) for v in values)]
            for ctrl in campaign.controllers}


def _write(path: Path, data: dict) -> None:
    from .report import write_whole
    from .summary import json_safe

    write_whole(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def write_boundary_report(out_dir: str | Path) -> Path:
    """``report.html`` and ``figures/boundary.png`` of the search in ``out_dir``, from boundary.json.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a search by :func:`find_boundary`.

    Returns
    -------
    Path
        The report written.
    """
    from . import figures
    from .report import write_study_report

    return write_study_report(out_dir, RESULT_NAME, "boundary", figures.boundary_figure, _report_page)


def _report_page(result: dict, pngs: dict) -> tuple[str, str]:
    """The boundary report's title and body (HTML)."""
    import html

    from .report import _fmt, _img, _table

    s = result["settings"]
    head = ["controller", *(["level of " + s["across"]] if s["across"] else []), "status",
            f"boundary {s['parameter']}", "interval (>= 95 %)", "probes"]
    body = [[html.escape(c), *([_fmt(v["level"])] if s["across"] else []), html.escape(v["status"]),
             _fmt(v["boundary"]), "–" if v["interval"] is None else
             f"[{_fmt(v['interval'][0])}, {_fmt(v['interval'][1])}]" + (" (open)" if any(v.get("open", [])) else ""),
             len(v["points"])] for c, searches in result["controllers"].items() for v in searches]
    pts = [[html.escape(c), *([_fmt(v["level"])] if s["across"] else []), _fmt(p["x"]), p["ok"], p["n"],
            f"{_fmt(p['rate'])} [{_fmt(p['ci95'][0])}, {_fmt(p['ci95'][1])}]"]
           for c, searches in result["controllers"].items() for v in searches for p in v["points"]]
    title = f"Boundary search: {s['parameter']} at success rate {s['target']:g}"
    text = (f"<p>Range [{_fmt(s['range'][0])}, "
            f"{_fmt(s['range'][1])}] {html.escape(s.get('unit', ''))}, {s['runs_per_probe']} draws of the "
            f"campaign's other uncertainties per probe, doubled while its interval holds the target, up to "
            f"{s['max_draws']} (the same draws at every probe), {s['steps']} bisection "
            f"steps; {result['runs']} runs in all. The interval lies between the nearest probes whose Wilson 95 % "
            "interval is wholly above and wholly below the target (valid if success is monotone in the "
            "parameter); open: no such probe on a side, the range end stands in.</p>"
            + _table(head, body) + _img(pngs, "boundary", "boundary") + "<h2>Probes</h2>"
            + _table(["controller", *(["level"] if s["across"] else []), s["parameter"], "ok", "runs",
                      "success [95 % CI]"], pts))
    return title, text

