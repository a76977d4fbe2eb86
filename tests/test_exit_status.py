"""Every exit status of every command, each produced by a real run in a temporary folder (through ``main``, the
entry point's function): 0 done, 2 bad input, 3 a run of the command's own did not end ok (simulate, replay,
and reproduce for the proposed law only: the baselines' fates are findings). A campaign's failed runs are
findings too: `campaign run` exits 0 with them, and counts them in its report. Status 130 (Ctrl-C) is tested
where the signal is sent: tests/test_cli_faults.py and tests/test_campaign_interrupt.py; reproduce's 0, with
its figures, in tests/test_cli.py (test_reproduce_writes_everything)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import tomli_w

from omniadapt import PureAdaptiveLinearizing
from omniadapt.cli import reproduce as reproduce_module
from omniadapt.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# 0.01 m off the circle's start in y and moving away at 0.5 m/s: the error passes 0.02 within 25 ms, so with
# lost_track = 0.001 the bound is twice the initial error and the run is lost_track (tests/test_rules.py).
LOST = {"t_final": 0.2, "x0": [0.5, 0.01, 0.0, 0.0, 0.6, 0.0], "lost_track": 1e-3}
CAMPAIGN = {"controllers": ["proposed", "pure_adaptive"], "runs": 2, "seed": 1, "save_series": "none",
            "simulation": {"t_final": 0.3, "mode": "continuous"},
            "uncertain": {"m": {"dist": "uniform", "low": 7.0, "high": 9.0}}}


def _toml(tmp_path, name, data) -> str:
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return str(path)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """A campaign in which every run of the pure adaptive law diverges (at 13 ms) and the proposed law's end ok."""
    tmp = tmp_path_factory.mktemp("campaign")
    spec = _toml(tmp, "c.toml", CAMPAIGN)
    code = main(["campaign", "run", spec, "--out", str(tmp / "store")])
    summary = json.loads((tmp / "store" / "summary.json").read_text())
    return code, spec, tmp / "store", summary


def test_campaign_run_exits_0_with_failed_runs_among_its_findings(campaign):
    code, _, _, summary = campaign
    assert summary["controllers"]["pure_adaptive"]["diverged"] == 2 and summary["controllers"]["proposed"]["ok"] == 2
    assert code == 0


def test_campaign_commands_exit_2_on_bad_input(campaign, tmp_path):
    _, spec, store, _ = campaign
    assert main(["campaign", "run", spec, "--out", str(store)]) == 2  # a store exists: --resume or another folder
    assert main(["campaign", "run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert main(["campaign", "report", str(tmp_path)]) == 2  # no store there
    assert main(["campaign", "replay", str(store), "--draw", "7", "--controller", "proposed",
                 "--out", str(tmp_path / "r")]) == 2  # no draw 7


@pytest.mark.parametrize(("controller", "status"), [("proposed", 0), ("pure_adaptive", 3)])
def test_campaign_replay_exits_by_the_replayed_runs_status(campaign, tmp_path, controller, status):
    _, _, store, _ = campaign
    assert main(["campaign", "replay", str(store), "--draw", "0", "--controller", controller,
                 "--out", str(tmp_path / "r")]) == status
    replayed = json.loads((tmp_path / "r" / "summary.json").read_text())["result"]["status"]
    assert replayed == ("ok" if status == 0 else "diverged")


def test_campaign_report_exits_0(campaign):
    _, _, store, _ = campaign
    assert main(["campaign", "report", str(store)]) == 0 and (store / "report.html").is_file()


@pytest.mark.parametrize(("scenario", "status", "run_status"), [
    ({"simulation": {"t_final": 0.2}}, 0, "ok"),
    ({"controller": {"kind": "pure_adaptive"}, "simulation": {"t_final": 0.2}}, 3, "diverged"),
    ({"simulation": LOST}, 3, "lost_track"),
], ids=["ok", "diverged", "lost_track"])
def test_simulate_exits_by_the_runs_status(tmp_path, scenario, status, run_status):
    path = _toml(tmp_path, "s.toml", {"robot": "paper", **scenario})
    assert main(["simulate", path, "--out", str(tmp_path / "o")]) == status
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["result"]["status"] == run_status


def test_simulate_exits_2_on_bad_input(tmp_path):
    path = _toml(tmp_path, "s.toml", {"robot": "paper", "simulation": {"t_final": -1.0}})
    assert main(["simulate", path, "--out", str(tmp_path / "o")]) == 2
    assert main(["simulate", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


@pytest.fixture
def short_reproduce(monkeypatch):
    """Section IV over 1 s instead of 60 (the exit status, not the figures, is under test here)."""
    monkeypatch.setattr(reproduce_module, "HORIZON", 1.0)


def test_reproduce_exits_3_when_the_proposed_law_does_not_end_ok(short_reproduce, monkeypatch, tmp_path):
    """The proposed law's place taken by Fig. 5's law, which diverges at 13 ms: the run is written, status 3."""
    section4 = reproduce_module.section4_controllers

    def failing(robot):
        ctrls = section4(robot)
        return {**ctrls, "proposed": PureAdaptiveLinearizing(robot.geometry, ctrls["proposed"].gains)}

    monkeypatch.setattr(reproduce_module, "section4_controllers", failing)
    assert main(["reproduce", "--out", str(tmp_path / "o")]) == 3
    runs = json.loads((tmp_path / "o" / "summary.json").read_text())["controllers"]
    assert runs["proposed"]["status"] == "diverged" and runs["oracle"]["status"] == "ok"


def test_reproduce_exits_2_on_bad_input(tmp_path):
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--frames", "1"]) == 2
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--mode", "fast"]) == 2
    assert not (tmp_path / "o").exists()


def test_model_exits_0(capsys):
    assert main(["model"]) == 0 and "0.0422" in capsys.readouterr().out


def test_export_c_exits_0_or_2(tmp_path):
    assert main(["export-c", "--out", str(tmp_path / "c"), "--scenario", str(EXAMPLES / "paper.toml")]) == 0
    assert (tmp_path / "c" / "oa_controller.c").is_file()
    assert main(["export-c", "--out", str(tmp_path / "p"), "--controller", "pid"]) == 2  # no C law for the PID
    assert main(["export-c", "--out", str(tmp_path / "x"), "--scenario", str(tmp_path / "missing.toml")]) == 2
