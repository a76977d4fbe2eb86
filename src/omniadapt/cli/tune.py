"""``omniadapt tune CAMPAIGN.toml --out DIR``: a robust gain search over a campaign's uncertainty.

Bad input exits 2 with one line (a CampaignError); Ctrl-C commits the chunk in flight of the candidate running,
prints the ``--resume`` command and exits 130; every candidate's store is kept, so ``--resume`` continues.
"""

from __future__ import annotations

import argparse
import shlex
import sys


def add_parser(sub) -> None:
    """Register ``tune`` on the entry point's subparsers."""
    from .parser import exit_help

    p = sub.add_parser(
        "tune", help="search a controller's gains over a campaign's uncertainty",
        description="Search the gains of a campaign file's [tune] section (trials, runs, seed, objective, quantile, "
                    "min_success, max_peak_voltage, peak_quantile, [tune.gains] NAME = {low, high, log}) with "
                    "Optuna's TPE sampler, every candidate on the same draws. Writes OUT/trials/NNNN/ (a campaign "
                    "store per candidate), OUT/tune.json, OUT/controller.toml (the chosen [controller] table), "
                    "OUT/campaign.toml (the campaign with it), OUT/report.html and OUT/figures/tune.png. See "
                    "docs/design.md, 'Tuning'.",
        epilog=exit_help(done="the search finished (tune.json says whether a candidate met the constraints)",
                         stopped="every committed chunk of every candidate is kept: rerun with --resume",
                         overwrite="A folder holding a tune is refused unless --resume."))
    p.add_argument("campaign", help="path of the campaign file with a [tune] section")
    p.add_argument("--out", required=True, help="output folder (candidate stores, tune.json, controller.toml, ...)")
    p.add_argument("--resume", action="store_true", help="continue the tune in --out (same file)")
    p.add_argument("--chunk", type=int, default=None, help="runs per chunk of each candidate (default: about 1 s)")
    p.set_defaults(func=_tune)


def _tune(args: argparse.Namespace) -> int:
    from .._interrupt import exit_status
    from ..campaign import CampaignInterrupted
    from ..campaign.tune import quantile_name, tune

    cmd = " ".join(shlex.quote(a) for a in sys.argv[1:] if a != "--resume")
    try:
        result = tune(args.campaign, args.out, resume=args.resume, chunk=args.chunk)
    except KeyboardInterrupt as exc:  # CampaignInterrupted or a second Ctrl-C: every committed chunk is kept
        done = f"{exc.done} of {exc.total} runs of a candidate committed; " \
            if isinstance(exc, CampaignInterrupted) else ""
        print(f"omniadapt: stopped; {done}resume with: omniadapt {cmd} --resume", file=sys.stderr)
        return exit_status(exc)
    s = result["settings"]
    best = result["best"]
    if best is None:
        print(f"no candidate of {len(result['trials'])} met the constraints (tune.json lists them)")
    else:
        t = result["trials"][best]
        gains = ", ".join(f"{k} = {v:.4g}" for k, v in t["gains"].items())
        print(f"trial {best}: {s['objective']} {quantile_name(s['quantile'])} = {t['objective']:.4g}, "
              f"success {t['success']:.3g}, peak {t['peak']:.3g} V; {gains}")
        if result["shipped"] is not None:
            sh = result["trials"][result["shipped"]]
            print(f"shipped gains (trial {result['shipped']}): {sh['objective']:.4g}, success {sh['success']:.3g}")
    print(f"wrote {args.out}/: tune.json, controller.toml, campaign.toml, report.html, figures/tune.png")
    return 0
