"""Figures of results. Each function takes results and returns a Matplotlib Figure; nothing calls show()."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

AXES = (("e_x", "m"), ("e_y", "m"), ("e_theta", "rad"))


# A voltage plot of more rows than this draws, per bin of rows, the band between the lowest and highest value
# and a thin line through the bins' means: a noisy signal sampled at 1 kHz is otherwise a solid block of colour.
ENVELOPE_ROWS, ENVELOPE_BINS = 2000, 300
# A run longer than this gets a second panel of its first TRANSIENT seconds, where the peaks of Fig. 4 are.
LONG_RUN, TRANSIENT = 20.0, 5.0


TITLES = {"errors": "Tracking errors", "voltages": "Driving voltages", "path": "Path"}  # of plot_result's kinds


def run_name(result) -> str:
    """The controller's scenario kind (``proposed``, ``pure_adaptive``, ...) or class name, for titles."""
    from .registry import kind_name

    return kind_name(result.controller)


def default_title(kind: str, result, scenario: str | None = None) -> str:
    """What a figure of ``kind`` says of its run: the controller, and the scenario it came from if given. Only
    the paper reproduction's figures cite the paper's (Fig. 3-5)."""
    return f"{TITLES[kind]}, {run_name(result)}" + (f" ({scenario})" if scenario else "")


def _mark_divergence(ax, result) -> None:
    """A dashed line at the time the run diverged."""
    if result.diverged_at is not None:
        ax.axvline(result.diverged_at, color="crimson", ls="--", lw=1)


def _divergence_caption(fig, result) -> None:
    """The time and reason of a divergence under the axes, where it can run into no curve."""
    if result.diverged_at is not None:
        fig.supxlabel(f"dashed: diverged at t = {result.diverged_at:.3g} s, {result.message}", fontsize=8,
                      color="crimson")


def tracking_errors(result, title: str | None = None) -> Figure:
    """e_x, e_y, e_theta against time, one panel each (title: default names the controller)."""
    fig = Figure(figsize=(7, 6), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    for i, (ax, (name, unit)) in enumerate(zip(axs, AXES, strict=True)):
        ax.plot(result.t, result.e[:, i], lw=1.2)
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
        _mark_divergence(ax, result)
    _divergence_caption(fig, result)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title or default_title("errors", result))
    return fig


def _voltage_lines(ax, t, u) -> bool:
    """u_i against t: every row, or, for a noisy signal of more than ENVELOPE_ROWS rows, the band between the
    lowest and highest value of each bin of rows and a thin line through the bins' means. True if banded."""
    n = len(t)  # noisy: on average a row moves more than 1 % of the whole range
    noisy = n > ENVELOPE_ROWS and float(np.mean(np.abs(np.diff(u, axis=0)))) > 0.01 * float(np.ptp(u))
    bins = np.array_split(np.arange(n), ENVELOPE_BINS) if noisy else []
    for i in range(u.shape[1]):
        color = f"C{i}"
        if not noisy:
            ax.plot(t, u[:, i], lw=1.0, color=color, label=f"u{i + 1}")
            continue
        tb = np.array([t[b].mean() for b in bins])
        lo, hi = (np.array([f(u[b, i]) for b in bins]) for f in (np.min, np.max))
        ax.fill_between(tb, lo, hi, color=color, alpha=0.25, lw=0)
        ax.plot(tb, [u[b, i].mean() for b in bins], lw=0.7, color=color, label=f"u{i + 1}")
    return noisy


def voltages(result, title: str | None = None) -> Figure:
    """u_1, u_2, u_3 against time, with the supply limit (u_max) and the divergence marked; a run longer than
    LONG_RUN s gets a second panel of its first TRANSIENT s. The legend sits outside the axes."""
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    long_run = len(result.t) > 1 and result.t[-1] > LONG_RUN and result.diverged_at is None
    axs = fig.subplots(2, 1) if long_run else [fig.subplots()]
    u_max = result.options.get("u_max")
    peak = float(np.max(np.abs(result.u))) if len(result.t) else 0.0
    banded = False
    for j, ax in enumerate(axs):
        keep = slice(None) if j == 0 else result.t <= TRANSIENT
        banded |= _voltage_lines(ax, result.t[keep], result.u[keep])
        if u_max is not None:
            for sign in (1, -1):
                ax.axhline(sign * u_max, color="0.3", ls=":", lw=1, label=f"supply limit ±{u_max:g} V" if sign > 0
                           else None)
        if peak > 100.0:  # a blow-up: a symmetric log scale keeps both the ordinary and the singular part visible
            ax.set_yscale("symlog", linthresh=1.0)
            low, high = ax.get_ylim()
            ax.set_ylim(min(low, -2.0), max(high, 2.0))  # past -1 and 1: both signs get a tick label
            ax.set_ylabel("voltage [V] (symmetric log)")
        else:
            ax.set_ylabel("voltage [V]")
        ax.grid(alpha=0.3)
        ax.set_xlabel("t [s]")
        _mark_divergence(ax, result)
    if long_run:
        axs[1].set_title(f"the first {TRANSIENT:g} s", fontsize=9)
    axs[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0,
                  title="line: mean, band:\nmin-max per bin" if banded else None, title_fontsize=7)
    axs[0].set_title(title or default_title("voltages", result))
    _divergence_caption(fig, result)
    return fig


def path(result, title: str | None = None) -> Figure:
    """Robot and reference in the plane."""
    fig = Figure(figsize=(5.5, 5), layout="constrained")
    ax = fig.subplots()
    ax.plot(result.xi_d[:, 0], result.xi_d[:, 1], "k--", lw=1, label="reference")
    ax.plot(result.xi[:, 0], result.xi[:, 1], lw=1.2, label="robot")
    if len(result.t):
        ax.plot(*result.xi[0, :2], "o", color="C1", label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title or default_title("path", result))
    return fig


def comparison(results: dict, title: str = "All controllers on Section IV") -> Figure:
    """Tracking-error norm (log scale) and peak voltage per controller."""
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    for name, res in results.items():
        norm = np.linalg.norm(res.e, axis=1)
        label = name + (f" (diverged at {res.diverged_at:.3g} s)" if res.diverged_at is not None else "")
        ax1.semilogy(res.t, np.maximum(norm, 1e-12), lw=1, label=label)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("||e|| [m, rad]")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend(fontsize=8)
    names = list(results)
    # The metric of the table (summary.json): for a run stopped by the voltage limit, the |u| that tripped it,
    # which falls between recorded rows (the largest recorded row of the pure law is 1e4 V, the trip 6e6 V).
    peaks = [r.metrics().max_abs_voltage or 0.0 for r in results.values()]
    bars = ax2.bar(names, peaks, color=[f"C{i}" for i in range(len(names))])
    ax2.bar_label(bars, labels=[f"{p:.3g} V" + (" (tripped)" if r.diverged_at is not None else "")
                                for p, r in zip(peaks, results.values(), strict=True)], fontsize=8)
    ax2.set_yscale("log")
    ax2.set_ylim(top=max(peaks) * 30 if max(peaks) > 0 else None)  # room for the labels
    ax2.set_ylabel("max |u| [V]")
    ax2.grid(alpha=0.3, axis="y")
    fig.suptitle(title)
    return fig


def plant_comparison(results: dict, title: str = "Section IV on two plants, proposed design") -> Figure:
    """The same controller's tracking errors on several plants ({label: result}): e_x, e_y, e_theta and the
    error norm on a log scale, one curve per plant."""
    fig = Figure(figsize=(7.5, 8), layout="constrained")
    axs = fig.subplots(4, 1, sharex=True)
    for j, (label, res) in enumerate(results.items()):
        style = dict(lw=1.1 if j == 0 else 0.9, color=f"C{j}", ls="-" if j == 0 else "--")
        for i, ax in enumerate(axs[:3]):
            ax.plot(res.t, res.e[:, i], label=label, **style)
        axs[3].semilogy(res.t, np.maximum(np.linalg.norm(res.e, axis=1), 1e-12), label=label, **style)
        for ax in axs:
            _mark_divergence(ax, res)
    for ax, (name, unit) in zip(axs[:3], AXES, strict=True):
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{name} [{unit}]")
    axs[3].set_ylabel("||e|| [m, rad]")
    for ax in axs:
        ax.grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=8)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def plot_result(result, kind: str = "errors", title: str | None = None) -> Figure:
    """One figure of one result: kind = errors, voltages or path (title: each kind's default names the run)."""
    makers = {"errors": tracking_errors, "voltages": voltages, "path": path}  # the keys of TITLES
    if kind not in makers:
        raise ValueError(f"kind = {kind!r}: must be one of {sorted(makers)}")
    return makers[kind](result, title)
