"""A campaign's backend: the compiled loops exactly where simulation says they serve every run of the campaign.

``simulation.simulate.compiled_serves`` answers from what the runs may hold; checked here against the compiled
plant's own refusal (``fast.encode.compiled_plant_refusal``) robot by robot, and through ``RunBuilder``.
"""

from __future__ import annotations

import dataclasses

import pytest

from omniadapt.campaign import parse_campaign
from omniadapt.campaign.build import RunBuilder
from omniadapt.fast.encode import compiled_plant_refusal
from omniadapt.model import Geometry, mecanum4_robot, omni4_robot, paper_robot
from omniadapt.simulation.simulate import compiled_serves

PAPER = paper_robot()
LAYOUT3 = Geometry.from_wheels([dataclasses.asdict(w) for w in PAPER.geometry.wheels])  # the paper's, as a list
UNBALANCED = dataclasses.replace(PAPER.geometry, alpha=(0.0, 2.0, 4.0))


def _robot(geometry=PAPER.geometry, **physics):
    return dataclasses.replace(PAPER, geometry=geometry, physics=dataclasses.replace(PAPER.physics, **physics))


ROBOTS = {"paper": PAPER, "paper, I_w": _robot(I_w=4e-3), "unbalanced": _robot(UNBALANCED),
          "unbalanced, I_w": _robot(UNBALANCED, I_w=4e-3), "omni4": omni4_robot(), "mecanum4": mecanum4_robot(),
          "three wheels as a list": _robot(LAYOUT3), "inductance": _robot(inductance=(1e-3,) * 3,
                                                                          resistance=(2.0,) * 3)}


@pytest.mark.parametrize("name", ROBOTS)
def test_the_predicate_is_the_compiled_plants_own_rule(name):
    robot = ROBOTS[name]
    p = robot.physics
    serves = compiled_serves(robot.geometry, analytic=True, wheel_inertia=bool(p.I_w),
                             motor_circuit=p.has_inductance, chains=False)
    assert serves == (compiled_plant_refusal(robot) == ""), compiled_plant_refusal(robot)
    assert not compiled_serves(robot.geometry, analytic=False, wheel_inertia=False, motor_circuit=False, chains=False)
    assert not compiled_serves(robot.geometry, analytic=True, wheel_inertia=False, motor_circuit=False, chains=True)


def _backend(**tables) -> str:
    data = {"controllers": ["proposed"], "runs": 2, "seed": 1,
            "simulation": {"mode": "sampled", "t_final": 0.2, "sample_time": 0.002}, **tables}
    return RunBuilder(parse_campaign(data)).backend


def test_a_campaign_runs_compiled_only_where_every_run_can():
    m = {"m": {"dist": "uniform", "low": 5.0, "high": 11.0}}
    assert _backend(uncertain=m) == "numba"
    assert _backend(uncertain={**m, "I_w": {"dist": "uniform", "low": 0.0, "high": 4e-3}}) == "numba"  # balanced
    assert _backend(robot={"preset": "paper", "inductance": 1e-3, "resistance": 2.0}) == "auto"
    assert _backend(robot={"preset": "paper", "inductance": 1e-3, "resistance": 2.0},
                    uncertain={"resistance": {"dist": "uniform", "low": 1.0, "high": 3.0, "shared": True}}) == "auto"
    assert _backend(sensing={"encoder_cpr": 512}) == "auto"
    assert _backend(sensing={"encoder_cpr": 512, "delay_samples": 2}) == "auto"
    # The pure measurement delay and the actuation chain run on the compiled loop.
    assert _backend(sensing={"delay_samples": 2}) == "numba"
    assert _backend(uncertain={"sensing": {"latency": {"dist": "choice", "values": [0.0, 0.01]}}}) == "numba"
    assert _backend(actuation={"delay_samples": 2, "pwm_levels": 255}, simulation={
        "mode": "sampled", "t_final": 0.2, "sample_time": 0.002, "u_max": 12.0}) == "numba"
    assert _backend(uncertain={"sensing": {"encoder_cpr": {"dist": "choice", "values": [512, 1024]}}}) == "auto"
    assert _backend(robot="omni4", controllers=["proposed_n"]) == "numba"  # its any-wheel form


def test_a_three_wheel_robot_given_as_a_wheel_list_runs_on_the_numpy_path():
    """The paper's law's compiled form holds (9), from r, l and alpha: a wheels = [...] layout of three wheels is
    not that, so its runs cannot be compiled (asking for numba failed every run)."""
    p = PAPER.physics
    robot = {"wheels": [dataclasses.asdict(w) for w in PAPER.geometry.wheels], "m": p.m, "J": p.J, "d": p.d,
             "phi": p.phi, "a": list(p.a), "b": list(p.b)}
    assert _backend(robot=robot) == "auto"
    # A kind with an any-wheel form runs the same list compiled; the campaign picks the backend per kind.
    assert _backend(robot=robot, controllers=["proposed_n", "pid"]) == "numba"
    builder = RunBuilder(parse_campaign({"controllers": ["proposed", "pid"], "runs": 2, "seed": 1, "robot": robot,
                                         "simulation": {"mode": "sampled", "t_final": 0.2, "sample_time": 0.002}}))
    assert builder.backend == "auto" and builder._backend_of("pid") == "numba"
    assert builder._backend_of("proposed") == "auto"
