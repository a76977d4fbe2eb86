"""A MuJoCo run is bounded before it starts, its settling included, and stops on Ctrl-C while it settles; what
MuJoCo refuses to build is one line under [plant]."""

from __future__ import annotations

import numpy as np
import pytest

from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate, simulate_batch
from omniadapt.errors import ScenarioError
from omniadapt.simulation import Budget

pytest.importorskip("mujoco")

from omniadapt.plants import mujoco as mujoco_plant  # noqa: E402
from omniadapt.plants.mujoco import MujocoPlant  # noqa: E402

ROBOT = paper_robot()


@pytest.fixture
def no_start(monkeypatch):
    """A refusal must come before any MuJoCo step: starting the run at all fails the test."""
    def started(self, plant, x0):
        raise AssertionError("the run started: it was not refused up front")

    monkeypatch.setattr(mujoco_plant.MujocoRun, "__init__", started)


@pytest.mark.parametrize(("options", "needs"), [
    (dict(settle_time=10_000.0), r"needs 1e\+07"),   # the settle alone: 1e7 steps (hours, deaf to Ctrl-C)
    (dict(timestep=1e-9), r"needs 3\.5e\+08"),       # (0.3 s settle + 0.05 s) / 1e-9
])
def test_settle_and_steps_count_against_the_budget(options, needs, no_start):
    plant = MujocoPlant(ROBOT, **options)
    args = (plant, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.05)
    with pytest.raises(ValueError, match=needs + r", beyond the budget engine_steps = 5e\+06; use a shorter "
                                              r"t_final or settle_time, or a larger timestep"):
        simulate(*args, mode="sampled")
    with pytest.raises(ValueError, match="engine_steps"):  # a batch checks every run before the first
        simulate_batch(*args, mode="sampled", n_runs=2)
    assert plant.engine_steps(0.05) == pytest.approx((plant.settle_time + 0.05) / plant.timestep)


def test_a_raised_budget_lets_it_through():
    plant = MujocoPlant(ROBOT, settle_time=0.02)
    res = simulate(plant, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.01, mode="sampled",
                   budget=Budget(engine_steps=31))  # 20 settle + 10 run steps, and the round-off
    assert res.ok and len(res.t) == 2


def test_an_overflowing_settle_time_is_one_line():
    """settle_time = 1e300 was a TypeError traceback from mj_step."""
    with pytest.raises(ValueError, match=r"settle_time = 1e\+300: more than 1e\+15 MuJoCo steps"):
        MujocoPlant(ROBOT, settle_time=1e300)


def test_settling_honours_ctrl_c(monkeypatch):
    """The settle ran as one mj_step call of settle_time / timestep steps: a Ctrl-C waited for all of it. Now the
    interrupt checkpoint runs between chunks of _SETTLE_CHUNK steps."""
    from omniadapt import _interrupt

    plant = MujocoPlant(ROBOT, settle_time=2.5 * mujoco_plant._SETTLE_CHUNK * 1e-3)
    calls = []
    monkeypatch.setattr(mujoco_plant, "checkpoint", lambda: calls.append(1), raising=False)
    plant.start(PAPER_INITIAL_STATE)
    assert len(calls) == 3  # 1000 + 1000 + 500 steps
    monkeypatch.setattr(mujoco_plant, "checkpoint", _interrupt.checkpoint)
    monkeypatch.setattr(_interrupt, "_hit", True)  # a Ctrl-C recorded by the command's handler
    with pytest.raises(KeyboardInterrupt):
        plant.start(PAPER_INITIAL_STATE)


def test_a_model_mujoco_refuses_is_one_line_under_plant():
    """MuJoCo's compile error is two lines; it surfaced at the first run, as a problem of [simulation]."""
    from omniadapt.plants.spec import parse_plant

    with pytest.raises(ValueError, match=r"^MuJoCo cannot build this robot: mass and inertia of moving bodies "
                                         r"must be larger than mjMINVAL; Element name 'wheel1'") as info:
        MujocoPlant(ROBOT, wheel_mass=1e-300)
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match=r"^\[plant\] MuJoCo cannot build this robot"):
        parse_plant({"kind": "mujoco", "wheel_mass": 1e-300}, ROBOT)
    assert np.isfinite(MujocoPlant(ROBOT).model.opt.timestep)
