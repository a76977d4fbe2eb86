"""The long-horizon study behind robust_controller() (ERRATA 15): parameter drift, noise and chattering.

Section IV's robot and circle, sampled at 1 kHz, for 12,000 s, with and without measurement noise (1e-3, 1e-2)
(seed 7, the issue's reproducer), for the paper's law, each robust adaptation option alone and the preset
candidates. The issue's acceptance, which the rules apply strictly (no tolerance):
(A) the 12,000-s runs, with and without noise: status ok, every recorded theta_hat and a_hat inside its box, and
    no upward trend of ||theta_hat|| over the last 6,000 s: the slope of a straight-line fit is <= 0;
(B) Section IV (continuous, 60 s): final error within 2x of the paper law's, and peak voltage no higher than the
    paper law's: max |u| of the two runs compared as floats, so even +1e-12 V fails.
The selection rules are code, applied to the computed tables:

1. Theta box. theta_bounds = parameter_box(nominal, U): the tightest U on the grid whose Section IV run with
   that box alone passes (B).
2. The a_hat box and the drift remedy. Families: rule 1's theta box or none, x a_hat ceiling A a_hat0 (A on
   the grid), x leakage sigma (0 or on the grid), x dead zone off or on; each with every floor of the floor
   grid, a_bounds = [floor, A a_hat0]. The floors extend far below the depth of Section IV's transient
   (a_hat_1 falls from 0.15 to ~1e-8 within 0.2 s under the paper law): such a floor keeps only the sign of
   a_hat (the paper law's long runs end with a_hat_min < 0), and the leakage keeps the margin. In each family,
   the floors passing (B), largest first, get their two 12,000-s runs until one meets (A): that is the
   family's floor (the largest on the grid that passes). Candidates: those families with the theta box (without
   it theta_hat has no box to stay inside, so (A) cannot hold as written; they are tabulated for comparison).
   Among them: the smallest worst final error of the two long runs (fewer options on a tie). If none passes,
   no preset is chosen (the study says so).
3. Velocity filter for the noisy figure-eight (examples/figure_eight_saturated_noisy.toml, 60 s): with the
   preset, the filter on the grid with the least total variation of u among those whose final error stays
   within 2x of the unfiltered paper law's. The issue asks for 10x less total variation at that error; the
   table and the trade-off figure show whether any setting on the grid reaches it.
4. The example's own tuning (not the preset, which rules 1-2 fix on Section IV): with the preset's options and
   rule 3's filter, the boundary layer eps and the adaptation gain Gamma_theta on the grid with the least total
   variation among those whose final error stays within 2x of the unfiltered paper law's. The robust term's
   gain from measurement noise to voltage scales with ||Y theta_hat|| / eps, so a wider layer and slower
   learning chatter less and track worse.

In continuous mode the a_hat box acts through the smooth projection, whose band is PROJECTION_BAND times the box
width (0.022 for a ceiling of 0.45), whatever the floor: a tiny floor still slows a_hat_1 from about 0.02 down,
so on Section IV a_hat_1 bottoms out near 1.5e-3 instead of 1.5e-8, and the peak voltage moves with the box.
In sampled mode the projection is a clip at the bounds, which acts only if a_hat reaches the floor.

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
#: Ceilings of a_hat, A a_hat0.
A_FACTOR_GRID = (3.0, 10.0)
#: Floors of a_hat, largest first: 0.05 = a_hat0 / 3 (the margin a motor box gives), then down to far below the
#: depth of Section IV's transient, where the floor keeps only the sign of a_hat.
A_FLOOR_GRID = (0.05, 0.02, 0.01, 0.005, 0.001, 1e-6, 1e-9, 1e-12)
SIGMA_GRID = (0.01, 0.1)
FINAL_ERROR_FACTOR = 2.0
#: (A)'s trend test: the fitted line over the last 6,000 s may not rise at all.
TREND_TOLERANCE = 0.0
#: The figure-eight example's own tuning on top of the preset (rule 4; not part of the preset).
EIGHT_EPS_GRID = (0.05, 0.1, 0.15)
EIGHT_GAMMA_THETA_GRID = (0.1, 0.03)
FILTER_GRID = ({"kind": "lowpass", "cutoff": 20.0}, {"kind": "lowpass", "cutoff": 5.0},
               {"kind": "alpha_beta", "cutoff": 5.0}, {"kind": "alpha_beta", "cutoff": 2.0})
#: What the preset replaced (theta box U = 2, a_hat in [a_hat0 / 3, 3 a_hat0], sigma = 0.01): a reference row.
PREVIOUS_PRESET = {"U": 2.0, "A": 3.0, "floor": 0.05, "deadzone": False, "sigma": 0.01}


def controller(gains=None, **spec) -> SingularityFreeAdaptive:
    """paper_controller() (or the law with ``gains``) with robust options. Besides the options themselves, ``spec``
    may give the boxes by size: ``U`` (theta_bounds = parameter_box(nominal, U)), ``A`` and ``floor``
    (a_bounds = [floor, A a_hat0]; floor None: a_hat0 / A)."""
    opts = dict(spec)
    U, A, floor = opts.pop("U", None), opts.pop("A", None), opts.pop("floor", None)
    gains = gains or paper_gains()
    if U is not None:
        opts["theta_bounds"] = parameter_box(paper_robot(), U)
    if A is not None:
        opts["a_bounds"] = motor_box(gains.a_hat0, A, floor)
    return SingularityFreeAdaptive(paper_robot().geometry, gains, **opts)


def name(spec: dict) -> str:
    """A short name of a configuration given by size (see ``controller``)."""
    parts = []
    if spec.get("U") is not None:
        parts.append(f"theta U={spec['U']:g}")
    if spec.get("A") is not None:
        floor = spec.get("floor")
        parts.append(f"a [{'.' if floor is None else f'{floor:g}'}, {spec['A']:g} a0]")
    if spec.get("deadzone"):
        parts.append("deadzone")
    if spec.get("sigma"):
        parts.append(f"sigma={spec['sigma']:g}")
    return " + ".join(parts) or "paper"


def n_options(spec: dict) -> int:
    return sum((spec.get("U") is not None, spec.get("A") is not None, bool(spec.get("deadzone")),
                bool(spec.get("sigma"))))


def section4(**spec) -> dict:
    """Final error, peak voltage and the smallest a_hat of the Section IV run (continuous, 60 s)."""
    r = simulate(paper_robot(), controller(**spec), paper_reference(), PAPER_INITIAL_STATE, 60.0)
    m = r.metrics()
    return {"status": m.status, "final_error": m.final_error, "max_abs_voltage": m.max_abs_voltage,
            "a_hat_low": float(np.min(r.a_hat))}


def passes_section4(case: dict, paper: dict) -> bool:
    """(B), strictly: ok, final error within 2x, and max |u| not above the paper law's (as floats)."""
    return (case["status"] == "ok" and case["final_error"] <= FINAL_ERROR_FACTOR * paper["final_error"]
            and case["max_abs_voltage"] <= paper["max_abs_voltage"])


def theta_table() -> list[dict]:
    """Section IV with each theta box of the grid alone (rule 1)."""
    return [{"U": U, **section4(U=U)} for U in THETA_UNCERTAINTY_GRID]


def choose_theta_box(table: list[dict], paper: dict) -> float:
    """Rule 1: the tightest theta box that passes (B)."""
    for row in sorted(table, key=lambda r: r["U"]):
        if passes_section4(row, paper):
            return row["U"]
    raise RuntimeError("no theta box on the grid keeps Section IV's accuracy and peak voltage")


def families(U: float) -> list[dict]:
    """Rule 2's families (every field but the floor)."""
    return [{"U": u, "A": A, "deadzone": dz, "sigma": s}
            for u, A, s, dz in itertools.product((U, None), A_FACTOR_GRID, (0.0, *SIGMA_GRID), (False, True))]


def family_table(U: float, paper: dict) -> list[dict]:
    """Section IV of every family with every floor of the grid, and whether it passes (B)."""
    rows = []
    for fam in families(U):
        for floor in A_FLOOR_GRID:
            spec = {**fam, "floor": floor}
            row = {**spec, **section4(**spec)}
            row["passes"] = passes_section4(row, paper)
            rows.append(row)
    return rows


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
    a_hat_low: float
    theta_rise: float | None
    in_bounds: bool | None
    t: np.ndarray = field(repr=False, default=None)
    theta_norm: np.ndarray = field(repr=False, default=None)
    a_hat: np.ndarray = field(repr=False, default=None)

    def row(self) -> dict:
        return {k: getattr(self, k) for k in ("name", "noise", "status", "diverged_at", "final_error",
                                               "tv_per_second", "max_abs_voltage", "theta_norm_end", "a_hat_min",
                                               "a_hat_low", "theta_rise", "in_bounds")}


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
                               a_hat_min=float(np.min(r.a_hat[-1])), a_hat_low=float(np.min(r.a_hat)),
                               theta_rise=trend(r.t, norm, horizon, window),
                               in_bounds=_in_bounds(ctrl, r.theta_hat, r.a_hat), t=r.t, theta_norm=norm,
                               a_hat=r.a_hat))
    return out


def meets_long_run(rows: list[dict]) -> bool:
    """(A) on the two long runs (dict rows) of one configuration: ok, inside its boxes, no upward trend."""
    return len(rows) == 2 and all(r["status"] == "ok" and r["in_bounds"] is not False and r["theta_rise"] is not None
                                  and r["theta_rise"] <= TREND_TOLERANCE for r in rows)


def family_floors(table: list[dict], fam: dict) -> list[float]:
    """The floors with which a family passes (B), largest first."""
    keys = ("U", "A", "deadzone", "sigma")
    return sorted((r["floor"] for r in table if r["passes"] and all(r[k] == fam[k] for k in keys)), reverse=True)


def evaluate_families(table: list[dict], U: float) -> tuple[list[dict], list[dict], list[LongRun]]:
    """Rule 2's long runs: in each family, the floors passing (B), largest first, until one meets (A). Returns one
    entry per family that passes (B) with some floor: its spec (with the floor it stopped at), the floors tried,
    whether it meets (A), and the rows of every long run done (each floor's batch holds every family still open)."""
    pending = {i: family_floors(table, fam) for i, fam in enumerate(families(U))}
    pending = {i: floors for i, floors in pending.items() if floors}
    done: dict[int, dict] = {}
    all_rows: list[dict] = []
    runs: list[LongRun] = []
    while pending:
        specs = {i: {**families(U)[i], "floor": floors[0]} for i, floors in pending.items()}
        batch = long_runs({name(spec): spec for spec in specs.values()})
        runs += batch
        rows = [r.row() for r in batch]
        all_rows += rows
        for i, spec in specs.items():
            ok = meets_long_run([r for r in rows if r["name"] == name(spec)])
            entry = done.setdefault(i, {"spec": spec, "tried": []})
            entry.update(spec=spec, meets_A=ok)
            entry["tried"].append(spec["floor"])
            pending[i] = [] if ok else pending[i][1:]
        pending = {i: floors for i, floors in pending.items() if floors}
    return [{**done[i], "name": name(done[i]["spec"])} for i in sorted(done)], all_rows, runs


def choose_preset(evaluated: list[dict], rows: list[dict]) -> dict | None:
    """Rule 2's choice among the families that meet (A) with the theta box: the smallest worst final error of the
    two long runs, fewer options on a tie. None if no family qualifies."""
    best, best_key = None, None
    for entry in evaluated:
        if not entry["meets_A"] or entry["spec"]["U"] is None:
            continue
        mine = [r for r in rows if r["name"] == entry["name"]]
        key = (max(r["final_error"] for r in mine), n_options(entry["spec"]))
        if best_key is None or key < best_key:
            best, best_key = entry, key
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
    thetas = theta_table()
    U = choose_theta_box(thetas, paper)
    table = family_table(U, paper)
    evaluated, rows, runs = evaluate_families(table, U)
    best = choose_preset(evaluated, rows)
    chosen = best["spec"] if best is not None else PREVIOUS_PRESET  # none strict: keep the previous preset
    a_box = {"A": chosen["A"], "floor": chosen["floor"]}
    single = [{}, {"deadzone": True}, {"U": U}, a_box, {"sigma": SIGMA_GRID[0]}, PREVIOUS_PRESET]
    single_runs = long_runs({name(spec): spec for spec in single})
    runs += single_runs
    rows += [r.row() for r in single_runs]
    sec4 = {name(spec): section4(**spec) for spec in single}
    sec4.update({e["name"]: section4(**e["spec"]) for e in evaluated})
    preset = controller(**chosen)
    eight = eight_runs(eight_scenario, {"paper": controller(), "robust": preset,
                        "robust+deadzone": controller(**{**chosen, "deadzone": True})})
    vf = choose_filter(eight)
    grid = {f"robust, eps {e:g}, Gamma_theta {g:g}": (e, g)
            for e, g in itertools.product(EIGHT_EPS_GRID, EIGHT_GAMMA_THETA_GRID)}
    tuned = {label: controller(gains=paper_gains(eps=e, Gamma_theta=np.full(7, g)), **chosen)
             for label, (e, g) in grid.items()}
    for row in eight_runs(eight_scenario, tuned, filters=(vf["velocity_filter"],)):
        row["eps"], row["Gamma_theta"] = grid[row["controller"]]
        eight.append(row)
    tuning = choose_tuning(eight)
    return {"strict": best is not None, "U": U, "preset": chosen, "preset_name": name(chosen),
            "paper_section4": paper, "theta_table": thetas, "family_table": table, "evaluated": evaluated,
            "singles": [name(spec) for spec in single], "section4": sec4, "runs": runs, "rows": rows,
            "eight": eight, "filter": vf, "tuning": tuning}


def figures(study: dict, folder: Path) -> list[Path]:
    """long_run_estimates.png (||theta_hat|| and min_i a_hat_i over 12,000 s) and eight_tradeoff.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    shown = [*study["singles"], study["preset_name"]]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.2), sharex=True)
    for row, noise in enumerate((True, False)):
        for run in study["runs"]:
            if run.noise != noise or run.name not in shown:
                continue
            label = run.name + (" (preset)" if run.name == study["preset_name"] else "")
            style = dict(lw=2.2, color="k") if run.name == study["preset_name"] else dict(lw=1.2)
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
    handles, labels = axes[0, 0].get_legend_handles_labels()  # below the axes: the curves fill every corner
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=4)
    fig.suptitle("Section IV sampled at 1 kHz for 12,000 s: estimates (x: diverged; dotted: the smallest true "
                 "a_i = 0.1; a_hat below 1e-30, or negative, drawn at 1e-30)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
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
            "a_hat_min", "a_hat_low", "theta_rise", "in_bounds")
    paper = study["paper_section4"]

    def long_table(names):
        lines = ["| configuration | noise | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 2)]
        for n in names:
            for r in study["rows"]:
                if r["name"] == n:
                    lines.append(f"| {r['name']} | {'yes' if r['noise'] else 'no'} | "
                                 + " | ".join(fmt(r[c]) for c in cols) + " |")
        return "\n".join(lines)

    volts = lambda v: f"{v:.6f}"  # (B) compares the peaks as floats: show more digits than fmt's three
    vs_paper = lambda v: f"{v - paper['max_abs_voltage']:+.2e}"
    sec_lines = ["| configuration | status | final_error | / paper law's | max_abs_voltage | - paper law's | "
                 "smallest a_hat | passes (B) |", "|---|---|---|---|---|---|---|---|"]
    sec_lines += [f"| {n} | {c['status']} | {fmt(c['final_error'])} | {c['final_error'] / paper['final_error']:.3f} | "
                  f"{volts(c['max_abs_voltage'])} | {vs_paper(c['max_abs_voltage'])} | {fmt(c['a_hat_low'])} | "
                  f"{passes_section4(c, paper)} |" for n, c in {"paper": paper, **study["section4"]}.items()]
    theta_lines = ["| U | status | final_error | max_abs_voltage | - paper law's | passes (B) |",
                   "|---|---|---|---|---|---|"]
    theta_lines += [f"| {fmt(r['U'])} | {r['status']} | {fmt(r['final_error'])} | {volts(r['max_abs_voltage'])} | "
                    f"{vs_paper(r['max_abs_voltage'])} | {passes_section4(r, paper)} |" for r in study["theta_table"]]
    fam_lines = ["| family | final error / paper law's | " + " | ".join(f"floor {f:g}" for f in A_FLOOR_GRID) + " |",
                 "|---|---|" + "---|" * len(A_FLOOR_GRID)]
    for fam in families(study["U"]):
        mine = [r for r in study["family_table"] if all(r[k] == fam[k] for k in ("U", "A", "deadzone", "sigma"))]
        fe = [r["final_error"] / paper["final_error"] for r in mine]
        cells = [f"{100 * (r['max_abs_voltage'] / paper['max_abs_voltage'] - 1):+.4f} %"
                 + (" **(B)**" if r["passes"] else "") for r in mine]
        fam_lines.append(f"| {name({**fam, 'floor': None})} | {min(fe):.3f}-{max(fe):.3f} | " + " | ".join(cells)
                         + " |")
    pick = study["preset"]
    band = [r for r in study["family_table"] if all(r[k] == pick[k] for k in ("U", "A", "deadzone", "sigma"))]
    band_lines = ["| floor | smallest a_hat (Section IV, continuous) | max_abs_voltage |", "|---|---|---|"]
    band_lines += [f"| {r['floor']:g} | {r['a_hat_low']:.3g} | {volts(r['max_abs_voltage'])} |" for r in band]
    ev_lines = ["| family (at the floor where it stopped) | floors tried | meets (A) | theta box | candidate |",
                "|---|---|---|---|---|"]
    ev_lines += [f"| {e['name']} | {', '.join(f'{f:g}' for f in e['tried'])} | {e['meets_A']} | "
                 f"{e['spec']['U'] is not None} | {e['meets_A'] and e['spec']['U'] is not None} |"
                 for e in study["evaluated"]]
    eight_lines = ["| controller | velocity filter | status | final_error | total_variation | tv_per_second | "
                   "saturation_fraction |", "|---|---|---|---|---|---|---|"]
    eight_lines += [f"| {r['controller']} | {r['filter'] or '-'} | {r['status']} | {fmt(r['final_error'])} | "
                    f"{fmt(r['total_variation'])} | {fmt(r['tv_per_second'])} | {fmt(r['saturation_fraction'])} |"
                    for r in study["eight"]]
    today = next(r for r in study["eight"] if r["controller"] == "paper" and r["filter"] is None)
    vf, tun = study["filter"], study["tuning"]
    doc = (__doc__ or "").strip()
    box = (f"theta_bounds = nominal theta +- {pick['U']:g} |nominal|, a_bounds = [{pick['floor']:g}, "
           f"{pick['A']:g} a_hat0], deadzone = {bool(pick.get('deadzone'))}, sigma = {pick.get('sigma', 0.0):g}")
    chosen = (f"**Chosen, meeting every line of (A) and (B) strictly:** `{study['preset_name']}` ({box})"
              if study["strict"] else
              f"**No candidate meets every line of (A) and (B) strictly.** The previous preset is kept: "
              f"`{study['preset_name']}` ({box})")
    return "\n\n".join([
        "# Long-horizon study behind `robust_controller()`",
        "Generated by `python studies/long_run.py`; do not edit by hand. Section IV robot and circle, sampled at "
        "1 kHz; errors in m and rad (final error: max |e_i| over the last 10 s), voltages in V; tv_per_second: "
        "total variation of u per second over every sample; theta_rise: rise of a line fitted to ||theta_hat|| "
        "over the last 6,000 s, relative to its mean there; a_hat_min: the smallest a_hat_i at the end; "
        "a_hat_low: the smallest a_hat_i over the run. Configurations: theta U = theta_bounds = nominal theta +- "
        "U |nominal| (parameter_box); a [f, A a0]: a_bounds = [f, A a_hat0] (a_hat0 = 0.15).",
        "```text\n" + doc + "\n```",
        chosen + f"; velocity filter for the figure-eight: {vf['filter']}.",
        "![estimates](figures/long_run_estimates.png)",
        "## 1. The paper's law, each option alone and the previous preset, 12,000 s",
        long_table(study["singles"]),
        "## 2. Rule 2: the families that pass (B) with some floor, and their long runs",
        "\n".join(ev_lines),
        long_table([e["name"] for e in study["evaluated"]]),
        "## 3. Section IV (continuous, 60 s): (B)",
        "\n".join(sec_lines),
        "Theta boxes alone (rule 1):",
        "\n".join(theta_lines),
        "Every family of rule 2 with every floor: the peak voltage against the paper law's "
        f"({volts(paper['max_abs_voltage'])} V); **(B)** marks the runs that pass (B), final error included.",
        "\n".join(fam_lines),
        f"The smooth projection's band with the preset's family (`{name({**pick, 'floor': None})}`): the band is "
        "a fraction of the box width (0.022 here), not of the floor, so a_hat_1 is slowed from about floor + 0.022 "
        "down. From a floor of 0.005 down it stays above the floor, and from 1e-6 down the run no longer changes "
        "(peaks equal to about 1e-6 V): a floor below the transient's depth does not leave the transient as the "
        "paper law's, and the leakage is what brings the peak below the paper law's.",
        "\n".join(band_lines),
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
