"""omniadapt tune: a robust gain search over a campaign's uncertainty (omniadapt.campaign.tune).

Tiny budgets (4-6 candidates of 4 draws, 1.5-s runs at 2 ms): the tests check the search's contracts, not its
optimum: the same seed gives the same candidates and result; a SIGKILL mid-tune and --resume give what an
uninterrupted tune gives, no candidate run twice; the constraints decide feasibility and the choice; bad input
is one line and exit 2; Ctrl-C exits 130 and leaves no partial file."""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
from pathlib import Path

import pytest

pytest.importorskip("optuna")

from commands import finish, start, wait_for  # noqa: E402
from omniadapt.campaign import CampaignError  # noqa: E402
from omniadapt.campaign.tune import INFEASIBLE, _scores, pareto_front, parse_tune, tune  # noqa: E402

TINY = """controllers = ["proposed"]
runs = 4
seed = 3
robot = "paper"
[reference]
kind = "circle"
radius = 0.5
omega = 0.2
[simulation]
t_final = 1.5
mode = "sampled"
sample_time = 0.002
[sampling]
method = "random"
[uncertain]
m = {{dist = "uniform", low = 5.0, high = 11.0}}
[tune]
trials = {trials}
seed = {seed}
objective = "rms_error_x"
min_success = 0.5
{extra}
[tune.gains]
{gains}
"""
GAINS = 'Lam = {low = 0.5, high = 8.0, log = true}\nk_s = {low = 0.2, high = 10.0, log = true}'


def _file(tmp_path: Path, name: str = "tune.toml", *, trials: int = 4, seed: int = 5, extra: str = "",
          gains: str = GAINS) -> Path:
    path = tmp_path / name
    path.write_text(TINY.format(trials=trials, seed=seed, extra=extra, gains=gains))
    return path


def _rows(folder: Path) -> int:
    with sqlite3.connect(folder / "campaign.sqlite") as db:
        return db.execute("select count(*) from runs").fetchone()[0]


def _cli(args, cwd, capsys, monkeypatch):
    """The entry point in this process (its imports are done: under load a new interpreter takes seconds)."""
    from omniadapt.cli.main import main

    monkeypatch.chdir(cwd)
    status = main(args)
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, status, out, err)


def test_the_same_seed_gives_the_same_trials_and_result_and_another_seed_other_trials(tmp_path):
    f = _file(tmp_path)
    a = tune(f, tmp_path / "a", progress=False)
    b = tune(f, tmp_path / "b", progress=False)
    assert a == b
    assert (tmp_path / "a" / "controller.toml").read_text() == (tmp_path / "b" / "controller.toml").read_text()
    assert a["shipped"] == 0 and a["trials"][0]["gains"] == {"Lam": 2.0, "k_s": 2.0}  # the search starts there
    other = tune(_file(tmp_path, "other.toml", seed=6), tmp_path / "c", progress=False)
    assert [t["gains"] for t in other["trials"][1:]] != [t["gains"] for t in a["trials"][1:]]
    for t in a["trials"]:  # every candidate ran on the same draws: every store holds the 4 draws of one design
        assert _rows(tmp_path / "a" / "trials" / f"{t['index']:04d}") == 4
        for g in a["settings"]["gains"]:
            assert g["low"] <= t["gains"][g["name"]] <= g["high"]


def test_a_sigkill_mid_tune_then_resume_repeats_and_loses_no_trial(tmp_path):
    f = _file(tmp_path, trials=6)
    reference = tune(f, tmp_path / "whole", progress=False)
    proc, _ = start(["tune", str(f), "--out", "killed"], tmp_path)
    second = tmp_path / "killed" / "trials" / "0002" / "campaign.sqlite"
    assert wait_for(proc, second), proc.communicate()[1][-2000:]
    proc.send_signal(signal.SIGKILL)
    finish(proc)
    done_before = {p.name: os.stat(p / "campaign.sqlite").st_ino for p in (tmp_path / "killed" / "trials").iterdir()
                   if (p / "campaign.sqlite").exists() and p.name < "0002"}
    assert done_before and not (tmp_path / "killed" / "tune.json").exists()
    tune(f, tmp_path / "killed", resume=True, progress=False)
    resumed = json.loads((tmp_path / "killed" / "tune.json").read_text())
    assert resumed == json.loads((tmp_path / "whole" / "tune.json").read_text())
    assert [t["gains"] for t in resumed["trials"]] == [t["gains"] for t in reference["trials"]]
    for name, inode in done_before.items():  # the candidates finished before the kill were kept, not run again
        assert os.stat(tmp_path / "killed" / "trials" / name / "campaign.sqlite").st_ino == inode
    assert sorted(p.name for p in (tmp_path / "killed" / "trials").iterdir()) == [f"{i:04d}" for i in range(6)]
    assert all(_rows(tmp_path / "killed" / "trials" / f"{i:04d}") == 4 for i in range(6))


def _row(status="ok", err=0.01, peak=10.0):
    return {"status": status, "rms_error": None if err is None else (err, 0.0, 0.0), "max_abs_voltage": peak}


def test_scores_apply_the_constraints_and_rank_infeasible_candidates_last():
    t = parse_tune({"tune": {"trials": 3, "objective": "rms_error_x", "min_success": 0.75, "max_peak_voltage": 20.0,
                             "quantile": 0.5, "gains": {"k_s": {"low": 1.0, "high": 2.0}}}}, _campaign())
    ok = _scores([_row(err=e) for e in (0.01, 0.02, 0.03, 0.04)], t)
    assert ok["feasible"] and ok["objective"] == 0.03 and ok["score"] == 0.03  # the upper median: a run's value
    few = _scores([_row(), _row(), _row("diverged", None), _row("lost_track")], t)  # success 0.5 < 0.75
    hot = _scores([_row(peak=p) for p in (5.0, 5.0, 5.0, 30.0)], t)  # the largest |u| 30 > 20 V
    assert not few["feasible"] and not hot["feasible"]
    assert few["score"] > INFEASIBLE > ok["score"] and hot["score"] > INFEASIBLE
    assert few["score"] == pytest.approx(INFEASIBLE * (1 + (0.75 - 0.5) / 0.75))
    assert hot["score"] == pytest.approx(INFEASIBLE * (1 + (30.0 - 20.0) / 20.0))
    assert math.isinf(_scores([_row("diverged", None)] * 4, t)["objective"])  # a run without it counts as +inf
    trials = [{"index": i, "objective": o, "effort": e, "feasible": f}
              for i, (o, e, f) in enumerate([(1.0, 5.0, True), (2.0, 3.0, True), (2.0, 6.0, True),
                                             (0.5, 1.0, False), (3.0, 3.0, True)])]
    assert pareto_front(trials) == [1, 0]  # 2 and 4 are dominated; 3 is infeasible


def test_the_choice_is_the_best_feasible_candidate_and_none_if_none_is(tmp_path):
    res = tune(_file(tmp_path, extra="max_peak_voltage = 24.0"), tmp_path / "ok", progress=False)
    feasible = [t for t in res["trials"] if t["feasible"]]
    for t in res["trials"]:
        assert t["feasible"] == (t["success"] >= 0.5 and t["peak"] <= 24.0)
    assert res["best"] == min(feasible, key=lambda t: (t["objective"], t["index"]))["index"]
    assert res["controller"] == {"kind": "proposed", **res["trials"][res["best"]]["gains"]}
    from omniadapt.campaign import load_campaign
    from omniadapt.scenario import load_scenario

    chosen = load_scenario(tmp_path / "ok" / "controller.toml").controller  # simulate reads it as it is
    assert chosen.gains.k_s == pytest.approx(res["controller"]["k_s"])
    assert load_campaign(tmp_path / "ok" / "campaign.toml").normalized["controller"]["proposed"]["k_s"] == \
        pytest.approx(res["controller"]["k_s"])  # and campaign run reads the tuned campaign
    none = tune(_file(tmp_path, "none.toml", extra="max_peak_voltage = 0.001"), tmp_path / "none", progress=False)
    assert none["best"] is None and none["controller"] is None and none["pareto"] == []
    assert not (tmp_path / "none" / "controller.toml").exists() and (tmp_path / "none" / "report.html").exists()


def _campaign():
    from omniadapt.campaign import parse_campaign

    return parse_campaign({"controllers": ["proposed"], "runs": 4, "seed": 1})


@pytest.mark.parametrize("gains,extra,needle", [
    ("zeta = {low = 1.0, high = 2.0}", "", "zeta: not a gain of proposed"),
    ("k_s = {low = 2.0, high = 1.0}", "", "low < high"),
    ("k_s = {low = 0.0, high = 1.0, log = true}", "", "log = true needs low > 0"),
    ("k_s = {low = 1.0}", "", "must be {low = A, high = B}"),
    (GAINS, "quantile = 1.5", "quantile = 1.5"),
    (GAINS, "controller = \"pid\"", "not in the campaign's controllers"),
])
def test_bad_tune_input_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, gains, extra, needle):
    f = _file(tmp_path, gains=gains, extra=extra)
    res = _cli(["tune", str(f), "--out", "out"], tmp_path, capsys, monkeypatch)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and needle in res.stderr, res.stderr
    assert not (tmp_path / "out").exists()


def test_a_campaign_without_tune_is_refused_and_campaign_run_ignores_tune(tmp_path, capsys, monkeypatch):
    bare = tmp_path / "bare.toml"
    bare.write_text(TINY.split("[tune]")[0].format())
    res = _cli(["tune", str(bare), "--out", "out"], tmp_path, capsys, monkeypatch)
    assert res.returncode == 2 and "[tune]: missing" in res.stderr and res.stderr.count("\n") == 1
    with pytest.raises(CampaignError, match="trials: missing"):
        parse_tune({"tune": {"gains": {"k_s": {"low": 1.0, "high": 2.0}}}}, _campaign())
    from omniadapt.campaign import load_campaign

    assert load_campaign(_file(tmp_path)).hash == load_campaign(bare).hash  # [tune] changes no campaign


def test_ctrl_c_stops_the_tune_with_130_and_no_partial_file(tmp_path):
    f = _file(tmp_path, trials=40)
    proc, _ = start(["tune", str(f), "--out", "out"], tmp_path)
    assert wait_for(proc, tmp_path / "out" / "trials" / "0001" / "campaign.sqlite")
    proc.send_signal(signal.SIGINT)
    status, _, err = finish(proc)
    assert status == 130 and "--resume" in err
    out = tmp_path / "out"
    assert not (out / "tune.json").exists() and not (out / "controller.toml").exists()
    assert not list(out.rglob("*.tmp"))


def test_a_ctrl_c_the_runner_took_in_a_candidates_last_chunk_still_stops_the_tune(tmp_path, monkeypatch, ctrl_c):
    """The campaign runner's first Ctrl-C lets the chunk in flight finish; when that was the candidate's last,
    run_campaign returns normally. The tune stops there all the same (KeyboardInterrupt, no result file), after
    the candidate whose store is complete. Here the runner's handler is stood in for by one that notes and
    swallows the signal, raised as the candidate's run ends."""
    from omniadapt.campaign import runner

    real = runner.run_campaign

    def swallowing(*args, **kwargs):
        store = real(*args, **kwargs)
        previous = signal.signal(signal.SIGINT, lambda *_: None)  # noted, not raised: as the runner's _Stop
        try:
            signal.raise_signal(signal.SIGINT)
        finally:
            signal.signal(signal.SIGINT, previous)
        return store

    monkeypatch.setattr(runner, "run_campaign", swallowing)
    with pytest.raises(KeyboardInterrupt):
        tune(_file(tmp_path), tmp_path / "o", progress=False)
    assert sorted(p.name for p in (tmp_path / "o" / "trials").iterdir()) == ["0000"]
    assert not (tmp_path / "o" / "tune.json").exists() and _rows(tmp_path / "o" / "trials" / "0000") == 4
