"""``omniadapt campaign run | report | replay | boundary``: robustness campaigns from the command line.

Bad input exits 2 with one line (a CampaignError is a ScenarioError, which the entry point turns into that);
Ctrl-C during ``run`` commits the chunk in flight (with ``--executor dask``: cancels the tasks in flight and commits
those that have arrived), prints the exact ``--resume`` command and exits 130.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

DESCRIPTION = """Run a campaign file (TOML): the [robot], [plant], [reference] and [simulation] sections of a
scenario file, plus controllers = [...], runs = N, seed = S, save_series = "none" | "worst" | "all", optional
[controller.<kind>] gain overrides, [sampling] method = "random" | "sobol" | "lhs" | "grid", and [uncertain]: m,
J, d, phi, a, b (per wheel, or shared = true), x0 (per component), noise_std, sample_time, u_max,
<controller>.<gain>, plant.<option> (friction, rollers, timestep, ... of [plant] kind = "mujoco"), each a
distribution {dist = "uniform" | "loguniform", low, high}, {dist = "normal", mean, std, low?, high?},
{dist = "choice", values = [...]} or {values = [...]} (grid); [budget] samples, memory raise the bounds on the
campaign's whole work (plant steps over all runs, bytes). A finished campaign exits 0 whatever its runs did
(diverged and lost-track runs are results; error runs are listed, and --resume retries them). See
examples/campaigns/."""


def add_parser(sub) -> None:
    """Register ``campaign`` and its verbs on the entry point's subparsers."""
    from .parser import FOLDER_RULES, NOT_OK, exit_help

    p = sub.add_parser("campaign", help="robustness campaigns: run, report, replay, boundary",
                       description="Many uncertain robots, every controller on the same draws, a resumable "
                                   "store (DIR/campaign.sqlite) and a report.",
                       epilog="See `omniadapt campaign VERB -h` for each verb's files and exit statuses.")
    verbs = p.add_subparsers(dest="verb", metavar="VERB", parser_class=type(p), required=True)
    r = verbs.add_parser("run", help="run a campaign file into DIR", description=DESCRIPTION,
                         epilog=exit_help(done="the campaign finished, whatever its runs did",
                                          stopped="every committed chunk is kept, and the --resume command that "
                                                  "continues is printed",
                                          overwrite="A folder holding a store is refused unless --resume."))
    r.add_argument("campaign", help="path of the campaign file")
    r.add_argument("--out", required=True, help="output folder (holds campaign.sqlite, report.html, ...)")
    r.add_argument("--resume", action="store_true", help="continue the store in --out (same campaign file)")
    r.add_argument("--executor", default="local", help="where chunks run: local or dask (default: %(default)s)")
    r.add_argument("--chunk", type=int, default=None, help="runs per chunk (default: about 1 s of work; with "
                   "dask, about 2 s per task from the cost measured on the workers)")
    r.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="with --executor dask: a running Dask scheduler (tcp://host:8786); its workers run the chunks")
    r.add_argument("--workers", type=int, default=None,
                   help="with --executor dask and no --scheduler: LocalCluster processes (default: the core count)")
    r.add_argument("--connect-timeout", type=float, default=None, metavar="SECONDS",
                   help="with --scheduler: seconds to reach it before giving up (default: 10; at most an hour)")
    r.add_argument("--until", metavar="RULE", default=None,
                   help="add draws until RULE holds for every controller, e.g. \"success_ci < 0.01\" or "
                        "\"p95_ci < 0.002 and success_ci < 0.02\" (see docs/campaigns.md); needs method random "
                        "or sobol")
    r.add_argument("--max-runs", type=int, default=None, metavar="N",
                   help="with --until: the budget in draws (default: the file's runs)")
    r.set_defaults(func=_run)
    r = verbs.add_parser("report", help="rebuild DIR/report.html from the store alone",
                         description="Write DIR/report.html, DIR/summary.json and DIR/figures/*.png (with "
                                     "--pdf also *.pdf) from DIR/campaign.sqlite.",
                         epilog=exit_help(stopped="report.html and summary.json are not written (the earlier "
                                                  "ones are removed first); run the command again"))
    r.add_argument("dir", help="the campaign's --out folder")
    r.add_argument("--pdf", action="store_true", help="also write every figure as PDF (figures/*.pdf; about "
                   "doubles the report's time)")
    r.set_defaults(func=_report)
    r = verbs.add_parser("replay", help="run one stored run again and write its outputs",
                         description="Write the scenario file of (draw, controller) to OUT/scenario.toml, run it "
                                     "(same parameters, same noise seed, same kernel: the stored metrics are "
                                     "reproduced bit for bit) and write run.csv, the figures and summary.json.",
                         epilog=exit_help(three=NOT_OK, overwrite=FOLDER_RULES))
    r.add_argument("dir", help="the campaign's --out folder")
    r.add_argument("--draw", type=int, required=True, help="draw index")
    r.add_argument("--controller", required=True, help="controller name, as in the campaign's controllers")
    r.add_argument("--out", required=True, help="output folder of the replayed run")
    r.add_argument("--overwrite", action="store_true", help="replace an earlier replay in --out")
    r.set_defaults(func=_replay)
    r = verbs.add_parser("boundary", help="find where each controller's success rate crosses a target",
                         description="Bisection on the success rate over the campaign's other uncertainties: the "
                                     "value of --parameter at which each controller's success rate crosses "
                                     "--target, with a >= 95 % interval (docs/campaigns.md). Every probe is a "
                                     "campaign store under OUT, so --resume continues a search.",
                         epilog=exit_help(done="the search finished (the boundary may lie outside the range: "
                                               "boundary.json says so)",
                                          stopped="every committed probe is kept: rerun with --resume",
                                          overwrite="A folder holding a search is refused unless --resume."))
    r.add_argument("campaign", help="path of the campaign file (runs = draws per probe)")
    r.add_argument("--parameter", required=True, help="an [uncertain] parameter of the file, e.g. sample_time")
    r.add_argument("--target", type=float, default=0.95, help="success rate (default: %(default)s)")
    r.add_argument("--range", type=float, nargs=2, metavar=("A", "B"), default=None,
                   help="search range (default: the parameter's support in the file)")
    r.add_argument("--across", default=None, help="a second [uncertain] parameter: trace the boundary curve")
    r.add_argument("--across-range", type=float, nargs=2, metavar=("A", "B"), default=None,
                   help="range of --across (default: its support)")
    r.add_argument("--levels", type=int, default=5, help="with --across: values of it (default: %(default)s)")
    r.add_argument("--steps", type=int, default=6, help="bisection steps (default: %(default)s)")
    r.add_argument("--max-draws", type=int, default=None, metavar="N",
                   help="draws a probe may grow to while its interval holds the target (default: 4 x the file's "
                        "runs for method random or sobol, else runs)")
    r.add_argument("--out", required=True, help="output folder (probe stores, boundary.json, report.html)")
    r.add_argument("--resume", action="store_true", help="continue the search in --out")
    r.add_argument("--chunk", type=int, default=None, help="runs per chunk of each probe (default: about 1 s)")
    r.set_defaults(func=_boundary)


def _resume_command(args: argparse.Namespace) -> str:
    cmd = f"omniadapt campaign run {shlex.quote(args.campaign)} --out {shlex.quote(args.out)} --resume"
    if args.executor != "local":
        cmd += f" --executor {shlex.quote(args.executor)}"
    for flag, value in _executor_options(args).items():
        cmd += f" --{flag.replace('_', '-')} {shlex.quote(str(value))}"
    if args.chunk is not None:
        cmd += f" --chunk {args.chunk}"
    if args.until is not None:
        cmd += f" --until {shlex.quote(args.until)}"
    if args.max_runs is not None:
        cmd += f" --max-runs {args.max_runs}"
    return cmd


def _executor_options(args: argparse.Namespace) -> dict:
    """The --scheduler / --workers / --connect-timeout given, as run_campaign's executor options."""
    opts = {"scheduler": args.scheduler, "workers": args.workers, "connect_timeout": args.connect_timeout}
    return {k: v for k, v in opts.items() if v is not None}


def _run(args: argparse.Namespace) -> int:
    from .._format import printable, short_int
    from .._interrupt import exit_status, stop_word
    from ..campaign import CampaignError, CampaignInterrupted, load_campaign, run_campaign, write_report
    from ..campaign.runner import MAX_CHUNK
    from .outdir import check_out, check_writable

    campaign = load_campaign(args.campaign)
    if args.chunk is not None and not 1 <= args.chunk <= MAX_CHUNK:
        raise CampaignError(f"--chunk {short_int(args.chunk)}: must be a whole number from 1 to {MAX_CHUNK:,}")
    if check_out(args.out).is_dir():
        check_writable(Path(args.out))
    try:
        options = _executor_options(args)
        if options and args.executor != "dask":
            raise CampaignError(f"--{next(iter(options)).replace('_', '-')} needs --executor dask")
        if args.until is not None:
            from ..campaign.until import run_until

            run_until(campaign, args.out, args.until, max_runs=args.max_runs, resume=args.resume,
                      executor=args.executor, chunk=args.chunk, **options)
        elif args.max_runs is not None:
            raise CampaignError("--max-runs is the budget of --until; without --until set runs in the file")
        else:
            run_campaign(campaign, args.out, resume=args.resume, executor=args.executor, chunk=args.chunk,
                         **options).close()
        write_report(args.out)
    except CampaignInterrupted as exc:
        print(printable(f"omniadapt: stopped: {exc.done} of {exc.total} runs are committed in "
                        f"{Path(args.out) / 'campaign.sqlite'}"), file=sys.stderr)
        print(printable(f"resume with: {_resume_command(args)}"), file=sys.stderr)
        return exit_status(exc)
    except KeyboardInterrupt as exc:  # a second Ctrl-C, SIGTERM, or one after the runs: whole chunks only
        print(printable(f"omniadapt: {stop_word(exc, 'stopped')}; every committed chunk is kept. resume with: "
                        f"{_resume_command(args)}"), file=sys.stderr)
        return exit_status(exc)
    except ValueError as exc:  # e.g. an unknown executor
        if isinstance(exc, CampaignError):
            raise
        raise CampaignError(str(exc)) from None
    summary = json.loads((Path(args.out) / "summary.json").read_text())
    _print_summary(summary)
    if args.until is not None:
        _print_until(summary["until"])
    for ctrl, text in summary.get("sobol_verdict", {}).get("final_error", {}).items():
        print(f"Sobol indices of the final error, {ctrl}: {text}")
    print(f"wrote {printable(args.out)}/: campaign.sqlite, report.html, summary.json, figures/ (PNG; PDF too with "
          f"`omniadapt campaign report {shlex.quote(args.out)} --pdf`)")
    errors = sum(e.get("error", 0) for e in summary["controllers"].values())
    if errors:  # runs that could not run are not results: say so, and how to retry them
        print(printable(f"omniadapt: {errors} runs could not run (status error; their messages are in the store "
                        f"and the report); --resume runs them again: {_resume_command(args)}"), file=sys.stderr)
    return 0


def _print_summary(summary: dict) -> None:
    from .output import print_rows

    rows = [["controller", "runs", "ok", "lost", "diverged", "error", "success [0-1, 95% CI]",
             "final p50 [m|rad]", "p99 [m|rad]"]]
    for name, e in summary["controllers"].items():
        lo, hi = e["success_ci95"]
        f = lambda v: "-" if v is None else (v if isinstance(v, str) else f"{v:.3g}")
        rows.append([name, str(e["runs"]), str(e["ok"]), str(e["lost_track"]), str(e["diverged"]), str(e["error"]),
                     f"{f(e['success_rate'])} [{f(lo)}, {f(hi)}]", f(e["final_error"]["p50"]),
                     f(e["final_error"]["p99"])])
    print_rows(rows)


def _print_until(state: dict) -> None:
    last = state["looks"][-1]
    fmt = lambda w: w if isinstance(w, str) else format(w, ".3g")  # "inf" as JSON holds it
    print(f"--until {state['rule']!r}: " + ("met" if state["met"] else "NOT met, the budget is spent")
          + f" after {state['draws']} of at most {state['max_runs']} draws ({len(state['looks'])} looks); widths: "
          + "; ".join(f"{c} " + ", ".join(f"{cl.split()[0]} {fmt(w)}" for cl, w in widths.items())
                      for c, widths in last["widths"].items()))


def _boundary(args: argparse.Namespace) -> int:
    from ..campaign import CampaignInterrupted, find_boundary, load_campaign, write_boundary_report

    campaign = load_campaign(args.campaign)
    cmd = " ".join(shlex.quote(a) for a in sys.argv[1:] if a != "--resume")
    try:
        result = find_boundary(campaign, args.out, args.parameter, args.target, range=args.range,
                               across=args.across, across_range=args.across_range, levels=args.levels,
                               steps=args.steps, max_draws=args.max_draws, resume=args.resume, chunk=args.chunk)
    except KeyboardInterrupt as exc:  # CampaignInterrupted or a second Ctrl-C: every committed chunk is kept
        done = f"{exc.done} of {exc.total} runs of a probe committed; " if isinstance(exc, CampaignInterrupted) else ""
        print(f"omniadapt: stopped; {done}resume with: omniadapt {cmd} --resume", file=sys.stderr)
        return 130
    write_boundary_report(args.out)
    for ctrl, searches in result["controllers"].items():
        for v in searches:
            at = "" if v["level"] is None else f" at {args.across} = {v['level']:.4g}"
            if v["boundary"] is None:
                print(f"{ctrl}{at}: success {v['status']} {args.target:g}")
            else:
                lo, hi = v["interval"]
                print(f"{ctrl}{at}: {args.parameter} = {v['boundary']:.4g} [{lo:.4g}, {hi:.4g}]")
    print(f"{result['runs']} runs; wrote {args.out}/: boundary.json, report.html, figures/boundary.png")
    return 0


def _report(args: argparse.Namespace) -> int:
    from .._format import printable
    from .._interrupt import exit_status, stop_word
    from ..campaign import write_report

    try:
        path = write_report(args.dir, pdf=args.pdf)
    except KeyboardInterrupt as exc:  # the figures written so far stay; report.html, written last, does not
        print(printable(f"omniadapt: {stop_word(exc)}; no report.html was written: run `omniadapt campaign report "
                        f"{shlex.quote(args.dir)}` again"), file=sys.stderr)
        return exit_status(exc)
    print(printable(f"wrote {path}, {Path(args.dir) / 'summary.json'}, {Path(args.dir) / 'figures'}/ "
                    f"({'PNG, PDF' if args.pdf else 'PNG'})"))
    return 0


def _replay(args: argparse.Namespace) -> int:
    import warnings

    import tomli_w

    from .._format import printable
    from ..campaign import CampaignError
    from ..campaign.replay import ReplayMismatchWarning, replay, scenario_of
    from ..plots import plot_result
    from .outdir import SIMULATE_FILES, OutputFolder
    from .output import dump_json, metrics_row, save_figure

    try:
        scenario = scenario_of(args.dir, args.draw, args.controller)
    except CampaignError:  # a store that cannot be used: the message names its file
        raise
    except ValueError as exc:
        raise CampaignError(f"{args.dir}: {exc}") from None
    header = f"# draw {args.draw}, controller {args.controller} of the campaign in {args.dir}\n"
    with OutputFolder(args.out, overwrite=args.overwrite, own=(*SIMULATE_FILES, "scenario.toml")) as out:
        out.write("scenario.toml", lambda path: Path(path).write_text(header + tomli_w.dumps(scenario)))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ReplayMismatchWarning)
            result = replay(args.dir, args.draw, args.controller)
        out.write("run.csv", result.to_csv)
        for kind in ("errors", "voltages", "path"):
            save_figure(out, plot_result(result, kind), kind)
        info = result.options["campaign"]
        options = {k: v for k, v in result.options.items() if k not in ("rng_state", "campaign")}
        out.write("summary.json", lambda path: dump_json(path, {"replay": info, "result": metrics_row(result),
                                                              "options": options, "scenario_file": scenario}))
    for w in caught:
        print(f"omniadapt: warning: {w.message}", file=sys.stderr)
    match = "reproduced exactly" if info["metrics_match"] else "NOT reproduced: " + ", ".join(info["differ"])
    print(printable(f"draw {args.draw}, {args.controller}: {result.status}; stored metrics {match}"))
    print(printable(f"wrote {out.path}/: scenario.toml, run.csv, errors, voltages, path (.png, .pdf), summary.json"))
    return 0 if result.status == "ok" else 3
