"""The long-horizon study behind robust_controller() (ERRATA 15): parameter drift, noise and chattering.

Section IV's robot and circle, sampled at 1 kHz, for 12,000 s, with and without measurement noise (1e-3, 1e-2)
(seed 7, the issue's reproducer), for the paper's law, each robust adaptation option alone and the preset
candidates. The selection rules are code, applied to the computed tables:

1. Boxes. theta_bounds = parameter_box(nominal, U), a_bounds = motor_box(a_hat0, A): the tightest box on the
   grid (smallest U, then smallest A) whose Section IV run (continuous, 60 s) keeps the final error within
   2x of the paper law's and the peak voltage within 1 % of it. A box that the estimates hit during the
   paper's own transient costs voltage; a floor on a_hat always changes that transient a little (the paper
   law lets a_hat_1 collapse from 0.15 to ~1e-9 within 0.2 s), hence the 1 %.
2. Drift remedy. With those boxes: the boxes alone, with the dead zone, or with leakage sigma on the grid.
   A candidate qualifies if, with and without noise, its 12,000-s run is ok, every recorded estimate lies in
   its box, ||theta_hat|| does not trend upwards over the last 6,000 s (a straight-line fit rises by at most
   1 % of its mean there), and its Section IV run passes rule 1's test. Among those: the smallest worst final
   error of the two long runs (fewer options on a tie).
3. Velocity filter for the noisy figure-eight (examples/figure_eight_saturated_noisy.toml, 60 s): with the
   preset, the filter on the grid with the least total variation of u among those whose final error stays
   within 2x of the unfiltered paper law's. The issue asks for 10x less total variation at that error; the
   table and the trade-off figure show whether any setting on the grid reaches it.
4. The example's own tuning (not the preset, which rules 1-2 fix on Section IV): with the preset's options and
   rule 3's filter, the boundary layer eps and the adaptation gain Gamma_theta on the grid with the least total
   variation among those whose final error stays within 2x of the unfiltered paper law's. The robust term's
   gain from measurement noise to voltage scales with ||Y theta_hat|| / eps, so a wider layer and slower
   learning chatter less and track worse.

Chattering is the total variation of u per second over every sample (the batch's metrics_dt = sample_time);
the trajectories are kept at 1 s.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._format import fmt
from ..controllers import SingularityFreeAdaptive, paper_gains
from ..controllers.robust import motor_box, parameter_box
from ..model import paper_robot
from ..references import PAPER_INITIAL_STATE, paper_reference
from ..simulation import simulate, simulate_batch

HORIZON = 12_000.0
TREND_WINDOW = 6_000.0
SAMPLE_TIME = 1e-3
OUTPUT_DT = 1.0
NOISE = (1e-3, 1e-2)
SEED = 7

THETA_UNCERTAINTY_GRID = (1.0, 2.0, 4.0)
A_FACTOR_GRID = (3.0, 10.0)
SIGMA_GRID = (0.01, 0.1)
#: Floors of a_hat below rule 1's box, with its ceiling: the Section IV peak against the floor (why rule 1 has a
#: tolerance: the peak approaches the paper law's only as the floor goes to 0).
A_FLOOR_GRID = (0.02, 0.01, 0.005, 0.001)
FINAL_ERROR_FACTOR = 2.0
PEAK_TOLERANCE = 0.01
TREND_TOLERANCE = 0.01
#: The figure-eight example's own tuning on top of the preset (rule 4; not part of the preset).
EIGHT_EPS_GRID = (0.05, 0.1, 0.15)
EIGHT_GAMMA_THETA_GRID = (0.1, 0.03)
FILTER_GRID = ({"kind": "lowpass", "cutoff": 20.0}, {"kind": "lowpass", "cutoff": 5.0},
               {"kind": "alpha_beta", "cutoff": 5.0}, {"kind": "alpha_beta", "cutoff": 2.0})


def controller(gains=None, **options) -> SingularityFreeAdaptive:
    """paper_controller() (or the law with ``gains``) with robust options (``theta_bounds``/``a_bounds`` given as
    (U, A) box sizes via ``boxes=(U, A)``)."""
    opts = dict(options)
    boxes = opts.pop("boxes", None)
    gains = gains or paper_gains()
    if boxes is not None:
        opts["theta_bounds"] = parameter_box(paper_robot(), boxes[0])
        opts["a_bounds"] = motor_box(gains.a_hat0, boxes[1])
    return SingularityFreeAdaptive(paper_robot().geometry, gains, **opts)


def section4(**options) -> dict:
    """Final error and peak voltage of the Section IV run (continuous, 60 s)."""
    m = simulate(paper_robot(), controller(**options), paper_reference(), PAPER_INITIAL_STATE, 60.0).metrics()
    return {"status": m.status, "final_error": m.final_error, "max_abs_voltage": m.max_abs_voltage}


def passes_section4(case: dict, paper: dict) -> bool:
    return (case["status"] == "ok" and case["final_error"] <= FINAL_ERROR_FACTOR * paper["final_error"]
            and case["max_abs_voltage"] <= (1.0 + PEAK_TOLERANCE) * paper["max_abs_voltage"])


def box_table() -> list[dict]:
    return [{"U": U, "A": A, **section4(boxes=(U, A))} for U, A in itertools.product(THETA_UNCERTAINTY_GRID,
                                                                                   A_FACTOR_GRID)]


def floor_table(U: float, A: float) -> list[dict]:
    """Section IV with rule 1's theta box and a_hat in [floor, A a_hat0], for each floor of A_FLOOR_GRID."""
    theta, a0 = parameter_box(paper_robot(), U), paper_gains().a_hat0
    return [{"floor": f, **section4(theta_bounds=theta, a_bounds=(np.full(3, f), A * np.asarray(a0, dtype=float)))}
            for f in A_FLOOR_GRID]


def choose_boxes(table: list[dict], paper: dict) -> tuple[float, float]:
    """Rule 1: the tightest (U, then A) box that passes the Section IV test."""
    for row in sorted(table, key=lambda r: (r["U"], r["A"])):
        if passes_section4(row, paper):
            return row["U"], row["A"]
    raise RuntimeError("no box on the grid keeps Section IV's accuracy and peak voltage")


def trend(t: np.ndarray, theta_norm: np.ndarray, horizon: float, window: float) -> float | None:
    """The rise of a straight-line fit of ||theta_hat|| over the last ``window`` s, relative to its mean there
    (None if the run did not reach the window's end)."""
    if len(t) == 0 or t[-1] < horizon - 1e-9:
        return None
    sel = t >= horizon - window
    slope = np.polyfit(t[sel], theta_norm[sel], 1)[0]
    return float(slope * window / np.mean(theta_norm[sel]))


@dataclass
class LongRun:
    """One 12,000-s run: its outcome, and the 1-s series of ||theta_hat|| and a_hat (for the figure)."""

    name: str
    noise: bool
    status: str
    diverged_at: float | None
    final_error: float | None
    tv_per_second: float | None
    max_abs_voltage: float | None
    theta_norm_end: float
    a_hat_min: float
    theta_rise: float | None
    in_bounds: bool | None
    t: np.ndarray = field(repr=False, default=None)
    theta_norm: np.ndarray = field(repr=False, default=None)
    a_hat: np.ndarray = field(repr=False, default=None)

    def row(self) -> dict:
        return {k: getattr(self, k) for k in ("name", "noise", "status", "diverged_at", "final_error",
                                               "tv_per_second", "max_abs_voltage", "theta_norm_end", "a_hat_min",
                                               "theta_rise", "in_bounds")}


def _in_bounds(ctrl, theta_hat, a_hat) -> bool | None:
    """Every recorded estimate inside its box (None for a law without boxes)."""
    if ctrl.theta_bounds is None and ctrl.a_bounds is None:
        return None
    ok = True
    if ctrl.theta_bounds is not None:
        ok &= bool(np.all((theta_hat >= np.array(ctrl.theta_bounds[0])) &
                          (theta_hat <= np.array(ctrl.theta_bounds[1]))))
    if ctrl.a_bounds is not None:
        ok &= bool(np.all((a_hat >= np.array(ctrl.a_bounds[0])) & (a_hat <= np.array(ctrl.a_bounds[1]))))
    return ok


def long_runs(configs: dict[str, dict], horizon: float = HORIZON, window: float = TREND_WINDOW) -> list[LongRun]:
    """Every configuration with and without noise, sampled at 1 kHz on the compiled batch (one batch each)."""
    names = list(configs)
    ctrls = [controller(**configs[n]) for n in names]
    out = []
    for noise in (True, False):
        kw = dict(noise_std=NOISE, seed=[SEED] * len(names)) if noise else {}
        batch = simulate_batch(paper_robot(), ctrls, paper_reference(), PAPER_INITIAL_STATE, horizon,
                               mode="sampled", sample_time=SAMPLE_TIME, output_dt=OUTPUT_DT, keep_results=True,
                               metrics_dt=SAMPLE_TIME, **kw)
        for name, ctrl, run in zip(names, ctrls, batch.runs, strict=True):
            r, m = run.result, run.metrics
            norm = np.linalg.norm(r.theta_hat, axis=1)
            out.append(LongRun(name=name, noise=noise, status=run.status, diverged_at=run.diverged_at,
                               final_error=m.final_error, tv_per_second=m.tv_per_second,
                               max_abs_voltage=m.max_abs_voltage, theta_norm_end=float(norm[-1]),
                               a_hat_min=float(np.min(r.a_hat[-1])),
                               theta_rise=trend(r.t, norm, horizon, window),
                               in_bounds=_in_bounds(ctrl, r.theta_hat, r.a_hat), t=r.t, theta_norm=norm,
                               a_hat=r.a_hat))
    return out


def qualifies(rows: list[dict], sec4: dict, paper: dict) -> bool:
    """Rule 2's test of one candidate from its two long runs (dict rows) and its Section IV run."""
    return (len(rows) == 2 and all(r["status"] == "ok" and r["in_bounds"] is not False and r["theta_rise"] is not None
                                   and r["theta_rise"] <= TREND_TOLERANCE for r in rows)
            and passes_section4(sec4, paper))


def choose_remedy(candidates: dict[str, dict], rows: list[dict], sec4: dict[str, dict], paper: dict) -> str:
    """Rule 2: among the qualifying candidates, the smallest worst final error of the two long runs."""
    best, best_key = None, None
    for name, opts in candidates.items():
        mine = [r for r in rows if r["name"] == name]
        if not qualifies(mine, sec4[name], paper):
            continue
        key = (max(r["final_error"] for r in mine), len(opts))
        if best_key is None or key < best_key:
            best, best_key = name, key
    if best is None:
        raise RuntimeError("no candidate survives 12,000 s without drift and keeps Section IV's accuracy")
    return best


def eight_runs(scenario_path: Path, presets: dict[str, object], filters=(None, *FILTER_GRID)) -> list[dict]:
    """The noisy figure-eight scenario with each controller, unfiltered and with each filter of the grid."""
    from ..scenario import load_scenario

    scenario = load_scenario(scenario_path)
    rows = []
    for name, ctrl in presets.items():
        for vf in filters:
            args = scenario.simulate_args()
            args["controller"] = ctrl
            res = simulate(**args, velocity_filter=vf)
            m = res.metrics()
            rows.append({"controller": name, "filter": None if vf is None else f"{vf['kind']} {vf['cutoff']:g} Hz",
                         "velocity_filter": vf, "status": res.status, "final_error": m.final_error,
                         "total_variation": m.total_variation, "tv_per_second": m.tv_per_second,
                         "saturation_fraction": m.saturation_fraction})
    return rows


def choose_filter(rows: list[dict], preset: str = "robust") -> dict:
    """Rule 3: with the preset, the least total variation among filters keeping the final error within 2x of
    the unfiltered paper law's."""
    today = next(r for r in rows if r["controller"] == "paper" and r["filter"] is None)
    ok = [r for r in rows if r["controller"] == preset and r["filter"] is not None and r["status"] == "ok"
          and r["final_error"] <= FINAL_ERROR_FACTOR * today["final_error"]]
    if not ok:
        raise RuntimeError("no velocity filter on the grid keeps the figure-eight's final error within 2x")
    return min(ok, key=lambda r: r["total_variation"])


def choose_tuning(rows: list[dict]) -> dict:
    """Rule 4: with the preset and rule 3's filter, the (eps, Gamma_theta) on the grid with the least total
    variation among those whose final error stays within 2x of the unfiltered paper law's."""
    today = next(r for r in rows if r["controller"] == "paper" and r["filter"] is None)
    ok = [r for r in rows if "eps" in r and r["status"] == "ok"
          and r["final_error"] <= FINAL_ERROR_FACTOR * today["final_error"]]
    if not ok:
        raise RuntimeError("no (eps, Gamma_theta) on the grid keeps the figure-eight's final error within 2x")
    return min(ok, key=lambda r: r["total_variation"])


def run_study(eight_scenario: Path) -> dict:
    """All tables and the choices the rules make (``eight_scenario``: examples/figure_eight_saturated_noisy.toml)."""
    paper = section4()
    boxes_tab = box_table()
    U, A = choose_boxes(boxes_tab, paper)
    floors = floor_table(U, A)
    single = {"paper": {}, "deadzone": {"deadzone": True},
              "theta_bounds": {"theta_bounds": parameter_box(paper_robot(), U)},
              "a_bounds": {"a_bounds": motor_box(paper_gains().a_hat0, A)}, f"sigma={SIGMA_GRID[0]:g}":
              {"sigma": SIGMA_GRID[0]}}
    candidates = {"boxes": {"boxes": (U, A)}, "boxes+deadzone": {"boxes": (U, A), "deadzone": True},
                  **{f"boxes+sigma={s:g}": {"boxes": (U, A), "sigma": s} for s in SIGMA_GRID}}
    runs = long_runs({**single, **candidates})
    rows = [r.row() for r in runs]
    sec4 = {name: section4(**opts) for name, opts in {**single, **candidates}.items()}
    remedy = choose_remedy(candidates, rows, sec4, paper)
    chosen = candidates[remedy]
    preset = controller(**chosen)
    eight = eight_runs(eight_scenario, {"paper": controller(), "robust": preset,
                        "robust+deadzone": controller(**chosen, deadzone=True)})
    vf = choose_filter(eight)
    grid = {f"robust, eps {e:g}, Gamma_theta {g:g}": (e, g)
            for e, g in itertools.product(EIGHT_EPS_GRID, EIGHT_GAMMA_THETA_GRID)}
    tuned = {name: controller(**chosen, gains=paper_gains(eps=e, Gamma_theta=np.full(7, g)))
             for name, (e, g) in grid.items()}
    for row in eight_runs(eight_scenario, tuned, filters=(vf["velocity_filter"],)):
        row["eps"], row["Gamma_theta"] = grid[row["controller"]]
        eight.append(row)
    tuning = choose_tuning(eight)
    return {"U": U, "A": A, "remedy": remedy, "deadzone": bool(chosen.get("deadzone", False)),
            "sigma": float(chosen.get("sigma", 0.0)), "paper_section4": paper, "box_table": boxes_tab,
            "floor_table": floors,
            "section4": sec4, "runs": runs, "rows": rows, "configs": {**single, **candidates}, "eight": eight,
            "filter": vf, "tuning": tuning}


def figures(study: dict, folder: Path) -> list[Path]:
    """long_run_estimates.png (||theta_hat|| and min_i a_hat_i over 12,000 s) and eight_tradeoff.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    shown = ["paper", "deadzone", "theta_bounds", "a_bounds", f"sigma={SIGMA_GRID[0]:g}", study["remedy"]]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    for row, noise in enumerate((True, False)):
        for run in study["runs"]:
            if run.noise != noise or run.name not in shown:
                continue
            label = run.name + (" (preset)" if run.name == study["remedy"] else "")
            style = dict(lw=2.2, color="k") if run.name == study["remedy"] else dict(lw=1.2)
            lines = axes[row, 0].semilogy(run.t, run.theta_norm, label=label, **style)
            axes[row, 1].semilogy(run.t, np.min(run.a_hat, axis=1).clip(1e-30), label=label, **style)
            if run.status != "ok":  # the end of a run that diverged
                axes[row, 0].plot(run.t[-1], run.theta_norm[-1], "x", ms=9, mew=2, color=lines[0].get_color())
        axes[row, 0].set_ylabel(("with noise" if noise else "no noise") + "\n||theta_hat||")
        axes[row, 1].set_ylabel("min_i a_hat_i")
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 1].axhline(0.1, color="grey", ls=":", lw=1)
    axes[1, 1].axhline(0.1, color="grey", ls=":", lw=1)
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 1].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Section IV sampled at 1 kHz for 12,000 s: estimates (x: diverged; dotted: the smallest true "
                 "a_i = 0.1; a_hat below 1e-30, or negative, drawn at 1e-30)", fontsize=10)
    fig.tight_layout()
    paths.append(folder / "long_run_estimates.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.5, 5))
    today = next(r for r in study["eight"] if r["controller"] == "paper" and r["filter"] is None)
    short = lambda f: "unfiltered" if f is None else f.replace("lowpass", "LP").replace("alpha_beta", "ab")
    groups = (("paper", "o", lambda r: r["controller"] == "paper", lambda r: short(r["filter"])),
              ("robust", "s", lambda r: r["controller"] == "robust", lambda r: short(r["filter"])),
              ("robust+deadzone", "^", lambda r: r["controller"] == "robust+deadzone", lambda r: short(r["filter"])),
              (f"robust + {study['filter']['filter']}, (eps, Gamma_theta) grid", "D", lambda r: "eps" in r,
               lambda r: f"{r['eps']:g}, {r['Gamma_theta']:g}"))
    for name, marker, pick, label in groups:
        rows = [r for r in study["eight"] if pick(r) and r["status"] == "ok"]
        ax.loglog([r["final_error"] for r in rows], [r["total_variation"] for r in rows], marker, ls="none",
                  label=name, ms=7)
        for r in rows:
            ax.annotate(label(r), (r["final_error"], r["total_variation"]), fontsize=6.5, xytext=(4, 3),
                        textcoords="offset points")
    ax.axvline(FINAL_ERROR_FACTOR * today["final_error"], color="r", ls="--", lw=1, label="2x today's final error")
    ax.axhline(today["total_variation"] / 10, color="r", ls=":", lw=1, label="10x less total variation")
    ax.set_xlabel("final error [m or rad]")
    ax.set_ylabel("total variation of u over 60 s [V]")
    ax.set_title("Noisy saturated figure-eight: chattering vs accuracy (target: lower left of the red lines)",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(folder / "eight_tradeoff.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def report(study: dict) -> str:
    """LONG_RUN.md."""
    cols = ("status", "diverged_at", "final_error", "tv_per_second", "max_abs_voltage", "theta_norm_end",
            "a_hat_min", "theta_rise", "in_bounds")

    def long_table(names):
        lines = ["| configuration | noise | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 2)]
        for r in study["rows"]:
            if r["name"] in names:
                lines.append(f"| {r['name']} | {'yes' if r['noise'] else 'no'} | "
                             + " | ".join(fmt(r[c]) for c in cols) + " |")
        return "\n".join(lines)

    singles = [n for n in study["configs"] if not n.startswith("boxes")]
    cands = [n for n in study["configs"] if n.startswith("boxes")]
    sec_lines = ["| configuration | status | final_error | max_abs_voltage |", "|---|---|---|---|"]
    volts = lambda v: f"{v:.4g}"  # the peak-voltage rule works at 1 %: more digits than fmt's three
    sec_lines += [f"| {n} | {c['status']} | {fmt(c['final_error'])} | {volts(c['max_abs_voltage'])} |"
                  for n, c in study["section4"].items()]
    box_lines = ["| U | A | status | final_error | max_abs_voltage |", "|---|---|---|---|---|"]
    box_lines += [f"| {fmt(r['U'])} | {fmt(r['A'])} | {r['status']} | {fmt(r['final_error'])} | "
                  f"{volts(r['max_abs_voltage'])} |" for r in study["box_table"]]
    floor_lines = ["| floor of a_hat | status | final_error | max_abs_voltage | / paper law's |",
                   "|---|---|---|---|---|"]
    floor_lines += [f"| {r['floor']:g} | {r['status']} | {fmt(r['final_error'])} | {volts(r['max_abs_voltage'])} | "
                    f"{r['max_abs_voltage'] / study['paper_section4']['max_abs_voltage']:.4f} |"
                    for r in study["floor_table"]]
    eight_lines = ["| controller | velocity filter | status | final_error | total_variation | tv_per_second | "
                   "saturation_fraction |", "|---|---|---|---|---|---|---|"]
    eight_lines += [f"| {r['controller']} | {r['filter'] or '-'} | {r['status']} | {fmt(r['final_error'])} | "
                    f"{fmt(r['total_variation'])} | {fmt(r['tv_per_second'])} | {fmt(r['saturation_fraction'])} |"
                    for r in study["eight"]]
    today = next(r for r in study["eight"] if r["controller"] == "paper" and r["filter"] is None)
    vf, tun = study["filter"], study["tuning"]
    doc = (__doc__ or "").strip()
    return "\n\n".join([
        "# Long-horizon study behind `robust_controller()`",
        "Generated by `python studies/long_run.py`; do not edit by hand. Section IV robot and circle, sampled at "
        "1 kHz; errors in m and rad (final error: max |e_i| over the last 10 s), voltages in V; tv_per_second: "
        "total variation of u per second over every sample; theta_rise: rise of a line fitted to ||theta_hat|| "
        "over the last 6,000 s, relative to its mean there; a_hat_min: the smallest a_hat_i at the end.",
        "```text\n" + doc + "\n```",
        f"**Chosen:** boxes U = {study['U']:g} (theta_bounds = nominal theta +- {study['U']:g} |nominal|), "
        f"A = {study['A']:g} (a_bounds = [a_hat0 / {study['A']:g}, {study['A']:g} a_hat0]); drift remedy "
        f"`{study['remedy']}` (deadzone = {study['deadzone']}, sigma = {study['sigma']:g}); velocity filter "
        f"for the figure-eight: {vf['filter']}.",
        "![estimates](figures/long_run_estimates.png)",
        "## 1. The paper's law and each option alone, 12,000 s",
        long_table(singles),
        "## 2. Preset candidates (rule 2)",
        long_table(cands),
        "## 3. Section IV (continuous, 60 s) of every configuration (rules 1 and 2)",
        "\n".join(sec_lines),
        "Boxes (rule 1):",
        "\n".join(box_lines),
        f"Lower floors of a_hat (theta box U = {study['U']:g}, ceiling {study['A']:g} a_hat0): the peak falls "
        "towards the paper law's only as the floor goes to 0. The paper law lets a_hat_1 collapse within 0.2 s, "
        "and a floor changes that transient: on this grid every floor raises the Section IV peak above the paper "
        "law's, so a preset with a_hat bounds meets \"no higher\" only within a tolerance.",
        "\n".join(floor_lines),
        "## 4. Noisy saturated figure-eight (60 s): chattering against accuracy (rule 3)",
        f"Today (paper law, no filter): total variation {fmt(today['total_variation'])} V at final error "
        f"{fmt(today['final_error'])}. With the preset and {vf['filter']}: {fmt(vf['total_variation'])} V "
        f"({today['total_variation'] / vf['total_variation']:.1f}x less) at {fmt(vf['final_error'])} "
        f"({vf['final_error'] / today['final_error']:.2f}x today's).",
        f"Rule 4 (the example's own tuning, not the preset): with {vf['filter']}, eps = {tun['eps']:g} and "
        f"Gamma_theta = {tun['Gamma_theta']:g} I: {fmt(tun['total_variation'])} V "
        f"({today['total_variation'] / tun['total_variation']:.1f}x less) at {fmt(tun['final_error'])} "
        f"({tun['final_error'] / today['final_error']:.2f}x today's); examples/figure_eight_robust.toml.",
        "![trade-off](figures/eight_tradeoff.png)",
        "\n".join(eight_lines),
    ]) + "\n"


def json_safe(study: dict) -> dict:
    """The tables without the series, for studies/long_run.json (what the test of the rules reads)."""
    return {k: v for k, v in study.items() if k != "runs"}
