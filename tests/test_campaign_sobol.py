"""Sobol indices, stopping on confidence (--until) and boundary search over campaigns.

Campaigns here are tiny (12-s runs sampled at 5 ms, tens to hundreds of draws): seconds in all once the kernels
are compiled.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from scipy import stats

from omniadapt.campaign import (
    CampaignError,
    find_boundary,
    open_store,
    parse_campaign,
    run_campaign,
    run_until,
    sobol_indices,
    write_report,
)
from omniadapt.campaign.boundary import Probe, _search
from omniadapt.campaign.sobol import check_saltelli_runs, indices_from_outputs, saltelli_unit_design
from omniadapt.campaign.until import parse_rule, quantile_interval

pytest.importorskip("SALib")

SRC = str(Path(__file__).resolve().parents[1] / "src")
SIM = {"t_final": 12.0, "mode": "sampled", "sample_time": 0.005}

# The final error of the proposed law depends on m only: pid.kp is a gain of the PID (an [uncertain] entry needs its
# controller listed, so the PID runs too), which the proposed runs never read (and nothing is noisy), so for the
# proposed law pid.kp is irrelevant by construction.
SOBOL = {"controllers": ["proposed", "pid"], "runs": 128 * 4, "seed": 3, "save_series": "none", "simulation": SIM,
         "sampling": {"method": "saltelli"},
         "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                       "pid": {"kp": {"dist": "uniform", "low": 1.0, "high": 3.0}}}}
UNTIL = {"controllers": ["proposed"], "runs": 240, "seed": 5, "save_series": "none", "simulation": SIM,
         "sampling": {"method": "sobol"}, "uncertain": {"m": {"dist": "uniform", "low": 6.0, "high": 10.0}}}
BOUNDARY = {"controllers": ["proposed"], "runs": 12, "seed": 4, "save_series": "none",
            "simulation": {"t_final": 12.0, "mode": "sampled"},
            "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                          "sample_time": {"dist": "loguniform", "low": 0.002, "high": 0.2}}}


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _cli(args, cwd, capsys, monkeypatch):
    """The entry point in this process (a subprocess costs seconds of imports): (exit status, stdout, stderr)."""
    from omniadapt.cli.main import main

    monkeypatch.chdir(cwd)
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _rows(path: Path, where: str = "") -> list[tuple]:
    con = sqlite3.connect(f"file:{path / 'campaign.sqlite'}?mode=ro", uri=True)
    try:
        return con.execute(f"SELECT * FROM runs {where} ORDER BY draw, controller").fetchall()
    finally:
        con.close()


def _stored(root: Path) -> int:
    """Rows committed in every store under root (0 while one is being created)."""
    n = 0
    for path in root.glob("**/campaign.sqlite"):
        try:
            con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1.0)
            try:
                n += con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            finally:
                con.close()
        except sqlite3.OperationalError:
            pass
    return n


def _kill_after(args, cwd: Path, out: Path, rows: int) -> None:
    """Start the command, SIGKILL it once ``rows`` rows are committed under ``out`` (a readiness mark, no delay)."""
    proc = subprocess.Popen([sys.executable, "-m", "omniadapt", *args], cwd=cwd, env=_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while _stored(out) < rows and proc.poll() is None:
        assert time.monotonic() - t0 < 600, "no progress"
        time.sleep(0.001)
    proc.kill()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err  # killed mid-run, not finished


def _no_repeats(root: Path) -> None:
    """Every committed chunk's runs are in the store once: nothing computed twice was committed twice."""
    for path in root.glob("**/campaign.sqlite"):
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            chunk_runs = con.execute("SELECT COALESCE(SUM(runs), 0) FROM chunks").fetchone()[0]
            assert chunk_runs == con.execute("SELECT COUNT(*) FROM runs").fetchone()[0], path
        finally:
            con.close()


# ------------------------------------------------------------------------------------------------------ Sobol


def test_ishigami_indices_match_the_known_values():
    """Ishigami (a = 7, b = 0.1) through the same design and analysis code: S1 = (0.314, 0.442, 0), ST = (0.558,
    0.442, 0.244) (Saltelli et al., Global Sensitivity Analysis: The Primer, 2008, 4.8)."""
    u = saltelli_unit_design(3, 1024, seed=11)
    x = -math.pi + 2 * math.pi * u
    y = np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    res = indices_from_outputs(y, ["x1", "x2", "x3"], seed=1)
    want = {"x1": (0.3139, 0.5576), "x2": (0.4424, 0.4424), "x3": (0.0, 0.2437)}
    for name, (s1, st) in want.items():
        # within the bootstrap half-width, plus 0.02 for the interval's own error at 1024 base points
        assert abs(res[name]["S1"] - s1) <= res[name]["S1_conf"] + 0.02, (name, res[name])
        assert abs(res[name]["ST"] - st) <= res[name]["ST_conf"] + 0.02, (name, res[name])
        assert 0 < res[name]["ST_conf"] < 0.15


def test_saltelli_design_is_salib_order_and_a_function_of_the_file():
    c = parse_campaign(SOBOL)
    d = c.design()
    assert d.shape == (512, 2) and np.array_equal(d, parse_campaign(SOBOL).design())
    blocks = d.reshape(128, 4, 2)  # per base point: A, AB_1, AB_2, B
    A, AB1, AB2, B = (blocks[:, k] for k in range(4))
    assert np.array_equal(AB1[:, 0], B[:, 0]) and np.array_equal(AB1[:, 1], A[:, 1])
    assert np.array_equal(AB2[:, 1], B[:, 1]) and np.array_equal(AB2[:, 0], A[:, 0])
    assert 5.0 <= d[:, 0].min() and d[:, 0].max() <= 11.0
    with pytest.raises(CampaignError, match="use runs = 128"):
        check_saltelli_runs(127, 2)
    with pytest.raises(CampaignError, match="N x \\(D \\+ 2\\)"):
        parse_campaign({**SOBOL, "runs": 102})


@pytest.fixture(scope="module")
def sobol_run(tmp_path_factory):
    """The SOBOL campaign through the CLI entry point, in this process: (its folder, what it printed)."""
    from omniadapt.cli.main import main

    root = tmp_path_factory.mktemp("sobol")
    (root / "s.toml").write_text(tomli_w.dumps(SOBOL))
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["campaign", "run", str(root / "s.toml"), "--out", str(root / "s")]) == 0
    return root / "s", printed.getvalue()


@pytest.fixture(scope="module")
def sobol_store(sobol_run):
    return sobol_run[0]


def test_irrelevant_parameter_has_zero_total_index(sobol_store):
    idx = sobol_indices(sobol_store, metric="final_error")
    assert set(idx) == {"proposed", "pid"} and set(idx["proposed"]) == {"m", "pid.kp"}
    kp, m = idx["proposed"]["pid.kp"], idx["proposed"]["m"]
    assert set(m) == {"S1", "S1_conf", "ST", "ST_conf"}
    assert abs(kp["ST"]) <= kp["ST_conf"] + 1e-12 and abs(kp["S1"]) <= kp["S1_conf"] + 1e-12
    # S1 of the one parameter that matters is 1 in expectation; its estimate is within its interval (and 0.3)
    assert abs(m["S1"] - 1.0) <= max(m["S1_conf"], 0.05) and m["S1_conf"] < 0.3
    assert abs(m["ST"] - 1.0) <= max(m["ST_conf"], 0.05)
    assert idx["pid"]["pid.kp"]["ST"] > idx["pid"]["m"]["ST"]  # the PID reads its gain


def test_cli_prints_the_verdict(sobol_run):
    assert "Sobol indices of the final error, proposed: most variance from m" in sobol_run[1]


def test_summary_and_report_hold_the_indices(sobol_store):
    summary = json.loads((sobol_store / "summary.json").read_text())
    want = json.loads(json.dumps(sobol_indices(sobol_store)))
    assert summary["sobol"] == want
    assert set(summary["sobol_by_metric"]) == {"final_error", "rms_error", "max_abs_voltage", "success"}
    assert "capped" in summary["sobol_treatment"]["rule"]
    html = (sobol_store / "report.html").read_text()
    assert "<h2>Sobol indices</h2>" in html and "most variance from m" in html
    assert (sobol_store / "figures" / "sobol.png").stat().st_size > 0


def test_sobol_refuses_a_non_saltelli_or_incomplete_store(tmp_path):
    out = tmp_path / "r"
    run_campaign(parse_campaign({**UNTIL, "runs": 4, "sampling": {"method": "random"}}), out).close()
    with pytest.raises(CampaignError, match="saltelli"):
        sobol_indices(out)
    with pytest.raises(CampaignError, match="metric"):
        sobol_indices(out, metric="nope")


# ------------------------------------------------------------------------------------------------------ --until


def test_until_grammar_is_parsed_never_evaluated():
    (c,) = parse_rule("success_ci < 0.01")
    assert (c.metric, c.q, c.target, c.inclusive) == ("success", None, 0.01, False)
    a, b = parse_rule("p95_ci <= 2e-3 and rms_error_p50_ci < 0.1")
    assert (a.metric, a.q, a.inclusive, b.metric, b.q) == ("final_error", 95, True, "rms_error", 50)
    for bad in ("success_ci > 0.01", "__import__('os').system('true') < 1", "p100_ci < 1", "speed_p95_ci < 1",
                "success_ci < 0", "success_ci < 0.01 or p95_ci < 1", ""):
        with pytest.raises(CampaignError, match="--until"):
            parse_rule(bad)


@pytest.mark.parametrize("n", [20, 59, 100, 1000])
@pytest.mark.parametrize("q", [50, 95])
def test_quantile_interval_covers_with_95_percent(n, q):
    """The order-statistic pair [x_(l), x_(u)] covers the q-th percentile with P(l <= B < u) >= 0.95, B the count
    of values below it (binomial), and no pair one step narrower does (independent of the code's search)."""
    x = np.arange(n, dtype=float)  # the values are their ranks: the interval's ends give l - 1 and u - 1
    lo, hi = quantile_interval(x, q)
    if not math.isfinite(hi):
        assert stats.binom.cdf(n - 1, n, q / 100) < 0.975 or n * q / 100 < 1
        return
    l, u = int(lo) + 1, int(hi) + 1
    F = lambda k: stats.binom.cdf(k, n, q / 100)  # P(B <= k)
    assert F(u - 1) - F(l - 1) >= 0.95  # P(l <= B < u): the pair covers the percentile
    assert F(l - 1) <= 0.025 < F(l)  # l is the largest with at most 2.5 % below it
    assert 1 - F(u - 1) <= 0.025 < 1 - F(u - 2)  # u the smallest with at most 2.5 % above


@pytest.fixture(scope="module")
def until_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("until") / "u"
    return out, run_until(parse_campaign(UNTIL), out, "success_ci < 0.03")


def test_until_stops_within_budget_and_equals_a_fixed_store(until_run, tmp_path):
    (out, state), ref = until_run, tmp_path / "fixed"
    assert state["met"] and state["draws"] < UNTIL["runs"] and len(state["looks"]) >= 2
    rows = open_store(out).runs()
    assert len(rows) == state["draws"]
    ok = sum(r["status"] == "ok" for r in rows)
    lo, hi = stats.binomtest(ok, len(rows)).proportion_ci(method="wilson")  # SciPy's Wilson, not ours
    assert hi - lo < 0.03
    run_campaign(parse_campaign(UNTIL), ref).close()
    assert _rows(out) == _rows(ref, f"WHERE draw < {state['draws']}")  # bit for bit: every column
    write_report(out)
    html = (out / "report.html").read_text()
    assert "<h2>Stopping rule</h2>" in html and "Incomplete" not in html


def test_until_budget_spent_is_reported(tmp_path):
    state = run_until(parse_campaign({**UNTIL, "runs": 40}), tmp_path / "u", "success_ci < 0.001")
    assert not state["met"] and state["draws"] == 40


def test_until_cli_bad_input_one_line_exit_2(tmp_path, capsys, monkeypatch):
    (tmp_path / "c.toml").write_text(tomli_w.dumps(UNTIL))
    (tmp_path / "lhs.toml").write_text(tomli_w.dumps({**UNTIL, "sampling": {"method": "lhs"}}))
    for args in (["c.toml", "--until", "success_ci ~ 1"], ["lhs.toml", "--until", "success_ci < 0.1"],
                 ["c.toml", "--max-runs", "10"]):
        code, _, err = _cli(["campaign", "run", *args, "--out", "o"], tmp_path, capsys, monkeypatch)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "o").exists()


def test_until_sigkill_then_resume_loses_and_repeats_nothing(until_run, tmp_path, capsys, monkeypatch):
    (tmp_path / "c.toml").write_text(tomli_w.dumps(UNTIL))
    args = ["campaign", "run", "c.toml", "--out", "o", "--until", "success_ci < 0.03", "--chunk", "10"]
    _kill_after(args, tmp_path, tmp_path / "o", 110)  # past the first look, inside the second
    code, out, err = _cli([*args, "--resume"], tmp_path, capsys, monkeypatch)
    assert code == 0, err
    assert "met after" in out
    ref, state = until_run  # the same rule, uninterrupted
    assert _rows(tmp_path / "o") == _rows(ref)
    assert json.loads((tmp_path / "o" / "until.json").read_text()) == json.loads((ref / "until.json").read_text())
    assert state["draws"] == len(_rows(ref))
    _no_repeats(tmp_path / "o")


# ------------------------------------------------------------------------------------------------------ boundary


def _bernoulli_probe(rate, n, seed):
    """A synthetic success model: n Bernoulli outcomes with success probability rate(x), common random numbers
    (the same uniforms at every x, as the same draws are in a campaign)."""
    u = np.random.default_rng(seed).random(n)
    return lambda x: Probe(x, int(np.sum(u < rate(x))), n)


def test_bisection_interval_holds_the_true_boundary():
    """Success 1 / (1 + exp((x - 3) / 0.3)) crosses 0.95 at x* = 3 - 0.3 ln 19 = 2.117: over 40 seeds the
    interval holds x* in at least 90 % (it is a >= 95 % interval) and is narrow."""
    rate = lambda x: 1.0 / (1.0 + math.exp((x - 3.0) / 0.3))
    x_star = 3.0 - 0.3 * math.log(19.0)
    hits = 0
    for seed in range(40):
        res = _search(_bernoulli_probe(rate, 800, seed), 0.0, 10.0, 0.95, 8, log=False)
        assert res["status"] == "crossed" and res["success_side"] == "low" and len(res["points"]) == 10
        lo, hi = res["interval"]
        hits += lo <= x_star <= hi
        assert lo <= res["boundary"] <= hi + 1e-12 and hi - lo < 1.5
    assert hits >= 36


def test_bisection_says_when_the_target_is_not_crossed():
    assert _search(_bernoulli_probe(lambda x: 1.0, 50, 0), 1.0, 2.0, 0.9, 4, log=False)["status"] == \
        "above over the range"
    res = _search(_bernoulli_probe(lambda x: 0.1 * x, 50, 0), 1.0, 10.0, 0.95, 4, log=True)
    assert res["status"] == "crossed" and res["success_side"] == "high"


def test_boundary_bad_input(tmp_path, capsys, monkeypatch):
    (tmp_path / "b.toml").write_text(tomli_w.dumps(BOUNDARY))
    for args, what in ((["--parameter", "J"], "not an uncertain parameter"),
                       (["--parameter", "sample_time", "--range", "0.001", "0.1"], "outside its support"),
                       (["--parameter", "sample_time", "--target", "1.5"], "--target")):
        code, _, err = _cli(["campaign", "boundary", "b.toml", *args, "--out", "o"], tmp_path, capsys, monkeypatch)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert what in err and not (tmp_path / "o").exists()


def test_boundary_sigkill_then_resume_loses_and_repeats_nothing(tmp_path, capsys, monkeypatch):
    (tmp_path / "b.toml").write_text(tomli_w.dumps(BOUNDARY))
    args = ["campaign", "boundary", "b.toml", "--parameter", "sample_time", "--target", "0.9", "--steps", "4",
            "--out", "o", "--chunk", "4"]
    _kill_after(args, tmp_path, tmp_path / "o", 30)  # inside the third probe
    code, _, err = _cli(args, tmp_path, capsys, monkeypatch)
    assert code == 2 and "--resume" in err  # a search is never silently restarted
    code, _, err = _cli([*args, "--resume"], tmp_path, capsys, monkeypatch)
    assert code == 0, err
    ref = find_boundary(parse_campaign(BOUNDARY), tmp_path / "ref", "sample_time", 0.9, steps=4, chunk=4)
    got = json.loads((tmp_path / "o" / "boundary.json").read_text())
    assert got["controllers"] == json.loads(json.dumps(ref["controllers"]))
    assert got["runs"] == ref["runs"] == _stored(tmp_path / "o")
    for v in got["controllers"]["proposed"][0]["points"]:  # a probe grows only while its interval holds the target
        lo, hi = v["ci95"]
        assert v["n"] == BOUNDARY["runs"] or (v["n"] <= 4 * BOUNDARY["runs"] and v["n"] % BOUNDARY["runs"] == 0)
        assert v["n"] == 4 * BOUNDARY["runs"] or not lo <= 0.9 <= hi
    for probe in (tmp_path / "ref").glob("proposed/*"):
        assert _rows(tmp_path / "o" / "proposed" / probe.name) == _rows(probe)
    _no_repeats(tmp_path / "o")
    assert (tmp_path / "o" / "report.html").exists() and (tmp_path / "o" / "figures" / "boundary.png").exists()


def test_boundary_curve_over_two_parameters(tmp_path):
    res = find_boundary(parse_campaign(BOUNDARY), tmp_path / "c", "sample_time", 0.9, steps=2,
                        across="m", across_range=(6.0, 10.0), levels=2)
    levels = [v["level"] for v in res["controllers"]["proposed"]]
    assert levels == [6.0, 10.0]
    # the probes of each level fix m: every stored run of a probe has that m
    for v in res["controllers"]["proposed"]:
        assert len(v["points"]) == 4
    for probe in (tmp_path / "c" / "proposed").iterdir():
        m = float(probe.name.split("_m=")[1])
        assert {r["params"]["m"] for r in open_store(probe).runs()} == {m}


def test_success_curve_uses_the_search_draws(tmp_path):
    """Common random numbers: the dense-grid rate at a probed value is the search's probe, run by run."""
    from omniadapt.campaign import success_curve

    res = find_boundary(parse_campaign(BOUNDARY), tmp_path / "b", "sample_time", 0.9, steps=1, max_draws=12)
    probed = {p["x"]: p for p in res["controllers"]["proposed"][0]["points"]}
    curve = success_curve(parse_campaign(BOUNDARY), tmp_path / "g", "sample_time", sorted(probed))
    assert [p["x"] for p in curve["proposed"]] == sorted(probed)
    for p in curve["proposed"]:
        assert (p["ok"], p["n"]) == (probed[p["x"]]["ok"], probed[p["x"]]["n"])
        name = f"sample_time={p['x']!r}"
        assert _rows(tmp_path / "g" / "proposed" / name) == _rows(tmp_path / "b" / "proposed" / name)
    with pytest.raises(CampaignError, match="within its support"):
        success_curve(parse_campaign(BOUNDARY), tmp_path / "g", "sample_time", [1.0])
