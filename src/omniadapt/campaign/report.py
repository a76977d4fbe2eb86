"""The campaign report, rebuilt from the store alone: ``report.html`` (self-contained: embedded PNGs, no script,
no network), ``summary.json`` and the figures as PNG (and PDF on request) under ``figures/``.

The output depends on the store's rows only (no timestamps, no timings), so an interrupted and resumed campaign
reports exactly what an uninterrupted one does.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

from .. import metric_table
from .._files import replace_durably
from . import figures
from .distributions import CampaignError
from .stats import CORRELATION_NOISE
from .store import open_store
from .summary import GRID_CELLS_MAX, STATUSES, json_safe, summarize

FIGURES_DIR = "figures"
PNG_DPI = 110
CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0 1.4em;font-size:13px}th,td{border:1px solid #ccc;padding:3px 7px;
text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}code{font-size:12px;background:#f6f6f6;
padding:1px 3px}summary{cursor:pointer;color:#555}pre{background:#f6f6f6;padding:.8em;overflow-x:auto;
font-size:12px}img{max-width:100%}.warn{color:#a00}
h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table[id^=worst] td:last-child,table[id^=worst] th:last-child{text-align:left}"""


def _corr(v) -> str:
    """A rank correlation to two decimals: over n runs its sampling error is about 1/sqrt(n), 0.01 only at
    10,000 runs, so more digits would be noise (and -0.004 reads 0.00, not -0.00)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{round(v, 2) + 0.0:.2f}"


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.3g}"
    return html.escape(str(v))


def _save(fig, stem: Path, pdf: bool) -> bytes:
    """Write stem.png (and stem.pdf if ``pdf``); return the PNG bytes (to embed). No dates in the files: reports
    compare. (The figures have fixed layouts: a layout engine would be solved again in every savefig, twice.)"""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI)
    png = buf.getvalue()
    _atomic_write(stem.with_suffix(".png"), png)
    if pdf:
        buf = io.BytesIO()
        fig.savefig(buf, format="pdf", metadata={"CreationDate": None, "ModDate": None})
        _atomic_write(stem.with_suffix(".pdf"), buf.getvalue())
    return png


def _table(header: list[str], rows: list[list], left: int = 1, id: str = "") -> str:
    th = "".join(f"<th class='l'>{html.escape(h)}</th>" if i < left else f"<th>{html.escape(h)}</th>"
                 for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f"<td class='l'>{c}</td>" if i < left else f"<td>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table id='{html.escape(id)}'><tr>{th}</tr>{body}</table>"


def write_whole(path: Path, data: bytes | str) -> None:
    """``data`` to ``path`` through ``<name>.tmp`` beside it, renamed once complete and on disk: a reader sees
    the old file or the new one, and an OSError (a full disk) leaves neither a half file nor the .tmp."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        replace_durably(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def _atomic_write(path: Path, data: bytes | str) -> None:
    try:
        write_whole(path, data)
    except OSError as exc:  # the store is untouched, so the report can be rebuilt
        raise CampaignError(f"{path}: cannot be written ({exc.strerror or exc}); free some space, then rebuild the "
                            "report with `omniadapt campaign report DIR`") from None


PAGE_END = "</body></html>\n"


def page_head(title: str) -> str:
    """The start of a report page, up to its heading: ``title`` as the page's title and h1, the report's style."""
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>")


def write_study_report(out_dir: str | Path, result_name: str, figure: str, draw, page) -> Path:
    """``report.html`` and ``figures/<figure>.png`` of a search over campaigns (a boundary search, a tune) in
    ``out_dir``, from its result file ``result_name`` (JSON).

    Parameters
    ----------
    out_dir : str or Path
        The search's folder.
    result_name : str
        Its result file, e.g. "boundary.json".
    figure : str
        The figure's name (its file stem, and its key in the PNGs given to ``page``).
    draw : callable
        result -> the Matplotlib figure.
    page : callable
        (result, {figure: PNG bytes}) -> (title, the page's body after its heading, as HTML).

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out_dir)
    result = json.loads((out / result_name).read_text())
    (out / FIGURES_DIR).mkdir(exist_ok=True)
    pngs = {figure: _save(draw(result), out / FIGURES_DIR / figure, pdf=False)}
    title, body = page(result, pngs)
    _atomic_write(out / "report.html", page_head(title) + body + PAGE_END)
    return out / "report.html"


def write_report(out_dir: str | Path, *, pdf: bool = False) -> Path:
    """Write ``report.html``, ``summary.json`` and ``figures/*.png`` (and ``figures/*.pdf`` with ``pdf=True``:
    they take as long as the rest of the report) for the store in ``out_dir``; return the HTML path.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a campaign's store.
    pdf : bool
        Also write each figure as PDF.

    Returns
    -------
    Path
        ``out_dir``/report.html.
    """
    out = Path(out_dir)
    with open_store(out) as store:
        campaign = store.campaign
        rows = store.runs()
        summary = summarize(store, out)
        summary.update(_analyses(store, out, rows))
    fig_dir = out / FIGURES_DIR
    fig_dir.mkdir(exist_ok=True)
    makers = {
        "final_error_cdf": lambda: figures.final_error_cdf(campaign, rows),
        "final_error_vs_parameters": lambda: figures.final_error_vs_parameters(campaign, rows),
        "success_vs_parameters": lambda: figures.success_vs_parameters(campaign, rows),
        "failure_map": lambda: figures.failure_map(campaign, rows, summary["most_influential"]),
        "sensitivity": lambda: figures.sensitivity_bars(campaign, summary["sensitivity"]),
        "sobol": lambda: figures.sobol_bars(campaign, summary["sobol_by_metric"]) if "sobol" in summary else None,
    }
    # An earlier report goes first, report.html and summary.json come last: a report phase cut short (Ctrl-C)
    # leaves no report.html beside figures of another store state, only what `campaign report` rebuilds.
    for old in (out / "report.html", out / "summary.json", *(fig_dir / f"{n}.{e}" for n in makers
                                                               for e in ("png", "pdf"))):
        old.unlink(missing_ok=True)
    pngs = {}
    for name, make in makers.items():  # one figure at a time: each is dropped once saved
        fig = make()
        if fig is not None:
            pngs[name] = _save(fig, fig_dir / name, pdf)
    summary["figures"] = [f"{FIGURES_DIR}/{name}.png" for name in pngs]
    _atomic_write(out / "summary.json", json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
    _atomic_write(out / "report.html", _html(campaign, summary, pngs))
    return out / "report.html"


def _analyses(store, out: Path, rows: list[dict]) -> dict:
    """The sections beyond summarize: Sobol indices (a saltelli campaign) and the --until stopping record."""
    from . import sobol, until

    extra = {}
    if store.campaign.method == "saltelli":
        try:
            results = {metric: sobol.analyse_store(store, metric, rows) for metric in sobol.METRICS}
        except CampaignError as exc:  # an interrupted design: the rest of the report still stands
            return {"sobol_missing": str(exc)}
        by_metric = {metric: r[0] for metric, r in results.items()}
        extra = {"sobol": by_metric["final_error"], "sobol_by_metric": by_metric,
                 "sobol_treatment": {"rule": sobol.TREATMENT, "capped_diverged_runs": results["final_error"][1]},
                 "sobol_verdict": {m: {c: sobol.verdict(v) for c, v in by_metric[m].items()} for m in by_metric}}
    state = until.read_state(out)  # kept only while it describes the store (a later --resume may complete it)
    if state is not None and sum(store.count().values()) == state["draws"] * len(store.campaign.controllers):
        extra["until"] = state
    return extra


def _sobol_html(s: dict, pngs: dict) -> str:
    if "sobol_missing" in s:
        return f"<h2>Sobol indices</h2><p class='warn'>Not computed: {html.escape(s['sobol_missing'])}</p>"
    if "sobol" not in s:
        return ""
    from .sobol import INDEX_KEYS, METRICS

    out = ["<h2>Sobol indices</h2><p>Share of each controller's output variance explained by each parameter alone "
           "(S1) and with its interactions (ST), Saltelli design, SALib's estimators; ± is the half-width of the "
           f"bootstrap 95 % interval. Diverged runs: {html.escape(s['sobol_treatment']['rule'])} (capped per "
           "controller: " + ", ".join(f"{html.escape(c)} {n}" for c, n in
                                      s["sobol_treatment"]["capped_diverged_runs"].items()) + ").</p><ul>"]
    for metric, per in s["sobol_verdict"].items():
        for ctrl, text in per.items():
            out.append(f"<li>{html.escape(METRICS[metric])}, {html.escape(ctrl)}: {html.escape(text)}.</li>")
    out.append("</ul>" + _img(pngs, "sobol", "Sobol indices"))
    for metric, per in s["sobol_by_metric"].items():
        ctrls = list(per)
        names = list(per[ctrls[0]]) if ctrls else []
        head = ["parameter"] + [f"{c} {k}" for c in ctrls for k in ("S1", "ST")]
        body = [[html.escape(n), *[f"{_fmt(per[c][n][k])} ± {_fmt(per[c][n][k + '_conf'])}" for c in ctrls
                                   for k in INDEX_KEYS[::2]]] for n in names]
        out.append(f"<p>{html.escape(METRICS[metric])}:</p>" + _table(head, body))
    return "".join(out)


def _until_html(s: dict) -> str:
    if "until" not in s:
        return ""
    u = s["until"]
    verdict = "met" if u["met"] else "<span class='warn'>not met: the budget is spent</span>"
    head = ["draws", *[f"{c}: {cl}" for c in s["campaign"]["controllers"] for cl in u["clauses"]], "met"]
    body = [[look["draws"], *[_fmt(look["widths"][c][cl]) if not isinstance(look["widths"][c][cl], str) else "∞"
                              for c in s["campaign"]["controllers"] for cl in u["clauses"]],
             "yes" if look["met"] else "no"] for look in u["looks"]]
    return (f"<h2>Stopping rule</h2><p><code>--until {html.escape(u['rule'])}</code>: {verdict} after "
            f"{u['draws']} of at most {u['max_runs']} draws. Each look's interval widths (Wilson 95 % for "
            "success, order statistics for a percentile):</p>" + _table(head, body, left=0))


def _img(pngs: dict, name: str, alt: str) -> str:
    if name not in pngs:
        return ""
    data = base64.b64encode(pngs[name]).decode()
    return f"<p><img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'></p>"


def _html(campaign, s: dict, pngs: dict) -> str:
    c, prog = s["campaign"], s["progress"]
    title = "Campaign report" + (f": {c['description']}" if c["description"] else "")
    parts = [page_head(title)]
    params = ", ".join(f"{p['name']}" for p in c["parameters"]) or "none"
    parts.append(f"<p>{c['runs']} draws ({html.escape(c['method'])} design, seed {c['seed']}) × "
                 f"{len(c['controllers'])} controllers on the same draws. Uncertain: {html.escape(params)}. "
                 f"Campaign hash <code>{c['hash'][:16]}</code>.</p>")
    if not prog["complete"] and "until" not in s:
        parts.append(f"<p class='warn'>Incomplete: {prog['stored']} of {prog['expected']} runs stored (or some "
                     "are errors); <code>--resume</code> runs the rest.</p>")
    parts.append("<h2>Outcomes per controller</h2>" + _outcomes_table(s) + _effort_table(campaign, s))
    if s["grid"] is not None:
        parts.append("<h2>Grid cells</h2>" + _grid_table(campaign, s["grid"], list(s["controllers"])))
    parts.append("<h2>Final-error distribution</h2>" + _img(pngs, "final_error_cdf", "final error CDF"))
    if campaign.parameters:
        parts.append("<h2>Final error against each parameter</h2>"
                     + (_img(pngs, "final_error_vs_parameters", "final error against each parameter")
                        or "<p>No run reached t_final with a positive final error.</p>"))
        parts.append("<h2>Success against each parameter</h2>"
                     + (_img(pngs, "success_vs_parameters", "success rate")
                        or "<p>Every run with a result succeeded (status ok): the success rate is 1 against every "
                           "parameter, so these panels are left out.</p>"))
    parts.append("<h2>Failure map</h2>" + _img(pngs, "failure_map", "failure map"))
    if campaign.parameter_names:
        parts.append(_sensitivity(campaign, s) + _img(pngs, "sensitivity", "sensitivity"))
    parts.append("<h2>Worst runs</h2>" + _worst_tables(campaign, s))
    parts.append(_sobol_html(s, pngs) + _until_html(s))
    parts.append("<h2>Definitions</h2><ul><li>success: status ok (reached t_final, tracking within bounds); rates "
                 "over runs with a result, with Wilson 95 % intervals; error runs are counted apart.</li>"
                 "<li>final error: max over axes of |e| in the last 10 s (the whole run if shorter); "
                 "percentiles are empirical (the smallest value with q % of runs at or below), a divergence "
                 "counts as +∞.</li><li>other metrics: over runs that reached t_final.</li>"
                 "<li>rank correlations (Spearman, PRCC): over the runs with a final error, printed to two "
                 f"decimals; a magnitude below {CORRELATION_NOISE:g} is round-off of an exact zero and reads 0."
                 "</li><li>–: undefined (no run to take it over, or a constant parameter or final error).</li></ul>")
    manifest = json.dumps(json_safe(s["manifest"]), indent=2, sort_keys=True)
    parts.append(f"<h2>Manifest</h2><details><summary>The campaign as stored (normalized, with its hash and the "
                 f"library versions): {len(manifest.splitlines())} lines of JSON</summary>"
                 f"<pre>{html.escape(manifest)}</pre></details>{PAGE_END}")
    return "".join(parts)


def _outcomes_table(s: dict) -> str:
    head = ["controller", "runs", *[st.replace("_", " ") for st in STATUSES], "success (95 % CI)",
            "final error p50", "p95", "p99", "max"]
    body = []
    for name, e in s["controllers"].items():
        lo, hi = e["success_ci95"]
        fe = e["final_error"]
        body.append([html.escape(name), e["runs"], *[e[st] for st in STATUSES],
                     f"{_fmt(e['success_rate'])} [{_fmt(lo)}, {_fmt(hi)}]",
                     _fmt(fe["p50"]), _fmt(fe["p95"]), _fmt(fe["p99"]), _fmt(fe["max"])])
    return _table(head, body, id="outcomes") + "<p>Final error in m or rad (max over axes).</p>"


def _effort_unit(name: str) -> str:
    """The unit of a summarised metric's percentiles, as the report prints it ("" for a name the table lacks: a
    summary written by another version)."""
    try:
        unit = metric_table.metric(name).summary_unit()
    except KeyError:
        return ""
    return "fraction" if unit == "1" else unit.replace("^2", "²")


def _effort_table(campaign, s: dict) -> str:
    effort = s["effort_metrics"]
    body = [[html.escape(name) if i == 0 else "", html.escape(label), html.escape(_effort_unit(k)),
             *[_fmt(e[k][q]) for q in ("p50", "p95", "p99", "max")]]
            for name, e in s["controllers"].items() for i, (k, label) in enumerate(effort.items())]
    out = ("<p>Effort and error over the runs that reached t_final:</p>"
           + _table(["controller", "metric", "unit", "p50", "p95", "p99", "max"], body, left=3, id="effort"))
    if "saturation_fraction" not in effort and ("u_max" in campaign.normalized["simulation"]
                                               or "u_max" in campaign.parameter_names):
        out += "<p>Time in saturation: not recorded by this omniadapt's metrics.</p>"
    return out


def _grid_table(campaign, grid: dict, ctrls: list[str]) -> str:
    if grid["cells"] is None:
        return (f"<p>The grid has {grid['n_cells']:,} cells, more than {GRID_CELLS_MAX:,}: too many to list; "
                "query the store (<code>open_store(DIR).to_dataframe()</code>).</p>")
    units = {p.name: p.unit for p in campaign.parameters}
    head = [f"{n} [{units[n]}]" if units[n] else n for n in grid["parameters"]]
    head += [f"{ctrl} {what}" for ctrl in ctrls for what in ("success", "final error p95")]
    body = []
    for cell in grid["cells"]:
        row = [_fmt(cell["values"][n]) for n in grid["parameters"]]
        for ctrl in ctrls:
            e = cell["controllers"][ctrl]
            n_result = e["runs"] - e["error"]
            row += [f"{e['ok']}/{n_result}" if n_result else "–", _fmt(e["final_error_p95"])]
        body.append(row)
    return ("<p>One row per cell of the grid, in design order; per controller the runs that succeeded of those "
            "with a result, and the p95 of the final error (m or rad; ∞: a divergence).</p>"
            + _table(head, body, left=0, id="grid"))


def _sensitivity(campaign, s: dict) -> str:
    names = campaign.parameter_names
    sens = s["sensitivity"]
    head = ["parameter"] + [f"{ctrl} {k}" for ctrl in sens for k in ("Spearman", "PRCC")]
    body = [[html.escape(n), *[_corr(sens[ctrl][n][k]) for ctrl in sens for k in ("spearman", "prcc")]]
            for n in names]
    n = min((e["runs"] - e["error"] for e in s["controllers"].values()), default=0)
    noise = (f" Over {n} runs a correlation of magnitude below {1.96 / math.sqrt(n - 3):.2f} (1.96/√(n−3)) is "
             "not distinguishable from 0 at 95 %." if n > 3 else "")
    return ("<h2>Sensitivity ranking</h2><p>Rank correlation of each parameter with the final error (a divergence "
            f"counts as +∞). Most influential: {html.escape(', '.join(s['most_influential']))}.{noise}</p>"
            + _table(head, body, id="sensitivity"))


def _worst_tables(campaign, s: dict) -> str:
    names = campaign.parameter_names
    parts = []
    for ctrl, worst in s["worst"].items():
        head = ["draw", "status", "final error", "diverged at [s]", *names, "replay"]
        body = [[w["draw"], html.escape(w["status"]), _fmt(w["final_error"]), _fmt(w["diverged_at"]),
                 *[_fmt(w["params"][n]) for n in names], f"<code>{html.escape(w['replay'])}</code>"]
                for w in worst]
        parts.append(f"<h3>{html.escape(ctrl)}</h3>" + _table(head, body, left=0, id=f"worst-{ctrl}"))
    return "".join(parts)
