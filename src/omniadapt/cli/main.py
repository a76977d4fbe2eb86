"""Entry point of the ``omniadapt`` command. Bad input exits with status 2 and one message, no traceback."""

from __future__ import annotations

import argparse
import sys

from .. import __version__  # cheap: NumPy and the rest are imported in main, under its Ctrl-C handler
from .._interrupt import catching  # the standard library only

EPILOG = """exit status: 0 done; 2 bad input or an unusable output folder (the message names what is wrong);
3 a run did not end "ok" (diverged or lost track: its files are still written, with status and time in
summary.json); 130 interrupted (Ctrl-C: no file of the run is left; a campaign keeps its committed chunks).
Output files appear whole or not at all, summary.json last; a folder holding an earlier run is refused unless
--overwrite."""


def _model(_: argparse.Namespace) -> int:
    import numpy as np

    from ..model import lambda0, paper_robot, parameter_vector

    robot = paper_robot()
    g, p = robot.geometry, robot.physics
    print("Section IV robot (Huang & Hung)")
    print(f"  geometry: r = {g.r} m, l = {g.l} m, alpha = {np.round(g.alpha, 4).tolist()} rad")
    print(f"  physics:  m = {p.m} kg, J = {p.J} kg m^2, d = {p.d} m, phi = {p.phi:.4f} rad")
    print(f"            a = {p.a}, b = {p.b}")
    print(f"  theta (23) = {np.round(parameter_vector(robot), 4).tolist()}")
    print(f"  lambda_0 bound (25) = {lambda0(robot):.4f} (the paper uses 0.1: ERRATA 8)")
    return 0


def _check_frames(args: argparse.Namespace) -> None:
    if args.frames < 2:
        raise _BadInput(f"--frames {args.frames}: must be at least 2")


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import proposed_status, reproduce

    _check_frames(args)
    mode = args.mode or ("sampled" if args.plant == "mujoco" else "continuous")
    if args.plant == "mujoco":
        if mode != "sampled":
            raise _BadInput("--plant mujoco runs only with --mode sampled (contact has no right-hand side)")
        try:
            import mujoco  # noqa: F401
        except ImportError:
            raise _BadInput("--plant mujoco needs the mujoco package: pip install 'omniadapt[mujoco]'") from None
    summary = reproduce(args.out, mode=mode, animate=args.animate, frames=args.frames, plant=args.plant,
                        overwrite=args.overwrite)
    return 0 if proposed_status(summary) == "ok" else 3  # the baselines' fates are findings, not failures


def _gif(plant, result, path, frames: int) -> str | None:
    """Write run.gif at ``path``; return why not (a run with no state, no OpenGL for MuJoCo), or None."""
    if len(result.t) == 0:
        return f"the run recorded no state ({result.message})"
    if type(plant).__name__ == "MujocoPlant":  # rendered by MuJoCo itself
        from ..plants.render import render_gif

        return render_gif(plant, result, path, frames=frames)
    from ..animate import animate

    animate(result, path, frames=frames)
    return None


def _simulate(args: argparse.Namespace) -> int:
    from ..scenario import load_scenario
    from ..simulation import simulate
    from .outdir import OutputFolder
    from .output import dump_json, metrics_row, plant_line, print_table, save_figure
    from .progress import advance, stages

    _check_frames(args)
    scenario = load_scenario(args.scenario)
    with OutputFolder(args.out, overwrite=args.overwrite) as out, stages(3 + args.animate) as bar:
        try:
            result = simulate(**scenario.simulate_args())
        except ValueError as exc:
            raise _BadInput(f"{args.scenario}: [simulation] {exc}") from None
        except MemoryError:
            raise _BadInput(f"{args.scenario}: [simulation] out of memory: the request is too large (shorten "
                            "t_final or raise output_dt)") from None
        advance(bar, "simulated")
        out.write("run.csv", result.to_csv)
        advance(bar, "run.csv")
        from pathlib import Path

        from ..plots import default_title

        for kind in ("errors", "voltages", "path"):
            save_figure(out, result.plot(kind, default_title(kind, result, Path(args.scenario).name)), kind)
        advance(bar, "figures")
        if args.animate:
            skipped: list[str] = []

            def gif(path) -> bool:
                note = _gif(scenario.plant, result, path, args.frames)
                skipped.extend([note] if note else [])
                return note is None  # False: nothing to keep

            out.write("run.gif", gif)
            for note in skipped:
                print(f"omniadapt: no run.gif: {note}", file=sys.stderr)
            advance(bar, "run.gif")
        row = metrics_row(result)
        options = {k: v for k, v in result.options.items() if k != "rng_state"}
        out.write("summary.json", lambda path: dump_json(
            path, {"scenario": str(args.scenario), "result": row, "options": options,
                   "plant": result.stats.get("plant", {}), "scenario_file": scenario.source}))
    print_table({type(scenario.controller).__name__: row})
    line = plant_line(result.stats.get("plant", {}))
    if line:
        print(f"\n{line}")
    print(f"wrote {out.path}/: run.csv, errors, voltages, path (.png, .pdf), {'run.gif, ' * args.animate}"
          "summary.json")
    return 0 if result.status == "ok" else 3  # diverged, lost_track: any status but ok


class _BadInput(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own usage errors: exit 2 with one line
        self.print_usage(sys.stderr)
        raise _BadInput(message)


def _animation_args(p: argparse.ArgumentParser, gif: str) -> None:
    p.add_argument("--animate", action="store_true", help=f"also write {gif} of the robot moving")
    p.add_argument("--frames", type=int, default=120, help="frames of the GIF (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier run in --out (its omniadapt files are removed first; nothing else is)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="omniadapt",
        description="Model, simulate and control uncertain three-wheel omnidirectional robots "
                    "(Huang & Hung, singularity-free adaptive control).",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"omniadapt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    p = sub.add_parser("model", help="print the Section IV robot model summary",
                       description="Print the Section IV robot, its parameter vector (23) and the bound of (25).")
    p.set_defaults(func=_model)
    p = sub.add_parser(
        "reproduce", help="run Section IV and write Figs. 3-5, CSVs and summary.json",
        description="Run Section IV (60 s) for the proposed law, Fig. 5's pure adaptive baseline and three "
                    "extensions (certainty equivalence, computed-torque oracle, inverse-kinematics PID). Writes "
                    "fig3/fig4/fig5/path/comparison as PNG and PDF, <controller>.csv, summary.json (metrics, "
                    "every assumption the paper omits, the lambda_0 finding) and prints a table. Exit status 3 "
                    "means the proposed law did not end ok; the baselines may fail (Fig. 5's does, by design).",
        epilog=EPILOG)
    p.add_argument("--out", default="reproduce-out", help="output folder (default: %(default)s)")
    p.add_argument("--mode", choices=("continuous", "sampled"), default=None,
                   help="continuous as in the paper (default) or sampled at 1 kHz (the only mode of --plant mujoco)")
    p.add_argument("--plant", choices=("analytic", "mujoco"), default="analytic",
                   help="the model of Section II (default), or the robot in MuJoCo with rollers, contact and "
                        "friction: Figs. 3-5 on it, plus plants.png with both plants' errors")
    _animation_args(p, "proposed.gif")
    p.set_defaults(func=_reproduce)
    p = sub.add_parser(
        "simulate", help="run a scenario file (TOML)",
        description="Run the scenario in SCENARIO.toml. Sections: [robot] ('paper', or preset = 'paper' plus any "
                    "of r, l, alpha, m, J, d, phi, a, b); [controller] kind = proposed | pure_adaptive | "
                    "certainty_equivalence | oracle | pid, plus its gains (Lam, k_s, delta, lam0, eps, Gamma_a, "
                    "Gamma_theta, theta_hat0, a_hat0; robust options deadzone, theta_bounds, a_bounds, sigma; "
                    "proposed: preset = paper | robust; a_min; K_pose, kp, ki, kd, tau_d, u_limit, k_aw); "
                    "[reference] kind = circle | rotating_circle | figure_eight | quintic | spline, plus its "
                    "parameters; [simulation] t_final, x0, mode, sample_time, method, rtol, atol, output_dt, "
                    "u_max, noise_std = [std_xi, std_xi_dot], seed, plant_substeps, velocity_filter = { kind = "
                    "'lowpass' | 'alpha_beta', cutoff = <Hz> }, backend, lost_track (m or rad: the error bound "
                    "past which a finite run is reported as lost track, default 1), budget = { plant_steps, "
                    "solver_steps, engine_steps, output_rows, ... } (the limits checked before the run, see "
                    "omniadapt.simulation.Budget); [plant] kind = analytic | "
                    "mujoco, plus its options (rollers, friction, timestep, wheel_mass, com_height, "
                    "contact_timeconst, noslip_iterations, settle_time) | mjcf, file = \"robot.xml\" (your robot; "
                    "no [robot] then), plus wheels, timestep, integrator, friction, noslip_iterations, "
                    "settle_time. See examples/.",
        epilog=EPILOG)
    p.add_argument("scenario", help="path of the scenario file")
    p.add_argument("--out", default="simulate-out", help="output folder (default: %(default)s)")
    _animation_args(p, "run.gif")
    p.set_defaults(func=_simulate)
    from .campaign import add_parser as add_campaign
    from .export_c import add_parser as add_export_c
    from .inspect_robot import add_parser as add_inspect

    add_campaign(sub, EPILOG)
    add_export_c(sub)
    add_inspect(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        with catching():  # before the imports of NumPy and the rest: they can lose a Ctrl-C (see _interrupt)
            from ..errors import ScenarioError  # (outdir's import takes ~6 ms: a Ctrl-C then is caught too)
            from .outdir import OutputError

            parser = build_parser()
            args = parser.parse_args(argv)
            if not getattr(args, "func", None):
                parser.print_help()
                return 0
            return int(args.func(args))
    except KeyboardInterrupt:  # the output folder has rolled back already (OutputFolder.__exit__)
        print("omniadapt: interrupted; no file of this run was left", file=sys.stderr)
        return 130
    except (_BadInput, ScenarioError, OutputError) as exc:
        print(f"omniadapt: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"omniadapt: error: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
