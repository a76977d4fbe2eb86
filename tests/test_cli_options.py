"""Hostile command-line options and paths: every request bounded before it starts, every refusal one printable
line that names the option, the bound and how to proceed; what each command's help promises; the tables."""

from __future__ import annotations

import errno
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import commands
from omniadapt.cli.main import main

CAMPAIGN = {"controllers": ["proposed", "oracle"], "runs": 2, "seed": 5,
            "simulation": {"t_final": 0.2, "mode": "sampled"},
            "uncertain": {"m": {"dist": "uniform", "low": 7.0, "high": 9.0}}}
SHORT = '[simulation]\nt_final = 0.5\noutput_dt = 0.05\n'
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def place(tmp_path_factory) -> Path:
    """A folder with a campaign file, its finished store (done/), a scenario and a plain file (a bad --out)."""
    from omniadapt.campaign import parse_campaign, run_campaign

    root = tmp_path_factory.mktemp("options")
    (root / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    (root / "s.toml").write_text(SHORT)
    (root / "afile").write_text("mine")
    run_campaign(parse_campaign(CAMPAIGN), root / "done", progress=False).close()
    return root


def error_line(capsys, argv: list[str]) -> str:
    """The command's refusal: status 2, no traceback, and its last stderr line (argparse's own errors print the
    usage first)."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err
    line = err.splitlines()[-1]
    assert line.startswith("omniadapt: error: ") and line.isprintable() and len(line) < 400, line
    return line


# Integers of every size (a 400-digit one must not be spelled out), and any text at all.
VALUES = st.one_of(st.integers(), st.integers(min_value=-10**400, max_value=10**400).map(str),
                   st.integers().map(str), st.text(max_size=30))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=VALUES)
def test_fuzz_integer_options_get_one_bounded_line(place, capsys, monkeypatch, value):
    """--frames, --chunk and --draw with any value: refused with one short printable line naming the option,
    or accepted, and then the next check (a missing scenario, a file as --out) refuses: nothing ever runs."""
    monkeypatch.chdir(place)
    text = str(value)
    cases = {"--frames": (["simulate", "missing.toml", "--out", "o", f"--frames={text}"], 2, 600),
             "--chunk": (["campaign", "run", "c.toml", "--out", "afile", f"--chunk={text}"], 1, 100_000),
             "--draw": (["campaign", "replay", "done", f"--draw={text}", "--controller", "oracle", "--out", "afile"],
                        0, CAMPAIGN["runs"] - 1)}
    for option, (argv, low, high) in cases.items():
        line = error_line(capsys, argv)
        try:
            number = int(text)
        except ValueError:
            assert "invalid int value" in line, line
            continue
        if low <= number <= high:  # accepted: the next check speaks
            assert "no such file" in line or "is a file, not a folder" in line, line
        else:
            assert option.lstrip("-") in line and f"{high:,}".replace(",", "") in line.replace(",", ""), line
            if abs(number) >= 10**25:
                assert "<an integer of" in line and "9" * 25 not in line, line


def test_frames_beyond_the_bound_says_how_long_a_gif_that_is(place, capsys, monkeypatch):
    monkeypatch.chdir(place)
    line = error_line(capsys, ["simulate", "s.toml", "--out", "o", "--animate", "--frames", "100000000"])
    assert line == ("omniadapt: error: --frames 100000000: must be from 2 to 600 (at 20 frames a second, 600 frames "
                    "are 30 s of GIF); choose fewer")
    assert not (place / "o").exists()


def test_connect_timeout_is_bounded_before_anything_waits(place, capsys, monkeypatch):
    """--connect-timeout 1e300 waited for ever for a scheduler that is not there. Beyond an hour, or not a
    positive number: refused at once, naming the option (the long ones in subprocesses, whose time-out is only a
    guard; both at once)."""
    pytest.importorskip("distributed")
    argv = ["campaign", "run", "c.toml", "--out", "ct", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
            "--connect-timeout"]
    procs = [subprocess.Popen([sys.executable, "-m", "omniadapt", *argv, value], cwd=place, env=commands.ENV,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for value in ("1e300", "3601")]
    try:
        for proc in procs:
            code, _, err = commands.finish(proc)
            assert code == 2 and err.splitlines()[-1].endswith(
                ": at most 3600 s (an hour); start the scheduler first, or check its address"), err
            assert len(err.splitlines()) == 1 and "--connect-timeout " in err, err
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    monkeypatch.chdir(place)
    for value in ("inf", "nan", "-1", "0"):
        line = error_line(capsys, [*argv, value])
        assert "--connect-timeout " in line and "must be a positive number of seconds" in line, line
    assert not (place / "ct").exists()


def test_workers_and_draw_messages_abbreviate_huge_integers(place, capsys, monkeypatch):
    monkeypatch.chdir(place)
    huge = "9" * 400
    line = error_line(capsys, ["campaign", "replay", "done", "--draw", huge, "--controller", "oracle", "--out", "r"])
    assert "draw <an integer of 400 digits>: must be a whole number from 0 to 1" in line
    pytest.importorskip("distributed")
    line = error_line(capsys, ["campaign", "run", "c.toml", "--out", "w", "--executor", "dask", "--workers", huge])
    assert "--workers <an integer of 400 digits>: must be a whole number from 1 to" in line
    assert not (place / "w").exists()


# --- paths ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["scenario", "campaign"])
def test_a_fifo_as_the_input_file_is_refused_at_once(tmp_path, kind):
    """Opening a FIFO waits for a writer, for ever; any file but a regular one is refused (in a subprocess: the
    old code blocked, and the time-out is only a guard)."""
    os.mkfifo(tmp_path / "pipe.toml")
    args = ["simulate", "pipe.toml", "--out", "o"] if kind == "scenario" else ["campaign", "run", "pipe.toml",
                                                                                "--out", "o"]
    done = subprocess.run([sys.executable, "-m", "omniadapt", *args], cwd=tmp_path, env=commands.ENV,
                          capture_output=True, text=True, timeout=commands.HANG)
    assert done.returncode == 2 and done.stderr == ("omniadapt: error: pipe.toml: is a FIFO (named pipe), not a "
                                                    "regular file; give the path of a TOML file\n"), done.stderr
    assert not (tmp_path / "o").exists()


def test_control_characters_in_paths_are_escaped_in_every_message(tmp_path, capsys, monkeypatch):
    """A newline, an escape sequence or a bidi override in a path is shown as its escape: the refusal stays one
    line and cannot recolour or rewrite the terminal; so is the "wrote" line of a finished run."""
    monkeypatch.chdir(tmp_path)
    line = error_line(capsys, ["simulate", "a\nb\x1b[31m\u202e.toml", "--out", "o"])
    assert line == "omniadapt: error: a\\nb\\x1b[31m\\u202e.toml: no such file"
    (tmp_path / "s.toml").write_text(SHORT)
    assert main(["simulate", "s.toml", "--out", "new\nline"]) == 0
    out = capsys.readouterr().out
    assert "wrote new\\nline/: run.csv" in out and "\x1b" not in out and (tmp_path / "new\nline" / "run.csv").is_file()


@pytest.mark.parametrize("command", ["simulate", "export-c", "campaign"])
def test_a_dangling_symlink_as_out_is_named_as_such(place, tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "link").symlink_to(tmp_path / "gone")
    argv = {"simulate": ["simulate", str(place / "s.toml"), "--out", "link"], "export-c": ["export-c", "--out", "link"],
            "campaign": ["campaign", "run", str(place / "c.toml"), "--out", "link"]}[command]
    line = error_line(capsys, argv)
    assert line == (f"omniadapt: error: --out link: is a symbolic link to {tmp_path / 'gone'}, which does not exist; "
                    "create that folder, remove the link, or choose another folder")
    assert not (tmp_path / "gone").exists()


@pytest.mark.parametrize("command", ["simulate", "export-c", "campaign"])
def test_a_read_only_folder_is_named_not_the_probe(place, tmp_path, capsys, monkeypatch, command):
    """On a read-only mount even removing a file that is not there fails (EROFS): the message names the folder
    and the reason, never a temporary or probe file. (Simulated for any user: root writes through chmod.)"""
    ro = tmp_path / "ro"
    ro.mkdir()
    real_open, real_unlink = os.open, os.unlink

    def refuse(call):
        def inner(path, *args, **kw):
            if str(path).startswith(str(ro) + os.sep):
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
            return call(path, *args, **kw)
        return inner

    monkeypatch.setattr(os, "open", refuse(real_open))
    monkeypatch.setattr(os, "unlink", refuse(real_unlink))
    argv = {"simulate": ["simulate", str(place / "s.toml"), "--out", str(ro)],
            "export-c": ["export-c", "--out", str(ro)],
            "campaign": ["campaign", "run", str(place / "c.toml"), "--out", str(ro)]}[command]
    line = error_line(capsys, argv)
    assert line == f"omniadapt: error: --out {ro}: cannot write there (Read-only file system)"
    assert list(ro.iterdir()) == []


# --- export-c ----------------------------------------------------------------------------------------------------

def test_export_c_refuses_an_empty_out_and_writes_nothing_here(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "README.md").write_text("my project")
    line = error_line(capsys, ["export-c", "--out", ""])
    assert line == "omniadapt: error: --out '': give a folder name (--out . is the current folder)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md"]
    assert (tmp_path / "README.md").read_text() == "my project"


def test_export_c_refuses_an_occupied_folder_unless_overwrite_and_honours_the_umask(tmp_path, capsys):
    out = tmp_path / "fw"
    out.mkdir()
    (out / "README.md").write_text("my notes")
    (out / "main.c").write_text("int main(void) { return 0; }\n")
    line = error_line(capsys, ["export-c", "--out", str(out)])
    assert "holds an earlier run (README.md); pass --overwrite to replace it" in line
    assert (out / "README.md").read_text() == "my notes"
    assert main(["export-c", "--out", str(out), "--overwrite"]) == 0
    names = ("oa_controller.h", "oa_controller.c", "example_main.c", "README.md")
    assert sorted(p.name for p in out.iterdir()) == sorted([*names, "main.c"])  # the user's main.c is kept
    mask = os.umask(0)
    os.umask(mask)
    for name in names:  # as open() makes files: 0666 less the umask, not mkstemp's private 0600
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~mask, name
    assert "oa_init" in (out / "README.md").read_text()
    assert main(["export-c", "--out", str(out)]) == 2  # the export itself is an earlier run now
    assert "holds an earlier run" in capsys.readouterr().err


def test_the_library_export_honours_the_umask(tmp_path):
    from omniadapt.controllers import paper_controller
    from omniadapt.export import export_c

    mask = os.umask(0o027)
    try:
        paths = export_c(paper_controller(), tmp_path / "lib")
    finally:
        os.umask(mask)
    assert {p.stat().st_mode & 0o777 for p in paths} == {0o640}


# --- what the commands say ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [[], ["campaign"]], ids=["omniadapt", "omniadapt campaign"])
def test_a_missing_command_prints_the_usage_and_exits_2(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: omniadapt") and err.splitlines()[-1].startswith(
        "omniadapt: error: the following arguments are required:"), err


HELPS = {  # command: (has exit status 3, has --overwrite)
    ("model",): (False, False), ("simulate",): (True, True), ("reproduce",): (True, True),
    ("campaign", "run"): (False, False), ("campaign", "report"): (False, False),
    ("campaign", "replay"): (True, True), ("export-c",): (False, True), ("tune",): (False, False),
}


@pytest.mark.parametrize("command", list(HELPS), ids=" ".join)
def test_each_help_lists_only_the_statuses_and_options_it_has(capsys, command):
    three, overwrite = HELPS[command]
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    status = text[text.index("exit status:"):]
    assert ("; 3 " in status) == three, status
    assert ("--overwrite" in text) == overwrite, text
    assert "130 interrupted (Ctrl-C), 143 terminated (SIGTERM)" in status, status


def test_the_terminal_table_has_units_and_names_the_controller_by_kind(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SHORT + '[controller]\nkind = "certainty_equivalence"\n')
    assert main(["simulate", "s.toml", "--out", "o"]) == 0
    header, rule, row = capsys.readouterr().out.splitlines()[:3]
    for column in ("diverged_at [s]", "final_error [m|rad]", "rms_error [m/m/rad]", "max_abs_voltage [V]",
                   "settling_time [s]", "control_energy [V^2 s]", "tv_per_second [V/s]", "saturation_fraction [0-1]"):
        assert column in header, header
    assert set(rule) <= {"-", " "} and row.split()[0] == "certainty_equivalence", row


def test_the_campaign_table_has_units(place, capsys):
    from omniadapt.campaign import write_report
    from omniadapt.cli.campaign import _print_summary

    write_report(place / "done")
    import json

    _print_summary(json.loads((place / "done" / "summary.json").read_text()))
    header = capsys.readouterr().out.splitlines()[0]
    assert "final p50 [m|rad]" in header and "p99 [m|rad]" in header and "success [0-1, 95% CI]" in header


def test_the_folders_the_documented_commands_write_are_git_ignored():
    """Every --out of a command in the README and docs/, the commands' default folders and the files the README's
    Python writes into the current folder: a clone that runs them stays clean."""
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    from omniadapt.cli.parser import build_parser

    text = "\n".join(p.read_text() for p in [REPO / "README.md", *(REPO / "docs").glob("*.md")])
    blocks = "\n".join(re.findall(r"```.*?\n(.*?)```", text, flags=re.S))
    outs = {m.split("/")[0] for m in re.findall(r"--out[ =]+([^\s`)\]]+)", text) if not m.isupper()
            and not m.startswith(("DIR", "OUT"))}
    outs |= set(re.findall(r"""to_csv\(["']([^"']+)["']\)""", blocks))
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    outs |= {p.get_default("out") for p in sub.choices.values() if p.get_default("out")}
    assert {"reproduce-out", "simulate-out", "motor-com", "run.csv"} <= outs, outs
    inside = [f"{name}/a-file" for name in sorted(outs)]  # a folder that does not exist yet: a file in it
    done = subprocess.run(["git", "check-ignore", "--no-index", *inside], cwd=REPO, capture_output=True, text=True)
    ignored = done.stdout.split()
    assert sorted(ignored) == sorted(inside), f"not ignored: {sorted(set(inside) - set(ignored))}"
