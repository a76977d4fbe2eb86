"""Entry point of the ``omniadapt`` command."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .. import __version__
from ..model import lambda0, paper_robot, parameter_vector


def _summary(_: argparse.Namespace) -> int:
    robot = paper_robot()
    g, p = robot.geometry, robot.physics
    print("Section IV robot (Huang & Hung)")
    print(f"  geometry: r = {g.r} m, l = {g.l} m, alpha = {np.round(g.alpha, 4).tolist()} rad")
    print(f"  physics:  m = {p.m} kg, J = {p.J} kg m^2, d = {p.d} m, phi = {p.phi:.4f} rad")
    print(f"            a = {p.a}, b = {p.b}")
    print(f"  theta (23) = {np.round(parameter_vector(robot), 4).tolist()}")
    print(f"  lambda_0 bound (25) = {lambda0(robot):.4f} (the paper uses 0.1: ERRATA 8)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="omniadapt",
        description="Model, simulate and control uncertain three-wheel omnidirectional robots (Huang & Hung).",
    )
    parser.add_argument("--version", action="version", version=f"omniadapt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("model", help="print the Section IV robot model summary")
    p.set_defaults(func=_summary)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
