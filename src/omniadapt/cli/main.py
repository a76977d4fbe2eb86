"""Entry point of the ``omniadapt`` command. Bad input exits with status 2 and one message, no traceback."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .. import __version__

EPILOG = """exit status: 0 done; 2 bad input (the message names what is wrong); 3 the simulated run diverged
(its files are still written, with status and time in summary.json)."""


def _model(_: argparse.Namespace) -> int:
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
    from .reproduce import reproduce

    _check_frames(args)
    mode = args.mode or ("sampled" if args.plant == "mujoco" else "continuous")
    if args.plant == "mujoco":
        if mode != "sampled":
            raise _BadInput("--plant mujoco runs only with --mode sampled (contact has no right-hand side)")
        try:
            import mujoco  # noqa: F401
        except ImportError:
            raise _BadInput("--plant mujoco needs the mujoco package: pip install 'omniadapt[mujoco]'") from None
    reproduce(Path(args.out), mode=mode, animate=args.animate, frames=args.frames, plant=args.plant)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from ..scenario import load_scenario
    from ..simulation import simulate
    from .output import metrics_row, print_table, save_figure
    from .progress import Progress

    _check_frames(args)
    scenario = load_scenario(args.scenario)
    bar = Progress(3 + args.animate)
    try:
        result = simulate(**scenario.simulate_args())
    except ValueError as exc:
        raise _BadInput(f"{args.scenario}: [simulation] {exc}") from None
    bar.advance("simulated")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "run.csv")
    bar.advance("run.csv")
    for kind in ("errors", "voltages", "path"):
        save_figure(result.plot(kind), out / kind)
    bar.advance("figures")
    if args.animate:
        from ..animate import animate

        try:
            if type(scenario.plant).__name__ == "MujocoPlant":  # rendered by MuJoCo itself
                from ..plants.render import render_gif

                note = render_gif(scenario.plant, result, out / "run.gif", frames=args.frames)
                if note is not None:
                    print(f"omniadapt: no run.gif: {note}", file=sys.stderr)
            else:
                animate(result, out / "run.gif", frames=args.frames)
        except ValueError as exc:
            print(f"omniadapt: no run.gif: {exc}", file=sys.stderr)
        bar.advance("run.gif")
    bar.close()
    row = metrics_row(result)
    options = {k: v for k, v in result.options.items() if k != "rng_state"}
    (out / "summary.json").write_text(json.dumps(
        {"scenario": str(args.scenario), "result": row, "options": options, "plant": result.stats.get("plant", {}),
         "scenario_file": scenario.source},
        indent=2, default=str))
    print_table({type(scenario.controller).__name__: row})
    print(f"wrote {out}/: run.csv, errors, voltages, path (.png, .pdf), summary.json")
    return 0 if result.status == "ok" else 3


class _BadInput(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own usage errors: exit 2 with one line
        self.print_usage(sys.stderr)
        raise _BadInput(message)


def _animation_args(p: argparse.ArgumentParser, gif: str) -> None:
    p.add_argument("--animate", action="store_true", help=f"also write {gif} of the robot moving")
    p.add_argument("--frames", type=int, default=120, help="frames of the GIF (default: %(default)s)")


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
                    "every assumption the paper omits, the lambda_0 finding) and prints a table.",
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
                    "'lowpass' | 'alpha_beta', cutoff = <Hz> }, backend. See examples/.",
        epilog=EPILOG)
    p.add_argument("scenario", help="path of the scenario file")
    p.add_argument("--out", default="simulate-out", help="output folder (default: %(default)s)")
    _animation_args(p, "run.gif")
    p.set_defaults(func=_simulate)
    from .export_c import add_parser as add_export_c

    add_export_c(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from ..scenario import ScenarioError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        return int(args.func(args))
    except (_BadInput, ScenarioError) as exc:
        print(f"omniadapt: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"omniadapt: error: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
