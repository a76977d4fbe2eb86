"""The wheels' spin inertia I_w in MujocoPlant (armature) and the torque limit, against the analytic model."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from omniadapt import paper_robot
from omniadapt.model import mass_matrix, wheel_matrix

mujoco = pytest.importorskip("mujoco")

from omniadapt.plants.mujoco import MujocoPlant, normal_loads  # noqa: E402
from test_mujoco_plant import _analytic, _mujoco, _required_wheel_forces  # noqa: E402

I_W = 0.004  # kg m^2: I_w / r^2 = 0.625 kg on the paper's r = 0.08 m, a 12 % larger translational inertia


def _with_I_w(robot, I_w):
    return dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, I_w=I_w))


def _full_mass_matrix(model, data):
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo 4: (model, data, dst)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)  # MuJoCo 3
    return M


def _rolling_map(plant, data, theta):
    """G, shape (nv, 3): every joint velocity from xi_dot under the rolling constraint of (8). The free joint's
    linear velocity is P's in the world frame, its angular velocity is in the base frame (R^T (0, 0, theta_dot));
    wheel i spins at (H xi_dot)_i / r; the rollers are held (their spin is not part of the planar model)."""
    m = plant.model
    G = np.zeros((m.nv, 3))
    G[0, 0] = G[1, 1] = 1.0
    R = data.xmat[m.body("base").id].reshape(3, 3)
    G[3:6, 2] = R.T @ np.array([0.0, 0.0, 1.0])
    H = wheel_matrix(theta, plant.robot)
    for i in range(plant.robot.n_wheels):
        G[m.jnt_dofadr[m.joint(f"wheel{i + 1}").id]] = H[i] / plant.robot.geometry.r
    return G


@pytest.mark.parametrize("armature", [None, "explicit"])
def test_reduced_mass_matrix_is_the_analytic_M_with_I_w(armature):
    """G^T M_full G, MuJoCo's inertia of base, wheels (hubs, rollers, armature) in the coordinates xi under the
    rolling constraint, equals M(theta) of (17) plus (I_w / r^2) H^T H, to 1e-12 relative: round-off only.
    The armature is what I_w asks for beyond the hubs and rollers (derived, or given to the same value)."""
    robot = _with_I_w(paper_robot(), I_W)
    plant = MujocoPlant(robot)
    if armature == "explicit":
        plant = MujocoPlant(robot, armature=plant.wheel_armature)
    assert plant.wheel_inertia == pytest.approx(I_W, rel=1e-15) and plant.wheel_armature > 0.0
    m, d = plant.model, mujoco.MjData(plant.model)
    rng = np.random.default_rng(11)
    for theta in (0.0, 0.7, -2.4, 3.1):
        d.qpos[:] = m.qpos0
        d.qpos[7:] = rng.uniform(-np.pi, np.pi, m.nq - 7)  # wheel and roller angles
        d.qpos[3:7] = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
        mujoco.mj_forward(m, d)
        M_full = _full_mass_matrix(m, d)
        G = _rolling_map(plant, d, theta)
        reduced = G.T @ M_full @ G
        M = mass_matrix(theta, robot)
        np.testing.assert_allclose(reduced, M, rtol=1e-12, atol=1e-12 * np.max(np.abs(M)))
        # Without I_w the analytic M misses the wheels: the comparison can fail.
        assert np.max(np.abs(reduced - mass_matrix(theta, paper_robot()))) > 0.5
        for i in range(3):  # each hinge carries its wheel's spin inertia, armature included
            dof = m.jnt_dofadr[m.joint(f"wheel{i + 1}").id]
            assert M_full[dof, dof] == pytest.approx(I_W, rel=1e-12)


def test_open_loop_agrees_with_the_analytic_model_with_I_w():
    """1 s of constant voltages from rest on both plants, with friction three times what the model needs (no slip).
    With I_w = 0.004 kg m^2 on both, the poses agree as closely as test_mujoco_plant's open loop without it
    (0.3 % of the distance, its tolerance); the analytic model without I_w is off by far more (measured over
    0.17 m: 0.07 % with I_w, 4 % without it: I_w adds 0.94 kg of translational inertia to the paper's 8 kg)."""
    robot = _with_I_w(paper_robot(), I_W)
    u_of_t = lambda t: np.array([2.0, -1.5, 1.0])
    x0 = np.array([0.2, 0.3, 0.1, 0.0, 0.0, 0.0])
    _, Xa, U = _analytic(robot, x0, u_of_t, 1.0)
    _, X0, _ = _analytic(paper_robot(), x0, u_of_t, 1.0)
    need = np.max(_required_wheel_forces(robot, Xa, U) / normal_loads(robot))
    Xm, _, run = _mujoco(MujocoPlant(robot, friction=3.0 * need), x0, u_of_t, 1.0)
    travelled = np.sum(np.linalg.norm(np.diff(Xa[:, :2], axis=0), axis=1))
    assert travelled > 0.05
    err = np.max(np.linalg.norm(Xm[:, :2] - Xa[:, :2], axis=1))
    err_without = np.max(np.linalg.norm(Xm[:, :2] - X0[:, :2], axis=1))
    assert err < 3e-3 * travelled
    assert err_without > 5 * err
    assert np.max(np.abs(Xm[:, 2] - Xa[:, 2])) < 1e-3
    assert run.summary()["failure"] is None


def test_torque_limit_clips_the_motor_torque():
    """|tau_i| <= torque_limit on MuJoCo's actuator force; below the limit (18) holds unchanged."""
    plant = MujocoPlant(paper_robot(), torque_limit=0.5)
    m, d = plant.model, mujoco.MjData(plant.model)
    d.ctrl[:] = [100.0, -100.0, 1.0]  # a = (0.1, 0.2, 0.3): 10, -20 and 0.3 N m asked for, at rest
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_force, [0.5, -0.5, 0.3], rtol=1e-12)
    unlimited = MujocoPlant(paper_robot())
    d2 = mujoco.MjData(unlimited.model)
    d2.ctrl[:] = d.ctrl
    mujoco.mj_forward(unlimited.model, d2)
    np.testing.assert_allclose(d2.actuator_force, [10.0, -20.0, 0.3], rtol=1e-12)
    assert "torque_limit=0.5" in repr(plant) and "torque_limit" not in repr(unlimited)


@pytest.mark.parametrize(("kwargs", "I_w", "match"), [
    ({"armature": -1e-5}, 0.0, "armature = -1e-05: must be >= 0"),
    ({"armature": math.nan}, 0.0, "armature = nan: must be a finite number"),
    ({"torque_limit": 0.0}, 0.0, "torque_limit = 0.0: must be > 0"),
    ({"torque_limit": math.inf}, 0.0, "torque_limit = inf"),
    ({}, 1e-6, "I_w = 1e-06 kg m^2 is less than the spin inertia of the wheels themselves"),
    ({"armature": 0.01}, I_W, "armature = 0.01 and the robot's I_w = 0.004 kg m^2 disagree"),
])
def test_bad_inertia_options_name_the_field(kwargs, I_w, match):
    with pytest.raises(ValueError, match=re.escape(match)):
        MujocoPlant(_with_I_w(paper_robot(), I_w), **kwargs)


def test_armature_without_I_w_is_unmodelled_inertia():
    """With I_w = 0 (the paper's (13)) an armature is allowed: inertia the analytic model leaves out, as the hubs'
    and rollers' own spin is; the default plant has no armature (today's model, unchanged)."""
    plant = MujocoPlant(paper_robot(), armature=0.002)
    assert plant.wheel_armature == 0.002
    assert plant.model.dof_armature[plant.model.jnt_dofadr[plant.model.joint("wheel1").id]] == 0.002
    default = MujocoPlant(paper_robot())
    assert default.wheel_armature == 0.0 and not np.any(default.model.dof_armature)


def test_plant_section_and_campaign_take_armature_and_torque_limit():
    from omniadapt.campaign import parse_campaign
    from omniadapt.campaign.build import RunBuilder
    from omniadapt.scenario import ScenarioError, parse_scenario

    s = parse_scenario({"robot": {"preset": "paper", "I_w": I_W},
                        "plant": {"kind": "mujoco", "torque_limit": 2.0}})
    assert s.robot.physics.I_w == I_W and s.plant.torque_limit == 2.0
    assert s.plant.wheel_inertia == pytest.approx(I_W, rel=1e-15)
    with pytest.raises(ScenarioError, match=re.escape("[plant] armature = -1.0: must be >= 0")):
        parse_scenario({"plant": {"kind": "mujoco", "armature": -1.0}})
    campaign = parse_campaign({
        "controllers": ["proposed"], "runs": 2, "seed": 1, "plant": {"kind": "mujoco"},
        "simulation": {"t_final": 0.1, "mode": "sampled"},
        "uncertain": {"plant": {"armature": {"dist": "uniform", "low": 0.0, "high": 0.01},
                                "torque_limit": {"dist": "uniform", "low": 1.0, "high": 3.0}}}})
    spec = RunBuilder(campaign).build({"plant.armature": 0.003, "plant.torque_limit": 1.5}, "proposed", 0)
    assert spec.plant.armature == 0.003 and spec.plant.torque_limit == 1.5
    assert spec.plant.model.actuator_forcerange[0].tolist() == [-1.5, 1.5]
