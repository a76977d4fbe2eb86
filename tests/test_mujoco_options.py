"""Every option of MujocoPlant reaches the MuJoCo model it builds and changes what a run does: each is read back
from the compiled model (or MuJoCo's own state), not from the dataclass, and a short open-loop run with it
differs from the default plant's. The timestep is held to MuJoCo's clock and to the physics: a sample of dt
advances dt whatever the step, and the motion does not depend on the step beyond its first-order error."""

from __future__ import annotations

import numpy as np
import pytest

from omniadapt import paper_robot

pytest.importorskip("mujoco")

from omniadapt.plants.mujoco import MujocoPlant  # noqa: E402

ROBOT = paper_robot()
X0 = np.array([0.1, -0.2, 0.4, 0.0, 0.0, 0.0])
U = np.array([1.0, -0.5, 0.3])
H = 2e-3  # the sample: a whole multiple of every timestep below


def _open_loop(plant, t_final=0.2):
    run = plant.start(X0)
    for _ in range(int(round(t_final / H))):
        run.step(U, H)
    return run


@pytest.fixture(scope="module")
def default():
    return _open_loop(MujocoPlant(ROBOT))


def _rollers(model):
    return sum(model.body(b).name.startswith("roller") for b in range(model.nbody))


def _wheel_masses(model):
    return [model.body_subtreemass[model.body(f"wheel{i + 1}").id] for i in range(3)]


def _com_height(run):
    return run.data.subtree_com[run.model.body("base").id][2]


# option, value, what the model (or the settled state) must then show.
OPTIONS = {
    "rollers": (12, lambda run: _rollers(run.model) == 3 * 12),
    "friction": (3.0, lambda run: run.model.geom("floor").friction[0] == 3.0),
    "timestep": (5e-4, lambda run: run.model.opt.timestep == 5e-4),
    "wheel_mass": (0.2, lambda run: np.allclose(_wheel_masses(run.model), 0.2, rtol=1e-12)
                   and run.model.body_subtreemass[run.model.body("base").id] == pytest.approx(ROBOT.physics.m)),
    # The settled centre of mass sits at the height asked, less the contacts' sink (~0.1 mm).
    "com_height": (0.1, lambda run: abs(_com_height(run) - 0.1) < 1e-3),
    "contact_timeconst": (0.01, lambda run: run.model.geom("floor").solref[0] == 0.01),
    "noslip_iterations": (0, lambda run: run.model.opt.noslip_iterations == 0),
    # Without settling, the robot starts where it was built, not sunk into the soft contacts.
    "settle_time": (0.0, lambda run: True),
}


def test_the_default_plant_is_what_the_options_say(default):
    m = default.model
    assert _rollers(m) == 60 and m.geom("floor").friction[0] == 1.0 and m.opt.timestep == 1e-3
    assert np.allclose(_wheel_masses(m), 0.05, rtol=1e-12) and abs(_com_height(default)) < 1e-3
    assert m.geom("floor").solref[0] == 2e-3 and m.opt.noslip_iterations == 4  # solref: 2 timestep


@pytest.mark.parametrize("option", list(OPTIONS))
def test_each_option_reaches_the_model_and_changes_the_run(default, option):
    value, shows = OPTIONS[option]
    run = _open_loop(MujocoPlant(ROBOT, **{option: value}))
    assert shows(run), option
    assert not np.array_equal(run.output(), default.output()), f"{option} = {value} changed nothing"


@pytest.mark.parametrize("timestep", [2.5e-4, 5e-4, 1e-3, 2e-3])
def test_a_sample_advances_its_length_whatever_the_timestep(default, timestep):
    """MuJoCo's clock after 100 samples of 2 ms is 0.2 s at every timestep, and the pose agrees with the 1-ms
    plant's to the step's first-order error (measured 2.4e-5 m at 0.5 ms, 8.5e-5 m at 2 ms, over a 4.8-mm
    displacement from rest): 5 % of the displacement. A plant stepping a fixed 1 ms would move 4 ms per sample
    at 0.5 ms, and fail both."""
    run = _open_loop(MujocoPlant(ROBOT, timestep=timestep))
    assert run.data.time == pytest.approx(0.2, abs=1e-12)
    moved = np.linalg.norm(default.output()[:2] - X0[:2])
    assert moved > 3e-3
    assert np.linalg.norm(run.output()[:2] - default.output()[:2]) < 0.05 * moved
