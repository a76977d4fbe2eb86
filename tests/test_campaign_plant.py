"""Campaigns on another plant: [plant] kind = "mujoco", with its friction, rollers and timestep drawn
per run. Each stored row equals a run built by hand from the row's values, bit for bit; replay reproduces it and
writes the drawn plant into its scenario file; bad plant parameters are refused before anything runs."""

from __future__ import annotations

import copy

import numpy as np
import pytest

pytest.importorskip("mujoco")

from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot  # noqa: E402
from omniadapt.campaign import CampaignError, open_store, parse_campaign, replay, run_campaign  # noqa: E402
from omniadapt.campaign.build import RunBuilder  # noqa: E402
from omniadapt.model import Physics, Robot  # noqa: E402
from omniadapt.plants.mujoco import MujocoPlant  # noqa: E402
from omniadapt.simulation import simulate  # noqa: E402

T_FINAL = 0.4
CAMPAIGN = {
    "controllers": ["proposed"], "runs": 3, "seed": 5, "save_series": "none",
    "plant": {"kind": "mujoco"},
    "simulation": {"t_final": T_FINAL, "mode": "sampled"},
    "uncertain": {"m": {"dist": "uniform", "low": 8.0, "high": 11.0},
                  "plant": {"friction": {"dist": "uniform", "low": 0.3, "high": 1.2},
                            "rollers": {"dist": "choice", "values": [12, 20]},
                            "timestep": {"dist": "choice", "values": [0.001, 0.0005]}}},
}


def _by_hand(params: dict):
    """The run of one row, built without the campaign code: the drawn robot in a MujocoPlant with the drawn
    options, the paper's controller, sampled at 1 kHz."""
    p = paper_robot().physics
    robot = Robot(geometry=paper_robot().geometry,
                  physics=Physics(m=params["m"], J=p.J, d=p.d, phi=p.phi, a=p.a, b=p.b))
    plant = MujocoPlant(robot, friction=params["plant.friction"], rollers=int(params["plant.rollers"]),
                        timestep=params["plant.timestep"])
    return simulate(plant, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, T_FINAL, mode="sampled",
                    sample_time=1e-3)


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("mujoco-campaign") / "c"
    run_campaign(parse_campaign(CAMPAIGN), out, chunk=2, progress=False).close()
    return out


def test_each_row_is_the_mujoco_run_of_its_draw(store_dir):
    with open_store(store_dir) as store:
        rows = store.runs()
    assert len(rows) == 3 and all(r["status"] == "ok" for r in rows)
    drawn = {(r["params"]["plant.rollers"], r["params"]["plant.timestep"]) for r in rows}
    assert all(isinstance(r["params"]["plant.friction"], float) for r in rows)
    assert len({r["params"]["plant.friction"] for r in rows}) == 3 and len(drawn) >= 2  # the options do vary
    for row in rows:
        m = _by_hand(row["params"]).metrics()
        assert row["final_error"] == m.final_error and row["control_energy"] == m.control_energy
        assert row["max_abs_voltage"] == m.max_abs_voltage and row["total_variation"] == m.total_variation
    # ... and it is not the analytic model: the same draw on the robot itself ends elsewhere.
    row = rows[0]
    p = paper_robot().physics
    robot = Robot(geometry=paper_robot().geometry,
                  physics=Physics(m=row["params"]["m"], J=p.J, d=p.d, phi=p.phi, a=p.a, b=p.b))
    analytic = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, T_FINAL, mode="sampled",
                        sample_time=1e-3).metrics()
    assert analytic.control_energy != pytest.approx(row["control_energy"], rel=1e-6)


def test_replay_reproduces_the_row_and_writes_the_drawn_plant(store_dir):
    with open_store(store_dir) as store:
        row = store.runs(draw=1)[0]
    result = replay(store_dir, 1, "proposed")
    assert result.options["campaign"]["metrics_match"], result.options["campaign"]
    sc = RunBuilder(parse_campaign(CAMPAIGN)).scenario(row["params"], "proposed", row["noise_seed"])
    assert sc["plant"] == {"kind": "mujoco", "friction": row["params"]["plant.friction"],
                           "rollers": int(row["params"]["plant.rollers"]), "timestep": row["params"]["plant.timestep"]}
    assert isinstance(sc["plant"]["rollers"], int)  # a scenario file's rollers must be a whole number


def _with(**over) -> dict:
    d = copy.deepcopy(CAMPAIGN)
    for key, value in over.items():
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value
    return d


@pytest.mark.parametrize("over, match", [
    ({"uncertain": {"plant": {"rollers": {"dist": "uniform", "low": 10, "high": 20}}}},
     r"plant.rollers .*whole number; use \{dist = \"choice\""),
    ({"uncertain": {"plant": {"timestep": {"dist": "choice", "values": [0.001, 0.0003]}}}},
     r"plant.timestep .*must divide the sample time 0.001 s \(0.0003 does not\)"),
    ({"uncertain": {"plant": {"timestep": {"dist": "uniform", "low": 5e-4, "high": 1e-3}}}},
     r"plant.timestep .*must divide the sample time"),
    ({"plant": None}, r"\[uncertain\] plant: the analytic plant has no options"),
    ({"simulation": {"t_final": 1.0}}, r"runs only in sampled mode"),
    ({"uncertain": {"plant": {"bogus": {"dist": "uniform", "low": 0.5, "high": 1.0}}}},
     r"plant.bogus: 'bogus' is not an option of the mujoco plant; accepted: rollers, friction"),
    ({"plant": {"kind": "mujoco", "friction": 0.5}}, r"plant.friction: also set in \[plant\]"),
    ({"uncertain": {"plant": {"friction": {"dist": "uniform", "low": -0.5, "high": 1.0}}}},
     r"friction must be > 0"),
    ({"uncertain": {"plant": {"rollers": {"dist": "choice", "values": [2, 20]}}}},
     r"at plant.rollers = 2 the proposed run cannot be built"),
    ({"plant": {"kind": "gazebo"}}, r"\[plant\] kind = 'gazebo': accepted: analytic, mujoco"),
])
def test_bad_plant_parameters_are_refused_before_any_run(over, match):
    with pytest.raises(CampaignError, match=match):
        parse_campaign(_with(**over))


def test_an_analytic_plant_table_is_the_default_campaign():
    plain = {k: v for k, v in CAMPAIGN.items() if k != "plant"}
    plain["uncertain"] = {"m": CAMPAIGN["uncertain"]["m"]}
    assert parse_campaign({**plain, "plant": {"kind": "analytic"}}).hash == parse_campaign(plain).hash
    spec = RunBuilder(parse_campaign(plain)).build({"m": 9.0}, "proposed", 0)
    assert spec.plant is spec.robot and spec.backend == "numba"  # the analytic model on the compiled loop
    assert np.isfinite(spec.t_final)
