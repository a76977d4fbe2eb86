"""Every simulation option has a test of its *effect*, in both backends, against something the simulator did not
compute: the plant's own dynamics re-integrated from the recorded states, an independent high-accuracy
integration, the controller re-evaluated at the recorded states, or statistics measured from what was recorded.

A bug written into both backends at once (an option silently ignored, RK4 weights changed, the Euler update
reordered) therefore still fails here, where the NumPy-vs-Numba comparison of test_fast_equivalence.py cannot.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import closed_loop
from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    InverseKinematicsPID,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.model import forward_dynamics, wheel_matrix
from omniadapt.simulation.spec import SOLVER_NAMES

BACKENDS = ["numba", "numpy"]


def _plant_flow(robot, x, u, T, n=8):
    """x after T seconds of the plant (20) with u held, by n classical RK4 steps (written here, not imported)."""
    f = lambda y: np.concatenate([y[3:], forward_dynamics(y[:3], y[3:], u, robot)])
    h = T / n
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


# ---------------------------------------------------------------------------------------------------- u_max

@pytest.mark.parametrize("backend", BACKENDS)
def test_u_max_bounds_the_plant_input_continuous(backend):
    """The plant's acceleration, differentiated from the recorded velocities, is forward_dynamics at the
    *clipped* voltages: the reported u is not just a clipped copy while the plant gets the raw command."""
    robot, u_max, h = paper_robot(), 3.0, 1e-3
    res = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0, u_max=u_max,
                   output_dt=h, backend=backend)
    assert res.ok
    np.testing.assert_array_equal(res.u, np.clip(res.u_cmd, -u_max, u_max))
    saturated = np.abs(res.u_cmd) > u_max
    assert saturated.mean() > 0.3  # measured 42 % of the samples: the limit is active
    acc = (res.x[2:, 3:] - res.x[:-2, 3:]) / (2 * h)  # central differences, O(h^2) ~ 1e-6 on smooth stretches
    X, U = res.x[1:-1], res.u_cmd[1:-1]
    clipped = np.array([forward_dynamics(x[:3], x[3:], np.clip(u, -u_max, u_max), robot)
                        for x, u in zip(X, U, strict=True)])
    raw = np.array([forward_dynamics(x[:3], x[3:], u, robot) for x, u in zip(X, U, strict=True)])
    # Where a wheel enters or leaves saturation the acceleration has a kink and the difference quotient an O(h)
    # error: measured 4.7e-3 there; elsewhere 1.8e-6 median, 1.3e-4 at most (the fast start), for accelerations
    # ~1.4 m/s^2.
    switch = np.any(saturated[1:] != saturated[:-1], axis=1)
    near_switch = np.zeros(len(X), bool)
    for k in np.nonzero(switch)[0]:
        near_switch[max(k - 2, 0):k + 2] = True
    assert np.max(np.abs(acc - clipped)[~near_switch]) < 5e-4
    assert np.max(np.abs(acc - clipped)) < 2e-2
    assert np.max(np.abs(acc - raw)) > 1.0  # the unclipped voltages would give another motion (measured 3.9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sampled_plant_follows_the_held_clipped_input(backend):
    """Between samples the plant moves exactly as (20) under the held, clipped voltage, whatever the noise,
    the sample time (2 ms here) and plant_substeps (2): re-integrating from each recorded state x_k with u_k
    for one sample gives the next recorded state. Noise therefore never reaches the plant, u_max bounds its
    input, and a wrong RK4 weight (an O(T^2) error per sample) shows at once."""
    robot, Ts, u_max = paper_robot(), 2e-3, 3.0
    res = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.5, mode="sampled",
                   sample_time=Ts, output_dt=Ts, plant_substeps=2, u_max=u_max,
                   noise_std=(2e-3, 2e-2), rng=np.random.default_rng(11), backend=backend)
    assert res.ok and len(res.t) == 251
    np.testing.assert_allclose(np.diff(res.t), Ts, rtol=1e-9)
    np.testing.assert_array_equal(res.u, np.clip(res.u_cmd, -u_max, u_max))
    assert np.mean(np.abs(res.u_cmd) > u_max) > 0.2  # saturation active (measured 55 % of the samples)
    nxt = np.array([_plant_flow(robot, x, u, Ts) for x, u in zip(res.x[:-1], res.u[:-1], strict=True)])
    # Two RK4 steps of 1 ms against eight: the simulator's own truncation per sample (measured 1.9e-14).
    np.testing.assert_allclose(res.x[1:], nxt, rtol=0, atol=1e-12)
    # The raw command would have moved it elsewhere (the check can fail).
    raw = np.array([_plant_flow(robot, x, u, Ts, n=1) for x, u in zip(res.x[:-1], res.u_cmd[:-1], strict=True)])
    assert np.max(np.abs(res.x[1:] - raw)) > 1e-6


# ------------------------------------------------------------------------------------------ sample_time, xc

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", ["proposed", "certainty_equivalence"])
def test_sampled_controller_is_zoh_with_forward_euler(backend, kind):
    """Sample k: u_k = controller(t_k, x_k, xc_k) is what was recorded and held, and
    xc_k+1 = project(xc_k + T dxc/dt(t_k, x_k, xc_k)) (forward Euler at the sample, then the controller's
    projection): re-evaluated here with the NumPy controller at every recorded sample, noise-free.
    certainty_equivalence with a_min = 0.145 just below a_hat(0) = 0.15 makes the projection act."""
    robot, Ts = paper_robot(), 5e-3
    ctrl = (paper_controller() if kind == "proposed"
            else CertaintyEquivalenceAdaptive(robot.geometry, paper_gains(), a_min=0.145))
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.5, mode="sampled", sample_time=Ts,
                   output_dt=Ts, backend=backend)
    assert res.ok
    refs = [(res.xi_d[k], res.xi_d_dot[k], res.xi_d_ddot[k]) for k in range(len(res.t))]
    u = np.array([ctrl.output(t, x, xc, r) for t, x, xc, r in zip(res.t, res.x, res.xc, refs, strict=True)])
    _close(res.u_cmd, u)
    step = np.array([xc + Ts * ctrl.state_derivative(t, x, xc, r)
                     for t, x, xc, r in zip(res.t[:-1], res.x[:-1], res.xc[:-1], refs[:-1], strict=True)])
    if kind == "certainty_equivalence":
        assert np.any(step[:, 7:] < 0.145)  # the projection has work to do
        step[:, 7:] = np.maximum(step[:, 7:], 0.145)
    _close(res.xc[1:], step)


def _close(a, b, rel=1e-10):
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b))))


# ------------------------------------------------------------------------------------------- plant_substeps

@pytest.fixture(scope="module")
def substep_runs():
    """Section IV sampled at 50 Hz (so that RK4's error stands above round-off) for 2 s, per backend, with
    plant_substeps 1, 2, 4, 8 and a fine 32."""
    robot, ctrl = paper_robot(), paper_controller()
    kw = dict(mode="sampled", sample_time=0.02, output_dt=0.02)
    return {(b, s): simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 2.0, plant_substeps=s,
                             backend=b, **kw)
            for b in BACKENDS for s in (1, 2, 4, 8, 32)}


@pytest.mark.parametrize("backend", BACKENDS)
def test_plant_substeps_converge_at_fourth_order(substep_runs, backend):
    """The plant is integrated by classical RK4 over T / plant_substeps: halving the substep divides the gap
    to the fine run by 2^4 (measured orders 4.06, 4.03, 4.02 in both backends; error 4.9e-5 at one substep)."""
    fine = substep_runs[(backend, 32)]
    gaps = [np.max(np.abs(substep_runs[(backend, s)].x - fine.x)) for s in (1, 2, 4, 8)]
    orders = np.log2(np.array(gaps[:-1]) / np.array(gaps[1:]))
    np.testing.assert_allclose(orders, 4.0, atol=0.25)
    assert 1e-5 < gaps[0] < 1e-3  # the substeps are what moves the result


def test_plant_substeps_agree_between_backends(substep_runs):
    for s in (1, 4):
        _close(substep_runs[("numba", s)].x, substep_runs[("numpy", s)].x, rel=1e-9)


# --------------------------------------------------------------------------------------------------- noise

def _measurement_from_pid(res, ctrl):
    """The measured [xi, xi_dot] the PID saw, recovered from its recorded diagnostics (sampled mode evaluates
    them on the measurement): omega_c = H(theta_m) (xi_d_dot - K e_m) / r and e_w = omega_c - H(theta_m)
    xi_dot_m / r. The rows of H sum to [0, 0, -3 l] for the wheel angles (0, 2pi/3, -2pi/3), which gives
    e_theta_m from sum(omega_c); then H(theta_m) is known and the rest follows by linear solves."""
    g, K = ctrl.geometry, np.asarray(ctrl.K_pose)
    oc, ew = res.diagnostics["omega_c"], res.diagnostics["e_w"]
    meas = np.empty_like(res.x)
    for k in range(len(res.t)):
        xi_d, xi_d_dot = res.xi_d[k], res.xi_d_dot[k]
        e_th = (xi_d_dot[2] + g.r * np.sum(oc[k]) / (3 * g.l)) / K[2]
        H = wheel_matrix(xi_d[2] + e_th, g)
        v = g.r * np.linalg.solve(H, oc[k])  # = xi_d_dot - K e_m
        e = (xi_d_dot - v) / K
        meas[k, :3] = xi_d + np.array([e[0], e[1], e_th])
        meas[k, 3:] = g.r * np.linalg.solve(H, oc[k] - ew[k])
    return meas


@pytest.mark.parametrize("backend", BACKENDS)
def test_noise_std_per_channel_is_measured_in_the_measurement(backend):
    """Six different standard deviations: the noise measured on each channel of the recorded measurement
    (recovered from the controller's diagnostics, minus the true state) has that std, zero mean and no
    correlation from one sample to the next. Pose and velocity levels swapped, or one level used for all,
    fail. 2001 samples: the std estimate is within 1.6 % (one sigma) of the truth; 8 % is allowed."""
    robot = paper_robot()
    ctrl = InverseKinematicsPID(robot.geometry, K_pose=(1.5, 2.0, 2.5))
    std = np.array([1e-3, 2e-3, 3e-3, 1e-2, 2e-2, 4e-2])
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 2.0, mode="sampled", output_dt=1e-3,
                   noise_std=(std[:3], std[3:]), rng=np.random.default_rng(2024), backend=backend)
    assert res.ok and len(res.t) == 2001
    noise = _measurement_from_pid(res, ctrl) - res.x
    n = len(noise)
    np.testing.assert_allclose(np.std(noise, axis=0), std, rtol=0.08)
    assert np.all(np.abs(np.mean(noise, axis=0)) < 5 * std / np.sqrt(n))
    lag1 = np.array([np.corrcoef(noise[1:, i], noise[:-1, i])[0, 1] for i in range(6)])
    assert np.all(np.abs(lag1) < 5 / np.sqrt(n))
    # Without noise the same recovery gives the true state back: the method itself adds nothing.
    clean = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.2, mode="sampled", output_dt=1e-3,
                     backend=backend)
    np.testing.assert_allclose(_measurement_from_pid(clean, ctrl), clean.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_recorded_rng_state_replays_the_noise(backend):
    """options["rng_state"] is the Generator's state when the run began: a Generator set to it replays the run
    bit for bit (a state recorded after the draws would replay nothing)."""
    robot, ctrl = paper_robot(), paper_controller()
    kw = dict(mode="sampled", noise_std=(1e-3, 1e-2), backend=backend)
    a = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.2, rng=np.random.default_rng(9), **kw)
    replay = np.random.default_rng()
    replay.bit_generator.state = a.options["rng_state"]
    b = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.2, rng=replay, **kw)
    np.testing.assert_array_equal(b.u_cmd, a.u_cmd)


# ------------------------------------------------------------------------------------------------ output_dt

@pytest.mark.parametrize("backend", BACKENDS)
def test_output_dt_sets_the_grid_not_the_trajectory(backend):
    """Continuous: rows at multiples of output_dt up to t_final, on a trajectory the grid does not steer (the
    solver's steps are the same, dense output is read at the grid). Sampled: one row every round(output_dt/T)
    samples plus the last; the same samples whatever the stride."""
    robot, ctrl, ref = paper_robot(), paper_controller(), paper_reference()
    a = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 1.0, output_dt=0.01, backend=backend)
    b = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 1.0, output_dt=0.05, backend=backend)
    np.testing.assert_allclose(a.t, np.arange(101) * 0.01, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.t, np.arange(21) * 0.05, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.x[::5], b.x, rtol=0, atol=1e-13)
    assert a.stats["rhs_evaluations"] == b.stats["rhs_evaluations"]
    kw = dict(mode="sampled", sample_time=1e-3, backend=backend)
    c = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 0.5, output_dt=1e-3, **kw)
    d = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 0.5, output_dt=0.0042, **kw)  # 4 samples per row
    assert len(c.t) == 501
    np.testing.assert_allclose(d.t[:-1], np.arange(0, 501, 4)[: len(d.t) - 1] * 1e-3, rtol=0, atol=1e-12)
    assert d.t[-1] == pytest.approx(0.5)  # the last sample is always recorded
    np.testing.assert_array_equal(d.x[:-1], c.x[::4][: len(d.t) - 1])
    np.testing.assert_array_equal(d.x[-1], c.x[-1])


# ---------------------------------------------------------------------------------- method, rtol and atol

HORIZON = 0.5


@pytest.fixture(scope="module")
def exact():
    """Section IV over 0.5 s by SciPy's DOP853 at rtol 1e-13, atol 1e-14, outside omniadapt.simulate: the
    states and estimates at t = 0, 0.1, ..., 0.5 to ~1e-12."""
    ctrl = paper_controller()
    t = np.linspace(0.0, HORIZON, 6)
    z0 = np.concatenate([PAPER_INITIAL_STATE, ctrl.initial_state()])
    sol = solve_ivp(closed_loop.rhs(paper_robot(), ctrl, paper_reference()), (0.0, HORIZON), z0,
                    method="DOP853", rtol=1e-13, atol=1e-14, t_eval=t)
    assert sol.success
    return sol.y.T


def _error(res, exact):
    return float(np.max(np.abs(np.hstack([res.x, res.xc]) - exact)))


def _run(**kw):
    return simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, HORIZON,
                    output_dt=0.1, **kw)


@pytest.fixture(scope="module")
def rk45():
    return _run(method="RK45", backend="numpy")


@pytest.mark.parametrize("method", sorted(SOLVER_NAMES))
def test_each_method_is_used_and_meets_the_tolerance(method, exact, rk45):
    """Every method reaches the default accuracy (measured errors 1e-9 to 4e-8 at rtol 1e-8 over 1 s; 1e-7
    allowed) and is the one that ran: its solution is not RK45's bit for bit, nor is its work."""
    res = _run(method=method)
    assert res.ok and res.options["method"] == method
    assert _error(res, exact) < 1e-7
    if method != "RK45":
        assert np.max(np.abs(res.x - rk45.x)) > 0.0
        assert res.stats["rhs_evaluations"] != rk45.stats["rhs_evaluations"]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("option", "loose", "tight", "other", "bound"), [
    ("rtol", 1e-5, 1e-8, {"atol": 1e-13}, 20.0),
    ("atol", 1e-4, 1e-8, {"rtol": 1e-12}, 50.0),
])
def test_tolerances_control_the_error(backend, exact, option, loose, tight, other, bound):
    """Error against the independent integration, with the other tolerance out of the way: below 20 rtol
    (measured 0.6-2.4 rtol over 1 s) or 50 atol (measured 3-7 atol); the tighter tolerance gives a >= 100 times
    smaller error, with more work."""
    runs = {v: _run(**{option: v}, **other, backend=backend) for v in (loose, tight)}
    errors = {v: _error(res, exact) for v, res in runs.items()}
    assert errors[loose] < bound * loose and errors[tight] < bound * tight
    assert errors[tight] < errors[loose] / 100
    assert runs[tight].stats["rhs_evaluations"] > runs[loose].stats["rhs_evaluations"]
    assert runs[loose].options[option] == loose
