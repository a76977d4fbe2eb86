"""The command line's parser: commands, options and what each command's help says about exit statuses."""

from __future__ import annotations

import argparse
import sys

from .. import __version__
from .main import MAX_FRAMES, _BadInput


def exit_help(*, three: str | None = None, stopped: str = "no file of the run is left",
              overwrite: str | None = None, done: str = "done") -> str:
    """The ``exit status`` paragraph of one command's help: only the statuses (and ``--overwrite``) it has."""
    parts = [f"0 {done}", "2 bad input or an unusable output folder (the message names what is wrong)"]
    if three:
        parts.append(f"3 {three}")
    parts.append(f"130 interrupted (Ctrl-C), 143 terminated (SIGTERM): {stopped}")
    text = "exit status: " + "; ".join(parts) + "."
    if overwrite:
        text += f" {overwrite}"
    return text


FOLDER_RULES = ("Output files appear whole or not at all, summary.json last; a folder holding an earlier run is "
                "refused unless --overwrite.")
NOT_OK = ('the run did not end "ok" (diverged or lost track: its files are still written, with status and time in '
          "summary.json)")


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own usage errors: exit 2 with one line
        self.print_usage(sys.stderr)
        raise _BadInput(message)


def _animation_args(p: argparse.ArgumentParser, gif: str) -> None:
    p.add_argument("--animate", action="store_true", help=f"also write {gif} of the robot moving")
    p.add_argument("--frames", type=int, default=120,
                   help=f"frames of the GIF, 2 to {MAX_FRAMES} (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier run in --out (its omniadapt files are removed first; nothing else is)")


def build_parser() -> argparse.ArgumentParser:
    from .campaign import add_parser as add_campaign
    from .export_c import add_parser as add_export_c
    from .inspect_robot import add_parser as add_inspect
    from .main import _model, _reproduce, _simulate
    from .tune import add_parser as add_tune

    parser = Parser(
        prog="omniadapt",
        description="Model, simulate and control uncertain omnidirectional robots of three or more wheels "
                    "(Huang & Hung, singularity-free adaptive control).",
        epilog=exit_help(three='a run did not end "ok" (simulate, reproduce, campaign replay)',
                         stopped="no file of the run is left (a campaign keeps its committed chunks)")
        + " See `omniadapt COMMAND -h` for what each command writes and returns.",
    )
    parser.add_argument("--version", action="version", version=f"omniadapt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser, required=True)
    p = sub.add_parser("model", help="print the Section IV robot model summary",
                       description="Print the Section IV robot, its parameter vector (23) and the bound of (25).",
                       epilog=exit_help(stopped="nothing was written"))
    p.set_defaults(func=_model)
    p = sub.add_parser(
        "reproduce", help="run Section IV and write Figs. 3-5, CSVs and summary.json",
        description="Run Section IV (60 s) for the proposed law, Fig. 5's pure adaptive baseline and three "
                    "extensions (certainty equivalence, computed-torque oracle, inverse-kinematics PID). Writes "
                    "fig3/fig4/fig5/path/comparison as PNG and PDF, <controller>.csv, summary.json (metrics, "
                    "every assumption the paper omits, the lambda_0 finding) and prints a table. Exit status 3 "
                    "means the proposed law did not end ok; the baselines may fail (Fig. 5's does, by design).",
        epilog=exit_help(three='the proposed law did not end "ok" (its files are still written)',
                         overwrite=FOLDER_RULES))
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
        description="Run the scenario in SCENARIO.toml. Sections: [robot] ('paper' | 'omni4' | 'mecanum4', or "
                    "preset = one of them plus any of r, l, alpha (three wheels) or wheels = [{x, y, drive_angle, "
                    "radius, roller_angle}, ...], m, J, d, phi, a, b, I_w, inductance, resistance); [controller] "
                    "kind = proposed | pure_adaptive | certainty_equivalence | oracle | pid | proposed_n (the "
                    "law for N wheels), plus its gains (Lam, k_s, delta, lam0, eps, Gamma_a, "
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
                    "contact_timeconst, noslip_iterations, settle_time, armature, torque_limit) | mjcf, file = "
                    "\"robot.xml\" (your robot; no [robot] then), plus wheels, timestep, integrator, friction, "
                    "noslip_iterations, settle_time; [sensing] (sampled mode) delay_samples, encoder_cpr, pose_rate, "
                    "pose_latency, pose_std, imu_std, imu_bias, estimator = none | alpha_beta | complementary | "
                    "kalman, cutoff, process_std (see omniadapt.simulation.sensing); [actuation] (sampled mode) "
                    "delay_samples, pwm_levels, deadband (see omniadapt.simulation.actuation). See examples/.",
        epilog=exit_help(three=NOT_OK, overwrite=FOLDER_RULES))
    p.add_argument("scenario", help="path of the scenario file")
    p.add_argument("--out", default="simulate-out", help="output folder (default: %(default)s)")
    _animation_args(p, "run.gif")
    p.set_defaults(func=_simulate)
    add_campaign(sub)
    add_export_c(sub)
    add_inspect(sub)
    add_tune(sub)
    return parser
