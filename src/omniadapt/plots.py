"""Figures of results. Each function takes results and returns a Matplotlib Figure; nothing calls show()."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

AXES = (("e_x", "m"), ("e_y", "m"), ("e_theta", "rad"))


def _mark_divergence(ax, result) -> None:
    if result.diverged_at is not None:
        ax.axvline(result.diverged_at, color="crimson", ls="--", lw=1)
        ax.annotate(f"diverged at t = {result.diverged_at:.3g} s\n{result.message}", xy=(result.diverged_at, 0.5),
                    xycoords=("data", "axes fraction"), xytext=(-6, 0), textcoords="offset points",
                    color="crimson", fontsize=7, va="center", ha="right", wrap=True)


def tracking_errors(result, title: str = "Tracking errors (Fig. 3)") -> Figure:
    """e_x, e_y, e_theta against time, one panel each."""
    fig = Figure(figsize=(7, 6), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    for i, (ax, (name, unit)) in enumerate(zip(axs, AXES, strict=True)):
        ax.plot(result.t, result.e[:, i], lw=1.2)
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
        _mark_divergence(ax, result)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return fig


def voltages(result, title: str = "Driving voltages (Fig. 4)") -> Figure:
    """u_1, u_2, u_3 against time, with the divergence marked for a run that ended early."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for i in range(result.u.shape[1]):
        ax.plot(result.t, result.u[:, i], lw=1.0, label=f"u{i + 1}")
    ax.set_xlabel("t [s]")
    peak = float(np.max(np.abs(result.u))) if len(result.t) else 0.0
    if peak > 100.0:  # a blow-up: a symmetric log scale keeps both the ordinary and the singular part visible
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylabel("voltage [V] (symmetric log scale)")
    else:
        ax.set_ylabel("voltage [V]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    _mark_divergence(ax, result)
    ax.set_title(title)
    return fig


def path(result, title: str = "Path") -> Figure:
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
    ax.set_title(title)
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
    peaks = [float(np.max(np.abs(r.u))) if len(r.t) else 0.0 for r in results.values()]
    ax2.bar(names, peaks, color=[f"C{i}" for i in range(len(names))])
    ax2.set_yscale("log")
    ax2.set_ylabel("max |u| [V] (recorded)")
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


def plot_result(result, kind: str = "errors") -> Figure:
    """One figure of one result: kind = errors, voltages or path."""
    makers = {"errors": tracking_errors, "voltages": voltages, "path": path}
    if kind not in makers:
        raise ValueError(f"kind = {kind!r}: must be one of {sorted(makers)}")
    return makers[kind](result)
