"""``omniadapt reproduce``: Section IV, Figs. 3-5, for the proposed law, Fig. 5's baseline and the extensions."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from .._format import printable
from ..analysis.theorem1 import lambda0_finding, lyapunov_rate
from ..controllers import (
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    paper_controller,
)
from ..model import lambda0, paper_robot
from ..references import PAPER_INITIAL_STATE, paper_reference
from ..simulation import simulate
from ..simulation.simulate import DEFAULT_ATOL, DEFAULT_RTOL
from .outdir import OutputFolder
from .output import dump_json, metrics_row, plant_line, print_table, save_figure
from .progress import advance, stages

HORIZON = 60.0


def section4_controllers(robot):
    """The controllers of the reproduction; the last three are extensions beyond the paper."""
    proposed = paper_controller(robot.geometry)
    ctrls = {
        "proposed": proposed,
        "pure_adaptive": PureAdaptiveLinearizing(robot.geometry, proposed.gains),
        "certainty_equivalence": CertaintyEquivalenceAdaptive(robot.geometry, proposed.gains),
        "oracle": ComputedTorqueOracle(robot, Lam=proposed.gains.Lam, k_s=proposed.gains.k_s),
        "pid": InverseKinematicsPID(robot.geometry),
    }
    return ctrls  # keys == outdir.SECTION4_NAMES: the CSV names that --overwrite knows as omniadapt's own


def along_run_36(robot, controller, result, stride: int = 1) -> dict:
    """(36) at the recorded states of a run, outside the boundary layer: how many samples break it."""
    checked = broken = 0
    eps = controller.gains.eps
    for k in range(0, len(result.t), stride):
        ref = (result.xi_d[k], result.xi_d_dot[k], result.xi_d_ddot[k])
        if np.linalg.norm(result.diagnostics["S"][k]) < max(eps, 1e-9):
            continue
        V_dot, bound, scale = lyapunov_rate(robot, controller, result.t[k], result.x[k], result.xc[k], ref)
        checked += 1
        broken += V_dot > bound + 1e-6 * (1.0 + scale)
    return {"samples_checked": checked, "samples_violating_36": int(broken)}


def _closer_look(plant, controller, result, mode):
    """A diverged run again up to its divergence on a 500-point grid, so the figure shows the blow-up. The
    trajectory is the same: the output grid does not steer the solver, and sampled runs are deterministic."""
    if result.diverged_at is None:
        return result
    t_end = result.diverged_at
    dt = t_end / 500 if mode == "continuous" else result.options["sample_time"]
    return simulate(plant, controller, paper_reference(), PAPER_INITIAL_STATE, t_end + dt, mode=mode, output_dt=dt)


def reproduce(out: str | os.PathLike, *, mode: str = "continuous", animate: bool = False, frames: int = 120,
              plant: str = "analytic", overwrite: bool = False) -> dict:
    """Run Section IV and write its files into ``out`` (see OutputFolder: checked first, atomic, summary last)."""
    if plant not in ("analytic", "mujoco"):
        raise ValueError(f"plant = {plant!r}: must be 'analytic' or 'mujoco'")
    with OutputFolder(out, overwrite=overwrite) as folder:
        if plant == "mujoco":
            return reproduce_mujoco(folder, animate=animate, frames=frames)
        summary = _reproduce(folder, mode, animate, frames)
    print_table(summary["controllers"])
    finding = summary["assumptions"]["lambda0_finding (ERRATA 8)"]
    print(f"\nlambda_0: paper {finding['lambda0_used']:g}, bound of (25) {finding['lambda0_bound']:.4f} "
          f"(factor {finding['violation_factor']:.2f}); (36) fails at {finding['adverse_states_violating_36']}"
          f"/{finding['adverse_states_checked']} adverse states, {finding['samples_violating_36']}"
          f"/{finding['samples_checked']} samples of the run.")
    print(f"wrote {printable(str(folder.path))}/: fig3, fig4, fig5, path, comparison (.png, .pdf), one CSV per "
          f"controller, {'proposed.gif, ' * animate}summary.json")
    return summary


def proposed_status(summary: dict) -> str:
    """The status of the proposed law's run in a reproduce summary (analytic or MuJoCo plant)."""
    rows = summary.get("controllers") or summary["runs"]
    return rows["proposed" if "proposed" in rows else "mujoco_proposed"]["status"]


def _reproduce(out: OutputFolder, mode: str, animate: bool, frames: int) -> dict:
    robot = paper_robot()
    ctrls = section4_controllers(robot)
    with stages(len(ctrls) + 2) as bar:
        results = {}
        for name, ctrl in ctrls.items():
            results[name] = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, HORIZON, mode=mode)
            out.write(f"{name}.csv", results[name].to_csv)
            advance(bar, name)
        proposed, pure = results["proposed"], results["pure_adaptive"]
        from ..plots import comparison, path, plot_result, voltages

        save_figure(out, plot_result(proposed, "errors", "Tracking errors of the proposed design (Fig. 3)"), "fig3")
        save_figure(out, plot_result(proposed, "voltages", "Driving voltages of the proposed design (Fig. 4)"), "fig4")

        save_figure(out, voltages(_closer_look(robot, ctrls["pure_adaptive"], pure, mode),
                                  "Driving voltages of pure adaptive control (Fig. 5)"), "fig5")
        save_figure(out, path(proposed, "Section IV path, proposed design"), "path")
        save_figure(out, comparison(results), "comparison")
        advance(bar, "figures")
        if animate:
            from ..animate import animate as make_gif

            out.write("proposed.gif", lambda p: make_gif(proposed, p, frames=frames))
        finding = lambda0_finding(robot, paper_controller(robot.geometry, eps=0.0))
        finding.update(along_run_36(robot, ctrls["proposed"], proposed))
        advance(bar, "lambda_0 check")
    g = ctrls["proposed"].gains
    summary = {
        "controllers": {name: dict(metrics_row(res), extension=name not in ("proposed", "pure_adaptive"))
                        for name, res in results.items()},
        "assumptions": {
            "printed_in_paper": {"Lam": 2.0, "k_s": 2.0, "delta": 0.1, "lambda0": 0.1, "robot": "Section IV",
                                 "reference": "0.5 [cos 0.2t, sin 0.2t, 0]", "x0": PAPER_INITIAL_STATE.tolist()},
            "chosen_here (ERRATA 10, studies/SENSITIVITY.md)": {
                "Gamma_a": np.diag(g.Gamma_a).tolist(), "Gamma_theta": np.diag(g.Gamma_theta).tolist(),
                "theta_hat0": g.theta_hat0.tolist(), "a_hat0": g.a_hat0.tolist(),
                "eps (Remark 2 boundary layer, ERRATA 9)": g.eps,
                "horizon_s": HORIZON, "mode": mode,
                "solver": f"RK45 (Dormand-Prince), rtol {DEFAULT_RTOL:g}, atol {DEFAULT_ATOL:g}"
                if mode == "continuous" else "ZOH at 1 kHz, forward-Euler adaptation, RK4 plant",
                "baselines share the proposed law's gains and initial estimates": True,
            },
            "lambda0_finding (ERRATA 8)": dict(
                finding, lambda0_bound=round(lambda0(robot), 6),
                note="The paper's lambda0 = 0.1 exceeds the bound of (25), so (35)-(36) do not follow: "
                     "adverse_states_violating_36 counts constructed states where V_dot > -k_s ||S||^2 with the "
                     "exact law; along the Section IV run itself the inequality was not observed to fail "
                     "(samples_violating_36). Use lam0 <= lambda0_bound for the guarantee."),
        },
    }
    out.write("summary.json", lambda p: dump_json(p, summary))
    return summary


def reproduce_mujoco(out: OutputFolder | str | os.PathLike, *, animate: bool = False, frames: int = 120,
                     horizon: float = HORIZON, overwrite: bool = False, **plant_options) -> dict:
    """Section IV on the MuJoCo plant (sampled at 1 kHz: contact has no right-hand side): Figs. 3-5 for it, the
    proposed law's errors on both plants together (plants.png), CSVs, summary.json with the plant's diagnostics,
    and with ``animate`` a GIF rendered by MuJoCo (skipped, with one line saying why, without OpenGL). ``out``
    is a folder (checked and written as OutputFolder does) or an OutputFolder already open."""
    if not isinstance(out, OutputFolder):
        with OutputFolder(out, overwrite=overwrite) as folder:
            return reproduce_mujoco(folder, animate=animate, frames=frames, horizon=horizon, **plant_options)
    from ..plants.mujoco import MujocoPlant
    from ..plots import path, plant_comparison, plot_result, voltages

    robot = paper_robot()
    mj = MujocoPlant(robot, **plant_options)
    proposed = paper_controller(robot.geometry)
    pure = PureAdaptiveLinearizing(robot.geometry, proposed.gains)
    bar = stages(4 + animate)
    ref = paper_reference()
    runs = {
        "mujoco_proposed": simulate(mj, proposed, ref, PAPER_INITIAL_STATE, horizon, mode="sampled"),
        "mujoco_pure_adaptive": None,
        "analytic_proposed": simulate(robot, proposed, ref, PAPER_INITIAL_STATE, horizon, mode="sampled"),
    }
    advance(bar, "proposed law on both plants")
    runs["mujoco_pure_adaptive"] = simulate(mj, pure, ref, PAPER_INITIAL_STATE, horizon, mode="sampled")
    advance(bar, "pure adaptive on MuJoCo")
    for name, res in runs.items():
        out.write(f"{name}.csv", res.to_csv)
    res = runs["mujoco_proposed"]
    save_figure(out, plot_result(res, "errors", "Tracking errors on the MuJoCo plant (Fig. 3)"), "fig3")
    save_figure(out, plot_result(res, "voltages", "Driving voltages of the proposed design, MuJoCo plant (Fig. 4)"),
                "fig4")
    save_figure(out, voltages(_closer_look(mj, pure, runs["mujoco_pure_adaptive"], "sampled"),
                              "Driving voltages of pure adaptive control, MuJoCo plant (Fig. 5)"), "fig5")
    save_figure(out, path(res, "Section IV path on the MuJoCo plant, proposed design"), "path")
    save_figure(out, plant_comparison({"MuJoCo plant": res, "analytic plant": runs["analytic_proposed"]}),
                "plants")
    advance(bar, "figures")
    gif_note = None
    if animate:
        from ..plants.render import render_gif

        notes: list[str] = []

        def gif(p) -> bool:
            note = render_gif(mj, res, p, frames=frames)
            notes.extend([note] if note else [])
            return note is None  # False: nothing to keep

        out.write("proposed.gif", gif)
        gif_note = notes[0] if notes else None
        advance(bar, "proposed.gif" if gif_note is None else "no GIF")
    bar.close()
    summary = {
        "horizon_s": horizon,
        "plant": {"kind": "mujoco", **{f.name: getattr(mj, f.name) for f in dataclasses.fields(mj)
                                      if f.init and f.name != "robot"}},
        "runs": {name: dict(metrics_row(r), plant=r.stats.get("plant", {})) for name, r in runs.items()},
        "note": "Sampled at 1 kHz (ZOH, forward-Euler adaptation); the analytic run is the same loop on the model "
                "of (20) with an RK4 step. slip_* = |r omega_i - (H xi_dot)_i| per wheel [m/s].",
    }
    out.write("summary.json", lambda p: dump_json(p, summary))
    print_table({name: metrics_row(r) for name, r in runs.items()})
    print(f"\n{plant_line(res.stats['plant'])}")
    if gif_note is not None:
        print(f"omniadapt: no proposed.gif: {gif_note}")
    print(f"wrote {printable(str(out.path))}/: fig3, fig4, fig5, path, plants (.png, .pdf), one CSV per run, "
          "summary.json" + (", proposed.gif" if animate and gif_note is None else ""))
    return summary
