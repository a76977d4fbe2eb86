"""The command line through its real entry point, in temporary folders."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("omniadapt")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "omniadapt", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    proc = run("reproduce", "--out", "figs", cwd=out)
    return proc, out / "figs"


def test_reproduce_writes_everything(reproduced):
    proc, out = reproduced
    assert proc.returncode == 0, proc.stderr
    for stem in ("fig3", "fig4", "fig5", "path", "comparison"):
        for ext in ("png", "pdf"):
            assert (out / f"{stem}.{ext}").stat().st_size > 1000
    for name in ("proposed", "pure_adaptive", "certainty_equivalence", "oracle", "pid"):
        assert (out / f"{name}.csv").stat().st_size > 100
    summary = json.loads((out / "summary.json").read_text())
    ctrls = summary["controllers"]
    for row in ctrls.values():
        assert {"status", "diverged_at", "final_error", "rms_error", "max_abs_voltage", "settling_time",
                "control_energy"} <= set(row)
    assert ctrls["proposed"]["status"] == "ok" and ctrls["proposed"]["final_error"] < 5e-3
    assert ctrls["pure_adaptive"]["status"] == "diverged" and ctrls["pure_adaptive"]["diverged_at"] < 5.0
    assert ctrls["oracle"]["extension"] and not ctrls["proposed"]["extension"]
    finding = summary["assumptions"]["lambda0_finding (ERRATA 8)"]
    assert finding["lambda0_used"] == 0.1 and abs(finding["lambda0_bound"] - 0.0422) < 1e-4
    assert finding["adverse_states_violating_36"] > 0
    chosen = summary["assumptions"]["chosen_here (ERRATA 10, studies/SENSITIVITY.md)"]
    assert {"Gamma_a", "Gamma_theta", "theta_hat0", "a_hat0", "horizon_s", "solver"} <= set(chosen)
    assert "proposed" in proc.stdout and "pure_adaptive" in proc.stdout  # the table on the terminal
    for name in ("proposed", "pure_adaptive"):
        assert "nan" not in (out / f"{name}.csv").read_text().lower()


def test_simulate_example(tmp_path):
    proc = run("simulate", str(EXAMPLES / "large_com_offset.toml"), "--out", "o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["result"]["status"] == "ok" and summary["result"]["final_error"] < 0.01
    assert (tmp_path / "o" / "run.csv").exists() and (tmp_path / "o" / "errors.png").exists()


def test_diverged_run_exits_3_and_keeps_files(tmp_path):
    proc = run("simulate", str(EXAMPLES / "pure_adaptive.toml"), "--out", "o", cwd=tmp_path)
    assert proc.returncode == 3
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["result"]["status"] == "diverged" and summary["result"]["diverged_at"] > 0


def test_animate_writes_a_gif(tmp_path):
    (tmp_path / "s.toml").write_text('robot = "paper"\n[simulation]\nt_final = 2.0\n')
    proc = run("simulate", "s.toml", "--out", "o", "--animate", "--frames", "12", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "o" / "run.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")


BROKEN = [
    ('robot = "paper"\n[controller]\nkind = "proposed"\nepsilon = 0.1\n', "unknown key 'epsilon'"),
    ('robot = "paper"\n[controller]\nk_s = "two"\n', "k_s = 'two': must be a number"),
    ('robot = "paper"\n[controller]\nk_s = -1.0\n', "k_s = -1.0: must be > 0"),
    ('robot = "paper"\n[controller]\nkind = "mpc"\n', "kind = 'mpc': accepted: proposed"),
    ('[robot]\npreset = "paper"\nm = 0\n', "m = 0"),
    ('[robot]\nm = 8.0\n', "missing r, l"),
    ('robot = "paper"\n[reference]\nkind = "circle"\nradius = -1\n', "radius = -1"),
    ('robot = "paper"\n[simulation]\nx0 = [1, 2]\n', "x0 = \\[1, 2\\]: must list 6 numbers"),
    ('robot = "paper"\n[simulation]\nmode = "fast"\n', "mode = 'fast'"),
    ('robot = "paper"\n[simulation]\nnoise_std = [0.1, 0.1]\nmode = "sampled"\n', "needs seed"),
    ('robot = "paper"\n[simulate]\nt_final = 1\n', "unknown section or key 'simulate'"),
    ('robot = "paper"\n[simulation\n', "not valid TOML"),
    ('robot = "paper"\n[controller]\nLam = [[1, 0], [0]]\n', r"\[controller\]"),
    ('robot = "paper"\n[controller]\nkind = "pid"\nK_pose = [1, 2]\n', r"K_pose = \[1, 2\]: must be a number or"),
    ('robot = "paper"\n[reference]\nkind = "spline"\ntimes = [0, 1]\nwaypoints = [[0, 0], [1, 1]]\n',
     "waypoints"),
]


@pytest.mark.parametrize(("text", "message"), BROKEN)
def test_broken_scenarios_exit_2_with_one_message(tmp_path, text, message):
    import re

    (tmp_path / "bad.toml").write_text(text)
    proc = run("simulate", "bad.toml", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert re.search(message, proc.stderr), proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_missing_file_and_bad_arguments_exit_2(tmp_path):
    proc = run("simulate", "nope.toml", cwd=tmp_path)
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("reproduce", "--mode", "fast", cwd=tmp_path)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("frobnicate", cwd=tmp_path)
    assert proc.returncode == 2


@pytest.mark.parametrize("args", [("--help",), ("reproduce", "--help"), ("simulate", "--help"), ("model", "--help")])
def test_help(tmp_path, args):
    proc = run(*args, cwd=tmp_path)
    assert proc.returncode == 0 and "usage" in proc.stdout
    if args[0] == "simulate":
        assert "noise_std" in proc.stdout and "figure_eight" in proc.stdout


def test_model_summary(tmp_path):
    proc = run("model", cwd=tmp_path)
    assert proc.returncode == 0 and "0.0422" in proc.stdout


def test_progress_bar_only_on_a_terminal():
    import io

    from omniadapt.cli.progress import advance, stages

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        with stages(2, file=stream, delay=0.0) as bar:
            advance(bar, "a")
            advance(bar, "b")
    assert "/2" in tty.getvalue() and pipe.getvalue() == ""  # drawn (then cleared: leave=False) on a terminal only


def test_run_singular_at_start_writes_valid_json(tmp_path):
    (tmp_path / "s.toml").write_text('robot = "paper"\n[controller]\nkind = "pure_adaptive"\na_hat0 = [0, 0, 0]\n'
                                     '[simulation]\nt_final = 1.0\n')
    proc = run("simulate", "s.toml", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 3
    text = (tmp_path / "o" / "summary.json").read_text()
    assert "NaN" not in text
    summary = json.loads(text)
    assert summary["result"]["status"] == "diverged" and summary["result"]["final_error"] is None
