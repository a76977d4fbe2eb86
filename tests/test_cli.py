"""The command line through its real entry point, in temporary folders."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exports import (
    ADAPTIVE_STATES,
    STATE_NAMES,
    assert_csv_matches,
    assert_summary_matches,
    check_pdf,
    check_png,
    color_count,
    load_json,
    read_csv,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
C = ("1f77b4", "ff7f0e", "2ca02c", "d62728", "9467bd")  # Matplotlib's default line colours C0-C4
STATE_SETS = {"proposed": ADAPTIVE_STATES, "pure_adaptive": ADAPTIVE_STATES,
              "certainty_equivalence": ADAPTIVE_STATES, "oracle": (), "pid": STATE_NAMES["InverseKinematicsPID"]}


def figure_sizes() -> dict[str, tuple[float, float]]:
    """Inches of each figure the commands save, from the plotting functions themselves."""
    from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate
    from omniadapt.plots import comparison

    res = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.05)
    sizes = {kind: tuple(res.plot(kind).get_size_inches()) for kind in ("errors", "voltages", "path")}
    sizes["comparison"] = tuple(comparison({"proposed": res}).get_size_inches())
    return sizes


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
    # Each figure decodes at its figure's size (saved at 120 dpi) and shows its data lines; each PDF is one page.
    sizes = figure_sizes()
    lines = {"fig3": C[:1], "fig4": C[:3], "fig5": C[:3], "path": C[:1] + ("000000",), "comparison": C}
    for stem, kind in (("fig3", "errors"), ("fig4", "voltages"), ("fig5", "voltages"), ("path", "path"),
                       ("comparison", "comparison")):
        check_png(out / f"{stem}.png", sizes[kind], colors=lines[stem])
        check_pdf(out / f"{stem}.pdf", sizes[kind])
    # Fig. 5 marks the divergence in crimson; Fig. 3 (the proposed law, no divergence) does not.
    import matplotlib.image as mpimg

    assert color_count(mpimg.imread(out / "fig5.png"), "dc143c") > 30  # measured 99: a dashed line and its label
    assert color_count(mpimg.imread(out / "fig3.png"), "dc143c") == 0
    summary = json.loads((out / "summary.json").read_text())
    for name in ("proposed", "pure_adaptive", "certainty_equivalence", "oracle", "pid"):
        header, cols = read_csv(out / f"{name}.csv")
        assert {"t", "x", "y", "theta", "x_d", "e_x", "u1", "u_cmd3", *STATE_SETS[name]} <= set(header), name
        assert all(np.all(np.isfinite(c)) for c in cols.values())
        row = summary["controllers"][name]
        if row["status"] == "ok":  # 60 s on the 10 ms grid
            np.testing.assert_allclose(cols["t"], np.arange(6001) * 0.01, atol=1e-9)
        else:
            assert cols["t"][-1] <= row["diverged_at"]
        np.testing.assert_allclose(cols["e_x"], cols["x"] - cols["x_d"], atol=2e-9)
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
    header, cols = read_csv(tmp_path / "o" / "run.csv")
    np.testing.assert_allclose(cols["t"], np.arange(6001) * 0.01, atol=1e-9)  # the example's 60 s
    sizes = figure_sizes()
    for kind in ("errors", "voltages", "path"):
        check_png(tmp_path / "o" / f"{kind}.png", sizes[kind])
        check_pdf(tmp_path / "o" / f"{kind}.pdf", sizes[kind])


def _shortened(example: Path, folder: Path, t_final: float = 1.0) -> Path:
    """A copy of an example with t_final cut to keep the suite lean; everything else as written."""
    import re
    import tomllib

    text = example.read_text()
    short, n = re.subn(r"(?m)^t_final\s*=.*$", f"t_final = {t_final}", text)
    if n == 0:
        short = text + f"\n[simulation]\nt_final = {t_final}\n" if "[simulation]" not in text else text.replace(
            "[simulation]", f"[simulation]\nt_final = {t_final}", 1)
    a, b = tomllib.loads(text), tomllib.loads(short)
    a.setdefault("simulation", {}).pop("t_final", None)
    assert b["simulation"].pop("t_final") == t_final and a == b  # only t_final changed
    path = folder / example.name
    path.write_text(short)
    return path


EXPECTED_STATUS = {"pure_adaptive.toml": "diverged"}  # its own comment: expect "diverged" (exit 3)


@pytest.mark.parametrize("example", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_every_example_runs_through_the_cli(tmp_path, capsys, example):
    """Each file in examples/, cut to 1 s, through the command's main(): the exit status its run deserves,
    summary.json equal to the Metrics of the same scenario run here, run.csv equal to its SimResult column by
    column, and the figures decodable at their sizes."""
    from omniadapt.cli.main import main
    from omniadapt.scenario import load_scenario
    from omniadapt.simulation import simulate

    path = _shortened(example, tmp_path)
    code = main(["simulate", str(path), "--out", str(tmp_path / "o")])
    assert capsys.readouterr().err == ""
    res = simulate(**load_scenario(path).simulate_args())
    assert res.status == EXPECTED_STATUS.get(example.name, "ok")
    assert code == (0 if res.ok else 3)
    summary = load_json(tmp_path / "o" / "summary.json")
    assert summary["result"]["status"] == res.status and summary["result"]["message"] == res.message
    assert_summary_matches(summary["result"], res.metrics())
    assert summary["options"]["t_final"] == 1.0
    assert_csv_matches(tmp_path / "o" / "run.csv", res)
    sizes = figure_sizes()
    # Data lines: three error panels in C0, three voltages; a path (robot C0, reference black) only when the
    # run went somewhere (the pure law stops after 13 ms).
    lines = {"errors": C[:1], "voltages": C[:3], "path": (C[0], "000000") if res.ok else ()}
    for kind in ("errors", "voltages", "path"):
        check_png(tmp_path / "o" / f"{kind}.png", sizes[kind], colors=lines[kind])
        check_pdf(tmp_path / "o" / f"{kind}.pdf", sizes[kind])


def test_diverged_run_exits_3_and_keeps_files(tmp_path):
    proc = run("simulate", str(EXAMPLES / "pure_adaptive.toml"), "--out", "o", cwd=tmp_path)
    assert proc.returncode == 3
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["result"]["status"] == "diverged" and summary["result"]["diverged_at"] > 0


def test_animate_writes_a_gif(tmp_path):
    (tmp_path / "s.toml").write_text('robot = "paper"\n[simulation]\nt_final = 2.0\n')
    proc = run("simulate", "s.toml", "--out", "o", "--animate", "--frames", "12", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    from PIL import Image, ImageSequence

    with Image.open(tmp_path / "o" / "run.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames == 12  # --frames 12 (the run has 201 rows)
        frames = [np.asarray(f.convert("RGB"), dtype=int) for f in ImageSequence.Iterator(gif)]
    assert len({f.shape for f in frames}) == 1 and frames[0].shape[0] == frames[0].shape[1] > 100  # 5 x 5 in
    # The robot moves: consecutive frames differ, and the first from the last in many pixels.
    assert all(np.any(f != g) for f, g in zip(frames, frames[1:], strict=False))
    assert np.mean(np.any(frames[0] != frames[-1], axis=2)) > 0.002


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


def test_the_plant_line_names_a_wheel_off_the_floor():
    from omniadapt.cli.output import plant_line

    assert plant_line({}) is None  # the analytic plant has nothing to add
    calm = plant_line({"slip_max": [0.01, 0.02, 0.03], "contact_loss_fraction": [0.0, 0.0, 0.05]})
    assert calm.startswith("MuJoCo plant: slip max per wheel 0.01, 0.02, 0.03 m/s") and "model" not in calm
    lifted = plant_line({"slip_max": [0.3, 1.5, 13.4], "contact_loss_fraction": [0.018, 0.029, 0.947]})
    assert "wheel 3 is off the floor for 95 % of the run" in lifted and "does not describe this run" in lifted
