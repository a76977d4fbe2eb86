"""Robust gain search: the gains of one controller that do best over a campaign's uncertainty.

``omniadapt tune CAMPAIGN.toml --out DIR [--resume]``

The campaign file gains a ``[tune]`` section (``campaign run`` ignores it)::

    [tune]
    controller = "proposed"        # one of the campaign's controllers (default: the first)
    trials = 40                    # candidates tried (the budget), each on the same `runs` draws
    runs = 200                     # draws per candidate (default: the campaign's runs)
    seed = 1                       # the sampler's seed (default: the campaign's)
    objective = "final_error"      # a stored metric; lower is better
    quantile = 0.95                # ... its quantile over the draws (a run without it counts as +inf)
    min_success = 0.99             # constraint: share of runs "ok"
    max_peak_voltage = 24.0        # constraint: the peak_quantile of max |u| over the draws [V]
    peak_quantile = 1.0            # (1.0: the largest)

    [tune.gains]                   # the gains searched (a matrix gain is searched as a multiple of I)
    k_s = {low = 0.5, high = 8.0, log = true}
    Lam = {low = 0.5, high = 6.0}

Method. Every candidate is the campaign with the searched gains set in ``[controller.<kind>]`` (over the file's own
overrides) and ``runs`` draws: the same rows of the same design and the same noise seeds for every candidate
(common random numbers), run through the campaign runner and its batch kernels into ``DIR/trials/NNNN/``, an
ordinary campaign store. The first candidate is the file's own gains (the shipped ones) when they lie in the
ranges, so the search starts from them; the design rules' gains (:func:`omniadapt.design_controller` on the
campaign's nominal robot) are run beside, in ``DIR/rules/``, as a reference.

The sampler is Optuna's TPE (tree-structured Parzen estimator, multivariate). Why TPE rather than CMA-ES: gains
live on log scales over decades and a robust evaluation costs a campaign, so budgets are tens of trials, where TPE
is at home and CMA-ES (a population method, which needs hundreds) has barely adapted its covariance; and TPE's
next proposal is a function of the trials so far alone. That makes a tune reproducible and resumable exactly:
candidate i is drawn by a TPE sampler seeded with (seed, i) from a study rebuilt from candidates 0 .. i-1 read
back from their stores, so the same seed gives the same candidates, and a tune killed at any point (SIGKILL
included) and rerun with ``--resume`` draws the same candidate i again, finds its store and runs only the draws
it lacks: no trial is repeated or lost. Constraints are handled by ranking: an infeasible candidate scores
INFEASIBLE plus its violations (relative), above every feasible one, so the sampler learns away from it, and only
feasible candidates may be chosen.

Results: ``DIR/tune.json`` (every candidate's gains, objective, success, peak, feasibility; the Pareto front of the
objective against the effort, the p95 of max |u|; the choice), ``DIR/controller.toml`` (the chosen
``[controller]`` table: ``kind`` and the gains, over the file's overrides, as ``omniadapt simulate`` reads it),
``DIR/campaign.toml`` (the campaign file with the chosen gains in ``[controller.<kind>]`` and no ``[tune]``,
for ``omniadapt campaign run``), ``DIR/report.html`` and ``DIR/figures/tune.png``. Each is written whole or not at
all.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import signal
import socket
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..scenario import read_toml
from .distributions import CampaignError, is_number, show
from .spec import Campaign, parse_campaign

SETTINGS_NAME = "tune_settings.json"
RESULT_NAME = "tune.json"
CONTROLLER_NAME = "controller.toml"
CAMPAIGN_NAME = "campaign.toml"
TRIALS_DIR = "trials"
RULES_DIR = "rules"
MAX_TRIALS = 1000
INFEASIBLE = 1e6  # an infeasible candidate's score starts here: above any feasible objective
TUNE_KEYS = ("controller", "trials", "runs", "seed", "objective", "quantile", "min_success", "max_peak_voltage",
             "peak_quantile", "gains")
AXES = ("x", "y", "theta")
OBJECTIVES = ("final_error", *(f"rms_error_{a}" for a in AXES), *(f"max_error_{a}" for a in AXES), "settling_time",
              "control_energy", "max_abs_voltage", "total_variation")
EFFORT = "max_abs_voltage"  # the Pareto front's effort axis: the p95 of max |u| over the draws
UNITS = {"final_error": "m or rad", "settling_time": "s", "control_energy": "V² s", "max_abs_voltage": "V",
         "total_variation": "V", **{f"{k}_{a}": "rad" if a == "theta" else "m" for k in ("rms_error", "max_error")
                                    for a in AXES}}


@dataclasses.dataclass(frozen=True)
class GainRange:
    """One searched gain: ``low`` .. ``high``, sampled on a log scale if ``log``."""

    name: str
    low: float
    high: float
    log: bool


@dataclasses.dataclass(frozen=True)
class TuneSpec:
    """The parsed ``[tune]`` section (module docstring)."""

    controller: str
    trials: int
    runs: int
    seed: int
    objective: str
    quantile: float
    min_success: float
    max_peak_voltage: float | None
    peak_quantile: float
    gains: tuple[GainRange, ...]

    def as_dict(self) -> dict:
        return {**dataclasses.asdict(self), "gains": [dataclasses.asdict(g) for g in self.gains]}


def _number(key: str, value: object, lo: float, hi: float, *, open_lo: bool = False) -> float:
    if not is_number(value) or not (lo < value <= hi if open_lo else lo <= value <= hi):
        raise CampaignError(f"[tune] {key} = {show(value)}: must be a number in {'(' if open_lo else '['}{lo:g}, "
                            f"{hi:g}]")
    return float(value)


def _whole(key: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise CampaignError(f"[tune] {key} = {show(value)}: must be a whole number from {lo} to {hi:,}")
    return value


def _gain_ranges(table: object, kind: str) -> tuple[GainRange, ...]:
    if not isinstance(table, dict) or not table:
        raise CampaignError("[tune.gains]: missing or empty; give the gains to search, e.g. "
                            "k_s = {low = 0.5, high = 8.0, log = true}")
    from ..registry import CONTROLLERS

    keys = CONTROLLERS[kind].keys
    searchable = [k for k, t in keys.items() if t in ("number", "matrix") and k not in ("theta_hat0", "a_hat0",
                                                                                          "theta_bounds", "a_bounds")]
    out = []
    for name, spec in table.items():
        if name not in searchable:
            raise CampaignError(f"[tune.gains] {name}: not a gain of {kind}; searchable: {', '.join(searchable)}")
        if not isinstance(spec, dict) or set(spec) - {"low", "high", "log"} or not {"low", "high"} <= set(spec):
            raise CampaignError(f"[tune.gains] {name} = {show(spec)}: must be {{low = A, high = B}} with an optional "
                                "log = true")
        lo, hi, log = spec["low"], spec["high"], spec.get("log", False)
        if not (is_number(lo) and is_number(hi) and math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise CampaignError(f"[tune.gains] {name}: low = {show(lo)}, high = {show(hi)}: need finite numbers with "
                                "low < high")
        if not isinstance(log, bool):
            raise CampaignError(f"[tune.gains] {name}: log = {show(log)}: must be true or false")
        if log and lo <= 0.0:
            raise CampaignError(f"[tune.gains] {name}: log = true needs low > 0 (got {lo:g})")
        out.append(GainRange(name, float(lo), float(hi), log))
    return tuple(out)


def parse_tune(data: dict, campaign: Campaign) -> TuneSpec:
    """The ``[tune]`` section of a campaign file's parsed TOML, checked against the campaign.

    Parameters
    ----------
    data : dict
        The campaign file's parsed TOML (with its ``tune`` table).
    campaign : Campaign
        The campaign parsed from the same file.

    Returns
    -------
    TuneSpec

    Raises
    ------
    CampaignError
        For a missing or bad ``[tune]`` section, naming the key.
    """
    t = data.get("tune")
    if not isinstance(t, dict):
        raise CampaignError("[tune]: missing; add a [tune] section with trials = N and [tune.gains] (see "
                            "docs/design.md, 'Tuning')")
    for key in t:
        if key not in TUNE_KEYS:
            raise CampaignError(f"[tune] unknown key {key!r}; accepted: {', '.join(TUNE_KEYS)}")
    ctrl = t.get("controller", campaign.controllers[0])
    if ctrl not in campaign.controllers:
        raise CampaignError(f"[tune] controller = {show(ctrl)}: not in the campaign's controllers = "
                            f"{show(list(campaign.controllers))}")
    if "trials" not in t:
        raise CampaignError("[tune] trials: missing; give the budget, trials = <number of candidates>")
    objective = t.get("objective", "final_error")
    if objective not in OBJECTIVES:
        raise CampaignError(f"[tune] objective = {show(objective)}: accepted: {', '.join(OBJECTIVES)}")
    peak = t.get("max_peak_voltage")
    spec = TuneSpec(
        controller=ctrl,
        trials=_whole("trials", t["trials"], 1, MAX_TRIALS),
        runs=_whole("runs", t.get("runs", campaign.runs), 1, campaign.runs),
        seed=_whole("seed", t.get("seed", campaign.seed), 0, 2**63 - 1),
        objective=objective,
        quantile=_number("quantile", t.get("quantile", 0.95), 0.0, 1.0),
        min_success=_number("min_success", t.get("min_success", 0.0), 0.0, 1.0),
        max_peak_voltage=None if peak is None else _number("max_peak_voltage", peak, 0.0, math.inf, open_lo=True),
        peak_quantile=_number("peak_quantile", t.get("peak_quantile", 1.0), 0.0, 1.0),
        gains=_gain_ranges(t.get("gains"), ctrl),
    )
    campaign.budget.refuse(f"[tune] {spec.trials} trials of {spec.runs} runs",
                           (spec.trials + 1) * spec.runs * campaign.steps_per_run, "samples")
    return spec


# ------------------------------------------------------------------------------------------ candidates


def _candidate_data(data: dict, spec: TuneSpec, gains: dict) -> dict:
    """The campaign file of one candidate: only the tuned controller, its gains over the file's overrides, the
    tune's draws, no series."""
    out = copy.deepcopy({k: v for k, v in data.items() if k != "tune"})
    tables = out.get("controller", {})
    own = dict(tables.get(spec.controller, {})) if isinstance(tables, dict) else {}
    out.update(controllers=[spec.controller], controller={spec.controller: {**own, **gains}}, runs=spec.runs,
               save_series="none")
    uncertain = out.get("uncertain", {})
    if isinstance(uncertain, dict):  # another controller's drawn gains do not apply
        out["uncertain"] = {k: v for k, v in uncertain.items()
                            if "." not in k or k.split(".")[0] in ("plant", spec.controller)}
    return out


def _shipped_gains(campaign: Campaign, spec: TuneSpec) -> dict | None:
    """The file's own values of the searched gains (a matrix gain as its multiple of I), if all lie in the ranges."""
    from ..scenario import parse_controller, parse_robot

    table = campaign.normalized.get("controller", {}).get(spec.controller, {})
    ctrl = parse_controller({"kind": spec.controller, **table}, parse_robot(campaign.normalized["robot"]))
    values = {}
    for g in spec.gains:
        v = getattr(ctrl.gains, g.name) if hasattr(ctrl, "gains") and hasattr(ctrl.gains, g.name) \
            else getattr(ctrl, g.name)
        v = np.asarray(v, dtype=float)
        if v.ndim == 2:
            v = np.diag(v) if np.allclose(v, np.diag(np.diag(v))) else np.array([np.nan])
        if v.ndim == 1:
            if not np.allclose(v, v[0]):
                return None
            v = v[0]
        v = float(v)
        if not g.low <= v <= g.high:
            return None
        values[g.name] = v
    return values


def _rules_table(campaign: Campaign, spec: TuneSpec) -> dict | None:
    """The design rules' gains for the tuned kind on the campaign's nominal robot, as a [controller] table; None
    when they do not apply (no sample time, no supply, another kind)."""
    from ..controllers.design import KINDS, design_controller

    sim = campaign.normalized["simulation"]
    supply = sim.get("u_max", spec.max_peak_voltage)
    if spec.controller not in KINDS or sim.get("mode") != "sampled" or supply is None:
        return None
    from ..scenario import parse_reference, parse_robot

    reference = parse_reference(campaign.normalized["reference"])
    try:
        c = design_controller(parse_robot(campaign.normalized["robot"]), kind=spec.controller,
                              sample_time=float(sim.get("sample_time", 1e-3)), u_max=float(supply),
                              reference=reference)
    except ValueError:
        return None
    if hasattr(c, "gains"):
        g = c.gains
        diag = lambda m: np.diag(m).tolist()  # noqa: E731
        return {"Lam": diag(g.Lam), "k_s": g.k_s, "delta": g.delta, "lam0": g.lam0, "eps": g.eps,
                "Gamma_a": diag(g.Gamma_a), "Gamma_theta": diag(g.Gamma_theta), "theta_hat0": g.theta_hat0.tolist(),
                "a_hat0": g.a_hat0.tolist()}
    return {"K_pose": list(c.K_pose), "kp": c.kp, "ki": c.ki, "kd": c.kd, "u_limit": c.u_limit}


def quantile_name(q: float) -> str:
    """How a quantile over the draws is named in the outputs: "max" for 1, "min" for 0, else "p95" and so on."""
    return "max" if q == 1.0 else "min" if q == 0.0 else f"p{100 * q:g}"


def _metric(row: dict, name: str) -> float:
    """A stored metric of one run (``rms_error_x``: axis x of rms_error); +inf when the run has none."""
    base, _, axis = name.rpartition("_")
    v = row.get(base)[AXES.index(axis)] if axis in AXES and isinstance(row.get(base), (tuple, list)) \
        else row.get(name)
    return math.inf if v is None or v != v else float(v)


def _scores(rows: list[dict], spec: TuneSpec) -> dict:
    """A candidate's objective, success, peak and effort over its runs, and its feasibility."""
    n = len(rows)
    vals = np.array([_metric(r, spec.objective) for r in rows], dtype=float)
    peaks = np.array([math.inf if r.get(EFFORT) is None else float(r[EFFORT]) for r in rows], dtype=float)
    quant = lambda x, q: float(np.quantile(x, q, method="higher")) if x.size else math.inf  # noqa: E731
    success = sum(r["status"] == "ok" for r in rows) / n if n else 0.0
    objective, peak = quant(vals, spec.quantile), quant(peaks, spec.peak_quantile)
    violation = max(spec.min_success - success, 0.0) / max(spec.min_success, 1e-12)
    if spec.max_peak_voltage is not None:
        violation += max(peak - spec.max_peak_voltage, 0.0) / spec.max_peak_voltage
    feasible = violation == 0.0 and math.isfinite(objective)
    score = objective if feasible else INFEASIBLE * (1.0 + min(violation, 1e6))
    return {"objective": objective, "success": success, "peak": peak, "effort": quant(peaks, 0.95),
            "feasible": feasible, "score": score, "runs": n}


def _run_store(data: dict, folder: Path, progress, chunk) -> list[dict]:
    from .runner import run_campaign
    from .store import open_store

    run_campaign(parse_campaign(data), folder, resume=True, progress=progress, chunk=chunk).close()
    with open_store(folder) as store:
        return store.runs()


def _propose(spec: TuneSpec, history: list[dict], index: int) -> dict:
    """Candidate ``index`` from the candidates before it: TPE seeded with (seed, index), rebuilt from history."""
    try:
        import optuna
    except ImportError:
        raise CampaignError("omniadapt tune needs Optuna (its TPE sampler): pip install 'omniadapt[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dists = {g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=g.log) for g in spec.gains}
    seed = int(np.random.SeedSequence([spec.seed, index]).generate_state(1)[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                             n_startup_trials=min(10, max(2, spec.trials // 3)))
        study = optuna.create_study(direction="minimize", sampler=sampler)
        for h in history:
            study.add_trial(optuna.trial.create_trial(params=h["gains"], distributions=dists, value=h["score"]))
        trial = study.ask(dists)
    return {name: float(trial.params[name]) for name in dists}


# ------------------------------------------------------------------------------------------ the search


@contextmanager
def _stop_signals_seen():
    """A function telling which stop signal (SIGINT, SIGTERM) arrived since its last call, or 0, whatever Python
    handler took it. The campaign runner's first-Ctrl-C handler lets the chunk in flight finish, and when that
    was a candidate's last chunk run_campaign returns normally: the tune must still stop. signal.set_wakeup_fd
    writes every signal's number to a socket, whichever handler runs (main thread only; elsewhere: never 0)."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: 0
        return
    reader, writer = socket.socketpair()
    reader.setblocking(False)
    writer.setblocking(False)
    previous = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
    try:
        def seen() -> int:
            try:
                data = reader.recv(512)
            except BlockingIOError:
                return 0
            return next((b for b in data if b in (signal.SIGINT, signal.SIGTERM)), 0)

        yield seen
    finally:
        signal.set_wakeup_fd(previous)
        reader.close()
        writer.close()


def tune(campaign_file: str | Path, out_dir: str | Path, *, resume: bool = False, progress: bool | None = None,
         chunk: int | None = None) -> dict:
    """Search the ``[tune]`` section's gains over the campaign's uncertainty (module docstring: method, files).

    Parameters
    ----------
    campaign_file : str or Path
        A campaign file with a ``[tune]`` section.
    out_dir : str or Path
        The tune's folder: one campaign store per candidate, tune.json, controller.toml, campaign.toml, the report.
    resume : bool
        Continue the tune in ``out_dir``; without it an existing tune is refused.
    progress : bool, optional
        Show the campaign runner's progress bars (default: when stderr is a terminal).
    chunk : int, optional
        Runs per chunk of each candidate's campaign.

    Returns
    -------
    dict
        What tune.json holds: ``settings``, ``trials`` (one per candidate: ``gains``, ``objective``, ``success``,
        ``peak``, ``effort``, ``feasible``, ``score``), ``shipped`` (its index or None), ``rules``, ``pareto``
        (indices), ``best`` (index or None) and ``controller`` (the chosen table).

    Raises
    ------
    CampaignError
        For a bad campaign or ``[tune]``, or an occupied ``out_dir`` without ``resume``.
    CampaignInterrupted
        On Ctrl-C, after the chunk in flight is committed (``--resume`` continues).
    """
    from ..plants.spec import resolve_file

    path = Path(campaign_file)
    data = resolve_file(read_toml(path, CampaignError), path.parent)
    campaign = dataclasses.replace(parse_campaign({k: v for k, v in data.items() if k != "tune"}), source=str(path))
    spec = parse_tune(data, campaign)
    out = Path(out_dir)
    settings = {"campaign": campaign.hash, "tune": spec.as_dict()}
    settings_path = out / SETTINGS_NAME
    if settings_path.exists():
        if not resume:
            raise CampaignError(f"{settings_path} exists: add --resume to continue that tune, or choose another --out")
        if json.loads(settings_path.read_text()) != json.loads(json.dumps(settings)):
            raise CampaignError(f"{settings_path} holds another tune (campaign or [tune] differ); use a new --out")
    elif out.exists() and any(out.iterdir()):
        raise CampaignError(f"{out}: not empty and not a tune; choose another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        _write(settings_path, json.dumps(settings, indent=2) + "\n")
    from .._interrupt import interrupt_for

    shipped = _shipped_gains(campaign, spec)
    history: list[dict] = []
    rules_table = _rules_table(campaign, spec)
    rules = None
    with _stop_signals_seen() as stopped:
        for i in range(spec.trials):
            gains = shipped if (i == 0 and shipped is not None) else _propose(spec, history, i)
            rows = _run_store(_candidate_data(data, spec, gains), out / TRIALS_DIR / f"{i:04d}", progress, chunk)
            signum = stopped()
            if signum:  # a Ctrl-C that the runner took during the candidate's last chunk
                raise interrupt_for(signum)
            history.append({"index": i, "gains": gains, **_scores(rows, spec)})
        if rules_table is not None:
            rows = _run_store(_candidate_data(data, spec, rules_table), out / RULES_DIR, progress, chunk)
            signum = stopped()
            if signum:
                raise interrupt_for(signum)
            rules = {"gains": rules_table, **_scores(rows, spec)}
    feasible = [h for h in history if h["feasible"]]
    best = min(feasible, key=lambda h: (h["objective"], h["index"])) if feasible else None
    own = campaign.normalized.get("controller", {}).get(spec.controller, {})
    result = {"settings": settings["tune"], "trials": history, "shipped": 0 if shipped is not None else None,
              "rules": rules, "pareto": pareto_front(history), "best": None if best is None else best["index"],
              "controller": None if best is None else {"kind": spec.controller, **own, **best["gains"]}}
    return _write_results(out, data, spec, result)


def pareto_front(trials: list[dict]) -> list[int]:
    """Indices of the feasible trials that no other feasible trial beats in both objective and effort.

    Parameters
    ----------
    trials : list of dict
        Trials with ``index``, ``objective``, ``effort`` and ``feasible``.

    Returns
    -------
    list of int
        The non-dominated trials' indices, by rising effort.
    """
    pts = [t for t in trials if t["feasible"]]
    front = [t for t in pts if not any((o["objective"] <= t["objective"] and o["effort"] <= t["effort"])
                                       and (o["objective"] < t["objective"] or o["effort"] < t["effort"])
                                       for o in pts)]
    return [t["index"] for t in sorted(front, key=lambda t: (t["effort"], t["index"]))]


def _write(path: Path, text: str) -> None:
    from .report import write_whole

    write_whole(path, text)


def _write_results(out: Path, data: dict, spec: TuneSpec, result: dict) -> dict:
    """Write controller.toml, campaign.toml (if a candidate was chosen), tune.json and the report; return what
    tune.json holds (infinities as "inf", as JSON has none)."""
    import tomli_w

    from .summary import json_safe

    if result["controller"] is not None:
        value = result["trials"][result["best"]]["objective"]
        header = (f"# The gains `omniadapt tune` chose (trial {result['best']}, {spec.objective} "
                  f"{quantile_name(spec.quantile)} = {value:.4g}); a scenario's [controller] table.\n")
        _write(out / CONTROLLER_NAME, header + tomli_w.dumps({"controller": result["controller"]}))
        tuned = {k: v for k, v in copy.deepcopy(data).items() if k != "tune"}
        table = {k: v for k, v in result["controller"].items() if k != "kind"}
        tuned["controller"] = {**(tuned.get("controller") or {}), spec.controller: table}
        _write(out / CAMPAIGN_NAME, "# The campaign with the gains `omniadapt tune` chose.\n" + tomli_w.dumps(tuned))
    text = json.dumps(json_safe(result), indent=2, allow_nan=False) + "\n"
    _write(out / RESULT_NAME, text)
    write_tune_report(out)
    return json.loads(text)


def write_tune_report(out_dir: str | Path) -> Path:
    """``report.html`` and ``figures/tune.png`` of the tune in ``out_dir``, from tune.json.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a tune by :func:`tune`.

    Returns
    -------
    Path
        The report written.
    """
    from .report import write_study_report

    return write_study_report(out_dir, RESULT_NAME, "tune", tune_figure, _report_page)


def _report_page(result: dict, pngs: dict) -> tuple[str, str]:
    """The tune report's title and body (HTML)."""
    import html

    from .report import _fmt, _img, _table

    s = result["settings"]
    names = [g["name"] for g in s["gains"]]
    rows = [[t["index"], *[_fmt(t["gains"][n]) for n in names], _fmt(t["objective"]), _fmt(t["success"]),
             _fmt(t["peak"]), _fmt(t["effort"]), "yes" if t["feasible"] else "no",
             ("best " if t["index"] == result["best"] else "") + ("shipped " if t["index"] == result["shipped"] else "")
             + ("Pareto" if t["index"] in result["pareto"] else "")] for t in result["trials"]]
    obj = f"{s['objective']} {quantile_name(s['quantile'])}"
    peak = f"max |u| {quantile_name(s['peak_quantile'])}"
    head = ["trial", *names, obj, "success", f"{peak} [V]", "max |u| p95 [V]", "feasible", ""]
    rules = result["rules"]
    rules_line = ("" if rules is None else
                  f"<p>The design rules' gains (docs/design.md) on the nominal robot: {html.escape(obj)} = "
                  f"{_fmt(rules['objective'])}, success {_fmt(rules['success'])}, peak {_fmt(rules['peak'])} V"
                  f" ({'feasible' if rules['feasible'] else 'infeasible'}).</p>")
    title = f"Gain search: {s['controller']}, {len(result['trials'])} trials of {s['runs']} draws"
    cons = f"success >= {s['min_success']:g}" + ("" if s["max_peak_voltage"] is None else
                                                 f", {peak} <= {s['max_peak_voltage']:g} V")
    text = (f"<p>Objective: {html.escape(obj)} over "
            f"the draws (lower is better), constraints {html.escape(cons)}; TPE (Optuna), seed {s['seed']}; every "
            "trial on the same draws and noise seeds (common random numbers). Trial 0 is the campaign file's own "
            "gains when they lie in the ranges.</p>" + rules_line + _img(pngs, "tune", "the search")
            + _table(head, rows))
    return title, text


def tune_figure(result: dict):
    """Three panels: the objective per trial (and the best so far), the objective against the effort with the
    Pareto front, and the chosen gains against the shipped and the design rules' (log scale).

    Parameters
    ----------
    result : dict
        What :func:`tune` returns (tune.json).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    s = result["settings"]
    number = ("objective", "effort", "peak")  # tune.json writes an infinity as "inf"
    trials = [{**t, **{k: float(t[k]) for k in number}} for t in result["trials"]]
    rules = None if result["rules"] is None else {**result["rules"], **{k: float(result["rules"][k]) for k in number}}
    fig = Figure(figsize=(13, 4.2))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.22, top=0.87, wspace=0.32)
    obj = f"{s['objective']} {quantile_name(s['quantile'])} [{UNITS[s['objective']]}]"
    idx = [t["index"] for t in trials]
    ok = [t for t in trials if t["feasible"]]
    bad = [t for t in trials if not t["feasible"] and math.isfinite(t["objective"])]
    ax1.semilogy([t["index"] for t in ok], [t["objective"] for t in ok], "o", color="C0", label="feasible")
    ax1.semilogy([t["index"] for t in bad], [t["objective"] for t in bad], "x", color="C3", label="infeasible")
    best, run = [], math.inf
    for t in trials:
        run = min(run, t["objective"]) if t["feasible"] else run
        best.append(run)
    ax1.step(idx, best, where="post", color="k", lw=1, label="best feasible so far")
    ax1.set(xlabel="trial", ylabel=obj, title="Objective per trial")
    ax1.legend(fontsize=8)
    ax2.scatter([t["effort"] for t in ok], [t["objective"] for t in ok], s=18, color="C0", label="feasible trials")
    front = [trials[i] for i in result["pareto"]]
    ax2.plot([t["effort"] for t in front], [t["objective"] for t in front], "-o", color="C1", ms=5,
             label="Pareto front")
    for key, marker, label in (("shipped", "s", "shipped gains"), ("best", "*", "chosen")):
        if result[key] is not None:
            t = trials[result[key]]
            ax2.plot(t["effort"], t["objective"], marker, color="k", ms=10, mfc="none", label=label)
    if rules is not None and math.isfinite(rules["objective"]) and math.isfinite(rules["effort"]):
        ax2.plot(rules["effort"], rules["objective"], "D", color="C2", ms=8, mfc="none",
                 label="design rules")
    ax2.set_yscale("log")
    ax2.set(xlabel="max |u| p95 over the draws [V]", ylabel=obj, title="Error against effort")
    ax2.legend(fontsize=8)
    names = [g["name"] for g in s["gains"]]
    x = np.arange(len(names))
    sets = [("shipped", None if result["shipped"] is None else trials[result["shipped"]]["gains"]),
            ("design rules", None if result["rules"] is None else result["rules"]["gains"]),
            ("chosen", None if result["best"] is None else trials[result["best"]]["gains"])]
    for k, (label, gains) in enumerate(sets):
        if gains is None:
            continue
        vals = [float(np.mean(gains[n])) if n in gains else np.nan for n in names]
        ax3.bar(x + (k - 1) * 0.27, vals, width=0.27, label=label)
    for i, g in enumerate(s["gains"]):
        ax3.plot([i - 0.45, i + 0.45], [g["low"]] * 2, color="0.5", lw=0.8)
        ax3.plot([i - 0.45, i + 0.45], [g["high"]] * 2, color="0.5", lw=0.8)
    ax3.set_yscale("log")
    ax3.set_xticks(x, names, rotation=25, ha="right")
    ax3.set(ylabel="gain (matrix gains: mean of the diagonal)", title="Gains (grey: the searched range)")
    ax3.legend(fontsize=8)
    return fig
