"""The wheels' spin inertia I_w through the stack: compiled paths against the NumPy reference, the oracle, the
Lyapunov function, scenario and campaign files. The model itself is tested in test_dynamics_symbolic.py and
test_dynamics_properties.py, MuJoCo's side in test_mujoco_inertia.py."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import (
    PAPER_INITIAL_STATE,
    ComputedTorqueOracle,
    paper_controller,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.controllers.base import tracking
from omniadapt.fast import ControllerStep, kernels
from omniadapt.fast.encode import robot_params
from omniadapt.model import Geometry, Physics, Robot, coriolis_matrix, forward_dynamics, mass_matrix
from omniadapt.simulation.lyapunov import lyapunov_series

I_W = 0.004  # kg m^2: on the paper's r = 0.08 m, 0.94 kg of added mass against its 8 kg
UNBALANCED = (0.1, 2.3, -1.9)  # wheel angles whose H^T H depends on theta


def _robot(I_w=I_W, alpha=None):
    robot = paper_robot()
    geometry = robot.geometry if alpha is None else replace(robot.geometry, alpha=alpha)
    return replace(robot, geometry=geometry, physics=replace(robot.physics, I_w=I_w))


def _close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def test_compiled_plant_folds_I_w_exactly_on_balanced_wheels(rng):
    """Balanced wheels (equally spaced, any offset): the compiled right-hand side, with I_w folded into m, d and J,
    is forward_dynamics with I_w to 1e-10 relative (tests/test_fast_equivalence's bar; the fold costs an ulp)."""
    for _ in range(200):
        c = rng.uniform(-3, 3)
        r = rng.uniform(0.03, 0.2)
        robot = Robot(Geometry(r=r, l=rng.uniform(0.1, 0.5), alpha=(c, c + 2 * math.pi / 3, c - 2 * math.pi / 3)),
                      Physics(m=rng.uniform(1, 20), J=rng.uniform(0.5, 20), d=rng.uniform(0, 0.4),
                              phi=rng.uniform(-3, 3), a=tuple(rng.uniform(0.05, 1, 3)),
                              b=tuple(rng.uniform(0, 1, 3)), I_w=rng.uniform(0, 20) * r * r))
        x, u = rng.normal(size=6), rng.normal(size=3) * 5
        out = np.empty(6)
        kernels.plant_rhs(robot_params(robot), x, u, out)
        _close(out, np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot)]), 1e-10)


@pytest.mark.parametrize("name", ["proposed", "oracle"])
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_short_runs_with_I_w_agree(name, mode):
    """0.5 s of the paper's loop on a robot with I_w: the compiled loop and the NumPy reference agree to
    round-off growth (1e-8, as tests/test_fast_equivalence without I_w), and I_w changed the motion."""
    robot = _robot()
    ctrl = paper_controller() if name == "proposed" else ComputedTorqueOracle(robot, Lam=np.full(3, 2.0), k_s=2.0)
    kw = dict(mode=mode, t_final=0.5, output_dt=0.01)
    fast = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, backend="numba", **kw)
    ref = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, backend="numpy", **kw)
    assert fast.backend == "numba" and ref.backend == "numpy" and fast.status == ref.status == "ok"
    _close(fast.x, ref.x, 1e-8)
    _close(fast.u_cmd, ref.u_cmd, 1e-6)
    bare_ctrl = ctrl if name == "proposed" else ComputedTorqueOracle(paper_robot(), Lam=np.full(3, 2.0), k_s=2.0)
    bare = simulate(paper_robot(), bare_ctrl, paper_reference(), PAPER_INITIAL_STATE, backend="numba", **kw)
    assert np.max(np.abs(bare.x - fast.x)) > 1e-4


def test_soa_batch_with_I_w_agrees_with_the_numpy_reference():
    robot, ctrl, ref = _robot(), paper_controller(), paper_reference()
    batch = oa.simulate_batch([robot], ctrl, ref, PAPER_INITIAL_STATE, 0.5, kernel="soa", keep_results=True)
    numpy_run = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 0.5, mode="sampled", backend="numpy")
    _close(batch[0].result.x, numpy_run.x, 1e-8)


def test_unbalanced_wheels_with_I_w_run_on_the_numpy_reference_and_say_why():
    robot = _robot(alpha=UNBALANCED)
    ctrl = paper_controller(robot.geometry)
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.05)
    assert res.backend == "numpy" and "I_w = 0.004 kg m^2 on unbalanced wheels" in res.backend_reason
    with pytest.raises(ValueError, match="backend='numba' does not support this: .*unbalanced wheels"):
        simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.05, backend="numba")
    oracle = ComputedTorqueOracle(robot, Lam=np.full(3, 2.0), k_s=2.0)
    with pytest.raises(ValueError, match="ComputedTorqueOracle: .*the oracle's true robot has I_w"):
        ControllerStep(oracle)
    batch = oa.simulate_batch([robot], oracle, paper_reference(), PAPER_INITIAL_STATE, 0.05, keep_results=True)
    assert batch[0].result.backend == "numpy"
    # Without I_w the same layout stays compiled.
    assert simulate(_robot(0.0, UNBALANCED), ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.05).backend == "numba"


@pytest.mark.parametrize("alpha", [None, UNBALANCED], ids=["balanced", "unbalanced"])
def test_oracle_closes_23_exactly_with_I_w(alpha, rng):
    """With the true I_w (folded, or its own regressor column) the oracle makes M S_dot + (V + k_s I) S = 0,
    on any layout (round-off: 1e-11 of the largest term)."""
    robot = _robot(alpha=alpha)
    oracle = ComputedTorqueOracle(robot, Lam=np.diag([2.0, 1.0, 3.0]), k_s=2.0)
    for _ in range(20):
        x = rng.normal(size=6)
        ref = tuple(rng.normal(size=3) for _ in range(3))
        u = oracle.output(0.0, x, np.zeros(0), ref)
        tr = tracking(x, ref, oracle.Lam, robot.geometry)
        S_dot = forward_dynamics(x[:3], x[3:], u, robot) - ref[2] + oracle.Lam @ tr.e_dot
        M, V = mass_matrix(x[2], robot), coriolis_matrix(x[2], x[5], robot, xy_dot=x[3:5])
        residual = M @ S_dot + (V + 2.0 * np.eye(3)) @ tr.S
        assert np.max(np.abs(residual)) < 1e-11 * (1.0 + np.max(np.abs(M @ S_dot)))


def test_lyapunov_series_holds_the_wheels_share_of_M():
    """V of (31) along a run: S^T M S / 2 with M including (I_w / r^2) H^T H, plus the estimate terms with the
    folded theta; None for a seven-parameter law on unbalanced wheels (no true theta exists there)."""
    robot, ctrl = _robot(), paper_controller()
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.2, output_dt=0.05)
    g = ctrl.gains
    for k in range(len(res.t)):
        S = res.x[k, 3:] - res.xi_d_dot[k] + g.Lam @ (res.x[k, :3] - res.xi_d[k])
        th = res.xc[k, :7] - oa.model.parameter_vector(robot)
        a = res.xc[k, 7:] - np.asarray(robot.physics.a)
        expected = 0.5 * (S @ mass_matrix(res.x[k, 2], robot) @ S + th @ np.linalg.solve(g.Gamma_theta, th)
                          + a @ np.linalg.solve(g.Gamma_a, a))
        assert res.V[k] == pytest.approx(expected, rel=1e-12)
    unbalanced = _robot(alpha=UNBALANCED)
    X = np.tile(PAPER_INITIAL_STATE, (3, 1))
    xi_d = np.zeros((3, 3))
    law = paper_controller(unbalanced.geometry)
    assert lyapunov_series(unbalanced, law, X, np.tile(law.initial_state(), (3, 1)), xi_d, xi_d) is None
    oracle = ComputedTorqueOracle(unbalanced, Lam=np.full(3, 2.0), k_s=2.0)
    V = lyapunov_series(unbalanced, oracle, X, np.zeros((3, 0)), xi_d, xi_d)
    S = X[0, 3:] + 2.0 * X[0, :3]
    assert V[0] == pytest.approx(0.5 * S @ mass_matrix(X[0, 2], unbalanced) @ S, rel=1e-12)


def test_I_w_in_a_scenario_file():
    from omniadapt.scenario import ScenarioError, parse_scenario

    s = parse_scenario({"robot": {"preset": "paper", "I_w": 0.002}})
    assert s.robot.physics.I_w == 0.002
    assert parse_scenario({}).robot.physics.I_w == 0.0
    full = {"r": 0.08, "l": 0.3, "m": 8.0, "J": 14.0, "d": 0.15, "phi": 0.7, "a": [0.1, 0.2, 0.3], "b": [0.2] * 3}
    assert parse_scenario({"robot": full}).robot.physics.I_w == 0.0  # not required: 0 is the paper's model
    for bad, message in [(-1.0, "[robot] I_w = -1.0: must be >= 0"), ("x", "[robot] I_w = 'x': must be a number")]:
        with pytest.raises(ScenarioError, match=re.escape(message)):
            parse_scenario({"robot": {"preset": "paper", "I_w": bad}})


def test_I_w_uncertain_in_a_campaign():
    from omniadapt.campaign import CampaignError, parse_campaign
    from omniadapt.campaign.build import RunBuilder

    base = {"controllers": ["proposed"], "runs": 2, "seed": 1, "simulation": {"t_final": 0.1, "mode": "sampled"}}
    campaign = parse_campaign({**base, "uncertain": {"I_w": {"dist": "uniform", "low": 0.0, "high": 0.01}}})
    assert campaign.parameter_names == ("I_w",) and campaign.parameters[0].unit == "kg m^2"
    builder = RunBuilder(campaign)
    spec = builder.build({"I_w": 0.003}, "proposed", 0)
    assert spec.robot.physics.I_w == 0.003 and spec.backend == "numba"
    assert builder.scenario({"I_w": 0.003}, "proposed", 0)["robot"]["I_w"] == 0.003
    plain = RunBuilder(parse_campaign({**base, "uncertain": {"m": {"dist": "uniform", "low": 7.0, "high": 9.0}}}))
    assert "I_w" not in plain.scenario({"m": 8.0}, "proposed", 0)["robot"]  # as before I_w existed
    with pytest.raises(CampaignError, match="I_w"):
        parse_campaign({**base, "uncertain": {"I_w": {"dist": "uniform", "low": -0.01, "high": 0.01}}})
    skewed = {**base, "robot": {"preset": "paper", "alpha": list(UNBALANCED)},
              "uncertain": {"I_w": {"dist": "uniform", "low": 0.0, "high": 0.01}}}
    assert RunBuilder(parse_campaign(skewed)).backend == "auto"  # the NumPy reference serves those runs
