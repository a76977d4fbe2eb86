"""The command line under interrupts, bad output folders, full disks and hostile files.

The CLI cases run as real subprocesses of ``python -m omniadapt``; a few rollback cases call ``main()`` in-process
with a fault injected where a subprocess could not reach.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import signal
import subprocess
import sys
import time
import weakref
from pathlib import Path

import pytest

import commands
import omniadapt
from commands import ENV
from omniadapt.cli import outdir
from omniadapt.cli.main import main
from omniadapt.cli.outdir import OWN_FILES, OutputError, OutputFolder

SHORT = '[simulation]\nt_final = 1.0\noutput_dt = 0.05\n'


def cli(*args: str, cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "omniadapt", *args], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=300, **kw)


def one_line_error(proc: subprocess.CompletedProcess, code: int = 2) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def leftovers(folder: Path) -> list[str]:
    """Files of a run, finished or not (temporary ones start with a dot)."""
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


# --- Ctrl-C ------------------------------------------------------------------------------------------------------

def _interrupt_after_start(tmp_path: Path, scenario: str, wait_for: str | None = "", delay: float = 2.0):
    """Start `simulate` on a long run, SIGINT it `delay` s after its output folder appears (the folder is made
    just before the simulation starts, so interpreter start-up and imports do not eat into the delay), or
    `delay` s after the command's handler is in place if `wait_for` is None (NumPy, SciPy, Numba still
    import then). The delay only varies where the signal lands: what is asserted holds for any delay."""
    (tmp_path / "long.toml").write_text(scenario)
    proc, ready = commands.start(["simulate", "long.toml", "--out", "o"], tmp_path,
                                 env={"PYTHONFAULTHANDLER": "1"})
    try:
        marks = [ready] if wait_for is None else [ready, tmp_path / "o" / wait_for]
        assert commands.wait_for(proc, *marks), f"the run ended before the interrupt: {proc.stderr.read()}"
        time.sleep(delay)
        assert proc.poll() is None, f"the run ended before the interrupt: {proc.stderr.read()}"
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=2.0)  # the acceptance: stopped within 2 s of Ctrl-C
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)  # faulthandler prints where every thread was
            _, err = proc.communicate(timeout=30)
            pytest.fail(f"still running 2 s after SIGINT; where it was:\n{err[-6000:]}")
        return proc.returncode, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


LONG_NUMPY = '[simulation]\nt_final = 3000.0\nmode = "sampled"\nbackend = "numpy"\n'
# The oracle does not drift or diverge, so the compiled loop would run for minutes: 1e8 samples.
LONG_NUMBA = ('[controller]\nkind = "oracle"\n[simulation]\nt_final = 100000.0\noutput_dt = 100.0\n'
              'mode = "sampled"\nbackend = "numba"\n')


@pytest.mark.parametrize("scenario", [
    pytest.param(LONG_NUMPY, id="numpy"),
    pytest.param(LONG_NUMBA, id="numba"),  # the compiled loop runs in chunks, so SIGINT is seen between them
])
def test_sigint_during_a_long_run_exits_130_with_one_line_and_no_files(tmp_path, scenario):
    code, err = _interrupt_after_start(tmp_path, scenario)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.strip().splitlines() == ["omniadapt: interrupted; no file of this run was left"]
    assert leftovers(tmp_path / "o") == []  # the folder it made is gone again


def test_the_lazy_package_still_serves_its_subpackages_and_names():
    """`import omniadapt` imports nothing heavy now, but `omniadapt.model`, `omniadapt.campaign.run_campaign` and
    the top-level names work as they did, in a fresh interpreter."""
    code = ("import sys, omniadapt as o; assert 'numba' not in sys.modules; "
            "print(o.model.paper_robot().physics.m, o.campaign.run_campaign.__name__, o.simulate.__name__); "
            "o.nothing_of_the_kind")
    done = subprocess.run([sys.executable, "-c", code], env=ENV, preexec_fn=commands.default_signals,
                          capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["8.0", "run_campaign", "simulate"], done.stderr
    assert "AttributeError: module 'omniadapt' has no attribute 'nothing_of_the_kind'" in done.stderr


def test_simulate_and_reproduce_do_not_import_scipys_pybind11_modules():
    """A Ctrl-C while one of SciPy's pybind11 modules (scipy.optimize's HiGHS, pulled in by scipy.interpolate and
    scipy.integrate) imports can crash Python at exit ("PyThreadState_Get ... finalizing", status -6: seen once
    in 25 interrupted reproduce runs under load). The paper's run, sampled and continuous, needs none of them."""
    code = ("import sys; from omniadapt.cli import main, reproduce; from omniadapt.scenario import load_scenario; "
            "from omniadapt.simulation import simulate; from omniadapt.model import paper_robot; "
            "from omniadapt.controllers import paper_controller; "
            "from omniadapt.references import PAPER_INITIAL_STATE, paper_reference; "
            "[simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.5, mode=m) "
            "for m in ('sampled', 'continuous')]; "
            "print(sorted(m for m in sys.modules if m.startswith(('scipy.optimize', 'scipy.interpolate', "
            "'scipy.integrate'))))")
    done = subprocess.run([sys.executable, "-c", code], env=ENV, preexec_fn=commands.default_signals,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("delay", [0.0, 0.15, 0.4, 0.8])
def test_sigint_while_the_command_still_imports_exits_130_with_one_line(tmp_path, delay):
    """Ctrl-C in the first second after the handler is in place, while NumPy, SciPy and Numba load: one line and
    status 130 (import omniadapt is lazy, so the imports happen under the command's handler; the process then
    ends at once, so CPython's exit never sees the KeyboardInterrupt that once left C code during an import)."""
    code, err = _interrupt_after_start(tmp_path, LONG_NUMBA, wait_for=None, delay=delay)
    assert code == 130, err
    assert err.strip().splitlines() == ["omniadapt: interrupted; no file of this run was left"], err
    assert leftovers(tmp_path / "o") == []


def test_sigint_during_reproduce_rolls_back_the_files_already_written(tmp_path):
    """reproduce writes each controller's CSV as soon as its run ends: Ctrl-C after the first must take it back."""
    proc, _ = commands.start(["reproduce", "--out", "r"], tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not (tmp_path / "r" / "proposed.csv").exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None and (tmp_path / "r" / "proposed.csv").exists()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert leftovers(tmp_path / "r") == []


def _lose_a_ctrl_c_in_a_callback() -> None:
    """Raise KeyboardInterrupt where Python drops it: SIGINT handled inside a weakref callback."""
    class Lost:
        pass

    lost = Lost()
    keep = weakref.ref(lost, lambda _: signal.raise_signal(signal.SIGINT))  # raise_signal runs the handler now
    del lost
    assert keep() is None


def _plant(kind: str):
    from omniadapt.model import paper_robot

    if kind != "mujoco":
        return paper_robot()
    pytest.importorskip("mujoco")
    from omniadapt.plants.mujoco import MujocoPlant

    return MujocoPlant(paper_robot())


@pytest.mark.parametrize("mode, backend, plant", [
    ("sampled", "numpy", "analytic"), ("continuous", "numpy", "analytic"), ("sampled", "numba", "analytic"),
    ("continuous", "numba", "analytic"), ("sampled", "numpy", "mujoco"), ("sampled", "auto", "mujoco"),
    ("batch", "numba", "analytic"),
])
def test_a_ctrl_c_python_lost_still_stops_each_simulation_loop(capsys, ctrl_c, mode, backend, plant):
    """Python loses a KeyboardInterrupt raised in a weakref callback (or in C code that clears errors: both were
    seen while NumPy and Numba import, and the run then carried on for minutes). Under the command's handler the
    interrupt is recorded, and every simulation loop raises it again at its next chunk; nothing is printed."""
    from omniadapt._interrupt import catching
    from omniadapt.controllers import paper_controller
    from omniadapt.references import PAPER_INITIAL_STATE, paper_reference
    from omniadapt.simulation import simulate, simulate_batch

    robot = _plant(plant)
    with catching():
        _lose_a_ctrl_c_in_a_callback()
        with pytest.raises(KeyboardInterrupt):
            if mode == "batch":
                simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 5.0, n_runs=2)
            else:
                simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 5.0, mode=mode,
                         backend=backend)
    assert "KeyboardInterrupt" not in capsys.readouterr().err  # the unraisable hook dropped the printout
    # Outside catching() nothing is recorded: the same run now ends.
    assert simulate(_plant("analytic"), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.1,
                    backend=backend if mode != "batch" else "numba").status == "ok"


def _catching_lines() -> list[int]:
    """The lines of catching() from its set-up on (after `try:`), except the first lines of its `finally`, up to
    the inner `try:` (no call precedes them, so no signal handler can run there)."""
    import inspect

    from omniadapt._interrupt import catching

    code = catching.__wrapped__.__code__
    src, first = inspect.getsourcelines(code)
    lines = {ln for _, _, ln in code.co_lines() if ln is not None}
    text = {first + i: ln.strip() for i, ln in enumerate(src)}
    start = next(n for n, t in text.items() if t.startswith("try:"))
    after = next(n for n, t in text.items() if t == "finally:")
    inner = next(n for n, t in text.items() if n > after and t.startswith("try:"))
    return sorted(n for n in lines if n > start and not after < n <= inner)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the lost Ctrl-C outside catching()
def test_a_second_ctrl_c_anywhere_in_catching_leaves_no_stale_record(ctrl_c):
    """A Ctrl-C raised at any line of catching()'s set-up or clean-up (as a second Ctrl-C would be) still
    leaves the SIGINT handler and the unraisable hook as they were, and nothing recorded: a later run of the same
    process (a library user, a second main()) is not stopped."""
    from omniadapt._interrupt import catching, checkpoint

    code = catching.__wrapped__.__code__
    interrupted = []
    for line in _catching_lines():
        fired = []

        def tracer(frame, event, arg, line=line, fired=fired):
            if frame.f_code is not code:
                return None

            def local(frame, event, arg):
                if event == "line" and frame.f_lineno == line and not fired:
                    fired.append(line)
                    raise KeyboardInterrupt  # what the handler in place does when a Ctrl-C arrives here
                return local
            return local

        handler, hook = signal.getsignal(signal.SIGINT), sys.unraisablehook
        sys.settrace(tracer)
        try:
            with catching():
                signal.raise_signal(signal.SIGINT)  # the first Ctrl-C: recorded, and the block unwinds
        except KeyboardInterrupt:
            pass
        finally:
            sys.settrace(None)
        interrupted += fired  # (the last line runs only after such an interrupt)
        assert signal.getsignal(signal.SIGINT) is handler and sys.unraisablehook is hook, line
        _lose_a_ctrl_c_in_a_callback()  # outside catching(): must not be recorded either
        checkpoint()  # raises if a record was left
    assert len(interrupted) >= 8, interrupted


def test_a_second_ctrl_c_inside_the_first_ones_handler_does_not_deadlock():
    """The handler runs on top of whatever the main thread did, and a second Ctrl-C can land inside it. (It used
    to call threading.Event.set, whose lock is not reentrant: a second handler run inside it waited for ever.) In
    a subprocess with a time-out, the second SIGINT is raised at the k-th line run by anything the handler calls,
    for each k until the handler runs no further line."""
    code = """if True:
        import signal, sys
        from omniadapt import _interrupt
        from omniadapt._interrupt import catching
        def in_handler(frame):
            while frame is not None and frame.f_code is not _interrupt._handler.__code__:
                frame = frame.f_back
            return frame is not None
        for k in range(1, 50):
            seen = []
            def tracer(frame, event, arg):
                if not in_handler(frame.f_back):
                    return None
                def local(frame, event, arg):
                    if event == "line":
                        seen.append(1)
                        if len(seen) == k:
                            signal.raise_signal(signal.SIGINT)  # the second Ctrl-C: its handler runs now
                    return local
                return local
            try:
                with catching():
                    sys.settrace(tracer)
                    signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt:
                sys.settrace(None)
            if len(seen) < k:
                break
        print("stopped every time")
    """
    done = subprocess.run([sys.executable, "-c", code], env=ENV, preexec_fn=commands.default_signals,
                          capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "stopped every time", done.stderr


def test_a_ctrl_c_that_c_code_turned_into_another_error_is_still_an_interrupt(monkeypatch, capsys, ctrl_c):
    """A pybind11 module whose import is interrupted raises ImportError("initialization failed") from the
    KeyboardInterrupt (seen under load: SciPy's _highspy, a traceback and exit 1). After a Ctrl-C, whatever error
    leaves the command is the interrupt: status 130, the one line. Without a Ctrl-C, errors are unchanged."""
    from omniadapt.cli import main as cli_main

    def interrupted_import(_):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt as exc:  # what the extension's init does with it
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(cli_main, "_model", interrupted_import)
    assert cli_main.main(["model"]) == 130
    assert capsys.readouterr().err.splitlines() == ["omniadapt: interrupted; no file of this run was left"]

    def broken(_):
        raise ImportError("initialization failed")

    monkeypatch.setattr(cli_main, "_model", broken)
    with pytest.raises(ImportError):
        cli_main.main(["model"])


def test_a_ctrl_c_while_main_imports_its_own_modules_exits_130_with_one_line():
    """main() imports its error classes (the output folder's module takes ~6 ms, with hashlib) under the handler
    too: a Ctrl-C there (seen once in 25 tries under load) is the one line and 130, not a traceback."""
    code = """if True:
        import sys
        from omniadapt.cli.main import main
        class Interrupt:  # a Ctrl-C landing while omniadapt.cli.outdir imports
            def find_spec(self, name, path=None, target=None):
                if name == "omniadapt.cli.outdir":
                    raise KeyboardInterrupt
        sys.meta_path.insert(0, Interrupt())
        sys.exit(main(["model"]))
    """
    done = subprocess.run([sys.executable, "-c", code], env=ENV, preexec_fn=commands.default_signals,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 130, done.stderr
    assert done.stderr.splitlines() == ["omniadapt: interrupted; no file of this run was left"]


def test_export_c_leaves_all_its_new_files_or_none_when_interrupted(tmp_path, monkeypatch, ctrl_c):
    """export-c renames its four files with Ctrl-C held off: a Ctrl-C between two renames is ignored (all the
    new files, and the command ends); one while the temporary files are written leaves none, and no temporary."""
    from omniadapt._interrupt import catching
    from omniadapt.controllers import paper_controller
    from omniadapt.export import export_c, generate

    names = sorted(generate.generate_c(paper_controller()))
    real_rename, real_create = generate.replace_durably, generate.create_new

    def rename_then_ctrl_c(tmp, path):
        real_rename(tmp, path)
        signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(generate, "replace_durably", rename_then_ctrl_c)
    with catching():
        try:
            export_c(paper_controller(), tmp_path / "renamed")
        except KeyboardInterrupt:  # not out of the test: pytest would stop the whole session
            pytest.fail(f"a Ctrl-C between two renames cut them short: {leftovers(tmp_path / 'renamed')}")
    assert leftovers(tmp_path / "renamed") == names

    made = []

    def ctrl_c_at_the_third(path):
        made.append(1)
        if len(made) == 3:
            signal.raise_signal(signal.SIGINT)
        return real_create(path)

    monkeypatch.setattr(generate, "create_new", ctrl_c_at_the_third)
    with catching(), pytest.raises(KeyboardInterrupt):
        export_c(paper_controller(), tmp_path / "written")
    assert leftovers(tmp_path / "written") == []


def test_ctrl_c_while_writing_leaves_nothing(tmp_path, monkeypatch, ctrl_c):
    """KeyboardInterrupt between two output files (after run.csv, in the figures): everything is taken back."""
    from omniadapt.cli import output

    (tmp_path / "s.toml").write_text(SHORT)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "notes.txt").write_text("mine")
    calls = []

    def interrupted(out, fig, stem):
        calls.append(stem)
        if len(calls) == 2:
            raise KeyboardInterrupt
        out.write(f"{stem}.png", lambda p: fig.savefig(p, format="png"))

    monkeypatch.setattr(output, "save_figure", interrupted)
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "s.toml", "--out", "o"]) == 130
    assert leftovers(tmp_path / "o") == ["notes.txt"]  # run.csv and errors.png rolled back, the user's file kept
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored after main()


# --- output folders ----------------------------------------------------------------------------------------------

def test_an_earlier_run_is_refused_and_overwrite_clears_only_omniadapts_files(tmp_path):
    (tmp_path / "s.toml").write_text(SHORT)
    o = tmp_path / "o"
    o.mkdir()
    for name in ("run.gif", "run.csv", "summary.json", "fig3.png", "proposed.csv", ".run-x1y2.partial.csv"):
        (o / name).write_text("stale")  # an earlier simulate, reproduce and killed run all in one folder
    (o / "notes.txt").write_text("mine")
    line = one_line_error(cli("simulate", "s.toml", "--out", "o", cwd=tmp_path))
    assert "holds an earlier run" in line and "--overwrite" in line
    assert (o / "run.gif").read_text() == "stale"  # refused: nothing touched
    proc = cli("simulate", "s.toml", "--out", "o", "--overwrite", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    names = leftovers(o)
    assert "run.gif" not in names and "fig3.png" not in names and "proposed.csv" not in names
    assert not [n for n in names if n.startswith(".")]
    assert (o / "notes.txt").read_text() == "mine"
    assert (o / "run.csv").read_text().startswith("t,") and json.loads((o / "summary.json").read_text())["result"]
    assert (o / "run.csv").stat().st_mode & 0o777 == 0o666 & ~_umask()  # as open() would make it, not 0600


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize(("out", "message"), [
    ("", "--out '': give a folder name"),
    ("s.toml", "--out s.toml: is a file, not a folder"),
], ids=["empty", "a-file"])
def test_unusable_out_is_reported_before_the_simulation(tmp_path, out, message):
    # The scenario's simulation would fail with its own message ("method"): the --out message proves the order.
    (tmp_path / "s.toml").write_text('[simulation]\nt_final = 1.0\nmethod = "nope"\n')
    line = one_line_error(cli("simulate", "s.toml", "--out", out, cwd=tmp_path))
    assert message in line and "method" not in line
    assert leftovers(tmp_path) == ["s.toml"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder anyway")
def test_read_only_out_is_reported_before_the_simulation(tmp_path):
    (tmp_path / "s.toml").write_text('[simulation]\nt_final = 1.0\nmethod = "nope"\n')
    (tmp_path / "ro").mkdir(mode=0o500)
    line = one_line_error(cli("simulate", "s.toml", "--out", "ro", cwd=tmp_path))
    assert "--out ro: cannot write there" in line


def test_output_folder_unit_rules(tmp_path):
    with pytest.raises(OutputError, match="give a folder name"):
        OutputFolder("")
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="f/sub: cannot create the folder"):
        OutputFolder(tmp_path / "f" / "sub")
    folder = OutputFolder(tmp_path / "new" / "deep")
    assert folder.created and (tmp_path / "new" / "deep").is_dir()

    def broken(path):
        path.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputError, match=r"cannot write .*deep/run.csv: No space left on device"):
        folder.write("run.csv", broken)
    assert leftovers(folder.path) == []  # the temporary file is gone, no run.csv appeared
    folder.write("run.csv", lambda p: p.write_text("whole"))
    folder.rollback()
    assert not folder.path.exists()  # created by this run and empty again: removed
    assert set(outdir.SIMULATE_FILES) | set(outdir.REPRODUCE_FILES) | set(outdir.REPRODUCE_MUJOCO_FILES) == set(
        OWN_FILES)


def test_reproduce_file_names_are_known_to_overwrite():
    from omniadapt.cli.reproduce import section4_controllers
    from omniadapt.model import paper_robot

    assert tuple(section4_controllers(paper_robot())) == outdir.SECTION4_NAMES


# --- full disk ---------------------------------------------------------------------------------------------------

def _limit_file_size():  # in the child: files beyond 20 kB fail with EFBIG, as a full disk fails with ENOSPC
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


def test_a_write_cut_short_by_the_kernel_exits_2_naming_the_file(tmp_path):
    (tmp_path / "s.toml").write_text(SHORT.replace("output_dt = 0.05", "output_dt = 0.001"))  # run.csv ~ 60 kB
    line = one_line_error(cli("simulate", "s.toml", "--out", "o", cwd=tmp_path, preexec_fn=_limit_file_size))
    assert "cannot write o/run.csv: File too large" in line
    assert leftovers(tmp_path / "o") == []


ENOSPC_RUN = """
import errno, os, sys
import omniadapt.simulation.result as result

def full_disk(self, path):
    with open(path, "w") as fh:
        fh.write("t,x\\n0.0,")  # part of the file reaches the disk, then the disk is full
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

result.SimResult.to_csv = full_disk
from omniadapt.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_full_disk_exits_2_naming_the_file_and_leaves_no_partial_file(tmp_path):
    (tmp_path / "s.toml").write_text(SHORT)
    (tmp_path / "o").mkdir()
    proc = subprocess.run([sys.executable, "-c", ENOSPC_RUN, "simulate", "s.toml", "--out", "o"], cwd=tmp_path,
                          env=ENV, capture_output=True, text=True, timeout=300)
    line = one_line_error(proc)
    assert line == "omniadapt: error: cannot write o/run.csv: No space left on device"
    assert leftovers(tmp_path / "o") == []


# --- hostile scenario files through the real command ------------------------------------------------------------

@pytest.mark.parametrize(("content", "message"), [
    (None, "/dev/zero: is a character device, not a regular file"),  # endless: no file but a regular one is read
    ("[simulation]\nt_final = 1.0\n".encode("utf-16"), "is UTF-16 text"),
    (b"[robot]\npreset = 'paper'\nm = " + b"9" * 400, "[robot] m = <an integer of 400 digits>: too large"),
    (b"[simulation]\nx0 = " + b"[" * 1000 + b"]" * 1000, "nested 1000 deep"),
], ids=["dev-zero", "utf-16", "400-digit-m", "nested-1000"])  # binary and more: test_hostile_input, in-process
def test_hostile_scenario_files_exit_2_with_one_line(tmp_path, content, message):
    path = "/dev/zero"
    if content is not None:
        (tmp_path / "s.toml").write_bytes(content)
        path = "s.toml"
    line = one_line_error(cli("simulate", path, "--out", "o", cwd=tmp_path))
    assert message in line
    assert not (tmp_path / "o").exists()


# --- status and summary ------------------------------------------------------------------------------------------

def test_any_status_but_ok_exits_3(tmp_path, monkeypatch):
    import omniadapt.simulation as sim
    from omniadapt.cli import output

    real = sim.simulate
    monkeypatch.setattr(output, "save_figure", lambda out, fig, stem: None)  # figures are not the point here
    monkeypatch.setattr(sim, "simulate", lambda *a, **kw: dataclasses.replace(
        real(*a, **kw), status="lost_track", message="error beyond the bound"))
    (tmp_path / "s.toml").write_text(SHORT)
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "s.toml", "--out", "o"]) == 3
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["result"]["status"] == "lost_track"


def test_meaningless_metrics_are_null_not_zero():
    """A run that ends before its first row: no error, no peak voltage, no energy. A run shorter than its output
    step records t = 0 and t_final (how it ended): over that one interval the energy and variation are those of
    the recorded rows, never a 0 read as "no effort" when nothing was recorded."""
    import numpy as np

    from omniadapt.cli.output import metrics_row

    robot = omniadapt.paper_robot()
    ctrl = omniadapt.PureAdaptiveLinearizing(robot.geometry, omniadapt.paper_gains(a_hat0=np.zeros(3)))
    res = omniadapt.simulate(robot, ctrl, omniadapt.paper_reference(), omniadapt.PAPER_INITIAL_STATE, 1.0)
    assert res.status == "diverged" and len(res.t) == 0
    row = metrics_row(res)
    for key in ("final_error", "max_abs_voltage", "control_energy", "total_variation", "settling_time"):
        assert row[key] is None, key
    assert row["rms_error"] == [None, None, None]
    one = omniadapt.simulate(robot, omniadapt.paper_controller(), omniadapt.paper_reference(),
                             omniadapt.PAPER_INITIAL_STATE, 0.005, output_dt=0.01)
    assert one.t.tolist() == [0.0, 0.005]
    row = metrics_row(one)
    assert row["max_abs_voltage"] > 0 and row["final_error"] > 0
    assert row["control_energy"] > 0 and row["total_variation"] is not None
