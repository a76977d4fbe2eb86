"""Entry point of the ``omniadapt`` command. Bad input exits with status 2 and one message, no traceback.

Ctrl-C and SIGTERM stop every command with one line and status 130 or 143, leaving no file of the run. At
start-up this module imports only what Python has loaded anyway and the handler (:mod:`omniadapt._interrupt`):
a signal that lands before :func:`main` installs it is Python's (a traceback), so the window is kept short, and
argparse, NumPy and the rest are imported under the handler.
"""

from __future__ import annotations

import os
import signal
import sys

from .._interrupt import catching, exit_status, held, honoured_signals, interrupt_for, stop_word

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (which is not cheap) at start-up
if TYPE_CHECKING:
    import argparse

MAX_FRAMES = 600  # frames of a GIF: 30 s at its 20 fps. Pillow holds every frame (~1 MB each) until it is written
#: A test hook: the path of a file that main() creates once its signal handlers are in place, so that a test
#: waits for it instead of guessing how long the start-up takes.
READY_FILE = "OMNIADAPT_READY_FILE"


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
    if not 2 <= args.frames <= MAX_FRAMES:
        from .._format import short_int

        raise _BadInput(f"--frames {short_int(args.frames)}: must be from 2 to {MAX_FRAMES} (at 20 frames a "
                        f"second, {MAX_FRAMES} frames are {MAX_FRAMES // 20} s of GIF); choose fewer")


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
    from .._format import printable
    from ..registry import controller_entry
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

        from ..plots import default_title, plot_result

        for kind in ("errors", "voltages", "path"):
            save_figure(out, plot_result(result, kind, default_title(kind, result, Path(args.scenario).name)), kind)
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
    entry = controller_entry(scenario.controller)
    print_table({entry.name if entry else type(scenario.controller).__name__: row})
    line = plant_line(result.stats.get("plant", {}))
    if line:
        print(f"\n{line}")
    print(f"wrote {printable(str(out.path))}/: run.csv, errors, voltages, path (.png, .pdf), "
          f"{'run.gif, ' * args.animate}summary.json")
    return 0 if result.status == "ok" else 3  # diverged, lost_track: any status but ok


class _BadInput(Exception):
    pass


def _stopped_line(stop: BaseException | int) -> str:
    """The last line of an interrupted command; ``stop`` is the interrupt or the signal's number."""
    if isinstance(stop, int):
        stop = interrupt_for(stop)
    return f"omniadapt: {stop_word(stop)}; no file of this run was left"


def _mark_ready() -> None:
    path = os.environ.get(READY_FILE)
    if path:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o600))


def _command(argv: list[str] | None, final: bool) -> int:
    """The command's exit status. ``final``: the process ends here if the command is interrupted (see run)."""
    opened = None  # how many output folders this process had opened before the command
    try:
        with catching():  # before the imports of NumPy and the rest: they can lose a Ctrl-C (see _interrupt)
            _mark_ready()
            from ..errors import ScenarioError  # (outdir's import takes ~6 ms: a Ctrl-C then is caught too)
            from .outdir import OutputError, folders_opened

            opened = folders_opened()
            from .parser import build_parser

            args = build_parser().parse_args(argv)
            return int(args.func(args))
    except KeyboardInterrupt as exc:
        with held():  # a second Ctrl-C must not cut the roll-back or the message short
            status = exit_status(exc)
            if opened is not None:  # also the folders that closed before the interrupt: the run is undone whole
                from .outdir import roll_back_since

                roll_back_since(opened)
            print(_stopped_line(exc), file=sys.stderr)
            if final:
                _exit(status)
        return status
    except (_BadInput, ScenarioError, OutputError) as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"{exc.strerror or exc}: {exc.filename or ''}")


def _error(message: str) -> int:
    from .._format import printable

    print(f"omniadapt: error: {printable(message)}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``) in this process and return its exit status."""
    return _command(argv, final=False)


def _exit(status: int):
    """End the process now, after flushing the output: nothing is left to roll back, and tearing down the heap
    (Numba's, LLVM's, Matplotlib's objects) took up to 17 s after a Ctrl-C on a loaded machine."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed pipe, or a write this signal cut into: there is no one left to tell
            pass
    os._exit(status)


def run():
    """The ``omniadapt`` command (the console script and ``python -m omniadapt``): :func:`main`, then exit.

    Interrupted, the process ends as soon as the run is rolled back and the message is out. Otherwise Python
    shuts down as usual, but a Ctrl-C or SIGTERM during that shutdown ends it at once with the command's status.
    """
    status = None

    def outside(signum, frame):  # before main's handler is in place, or once it is gone again
        if status is None:  # the command has not returned: whatever it wrote is taken back, as inside
            outdir = sys.modules.get(f"{__package__}.outdir")
            if outdir is not None:
                outdir.roll_back_since(0)
            os.write(2, f"{_stopped_line(signum)}\n".encode())  # not print: this may cut into one
            _exit(128 + signum)
        _exit(status)

    for signum in honoured_signals():
        signal.signal(signum, outside)
    status = _command(None, final=True)
    if status > 128:  # a command that handled its own interrupt (a campaign): nothing is left to roll back
        _exit(status)
    sys.exit(status)
