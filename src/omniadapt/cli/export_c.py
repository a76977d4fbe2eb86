"""``omniadapt export-c``: write an adaptive controller as dependency-free C99 (see :mod:`omniadapt.export`)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

DEFAULT_SAMPLE_TIME = 1e-3  # [s] a scenario's sample time when [simulation] gives none (simulate's default)

DESCRIPTION = (
    "Write <prefix>_controller.h, <prefix>_controller.c, example_main.c and README.md: the controller as C99 with "
    "no heap, no mutable globals and math.h only (oa_default_params, oa_init, oa_output, oa_update). The "
    "controller is the [controller] of a scenario file, or a kind with the Section IV gains (default: proposed). "
    "Exportable kinds: the adaptive laws proposed, pure_adaptive, certainty_equivalence, with any of their robust "
    "adaptation options (deadzone, theta_bounds, a_bounds, sigma; preset = \"robust\" on proposed). With "
    "--estimator, also the state estimator of the scenario's [sensing] (oa_estimator_init, oa_estimator_update), "
    "which turns encoder counts, pose frames and the gyro into the state oa_output reads.")


def add_parser(sub) -> None:
    """Register the subcommand on the subparsers ``sub`` of the main parser."""
    from .parser import exit_help

    p = sub.add_parser("export-c", help="write the controller as dependency-free C99", description=DESCRIPTION,
                       epilog=exit_help(overwrite="The files appear whole or not at all; a folder holding "
                                                  "any of them is refused unless --overwrite."))
    p.add_argument("--out", required=True, help="output folder (created if needed)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--scenario", metavar="FILE.toml", help="export the [controller] of this scenario file")
    which.add_argument("--controller", metavar="KIND",
                       help="export this kind with the Section IV gains (default: proposed)")
    p.add_argument("--prefix", default="oa", help="prefix of the C names and files (default: %(default)s)")
    p.add_argument("--estimator", metavar="NAME",
                   help="also write <prefix>_estimator.h/.c: this state estimator (none, alpha_beta, complementary, "
                        "kalman) of the --scenario's [sensing], which must have encoder_cpr, at its sample_time")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier export (or a README.md) in --out; nothing else there is touched")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .._format import printable
    from ..export import SUPPORTED_KINDS, check_prefix, generate_c, law_of
    from .main import _BadInput
    from .outdir import OutputFolder, check_out

    try:
        prefix = check_prefix(args.prefix)
    except ValueError:
        raise _BadInput(f"--prefix {args.prefix!r}: must be a lower-case C identifier of at most 31 characters "
                        "(letters, digits, single underscores, starting with a letter), e.g. oa") from None
    check_out(args.out)  # reported before the controller's errors, as every command does
    controller, source, option, options = _controller(args, SUPPORTED_KINDS)
    try:
        law_of(controller)
    except ValueError as exc:
        raise _BadInput(f"{option}: {exc}") from None
    estimator = _estimator(args, option, options, controller.geometry)
    extra = ["--estimator", args.estimator] if args.estimator is not None else []
    command = shlex.join(["omniadapt", "export-c", *option.split(" ", 1), *extra, "--prefix", prefix, "--out",
                          args.out])
    files = generate_c(controller, prefix, source=source, command=command, **estimator)
    with OutputFolder(args.out, overwrite=args.overwrite, own=tuple(files)) as out:
        paths = [out.write(name, lambda path, text=text: Path(path).write_text(text, encoding="utf-8",
                                                                             newline="\n"))
                 for name, text in files.items()]
    print(f"wrote {printable(str(out.path))}/: {', '.join(p.name for p in paths)}")
    print(f"build: cc -std=c99 -O2 -c {printable(shlex.quote(str(paths[1])))}")
    return 0


def _controller(args: argparse.Namespace, supported: tuple[str, ...]):
    """(controller, source sentence, the option that chose it, the scenario's simulation options) from --scenario
    or --controller."""
    from ..registry import CONTROLLERS
    from ..scenario import load_scenario, parse_controller
    from .main import _BadInput

    if args.scenario is not None:
        scenario = load_scenario(args.scenario)  # ScenarioError: one line, exit 2 (main)
        kind = scenario.source.get("controller", {}).get("kind", "proposed")
        return scenario.controller, f"Built from the scenario {args.scenario} ([controller] kind = {kind!r}).", \
            f"--scenario {args.scenario}", scenario.options
    kind = args.controller or "proposed"
    if kind not in supported:
        known = " (it has no C export)" if kind in CONTROLLERS else ""
        raise _BadInput(f"--controller {kind!r}{known}: exportable kinds are {', '.join(supported)}")
    from ..model import paper_robot

    controller = parse_controller({"kind": kind}, paper_robot())
    return (controller, f"Built from --controller {kind}: the Section IV gains and geometry.", f"--controller {kind}",
            {})


def _estimator(args: argparse.Namespace, option: str, options: dict, geometry) -> dict:
    """generate_c's estimator keywords from --estimator and the scenario's [sensing] and sample time ({} without
    --estimator); a bad choice, or a robot the estimator cannot serve (``geometry``), is one line (exit 2)."""
    from ..export.estimator import estimator_export
    from .main import _BadInput

    if args.estimator is None:
        return {}
    sensing, sample_time = options.get("sensing"), options.get("sample_time", DEFAULT_SAMPLE_TIME)
    try:
        estimator_export(args.estimator, sensing, sample_time, geometry)
    except ValueError as exc:
        raise _BadInput(f"--estimator {args.estimator} with {option}: {exc}") from None
    return {"estimator": args.estimator, "sensing": sensing, "sample_time": sample_time}
