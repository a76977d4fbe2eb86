"""The campaign report, rebuilt from the store alone: ``report.html`` (self-contained: embedded PNGs, no script,
no network), ``summary.json`` and the figures as PNG and PDF under ``figures/``.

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

from .._files import replace_durably
from . import figures
from .distributions import CampaignError
from .store import open_store
from .summary import STATUSES, json_safe, summarize

FIGURES_DIR = "figures"
CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0 1.4em;font-size:13px}th,td{border:1px solid #ccc;padding:3px 7px;
text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}code{font-size:12px;background:#f6f6f6;
padding:1px 3px}pre{background:#f6f6f6;padding:.8em;overflow-x:auto;font-size:12px}img{max-width:100%}
.warn{color:#a00}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}"""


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


def _save(fig, stem: Path) -> bytes:
    """Write stem.png and stem.pdf; return the PNG bytes (to embed). No dates in the files: reports compare."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    png = buf.getvalue()
    _atomic_write(stem.with_suffix(".png"), png)
    buf = io.BytesIO()
    fig.savefig(buf, format="pdf", metadata={"CreationDate": None, "ModDate": None})
    _atomic_write(stem.with_suffix(".pdf"), buf.getvalue())
    return png


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    th = "".join(f"<th class='l'>{html.escape(h)}</th>" if i < left else f"<th>{html.escape(h)}</th>"
                 for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f"<td class='l'>{c}</td>" if i < left else f"<td>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _atomic_write(path: Path, data: bytes | str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        replace_durably(tmp, path)
    except OSError as exc:  # a full disk: no half file; the store is untouched, so the report can be rebuilt
        tmp.unlink(missing_ok=True)
        raise CampaignError(f"{path}: cannot be written ({exc.strerror or exc}); free some space, then rebuild the "
                            "report with `omniadapt campaign report DIR`") from None


def write_report(out_dir: str | Path) -> Path:
    """Write ``report.html``, ``summary.json`` and ``figures/`` for the store in ``out_dir``; return the HTML path.

    Parameters
    ----------
    out_dir : str or Path
        The folder of a campaign's store.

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
    made = {name: make() for name, make in makers.items()}
    pngs = {name: _save(fig, fig_dir / name) for name, fig in made.items() if fig is not None}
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
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>"]
    params = ", ".join(f"{p['name']}" for p in c["parameters"]) or "none"
    parts.append(f"<p>{c['runs']} draws ({html.escape(c['method'])} design, seed {c['seed']}) × "
                 f"{len(c['controllers'])} controllers on the same draws. Uncertain: {html.escape(params)}. "
                 f"Campaign hash <code>{c['hash'][:16]}</code>.</p>")
    if not prog["complete"] and "until" not in s:
        parts.append(f"<p class='warn'>Incomplete: {prog['stored']} of {prog['expected']} runs stored (or some "
                     "are errors); <code>--resume</code> runs the rest.</p>")
    # Per-controller table.
    effort = s["effort_metrics"]
    head = ["controller", "runs", *[st.replace("_", " ") for st in STATUSES], "success (95 % CI)",
            "final error p50", "p95", "p99", "max"]
    body = []
    for name, e in s["controllers"].items():
        lo, hi = e["success_ci95"]
        fe = e["final_error"]
        body.append([html.escape(name), e["runs"], *[e[st] for st in STATUSES],
                     f"{_fmt(e['success_rate'])} [{_fmt(lo)}, {_fmt(hi)}]",
                     _fmt(fe["p50"]), _fmt(fe["p95"]), _fmt(fe["p99"]), _fmt(fe["max"])])
    parts.append("<h2>Outcomes per controller</h2>" + _table(head, body))
    units = {"rms_error": "m or rad", "max_abs_voltage": "V", "control_energy": "V² s", "total_variation": "V",
             "saturation_fraction": "fraction of time"}
    body2 = [[html.escape(name) if i == 0 else "", html.escape(label), units.get(k, ""),
              *[_fmt(e[k][q]) for q in ("p50", "p95", "p99", "max")]]
             for name, e in s["controllers"].items() for i, (k, label) in enumerate(effort.items())]
    parts.append("<p>Effort and error over the runs that reached t_final:</p>"
                 + _table(["controller", "metric", "unit", "p50", "p95", "p99", "max"], body2, left=3))
    if "saturation_fraction" not in effort and ("u_max" in campaign.normalized["simulation"]
                                               or "u_max" in campaign.parameter_names):
        parts.append("<p>Time in saturation: not recorded by this omniadapt's metrics.</p>")
    parts.append("<h2>Final-error distribution</h2>" + _img(pngs, "final_error_cdf", "final error CDF"))
    parts.append("<h2>Success against each parameter</h2>" + _img(pngs, "success_vs_parameters", "success rate"))
    parts.append("<h2>Failure map</h2>" + _img(pngs, "failure_map", "failure map"))
    # Sensitivity.
    names = campaign.parameter_names
    if names:
        head3 = ["parameter"] + [f"{ctrl} {k}" for ctrl in s["sensitivity"] for k in ("Spearman", "PRCC")]
        body3 = [[html.escape(n), *[_fmt(s["sensitivity"][ctrl][n][k]) for ctrl in s["sensitivity"]
                                    for k in ("spearman", "prcc")]] for n in names]
        parts.append("<h2>Sensitivity ranking</h2><p>Rank correlation of each parameter with the final error "
                     "(a divergence counts as +∞). Most influential: "
                     f"{html.escape(', '.join(s['most_influential']))}.</p>" + _table(head3, body3)
                     + _img(pngs, "sensitivity", "sensitivity"))
    # Worst runs.
    parts.append("<h2>Worst runs</h2>")
    for ctrl, worst in s["worst"].items():
        head4 = ["draw", "status", "final error", "diverged at [s]", *names, "replay"]
        body4 = [[w["draw"], html.escape(w["status"]), _fmt(w["final_error"]), _fmt(w["diverged_at"]),
                  *[_fmt(w["params"][n]) for n in names], f"<code>{html.escape(w['replay'])}</code>"]
                 for w in worst]
        parts.append(f"<h3>{html.escape(ctrl)}</h3>" + _table(head4, body4, left=0))
    parts.append(_sobol_html(s, pngs) + _until_html(s))
    parts.append("<h2>Definitions</h2><ul><li>success: status ok (reached t_final, tracking within bounds); rates "
                 "over runs with a result, with Wilson 95 % intervals; error runs are counted apart.</li>"
                 "<li>final error: max over axes of |e| in the last 10 s (the whole run if shorter); "
                 "percentiles are empirical (the smallest value with q % of runs at or below), a divergence "
                 "counts as +∞.</li><li>other metrics: over runs that reached t_final.</li></ul>")
    manifest = json.dumps(json_safe(s["manifest"]), indent=2, sort_keys=True)
    parts.append(f"<h2>Manifest</h2><pre>{html.escape(manifest)}</pre></body></html>\n")
    return "".join(parts)
