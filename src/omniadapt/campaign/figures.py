"""Figures of a campaign report. Each function takes the campaign and the store's rows and returns a Matplotlib
Figure, or None when it would show nothing (no parameter, no run with a result, ...).

Rows come from a store, so any value may be missing (None), zero, infinite or extreme (a log-uniform parameter
from 1e-300 to 1e300): a log axis shows only the positive finite values, a colour scale is clipped to the finite
ones, and a parameter whose range would overflow a linear axis is drawn in units of a power of ten.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator
from matplotlib.transforms import offset_copy

from ..simulation.batch import FINAL_WINDOW
from .distributions import Choice, LogUniform
from .stats import bins, percentiles, wilson
from .summary import final_error

STATUS_STYLE = {"ok": dict(color="tab:green", marker=".", s=14, label="ok"),
                "lost_track": dict(color="tab:orange", marker="s", s=14, label="lost track"),
                "diverged": dict(color="crimson", marker="x", s=22, label="diverged"),
                "error": dict(color="0.5", marker="^", s=14, label="error")}
ERROR_UNIT = "m or rad"
# A linear axis spans hi - lo in double precision: beyond this magnitude the parameter is drawn in units of 10^k.
LINEAR_LIMIT = 1e300
MAX_CATEGORY_LABELS = 12
MINOR_DECADES = 2.5
TINY = float(np.finfo(float).tiny)


def _minor(v: float, _pos) -> str:
    mant = round(v / 10 ** math.floor(math.log10(v)), 6) if v > 0 else 0
    return f"{v:g}" if mant in (2, 3, 5) else ""


class FiniteLogLocator(LogLocator):
    """Matplotlib's LogLocator without the ticks it puts past the largest double (10^k for k > 308 is inf, and
    its formatters cannot round inf) on an axis that spans hundreds of decades."""

    def tick_values(self, vmin, vmax):
        ticks = np.asarray(super().tick_values(vmin, vmax))
        return ticks[np.isfinite(ticks) & (ticks > 0)]


def _plain(v: float, _pos=None) -> str:
    return f"{v:g}"


def _log(ax, which: str, values=()) -> None:
    """A log axis labelled 0.04, 0.1, 0.2 instead of 4 x 10^-2 (plain text is also much cheaper to lay out than
    mathtext). Minor ticks (labelled at 2, 3 and 5) only when ``values`` span at most MINOR_DECADES decades:
    beyond, they would be a comb, and each tick costs a Matplotlib object on every draw."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(FiniteLogLocator())
    axis.set_major_formatter(FuncFormatter(_plain))
    v = _positive(values)
    if len(v) and math.log10(v.max()) - math.log10(v.min()) > MINOR_DECADES:
        axis.set_minor_locator(NullLocator())
    else:
        axis.set_minor_locator(FiniteLogLocator(subs="auto"))
        axis.set_minor_formatter(FuncFormatter(_minor))


def _window(campaign) -> str:
    t_final = float(campaign.normalized["simulation"].get("t_final", 60.0))
    return f"the last {min(FINAL_WINDOW, t_final):g} s"


def _positive(values) -> np.ndarray:
    """The values a log axis can show: finite and > 0."""
    v = np.asarray(values, dtype=float)
    return v[np.isfinite(v) & (v > 0)]


@dataclass(frozen=True)
class ParameterAxis:
    """How one parameter is drawn along an axis: categorically for a choice (one evenly spaced tick per value),
    on a log scale for a log-uniform, else linearly (in units of ``factor`` when its values would overflow)."""

    name: str
    unit: str
    kind: str  # "category" | "log" | "linear"
    levels: tuple[float, ...] = ()  # a choice's values; a log axis's (low, high)
    factor: float = 1.0

    @classmethod
    def of(cls, p, values=()) -> ParameterAxis:
        if isinstance(p.dist, Choice):
            return cls(p.name, p.unit, "category", tuple(np.unique(np.asarray(p.dist.values, float))))
        if isinstance(p.dist, LogUniform):
            return cls(p.name, p.unit, "log", levels=p.dist.support())
        lo, hi = (float(v) for v in p.dist.support())
        seen = np.abs(np.asarray(values, float))
        big = max([abs(v) for v in (lo, hi) if math.isfinite(v)] + seen[np.isfinite(seen)].tolist(), default=0.0)
        factor = 10.0 ** math.floor(math.log10(big)) if big > LINEAR_LIMIT else 1.0
        return cls(p.name, p.unit, "linear", factor=factor)

    @property
    def discrete(self) -> bool:
        return self.kind == "category"

    def label(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.name}{unit}" + (f" / {self.factor:g}" if self.factor != 1.0 else "")

    def positions(self, values, jitter=None) -> np.ndarray:
        """Plot coordinates of ``values``; ``jitter`` (one number in [-0.5, 0.5] per value) spreads the points
        of one category over part of its slot."""
        v = np.asarray(values, dtype=float)
        if self.kind == "category":
            lev = np.asarray(self.levels)
            idx = np.abs(v[:, None] - lev[None, :]).argmin(axis=1).astype(float) if len(v) else v
            return idx if jitter is None else idx + 0.5 * np.asarray(jitter, float)
        return v / self.factor

    def apply(self, ax, which: str) -> None:
        """Scale, ticks and label of the axis ``which`` ("x" or "y") of ``ax``."""
        set_label = ax.set_xlabel if which == "x" else ax.set_ylabel
        axis = ax.xaxis if which == "x" else ax.yaxis
        set_label(self.label())
        if self.kind == "category":
            n = len(self.levels)
            step = max(1, math.ceil(n / MAX_CATEGORY_LABELS))
            ticks = list(range(0, n, step))
            (ax.set_xticks if which == "x" else ax.set_yticks)(ticks, [f"{self.levels[i]:g}" for i in ticks])
            (ax.set_xlim if which == "x" else ax.set_ylim)(-0.5, n - 0.5)
        elif self.kind == "log":
            _log(ax, which, self.levels)
        else:
            axis.set_major_locator(MaxNLocator(5))


def _jitter(draws) -> np.ndarray:
    """A fixed spread in [-0.5, 0.5) per draw (golden-ratio sequence): the same picture for the same store."""
    return (np.asarray(draws, dtype=float) * 0.6180339887498949) % 1.0 - 0.5


def _results(rows, ctrl: str) -> list[dict]:
    """The rows of ``ctrl`` that have a result (status other than "error")."""
    return [r for r in rows if r["controller"] == ctrl and r["status"] != "error"]


def final_error_cdf(campaign, rows) -> Figure | None:
    """Empirical CDF of the final error, every controller on one axis; divergences never reach the curve, so
    each curve ends at its controller's non-diverged fraction. The legend sits below the axes (it covers no
    curve) and counts each controller's divergences."""
    curves = {}
    for ctrl in campaign.controllers:
        fe = np.array([final_error(r) for r in _results(rows, ctrl)], dtype=float)
        fe = fe[~np.isnan(fe)]
        if len(fe):
            curves[f"{ctrl} ({int(np.sum(fe == math.inf))} of {len(fe)} diverged)"] = fe
    if not curves:
        return None
    legend_cols = _legend_columns(list(curves), 6.6)
    fig, ax = _single_axes((6.0, 3.2), left=0.8, right=0.25, top=0.4,
                           bottom=0.62 + 0.26 * math.ceil(len(curves) / legend_cols))
    drawn = False
    for label, fe in curves.items():
        finite = np.sort(fe[np.isfinite(fe)])
        shown = finite[finite > 0]  # a log axis cannot show an exact 0: such runs count from the start
        start = (len(finite) - len(shown)) / len(fe)
        if len(shown):
            y = start + np.arange(1, len(shown) + 1) / len(fe)
            ax.step(np.concatenate([shown[:1], shown]), np.concatenate([[start], y]), where="post", label=label)
            drawn = True
        else:  # still named in the legend, with its count
            ax.plot([], [], label=label)
    if drawn:
        _log(ax, "x", [v for line in ax.get_lines() for v in line.get_xdata()])
    else:
        ax.text(0.5, 0.5, "no run has a positive finite final error", transform=ax.transAxes, ha="center")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(f"final error: max |e_i| over {_window(campaign)} [{ERROR_UNIT}]")
    ax.set_ylabel("fraction of draws at or below")
    ax.set_title(f"Final-error CDF over {campaign.runs} draws (same draws for every controller)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    _legend_below(fig, *ax.get_legend_handles_labels(), legend_cols)
    return fig


@dataclass(frozen=True)
class Margins:
    """Fixed margins of a panel grid, in inches: what the tick labels, axis labels, title and legend need at the
    report's font sizes (10 pt labels, 8 pt legend)."""

    left: float = 0.85  # y tick labels and the y label of the first column
    right: float = 0.25
    title_line: float = 0.24
    bottom: float = 0.62  # the last row's x tick labels and x label
    legend_row: float = 0.26
    wgap: float = 0.22  # the y axis is shared: no tick labels between columns
    hgap: float = 0.78  # a row's x tick labels and x label


def _panel_grid(n: int, ncols: int, panel: tuple[float, float], title: str, legend_rows: int, *,
                margins: Margins = Margins(), extra_right: float = 0.0, panel_titles: bool = False):
    """A figure of ``n`` panels (``ncols`` a row, the y axis shared) with fixed margins and no layout engine:
    solving a constrained layout over nine panels costs more than drawing them. The title is wrapped to the
    figure's width; the bottom margin holds ``legend_rows`` rows of legend, and each row room for a panel title
    if ``panel_titles``."""
    import textwrap

    nrows = math.ceil(n / ncols)
    m = margins
    width = m.left + ncols * panel[0] + (ncols - 1) * m.wgap + m.right + extra_right
    lines = textwrap.wrap(title, max(20, int(width * 72 / 5.6)))  # ~5.6 pt a character at 10 pt
    titled = m.title_line if panel_titles else 0.0
    top = 0.12 + m.title_line * len(lines) + titled
    bottom = m.bottom + m.legend_row * legend_rows
    hgap = m.hgap + titled
    height = top + nrows * panel[1] + (nrows - 1) * hgap + bottom
    fig = Figure(figsize=(width, height))
    axs = fig.subplots(nrows, ncols, squeeze=False, sharey=True, gridspec_kw=dict(
        left=m.left / width, right=1 - (m.right + extra_right) / width, bottom=bottom / height,
        top=1 - top / height, wspace=m.wgap / panel[0], hspace=hgap / panel[1])).ravel()
    for ax in axs[n:]:
        ax.set_visible(False)
    fig.suptitle("\n".join(lines), fontsize=10, y=1 - 0.08 / height, va="top")
    return fig, axs[:n]


def _single_axes(size: tuple[float, float], *, left: float, right: float, top: float, bottom: float):
    """A figure of one axes of ``size`` (inches) with these margins (inches) and no layout engine."""
    width, height = left + size[0] + right, bottom + size[1] + top
    fig = Figure(figsize=(width, height))
    ax = fig.add_axes((left / width, bottom / height, size[0] / width, size[1] / height))
    return fig, ax


def _legend_columns(labels: list[str], width: float) -> int:
    """How many legend entries of 8-pt text fit side by side in ``width`` inches (about 4.7 pt a character,
    plus the handle and the padding)."""
    entry = (max(len(lab) for lab in labels) * 4.7 + 40) / 72
    return max(1, min(len(labels), int(width / entry)))


def _legend_below(fig, handles, labels, ncols: int) -> None:
    """The legend in the bottom margin of a panel grid, centred."""
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncols=ncols, fontsize=8,
               frameon=False)


def _parameter_panels(campaign, rows, ylabel: str, title: str, legend_entries: int):
    """A panel grid with one panel per parameter (three a row, 4 x 2.9 in each), the axes of the parameters, and
    ``shift(ax, ci, artists)``, which moves controller ci's artists a few points along x (their intervals would
    hide each other) once they are drawn: an artist drawn with an offset transform would not count in the
    axes' data limits."""
    params = campaign.parameters
    ncols = min(3, len(params))
    legend_cols = min(legend_entries, 6)
    fig, axs = _panel_grid(len(params), ncols, (4.0, 2.9), title, math.ceil(legend_entries / legend_cols))
    for ax in axs[::ncols]:
        ax.set_ylabel(ylabel)
    axes = [ParameterAxis.of(p, [r["params"][p.name] for r in rows]) for p in params]
    n_ctrl = len(campaign.controllers)

    def shift(ax, ci, artists):
        tr = offset_copy(ax.transData, fig=fig, x=3.0 * (ci - (n_ctrl - 1) / 2), units="points")
        for a in artists:
            a.set_transform(tr)

    return fig, list(zip(axs, params, axes, strict=True)), shift, legend_cols


def _legend_entries(axs) -> tuple[list, list]:
    """The labelled artists of ``axs``, each label once (a controller drawn in one panel only still counts)."""
    handles, labels = [], []
    for ax in axs:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    return handles, labels


def _bin_points(pa: ParameterAxis, v: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """(position of each bin, index sets): one bin per value of a choice, else ``stats.bins``."""
    idx = bins(v, max_levels=len(pa.levels) if pa.discrete else 12)
    return pa.positions([float(np.median(v[i])) for i in idx]), idx


def final_error_vs_parameters(campaign, rows) -> Figure | None:
    """The median and p95 of the final error against each parameter, binned, per controller, over the runs
    that reached t_final (divergences are in the success panels and the failure map)."""
    if not campaign.parameters:
        return None
    title = (f"Final error (max |e_i| over {_window(campaign)}) against each uncertain parameter, binned; runs "
             "that reached t_final")
    fig, panels, shift, legend_cols = _parameter_panels(campaign, rows, f"final error [{ERROR_UNIT}]", title,
                                                        len(campaign.controllers) + 2)
    colors = {c: f"C{i}" for i, c in enumerate(campaign.controllers)}
    found = []
    for ax, p, pa in panels:
        for ci, ctrl in enumerate(campaign.controllers):
            sub = [r for r in rows if r["controller"] == ctrl and r["status"] in ("ok", "lost_track")]
            if not sub:
                continue
            v = np.array([r["params"][p.name] for r in sub], dtype=float)
            fe = np.array([final_error(r) for r in sub], dtype=float)
            xs, idx = _bin_points(pa, v)
            q = [percentiles(_positive(fe[i]), qs=(50, 95)) for i in idx]
            med, p95 = np.array([s["p50"] for s in q]), np.array([s["p95"] for s in q])
            found.append(_positive(np.concatenate([med, p95])))
            shift(ax, ci, [*ax.plot(xs, med, marker="o", ms=3.5, lw=1.2, color=colors[ctrl], label=ctrl),
                           *ax.plot(xs, p95, marker="v", ms=3.0, lw=0.9, ls="--", color=colors[ctrl])])
        pa.apply(ax, "x")
        ax.grid(alpha=0.3, which="both")
    if not found or not len(np.concatenate(found)):
        return None
    _log(panels[0][0], "y", np.concatenate(found))  # the y axis is shared
    handles, labels = _legend_entries([ax for ax, _, _ in panels])
    handles += [Line2D([], [], color="0.35", marker="o", ms=3.5, lw=1.2), Line2D([], [], color="0.35", marker="v",
                                                                                 ms=3.0, lw=0.9, ls="--")]
    labels += ["median", "p95"]
    _legend_below(fig, handles, labels, legend_cols)
    return fig


def success_vs_parameters(campaign, rows) -> Figure | None:
    """Success rate (status ok) against each parameter, in bins, with Wilson 95 % intervals. None when every run
    with a result succeeded: its panels would be flat lines at 1."""
    results = [r for r in rows if r["status"] != "error"]
    if not campaign.parameters or all(r["status"] == "ok" for r in results):
        return None
    title = "Success rate (status ok) against each uncertain parameter, binned; bars: Wilson 95 % interval"
    fig, panels, shift, legend_cols = _parameter_panels(campaign, rows, "success rate", title,
                                                        len(campaign.controllers))
    for ax, p, pa in panels:
        for ci, ctrl in enumerate(campaign.controllers):
            sub = _results(rows, ctrl)
            if not sub:
                continue
            v = np.array([r["params"][p.name] for r in sub], dtype=float)
            ok = np.array([r["status"] == "ok" for r in sub])
            xs, idx = _bin_points(pa, v)
            ys, lo, hi = [], [], []
            for i in idx:
                k, n = int(ok[i].sum()), len(i)
                a, b = wilson(k, n)
                ys.append(k / n)
                lo.append(max(0.0, k / n - a))  # round-off can put a bound a hair past the rate
                hi.append(max(0.0, b - k / n))
            bars = ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", ms=3.5, lw=1.0, capsize=2, label=ctrl)
            shift(ax, ci, bars.get_children())
        pa.apply(ax, "x")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    _legend_below(fig, *_legend_entries([ax for ax, _, _ in panels]), legend_cols)
    return fig


def failure_map(campaign, rows, names: list[str]) -> Figure | None:
    """Every run over the two most influential parameters (or one parameter against the final error), one
    panel per controller: runs that reached t_final coloured by their final error (one log colour scale for all
    panels), divergences and errors marked apart (at the top edge when the y axis is the final error). The
    points of a choice are spread over its slot so that they do not hide each other."""
    if not names:
        return None
    from matplotlib.colors import LogNorm

    params = {p.name: p for p in campaign.parameters}
    px = ParameterAxis.of(params[names[0]], [r["params"][names[0]] for r in rows])
    py = ParameterAxis.of(params[names[1]], [r["params"][names[1]] for r in rows]) if len(names) > 1 else None
    n_ctrl = len(campaign.controllers)
    ncols = min(2, n_ctrl)
    reached = [r for r in rows if r["status"] in ("ok", "lost_track")]
    colour_range = _positive([r["final_error"] for r in reached if r["final_error"] is not None])
    norm = LogNorm(colour_range.min(), colour_range.max()) if len(colour_range) and \
        colour_range.min() < colour_range.max() else None
    colour_bar = norm is not None and py is not None
    what = f"{names[0]} and {names[1]}" if py is not None else names[0]
    fig, axs = _panel_grid(n_ctrl, ncols, (5.0, 3.6), f"Failure map over {what} (the most influential parameters "
                           "by |Spearman|)", legend_rows=1, extra_right=1.0 if colour_bar else 0.0, panel_titles=True)
    mappable = None

    def xy(pts):
        draws = [r["draw"] for r in pts]
        x = px.positions([r["params"][px.name] for r in pts], _jitter(draws) if px.discrete else None)
        if py is None:
            return x, np.array([r["final_error"] for r in pts], dtype=float)
        return x, py.positions([r["params"][py.name] for r in pts], _jitter(np.add(draws, 0.5)) if py.discrete
                               else None)

    for ax, ctrl in zip(axs, campaign.controllers, strict=False):
        sub = [r for r in rows if r["controller"] == ctrl]
        fin = [r for r in sub if r["status"] in ("ok", "lost_track") and r["final_error"] is not None]
        if fin:
            x, y = xy(fin)
            fe = np.array([r["final_error"] for r in fin], dtype=float)
            if norm is not None:
                colour = dict(c=np.clip(np.nan_to_num(fe, nan=norm.vmin), norm.vmin, norm.vmax), norm=norm,
                              cmap="viridis")
            else:
                colour = dict(color="tab:green")
            if py is None:  # the final error is the y axis: a log axis shows the positive finite ones
                keep = np.isfinite(y) & (y > 0)
                x, y = x[keep], y[keep]
                colour = {k: (v[keep] if k == "c" else v) for k, v in colour.items()}
            sc = ax.scatter(x, y, s=16, marker="o", linewidths=0, rasterized=True, **colour)
            mappable = sc if norm is not None else mappable
            lost = [r for r in fin if r["status"] == "lost_track"]
            if lost:
                lx, ly = xy(lost)
                ax.scatter(lx, ly, facecolors="none", edgecolors="tab:orange", s=40, marker="s", label="lost track",
                           rasterized=True)
        for status in ("diverged", "error"):
            pts = [r for r in sub if r["status"] == status]
            if not pts:
                continue
            x, y = xy(pts)
            if py is None:  # no final error to place them by: along the top edge
                ax.scatter(x, np.full(len(x), 0.97), transform=ax.get_xaxis_transform(), clip_on=False,
                           **STATUS_STYLE[status], linewidths=1.2)
            else:
                ax.scatter(x, y, **STATUS_STYLE[status], linewidths=1.2, rasterized=True)
        n_fail = sum(r["status"] in ("diverged", "lost_track") for r in sub)
        ax.set_title(f"{ctrl}: {n_fail} of {len(sub)} failed", fontsize=9)
        px.apply(ax, "x")
        if py is not None:
            py.apply(ax, "y")
        else:
            ax.set_ylabel(f"final error [{ERROR_UNIT}]")
            if len(colour_range):
                _log(ax, "y", colour_range)
        ax.grid(alpha=0.3)
    for i, ax in enumerate(axs):
        if i % ncols:  # the y axis is shared: its label once a row
            ax.set_ylabel("")
    if colour_bar and mappable is not None:
        boxes = [ax.get_position() for ax in axs]
        y0, y1 = min(b.y0 for b in boxes), max(b.y1 for b in boxes)
        width = fig.get_figwidth()
        cax = fig.add_axes((max(b.x1 for b in boxes) + 0.2 / width, y0 + 0.1 * (y1 - y0), 0.14 / width,
                            0.8 * (y1 - y0)))
        bar = fig.colorbar(mappable, cax=cax, label=f"final error [{ERROR_UNIT}], runs that reached t_final",
                           ticks=FiniteLogLocator(), format=FuncFormatter(_plain))
        bar.minorlocator = NullLocator()
    handles, labels = _legend_entries(axs)
    if handles:
        _legend_below(fig, handles, labels, 4)
    return fig


def sensitivity_bars(campaign, sensitivity: dict) -> Figure | None:
    """Spearman rank correlation of each parameter with the final error, per controller ("n/a" where it is
    undefined: a constant parameter or final error, or fewer than 3 runs)."""
    names = list(campaign.parameter_names)
    if not names:
        return None
    ctrls = list(campaign.controllers)
    right = 0.55 + 0.07 * max(len(c) for c in ctrls)  # the legend, beside the axes
    fig, ax = _single_axes((5.0, 0.28 * len(names) * max(1, len(ctrls) / 2) + 0.3), top=0.35, bottom=0.6,
                           left=0.3 + 0.085 * max(len(n) for n in names), right=right)
    h = 0.8 / len(ctrls)
    ypos = np.arange(len(names))
    for i, ctrl in enumerate(ctrls):
        vals = np.array([sensitivity[ctrl][n]["spearman"] for n in names], dtype=float)
        y = ypos + (i - (len(ctrls) - 1) / 2) * h
        bars = ax.barh(y, np.nan_to_num(vals), height=h, label=ctrl)
        for yy in y[np.isnan(vals)]:
            ax.text(0.02, yy, "n/a", va="center", fontsize=7, color=bars.patches[0].get_facecolor())
    ax.set_yticks(ypos, names)
    ax.invert_yaxis()
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel("Spearman rank correlation with the final error (diverged = +inf)")
    ax.set_title("Sensitivity ranking: which parameter matters", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    box = ax.get_position()
    fig.legend(fontsize=8, loc="upper left", bbox_to_anchor=(box.x1 + 0.12 / fig.get_figwidth(), box.y1))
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
