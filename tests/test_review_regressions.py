"""Defects a hostile review of the N-wheel C export, the analytic plant's general layouts, the compiled delays and
the continuous mode with motor inductance found, each pinned by the command or call that showed it."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from commands import ENV
from omniadapt import Circle, SingularityFreeAdaptive, paper_gains, paper_robot, simulate
from omniadapt.campaign import CampaignError, parse_campaign
from omniadapt.model import Geometry, Physics, Robot, Wheel
from omniadapt.plants.mujoco import GRAVITY, normal_loads
from omniadapt.scenario import ScenarioError, parse_scenario
from omniadapt.simulation import Actuation


def test_export_c_refuses_an_estimator_for_four_wheels_in_one_line(tmp_path):
    """--estimator on a four-wheel scenario: one line naming the option and the wheel count, exit 2, no files
    (it was a ValueError traceback, exit 1)."""
    scenario = tmp_path / "omni4.toml"
    scenario.write_text('robot = "omni4"\n\n[controller]\nkind = "proposed_n"\n\n[simulation]\nmode = "sampled"\n'
                        'sample_time = 0.002\n\n[sensing]\nencoder_cpr = 2048\n', encoding="utf-8")
    out = tmp_path / "fw"
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "export-c", "--scenario", str(scenario), "--estimator",
                           "alpha_beta", "--out", str(out)], capture_output=True, text=True, timeout=120, env=ENV)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "--estimator alpha_beta" in lines[0] and "4 wheels" in lines[0]
    assert not out.exists() or not any(out.iterdir())


def test_normal_loads_of_a_three_wheel_layout_stand_on_its_own_wheels():
    """A three-wheel general layout whose wheels sit at different distances: the loads balance the weight about
    the true contacts (x_i, y_i); they were computed at l (cos alpha_i, sin alpha_i), l the largest distance
    (30.3 N on the far wheel instead of m g / 4 = 24.5 N)."""
    robot = Robot(Geometry.from_wheels([Wheel(0.3, 0.0, math.pi / 2, 0.05),
                                        Wheel(-0.1, 0.2, math.pi / 2 + 2.0, 0.05),
                                        Wheel(-0.1, -0.2, -math.pi / 2 - 2.0, 0.05)]),
                  Physics(m=10.0, J=0.5, d=0.0, phi=0.0, a=(0.5,) * 3, b=(0.01,) * 3))
    loads = normal_loads(robot)
    contacts = np.array([(0.3, 0.0), (-0.1, 0.2), (-0.1, -0.2)])
    weight = 10.0 * GRAVITY
    # the two balances of the statics, independently: sum N = m g and sum N p = m g c with c = 0 here
    np.testing.assert_allclose(loads.sum(), weight, rtol=1e-12)
    np.testing.assert_allclose(loads @ contacts, 0.0, atol=1e-12 * weight)
    np.testing.assert_allclose(loads, [weight / 4, 3 * weight / 8, 3 * weight / 8], rtol=1e-12)


@pytest.mark.parametrize("deadband", [2.0, 1.0])
def test_a_dead_zone_as_wide_as_the_supply_is_refused(deadband):
    """deadband >= u_max: every applied voltage would be 0 (the run reported "ok" with a robot that never moved);
    refused in one line naming both values, on simulate and in a scenario."""
    robot = paper_robot()
    controller = SingularityFreeAdaptive(robot.geometry, paper_gains())
    with pytest.raises(ValueError, match=r"actuation.deadband = .* >= u_max = 1 V") as exc:
        simulate(robot, controller, Circle(), np.zeros(6), 0.1, mode="sampled", sample_time=0.01, u_max=1.0,
                 actuation=Actuation(deadband=deadband))
    assert "\n" not in str(exc.value)
    with pytest.raises(ScenarioError, match=r"\[actuation\] deadband = .* >= u_max = 1 V"):
        parse_scenario({"simulation": {"mode": "sampled", "sample_time": 0.01, "u_max": 1.0},
                        "actuation": {"deadband": deadband}})
    Actuation(deadband=0.99).check(1.0)  # a narrower one leaves the drive 0.01 V


def _inductive(robot, inductance):
    return dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, inductance=inductance,
                                                                 resistance=(1.0,) * len(inductance)))


def test_a_subnormal_electrical_time_constant_is_refused_by_the_budget():
    """L/R = 5e-324 s on one motor: electrical_substeps raised OverflowError (ceil of inf); now the run's budget
    refuses it in one line, as any L/R far below the sample time."""
    robot = _inductive(paper_robot(), (5e-324, 0.0, 0.0))
    controller = SingularityFreeAdaptive(robot.geometry, paper_gains())
    with pytest.raises(ValueError, match=r"RK4 steps a sample.*plant_steps_numpy") as exc:
        simulate(robot, controller, Circle(), np.zeros(6), 0.01, mode="sampled", sample_time=1e-3)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("dt", [0.0, 0.01])
def test_python_control_refuses_a_plant_with_motor_currents(dt):
    """plant_system's states are [xi, xi_dot]: with inductance the continuous form failed on a broadcast, and the
    discrete one restarted the currents at 0 A every sample (0.057 m/s after 10 samples where the plant reaches
    0.090 m/s); both are refused in one line."""
    pytest.importorskip("control")
    from omniadapt.interop.control import plant_system

    robot = _inductive(paper_robot(), (5e-3,) * 3)
    with pytest.raises(ValueError, match="plant_system: the motors have inductance") as exc:
        plant_system(robot, dt)
    assert "\n" not in str(exc.value)
    plant_system(paper_robot(), dt)  # without inductance, as before


@pytest.mark.parametrize(("fixed", "uncertain"), [
    ({"delay_samples": 3}, {"latency": {"dist": "uniform", "low": 0.0, "high": 0.04}}),
    ({}, {"latency": {"dist": "uniform", "low": 0.0, "high": 0.04},
          "delay_samples": {"dist": "choice", "values": [0, 2]}}),
])
def test_a_campaigns_command_delay_is_given_in_one_place(fixed, uncertain):
    """actuation.latency and actuation.delay_samples are one quantity (delay_samples = round(latency / T)): both
    given is refused in one line, as for sensing (the drawn latency silently replaced [actuation] delay_samples)."""
    data = {"controllers": ["proposed"], "runs": 2, "seed": 1,
            "simulation": {"t_final": 0.5, "mode": "sampled", "sample_time": 0.01},
            "uncertain": {"actuation": uncertain}}
    if fixed:
        data["actuation"] = fixed
    with pytest.raises(CampaignError, match=r"^\[uncertain\] actuation\.latency: .*delay_samples sets the same "
                                            r"quantity; give it in one place$"):
        parse_campaign(data)
