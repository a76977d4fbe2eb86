"""Ctrl-C and SIGTERM through the real command: each stops it with one line and status 130 or 143, leaves no
file of the run and no partial file, and the process ends without tearing down its heap.

Every child starts with SIGINT and SIGTERM at their defaults and is signalled only after its readiness mark
(tests/commands.py): these tests pass when the suite runs in the background with SIGINT ignored, and on a loaded
machine (nothing here measures time; the waits are guards against a hang).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import commands
from omniadapt.cli.outdir import REPRODUCE_FILES, SIMULATE_FILES

# The command as the console script runs it, plus an exit handler that says when Python shuts down normally: an
# interrupted command must end before that (no heap teardown), so "teardown" never follows its message.
WRAPPED = [sys.executable, "-c", "import atexit, sys; atexit.register(print, 'teardown', file=sys.stderr); "
                                 "from omniadapt.cli.main import run; run()"]
TEARDOWN = "teardown"
STOPPED = {signal.SIGINT: "omniadapt: interrupted; no file of this run was left",
           signal.SIGTERM: "omniadapt: terminated (SIGTERM); no file of this run was left"}
LONG = '[simulation]\nt_final = 3000.0\nmode = "sampled"\nbackend = "numpy"\n'
SHORT = '[simulation]\nt_final = 1.0\noutput_dt = 0.05\n'
CAMPAIGN = {"controllers": ["proposed", "oracle"], "runs": 4, "seed": 3,
            "simulation": {"t_final": 0.5, "mode": "sampled"},
            "uncertain": {"m": {"dist": "uniform", "low": 7.0, "high": 9.0}}}
EXPORT_FILES = ("oa_controller.h", "oa_controller.c", "example_main.c", "README.md")


def partial_files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")
                  if ".partial" in p.name or p.name.endswith(".tmp") or p.name.startswith(".omniadapt-probe"))


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory) -> Path:
    """A finished small campaign (for report and replay) and its file (for run)."""
    from omniadapt.campaign import parse_campaign, run_campaign, write_report

    root = tmp_path_factory.mktemp("signals")
    (root / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    run_campaign(parse_campaign(CAMPAIGN), root / "done", progress=False).close()
    write_report(root / "done")
    return root


def _stop_after_ready(args: list[str], cwd: Path, signum: int, delay: float, wait_for: Path | None = None):
    """Start the wrapped command, wait for its mark (and ``wait_for``), ``delay`` s more (where the signal lands
    varies; nothing asserted depends on it), send ``signum``; return (status, stdout, stderr lines, sent)."""
    proc, ready = commands.start(args, cwd, python=WRAPPED)
    sent = commands.wait_for(proc, ready, *([wait_for] if wait_for else []))
    if sent:
        time.sleep(delay)
        sent = proc.poll() is None
        if sent:
            proc.send_signal(signum)
    code, out, err = commands.finish(proc)
    return code, out, [ln for ln in err.splitlines() if ln.strip()], sent


def test_sigterm_during_a_run_is_a_ctrl_c_exit_143_one_line_no_file(tmp_path):
    """What `timeout`, systemd and batch schedulers send: the same roll-back as Ctrl-C, status 143, one line; and
    the process ends without Python's shutdown (no "teardown" from its exit handler)."""
    (tmp_path / "long.toml").write_text(LONG)
    code, _, err, sent = _stop_after_ready(["simulate", "long.toml", "--out", "o"], tmp_path, signal.SIGTERM, 0.5,
                                           wait_for=tmp_path / "o")
    assert sent, err
    assert (code, err) == (143, [STOPPED[signal.SIGTERM]])
    assert not (tmp_path / "o").exists()  # the folder it made is gone again


def test_ctrl_c_ends_the_process_without_tearing_down_the_heap(tmp_path):
    (tmp_path / "long.toml").write_text(LONG)
    code, _, err, sent = _stop_after_ready(["simulate", "long.toml", "--out", "o"], tmp_path, signal.SIGINT, 0.5,
                                           wait_for=tmp_path / "o")
    assert sent and (code, err) == (130, [STOPPED[signal.SIGINT]])  # no "teardown": os._exit after flushing


def test_an_ignored_ctrl_c_stays_ignored_and_sigterm_still_stops(tmp_path):
    """Started with SIGINT ignored (`nohup`, a background job), the command keeps ignoring it (whoever ignored
    it means it) and still honours SIGTERM."""
    (tmp_path / "long.toml").write_text(LONG)
    ready = tmp_path / "ready"

    def ignore_ctrl_c():
        commands.default_signals()
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([sys.executable, "-m", "omniadapt", "simulate", "long.toml", "--out", "o"],
                            cwd=tmp_path, env={**commands.ENV, "OMNIADAPT_READY_FILE": str(ready)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ignore_ctrl_c)
    assert commands.wait_for(proc, ready, tmp_path / "o")
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGTERM)  # signals arrive in order: had SIGINT stopped it, the line would say so
    code, _, err = commands.finish(proc)
    assert (code, err.splitlines()) == (143, [STOPPED[signal.SIGTERM]])
    assert not (tmp_path / "o").exists()


def test_a_signal_during_pythons_shutdown_ends_it_at_once_with_the_commands_status(tmp_path):
    """After the command returned, Python's shutdown (garbage collection of Numba's and Matplotlib's objects)
    took seconds: a Ctrl-C or SIGTERM then ends the process at once, with the status the command returned and
    without a traceback. An exit handler sends the signal and then would wait 60 s."""
    code = ("import atexit, os, signal, sys, time\n"
            "from omniadapt.cli import main as m\n"
            "signum = int(sys.argv[1])\n"
            "atexit.register(lambda: (os.kill(os.getpid(), signum), time.sleep(60)))\n"
            "sys.argv[1:] = ['model']\n"
            "m.run()\n")
    for signum in (signal.SIGINT, signal.SIGTERM):
        done = subprocess.run([sys.executable, "-c", code, str(int(signum))], cwd=tmp_path, env=commands.ENV,
                              capture_output=True, text=True, timeout=commands.HANG,
                              preexec_fn=commands.default_signals)
        assert done.returncode == 0, (signum, done.returncode, done.stderr)  # not 130, not killed by SIGTERM
        assert done.stderr == "" and "Section IV robot" in done.stdout, done.stderr


def test_sigterm_stops_a_campaign_at_once_with_whole_chunks_and_the_resume_command(tmp_path):
    import sqlite3

    (tmp_path / "c.toml").write_text(tomli_w.dumps({**CAMPAIGN, "runs": 400, "simulation": {
        "t_final": 2.0, "mode": "sampled"}}))
    store = tmp_path / "c" / "campaign.sqlite"

    def stored() -> int:
        try:
            with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=1.0) as con:
                return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:  # not created yet
            return 0

    proc, ready = commands.start(["campaign", "run", "c.toml", "--out", "c", "--chunk", "4"], tmp_path,
                                 python=WRAPPED)
    assert commands.wait_for(proc, ready)
    deadline = time.monotonic() + commands.HANG
    while stored() < 4 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    code, _, err = commands.finish(proc)
    lines = err.splitlines()
    assert code == 143 and len(lines) == 1, err
    assert lines[0].startswith("omniadapt: terminated (SIGTERM); every committed chunk is kept. resume with: "
                               "omniadapt campaign run c.toml --out c --resume --chunk 4"), err
    assert 4 <= stored() < 800 and stored() % 4 == 0  # whole chunks only
    assert partial_files(tmp_path) == []
    from omniadapt.campaign import open_store

    with open_store(tmp_path / "c") as kept:  # the store opens as any other, with the rows counted above
        assert len(kept.runs()) == stored()


def _expected(command: str, root: Path) -> dict[Path, tuple[str, ...]]:
    """The files each command of the fuzz writes when it completes: folder -> names."""
    return {"model": {}, "simulate": {root / "o": SIMULATE_FILES[:-2] + ("summary.json",)},
            "export-c": {root / "e": EXPORT_FILES}, "reproduce": {root / "r": REPRODUCE_FILES[:-2] + ("summary.json",)},
            "replay": {root / "p": ("scenario.toml", *SIMULATE_FILES[:-2], "summary.json")},
            "report": {root / "done": ("report.html", "summary.json")},
            "run": {root / "c": ("campaign.sqlite", "report.html", "summary.json")}}[command]


def test_signals_at_varied_points_of_every_command(campaign_dir):
    """Fuzz: each command once, SIGINT or SIGTERM at a random point after its mark, all at once (so the test
    takes the time of the slowest). Whatever the point, the outcome is one of two: stopped (status 130 or 143,
    the command's own last line, none of its files) or finished before the signal (all of them), and never a
    traceback, a partial file, or Python's shutdown after the message."""
    seed = int.from_bytes(os.urandom(4), "little")  # printed on failure: the points are random
    rng = np.random.default_rng(seed)
    root = campaign_dir
    (root / "s.toml").write_text(SHORT)
    jobs = {"model": (["model"], 2.0), "simulate": (["simulate", "s.toml", "--out", "o"], 4.0),
            "export-c": (["export-c", "--out", "e"], 2.0), "reproduce": (["reproduce", "--out", "r"], 3.0),
            "replay": (["campaign", "replay", "done", "--draw", "1", "--controller", "oracle", "--out", "p"], 4.0),
            "report": (["campaign", "report", "done"], 6.0), "run": (["campaign", "run", "c.toml", "--out", "c"], 8.0)}
    signums = {name: (signal.SIGINT, signal.SIGTERM)[i % 2 ^ seed % 2] for i, name in enumerate(jobs)}
    delays = {name: float(rng.uniform(0.0, span)) for name, (_, span) in jobs.items()}
    started = {name: commands.start(args, root, python=WRAPPED) for name, (args, _) in jobs.items()}
    try:
        _signal_when_due(started, signums, delays, seed, root)
    finally:
        for proc, _ in started.values():
            if proc.poll() is None:
                proc.kill()
                proc.communicate()


def _signal_when_due(started: dict, signums: dict, delays: dict, seed: int, root: Path) -> None:
    """Send each command its signal once its delay after its mark has passed, then judge every outcome."""
    ready_at: dict[str, float] = {}
    sent: dict[str, bool] = {}
    deadline = time.monotonic() + commands.HANG
    while len(sent) < len(started) and time.monotonic() < deadline:
        for name, (proc, ready) in started.items():
            if name in sent:
                continue
            if name not in ready_at and ready.exists():
                ready_at[name] = time.monotonic()
            if proc.poll() is not None:
                sent[name] = False
            elif name in ready_at and time.monotonic() >= ready_at[name] + delays[name]:
                proc.send_signal(signums[name])
                sent[name] = True
        time.sleep(0.005)
    for name, (proc, _) in started.items():
        code, out, err = commands.finish(proc)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        case = (name, signums[name].name, round(delays[name], 3), seed, code, err[-3000:])
        assert "Traceback" not in err, case
        files = _expected(name, root)
        if code == 0 or (TEARDOWN in lines and code == -signums[name]):
            # finished before the signal, or during Python's shutdown: it then ended at once, with the command's
            # status, or killed by the signal once Python had put the default dispositions back, at its very end
            assert set(lines) <= {TEARDOWN}, case
            for folder, names in files.items():
                assert all((folder / n).is_file() for n in names), case
        else:
            assert sent.get(name) and code == 128 + signums[name], case
            assert TEARDOWN not in lines, case  # ended before Python's shutdown
            if name == "run":  # a campaign keeps its committed chunks and says how to resume
                assert "resume with: " in lines[-1] or lines == [STOPPED[signums[name]]], case
            elif name == "report":
                assert lines[-1].endswith("again") or lines == [STOPPED[signums[name]]], case
            else:
                assert lines == [STOPPED[signums[name]]], case
                for folder in files:
                    assert not folder.exists() or not [p for p in folder.iterdir()], case
        assert partial_files(root) == [], case
