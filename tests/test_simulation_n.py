"""N-wheel laws through the simulator, scenario files and campaign files: u has one entry per wheel everywhere,
and the compiled paths run them (tests/test_n_wheel_compiled.py holds their numbers to the NumPy reference)."""

from __future__ import annotations

import numpy as np

import omniadapt as oa
from omniadapt.scenario import parse_scenario


def test_proposed_n_runs_from_a_scenario_on_the_compiled_path():
    sc = parse_scenario({"controller": {"kind": "proposed_n", "lam0": 0.04, "a_min": 0.02},
                         "simulation": {"t_final": 0.2, "mode": "sampled", "sample_time": 1e-3}})
    assert type(sc.controller) is oa.SingularityFreeN and sc.controller.a_min == 0.02
    res = oa.simulate(sc.robot, sc.controller, sc.reference, sc.x0, sc.t_final, **sc.options)
    assert res.backend == "numba" and res.backend_reason == ""
    assert res.u.shape == (len(res.t), 3) and res.diagnostics["share"].shape == (len(res.t), 3)
    cols = res.columns()
    assert {"u1", "u3", "share1", "a_hat_3", "theta_hat_7"} <= set(cols) and "u4" not in cols
    # The recorded shares are the power S^T w split over the wheels.
    np.testing.assert_allclose(res.diagnostics["share"].sum(axis=1),
                               np.einsum("ni,ni->n", res.diagnostics["S"], res.diagnostics["w"]), rtol=1e-12,
                               atol=1e-15)
    assert res.V is not None and res.V[-1] < res.V[0]


def test_a_campaign_of_proposed_n_stores_its_series_and_replays_it(tmp_path):
    """A campaign runs proposed_n on the compiled loops and asks the same backend for its series and replays (a
    replay asking for another backend had failed, and its series file was silently missing)."""
    import tomli_w

    from omniadapt.campaign import open_store, replay
    from omniadapt.cli.main import main

    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps({
        "controllers": ["proposed_n", "pid"], "runs": 2, "seed": 3, "save_series": "all",
        "simulation": {"t_final": 0.3, "mode": "sampled", "sample_time": 0.002},
        "uncertain": {"a": {"dist": "loguniform", "low": [0.04, 0.08, 0.12], "high": [0.16, 0.32, 0.48]}},
        "controller": {"proposed_n": {"lam0": 0.03}}}))
    out = tmp_path / "out"
    assert main(["campaign", "run", str(path), "--out", str(out)]) == 0
    assert {p.name for p in (out / "series").iterdir()} == {f"draw{d:06d}_{c}.npz" for d in (0, 1)
                                                             for c in ("proposed_n", "pid")}
    row = next(r for r in open_store(out).runs() if r["controller"] == "proposed_n")
    res = replay(out, row["draw"], "proposed_n")
    assert res.backend == "numba" and res.metrics().final_error == row["final_error"]
    assert list(open_store(out).campaign.parameter_names) == ["a_1", "a_2", "a_3"]


def test_four_wheel_runs_record_one_voltage_per_wheel(tmp_path):
    from omniadapt.model import lambda0

    for robot in (oa.omni4_robot(), oa.mecanum4_robot()):
        # lam0 at 0.4 of (25)'s bound, as the four-wheel campaigns (a far smaller one is a loop gain that the
        # 500-Hz sampling does not take on the mecanum base, whose velocity time constant is 27 ms)
        gains = oa.paper_gains(n_wheels=4, lam0=0.4 * lambda0(robot), a_hat0=list(robot.physics.a))
        law = oa.SingularityFreeN(robot.geometry, gains)
        res = oa.simulate(robot, law, oa.FigureEight(amplitude=0.8, omega=0.3), np.zeros(6), 0.1, mode="sampled",
                          sample_time=2e-3)
        assert res.ok and res.backend == "numba", res.backend_reason
        assert res.u.shape == (len(res.t), 4) and res.a_hat.shape == (len(res.t), 4)
        assert res.theta_hat.shape == (len(res.t), 8) and res.V is not None
        header = res.to_csv(tmp_path / "run.csv").read_text().splitlines()[0].split(",")
        assert {"u1", "u4", "u_cmd4", "a_hat_4", "theta_hat_8", "share4", "HS4", "S3"} <= set(header)
        assert "S4" not in header  # S lives in the world frame: three entries, whatever N


def test_scenarios_name_the_four_wheel_presets_and_refuse_the_paper_law_on_them():
    import pytest

    from omniadapt.scenario import ScenarioError

    sc = parse_scenario({"robot": "mecanum4", "controller": {"kind": "proposed_n", "lam0": 0.2},
                         "simulation": {"t_final": 0.1, "mode": "sampled", "sample_time": 2e-3}})
    assert sc.robot == oa.mecanum4_robot() and sc.controller.STATE_NAMES[-1] == "a_hat_4"
    with pytest.raises(ScenarioError, match="exactly 3 wheels.*proposed_n"):
        parse_scenario({"robot": "omni4", "controller": {"kind": "proposed"}})


def test_a_campaign_on_a_mecanum_layout_writes_scenarios_of_the_same_robot():
    """A general layout (Geometry.from_wheels) has no r, l, alpha form: the scenario a campaign writes for a draw
    (what replay runs) carries its wheels, so it builds the very robot of the run."""
    from omniadapt.campaign import parse_campaign
    from omniadapt.campaign.build import RunBuilder

    camp = parse_campaign({"controllers": ["proposed_n", "pid"], "runs": 2, "seed": 1, "robot": "mecanum4",
                           "simulation": {"t_final": 0.1, "mode": "sampled", "sample_time": 2e-3},
                           "controller": {"proposed_n": {"lam0": 0.2}},
                           "uncertain": {"a": {"dist": "uniform", "low": 0.5, "high": 1.2}}})
    assert camp.parameter_names == ("a_1", "a_2", "a_3", "a_4")
    builder = RunBuilder(camp)
    params = dict(zip(camp.parameter_names, camp.design()[0], strict=True))
    spec = builder.build(params, "proposed_n", 0)
    again = parse_scenario(builder.scenario(params, "proposed_n", 0))
    assert again.robot == spec.robot and again.robot.geometry.layout is not None
    assert spec.backend == "numba"  # the any-wheel forms run the layout
