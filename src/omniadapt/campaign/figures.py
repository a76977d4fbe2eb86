"""Figures of a campaign report. Each function takes the store's rows and returns a Matplotlib Figure."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from ..simulation.batch import FINAL_WINDOW
from .distributions import LogUniform
from .stats import bins, wilson
from .summary import final_error

STATUS_STYLE = {"ok": dict(color="tab:green", marker=".", s=14, label="ok"),
                "lost_track": dict(color="tab:orange", marker="s", s=14, label="lost track"),
                "diverged": dict(color="crimson", marker="x", s=22, label="diverged"),
                "error": dict(color="0.5", marker="^", s=14, label="error")}


def _minor(v: float, _pos) -> str:
    mant = round(v / 10 ** math.floor(math.log10(v)), 6) if v > 0 else 0
    return f"{v:g}" if mant in (2, 3, 5) else ""


def _log(ax, which: str) -> None:
    """A log axis for a parameter, labelled 0.04, 0.1, 0.2 instead of 4 x 10^-2 (they span a decade or two)."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(_minor))


def _label(p) -> str:
    return f"{p.name} [{p.unit}]" if p.unit else p.name


def _window(campaign) -> str:
    t_final = float(campaign.normalized["simulation"].get("t_final", 60.0))
    return f"the last {min(FINAL_WINDOW, t_final):g} s"


def final_error_cdf(campaign, rows) -> Figure:
    """Empirical CDF of the final error, every controller on one axis; divergences never reach the curve, so
    each curve ends at its controller's non-diverged fraction."""
    fig = Figure(figsize=(7, 4.2), layout="constrained")
    ax = fig.subplots()
    for ctrl in campaign.controllers:
        fe = np.array([final_error(r) for r in rows if r["controller"] == ctrl and r["status"] != "error"])
        if len(fe) == 0:
            continue
        finite = np.sort(fe[np.isfinite(fe)])
        n_div = int(np.sum(np.isinf(fe)))
        label = f"{ctrl} ({n_div} of {len(fe)} diverged)"
        if len(finite) == 0:  # every run diverged: no curve to draw, but the legend says so
            ax.plot([], [], label=label)
            continue
        y = np.arange(1, len(finite) + 1) / len(fe)
        ax.step(np.concatenate([finite[:1], finite]), np.concatenate([[0.0], y]), where="post", label=label)
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(f"final error: max |e_i| over {_window(campaign)} [m or rad]")
    ax.set_ylabel("fraction of draws at or below")
    ax.set_title(f"Final-error CDF over {campaign.runs} draws (same draws for every controller)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower right")
    return fig


def success_vs_parameters(campaign, rows) -> Figure | None:
    """Success rate (status ok) against each parameter, in bins, with Wilson 95 % intervals."""
    params = campaign.parameters
    if not params:
        return None
    ncols = min(3, len(params))
    nrows = math.ceil(len(params) / ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.2 * nrows + 0.6), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    n_ctrl = len(campaign.controllers)
    for ax, p in zip(axs, params, strict=False):
        for ci, ctrl in enumerate(campaign.controllers):
            sub = [r for r in rows if r["controller"] == ctrl and r["status"] != "error"]
            if not sub:
                continue
            v = np.array([r["params"][p.name] for r in sub])
            ok = np.array([r["status"] == "ok" for r in sub])
            xs, ys, lo, hi = [], [], [], []
            for idx in bins(v):
                k, n = int(ok[idx].sum()), len(idx)
                a, b = wilson(k, n)
                xs.append(float(np.median(v[idx])))
                ys.append(k / n)
                lo.append(max(0.0, k / n - a))  # round-off can put a bound a hair past the rate
                hi.append(max(0.0, b - k / n))
            xs = np.array(xs)
            # Offset the controllers slightly along x so that their intervals do not hide each other.
            span = (np.ptp(v) or 1.0) * 0.012 * (ci - (n_ctrl - 1) / 2)
            xplot = xs * (1 + 0.02 * (ci - (n_ctrl - 1) / 2)) if isinstance(p.dist, LogUniform) else xs + span
            ax.errorbar(xplot, ys, yerr=[lo, hi], marker="o", ms=3.5, lw=1.0, capsize=2, label=ctrl)
        if isinstance(p.dist, LogUniform):
            _log(ax, "x")
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(_label(p))
        ax.set_ylabel("success rate")
        ax.grid(alpha=0.3)
    for ax in axs[len(params):]:
        ax.set_visible(False)
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(n_ctrl, 5), fontsize=8)
    fig.suptitle("Success rate (status ok) against each uncertain parameter, binned; bars: Wilson 95 % interval",
                 fontsize=10)
    return fig


def failure_map(campaign, rows, names: list[str]) -> Figure | None:
    """Every run over the two most influential parameters (or one parameter against the final error), one
    panel per controller: runs that reached t_final coloured by their final error (one log colour scale for all
    panels), divergences and errors marked apart."""
    if not names:
        return None
    from matplotlib.colors import LogNorm

    params = {p.name: p for p in campaign.parameters}
    n_ctrl = len(campaign.controllers)
    ncols = min(2, n_ctrl)
    nrows = math.ceil(n_ctrl / ncols)
    fig = Figure(figsize=(5.2 * ncols + 0.8, 3.9 * nrows + 0.6), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    px = params[names[0]]
    py = params[names[1]] if len(names) > 1 else None
    reached = [r["final_error"] for r in rows if r["status"] in ("ok", "lost_track") and (r["final_error"] or 0) > 0]
    norm = LogNorm(min(reached), max(reached)) if reached and min(reached) < max(reached) else None
    mappable = None
    for ax, ctrl in zip(axs, campaign.controllers, strict=False):
        sub = [r for r in rows if r["controller"] == ctrl]
        xy = lambda pts: ([r["params"][px.name] for r in pts],
                          [r["params"][py.name] if py is not None else r["final_error"] for r in pts])
        fin = [r for r in sub if r["status"] in ("ok", "lost_track") and r["final_error"] is not None]
        if fin:
            x, y = xy(fin)
            mappable = ax.scatter(x, y, c=[r["final_error"] for r in fin], norm=norm, cmap="viridis", s=16,
                                  marker="o", linewidths=0)
        lost = [r for r in fin if r["status"] == "lost_track"]
        if lost:
            ax.scatter(*xy(lost), facecolors="none", edgecolors="tab:orange", s=40, marker="s", label="lost track")
        for status in ("diverged", "error"):
            pts = [r for r in sub if r["status"] == status]
            if pts:
                x, _ = xy(pts)
                y = [r["params"][py.name] for r in pts] if py is not None else [np.nan] * len(pts)
                ax.scatter(x, y, **STATUS_STYLE[status], linewidths=1.2)
        n_fail = sum(r["status"] in ("diverged", "lost_track") for r in sub)
        ax.set_title(f"{ctrl}: {n_fail} of {len(sub)} failed", fontsize=9)
        ax.set_xlabel(_label(px))
        ax.set_ylabel(_label(py) if py is not None else "final error [m or rad]")
        if isinstance(px.dist, LogUniform):
            _log(ax, "x")
        if py is None:
            ax.set_yscale("log")
        elif isinstance(py.dist, LogUniform):
            _log(ax, "y")
        ax.xaxis.set_major_locator(MaxNLocator(5)) if not isinstance(px.dist, LogUniform) else None
        ax.grid(alpha=0.3)
    for ax in axs[n_ctrl:]:
        ax.set_visible(False)
    if mappable is not None and py is not None:
        fig.colorbar(mappable, ax=axs[:n_ctrl].tolist(), label="final error [m or rad], runs that reached t_final",
                     shrink=0.8)
    handles, labels = [], []
    for ax in axs[:n_ctrl]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    what = f"{names[0]} and {names[1]}" if py is not None else names[0]
    fig.suptitle(f"Failure map over {what} (the most influential parameters by |Spearman|)", fontsize=10)
    return fig


def sensitivity_bars(campaign, sensitivity: dict) -> Figure | None:
    """Spearman rank correlation of each parameter with the final error, per controller."""
    names = list(campaign.parameter_names)
    if not names:
        return None
    ctrls = list(campaign.controllers)
    fig = Figure(figsize=(7.5, 0.28 * len(names) * max(1, len(ctrls) / 2) + 1.5), layout="constrained")
    ax = fig.subplots()
    h = 0.8 / len(ctrls)
    ypos = np.arange(len(names))
    for i, ctrl in enumerate(ctrls):
        vals = [sensitivity[ctrl][n]["spearman"] for n in names]
        ax.barh(ypos + (i - (len(ctrls) - 1) / 2) * h, np.nan_to_num(vals), height=h, label=ctrl)
    ax.set_yticks(ypos, names)
    ax.invert_yaxis()
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel("Spearman rank correlation with the final error (diverged = +inf)")
    ax.set_title("Sensitivity ranking: which parameter matters", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    fig.legend(fontsize=8, loc="outside right upper")
    return fig


def sobol_bars(campaign, by_metric: dict) -> Figure | None:
    """First-order (S1) and total (ST) Sobol indices with their bootstrap 95 % intervals: one row per controller,
    a column for the final error and one for success (the RMS error instead when no controller's success
    varies)."""
    names = list(campaign.parameter_names)
    varies = any(not math.isnan(v["ST"]) for per in by_metric.get("success", {}).values() for v in per.values())
    metrics = [m for m in ("final_error", "success" if varies else "rms_error") if m in by_metric]
    if not names or not metrics:
        return None
    from .sobol import METRICS

    ctrls = list(campaign.controllers)
    fig = Figure(figsize=(max(5.0, 0.55 * len(names)) * len(metrics) + 0.5, 2.5 * len(ctrls) + 0.9),
                 layout="constrained")
    axs = fig.subplots(len(ctrls), len(metrics), squeeze=False, sharex=True)
    x = np.arange(len(names))
    for i, ctrl in enumerate(ctrls):
        for j, metric in enumerate(metrics):
            ax, idx = axs[i, j], by_metric[metric][ctrl]
            for k, (key, colour) in enumerate((("S1", "tab:blue"), ("ST", "tab:orange"))):
                vals = np.array([idx[n][key] for n in names])
                conf = np.array([idx[n][f"{key}_conf"] for n in names])
                ax.bar(x + (k - 0.5) * 0.38, np.nan_to_num(vals), width=0.38, yerr=np.nan_to_num(conf),
                       capsize=2, color=colour, error_kw={"lw": 0.8}, label="first order S1" if k == 0 else
                       "total ST")
            if all(math.isnan(idx[n]["ST"]) for n in names):
                ax.text(0.5, 0.5, "no variance (every run alike)", transform=ax.transAxes, ha="center", fontsize=8)
            ax.axhline(0, color="0.3", lw=0.6)
            ax.set_ylim(-0.15, 1.1)
            ax.set_title(f"{ctrl}: {METRICS[metric]}", fontsize=9)
            ax.set_ylabel("Sobol index")
            ax.grid(alpha=0.3, axis="y")
            ax.set_xticks(x, names, rotation=45 if len(names) > 4 else 0, ha="right" if len(names) > 4 else "center")
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
    n_base = campaign.runs // (len(names) + 2)
    fig.suptitle(f"Sobol indices, {n_base} base points x {len(names) + 2} = {campaign.runs} draws; bars: bootstrap "
                 "95 % interval", fontsize=10)
    return fig


def boundary_figure(result: dict) -> Figure:
    """A boundary search: the success rate of every probe (Wilson 95 % bars), the target, each controller's
    boundary and its interval (band); with a second parameter, the boundary curve with its band instead."""
    s = result["settings"]
    name = s["parameter"] + (f" [{s['unit']}]" if s.get("unit") else "")
    fig = Figure(figsize=(7.5, 4.4), layout="constrained")
    ax = fig.subplots()
    colours = {c: f"C{i}" for i, c in enumerate(result["controllers"])}
    for ctrl, searches in result["controllers"].items():
        col = colours[ctrl]
        if s["across"] is None:
            srch = searches[0]
            pts = srch["points"]
            x = np.array([p["x"] for p in pts])
            r = np.array([p["rate"] for p in pts], dtype=float)
            lo = np.array([p["ci95"][0] for p in pts], dtype=float)
            hi = np.array([p["ci95"][1] for p in pts], dtype=float)
            where = "" if srch["boundary"] is None else f": {srch['boundary']:.3g} [{srch['interval'][0]:.3g}, " \
                                                         f"{srch['interval'][1]:.3g}]"
            ax.errorbar(x, r, yerr=[np.maximum(r - lo, 0), np.maximum(hi - r, 0)], fmt="o", ms=4, capsize=2,
                        color=col, label=f"{ctrl} ({srch['status']}{where})")
            if srch["boundary"] is not None:
                ax.axvspan(*srch["interval"], color=col, alpha=0.15, lw=0)
                ax.axvline(srch["boundary"], color=col, lw=1.0, ls="--")
        else:
            found = [v for v in searches if v["boundary"] is not None]
            if found:  # an interval per level: bars, not a band (nothing is known between the levels)
                lv = np.array([v["level"] for v in found], dtype=float)
                bd = np.array([v["boundary"] for v in found], dtype=float)
                band = np.array([v["interval"] for v in found], dtype=float)
                ax.errorbar(lv, bd, yerr=[bd - band[:, 0], band[:, 1] - bd], fmt="o-", capsize=4, color=col,
                            label=ctrl)
    if s["across"] is None:
        ax.axhline(s["target"], color="0.3", lw=0.8, ls=":", label=f"target {s['target']:g}")
        ax.set_xlabel(name)
        ax.set_ylabel("success rate (status ok)")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(f"Success rate against {s['parameter']}: probes (Wilson 95 % bars), boundary (dashed) and its "
                     "interval (band)", fontsize=9)
    else:
        ax.set_xlabel(s["across"] + (f" [{s['across_unit']}]" if s.get("across_unit") else ""))
        ax.set_ylabel(f"{name} where success = {s['target']:g}")
        ax.set_title(f"Boundary curve: {s['parameter']} at success {s['target']:g} against {s['across']} "
                     "(bars: interval)", fontsize=9)
    if s["range"][0] > 0 and s["range"][1] / s["range"][0] >= 10:
        _log(ax, "x" if s["across"] is None else "y")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="best")
    return fig
