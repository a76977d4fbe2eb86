"""The simulator: Section IV convergence, the baseline's singularity, V along runs, sampled -> continuous,
options, divergence handling, exports and metrics."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    DivergenceLimits,
    PureAdaptiveLinearizing,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.model import mass_matrix
from omniadapt.simulation import compute_metrics


@pytest.fixture(scope="module")
def section4():
    robot = paper_robot()
    return {mode: simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 60.0, mode=mode)
            for mode in ("continuous", "sampled")}


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_section4_proposed_converges(section4, mode):
    res = section4[mode]
    assert res.status == "ok" and res.diverged_at is None
    m = res.metrics()
    # Ultimate boundedness inside the eps = 0.05 layer (ERRATA 9): measured 2.7e-3 in both modes; the bound
    # is 5e-3, two orders below the initial error 0.3.
    assert m.final_error < 5e-3
    # And it gets there at the rate Lam = 2 sets: max_i |e_i| falls below 1 cm for good at 3.41 s in both modes
    # (measured), below 2 cm at 3.03 s (Lam = 1.5: 2.45 s; k_s barely matters, 3.54 s at k_s = 1).
    assert 2.5 < m.settling_time < 4.5
    assert 2.5 < res.metrics(settle_tol=0.02).settling_time < m.settling_time
    # Once settled it stays settled: below 5 mm from 10 s on (measured at most 4.8e-3, on [10, 20]; a layer
    # eps = 0.1 gives 8.2e-3 there while its final error, 3.9e-3, would still pass the bound above).
    assert np.max(np.abs(res.e[res.t >= 10.0])) < 5e-3
    assert np.all(np.isfinite(res.u)) and m.max_abs_voltage < 24.0  # the study's voltage budget holds


def test_modes_agree_on_section4(section4):
    a, b = section4["continuous"].metrics(), section4["sampled"].metrics()
    # 1 kHz sampling is first order with error ~1e-3 of the state scale (see the convergence-order test)
    assert a.final_error == pytest.approx(b.final_error, rel=0.05)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_pure_adaptive_fails_within_seconds(mode, backend):
    """Fig. 5: the baseline ends diverged, or with voltages an order of magnitude above the proposed law's.

    Measured: continuous, |u| > 1e6 V at 0.013 s. Sampled at 1 kHz the loop is chaotic near its singular set
    (round-off grows ~1e4 per 10 ms), so the backends' trajectories part after ~0.1 s and their details depend
    on round-off; what both show, with every sample recorded, is held voltages of 1e3-6e3 V within 2 s (the
    proposed law peaks at 20.1 V) and a lost track (final error 0.4-0.8 m)."""
    robot = paper_robot()
    res = simulate(robot, PureAdaptiveLinearizing(robot.geometry, paper_gains()), paper_reference(),
                   PAPER_INITIAL_STATE, 10.0, mode=mode, backend=backend,
                   output_dt=1e-3 if mode == "sampled" else 0.01)
    proposed_peak = 20.1  # Section IV, studies/SENSITIVITY.md
    if mode == "continuous":
        # The voltage limit trips at the singular time t* = 0.0126154868 s of an independent integration
        # (test_divergence.py derives it and the 1e-6 s tolerance); not a collapsed step or the state limit.
        assert res.status == "diverged" and "voltage" in res.message and "step" not in res.message
        assert res.diverged_at == pytest.approx(0.0126154868, abs=1e-6)
    if res.status == "diverged":
        assert 0.0 < res.diverged_at < 10.0
        assert "singularity" in res.message or "state" in res.message
    else:
        assert mode == "sampled"
        assert np.max(np.abs(res.u[res.t < 2.0])) > 10 * proposed_peak
        assert res.metrics().final_error > 0.05  # 20x the proposed law's 2.7e-3
    # What was computed before a blow-up is kept, and nothing non-finite is written.
    assert len(res.t) >= 1 and (res.diverged_at is None or res.t[-1] <= res.diverged_at)
    for arr in (res.x, res.xc, res.u, res.V, *res.diagnostics.values()):
        assert np.all(np.isfinite(arr))
    if mode == "continuous":
        # No crawl towards the singularity: the run stops after a bounded amount of work.
        assert res.stats["rhs_evaluations"] < 100_000


def test_V_nonincreasing_outside_boundary_layer_when_lambda0_valid():
    """Theorem 1 along a run, on a robot where lam0 = 0.04 <= 0.0422 is valid: V never rises while
    ||S|| >= eps (inside the layer the Remark 2 law trades exact decrease for no chattering)."""
    robot = paper_robot()
    ctrl = paper_controller(lam0=0.04)
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 20.0, output_dt=0.001, rtol=1e-10,
                   atol=1e-12)
    nS = np.linalg.norm(res.diagnostics["S"], axis=1)
    outside = (nS[1:] >= ctrl.gains.eps) & (nS[:-1] >= ctrl.gains.eps)
    assert outside.sum() > 100  # the check is not vacuous
    dV = np.diff(res.V)
    # V ~ 10 at the start; integration at rtol 1e-10 leaves ~1e-9 of noise on each difference.
    assert np.max(dV[outside]) <= 1e-8
    # V is dominated by the parameter-error terms (Gamma_theta = 0.1 I weights them by 10); the drop it must
    # show is at least most of the initial S^T M S / 2, which the tracking removes.
    S0 = res.diagnostics["S"][0]
    W0 = 0.5 * S0 @ mass_matrix(res.x[0, 2], robot) @ S0
    assert res.V[0] - res.V[-1] > 0.5 * W0


def test_sampled_converges_to_continuous_at_first_order():
    """ZOH + forward Euler are first order: the gap to the continuous run halves with the sample time."""
    robot, ctrl = paper_robot(), paper_controller()
    kw = dict(t_final=2.0, output_dt=0.004)
    exact = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, rtol=1e-12, atol=1e-13, **kw)
    gaps = []
    for Ts in (4e-3, 2e-3, 1e-3, 5e-4):
        s = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, mode="sampled", sample_time=Ts, **kw)
        gaps.append(np.max(np.abs(s.x - exact.x)))
    orders = np.log2(np.array(gaps[:-1]) / np.array(gaps[1:]))
    np.testing.assert_allclose(orders, 1.0, atol=0.05)  # measured 1.00, 1.00, 1.00


def test_saturation_and_noise():
    robot, ctrl = paper_robot(), paper_controller()
    kw = dict(mode="sampled", u_max=3.0, noise_std=(1e-3, (1e-2, 1e-2, 2e-2)))
    a = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 5.0, rng=np.random.default_rng(1), **kw)
    b = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 5.0, rng=np.random.default_rng(1), **kw)
    c = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 5.0, rng=np.random.default_rng(2), **kw)
    assert np.max(np.abs(a.u)) <= 3.0 < np.max(np.abs(a.u_cmd))
    np.testing.assert_array_equal(a.x, b.x)  # seeded: reproducible
    assert np.max(np.abs(a.x - c.x)) > 1e-6  # and the noise is real
    assert a.options["rng_state"]["state"] != c.options["rng_state"]["state"]


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(mode="fast"), "mode = 'fast'"),
    (dict(t_final=-1.0), "t_final = -1.0: must be > 0"),
    (dict(x0=np.zeros(5)), r"x0 must have shape \(6,\)"),
    (dict(x0=np.full(6, np.nan)), "x0 = .*must be finite"),
    (dict(u_max=0.0), "u_max = 0.0: must be > 0"),
    (dict(noise_std=(0.1, 0.1), mode="sampled"), "needs rng"),
    (dict(noise_std=(0.1, 0.1), rng=np.random.default_rng(0)), "needs mode='sampled'"),
    (dict(noise_std=(-0.1, 0.1), rng=np.random.default_rng(0), mode="sampled"), r"noise_std\[0\]"),
    (dict(method="Euler"), "method = 'Euler'"),
    (dict(mode="sampled", sample_time=0.0), "sample_time = 0.0"),
    (dict(backend="gpu"), "backend = 'gpu'"),
    (dict(plant="paper"), "plant = 'paper'"),
])
def test_bad_options_name_the_argument(kwargs, message):
    args = dict(plant=paper_robot(), controller=paper_controller(), reference=paper_reference(),
                x0=PAPER_INITIAL_STATE, t_final=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        simulate(**args)


def test_divergence_limits_stop_a_run_and_keep_its_past():
    robot = paper_robot()
    res = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 10.0,
                   limits=DivergenceLimits(voltage=5.0))
    assert res.status == "diverged" and "5 V" in res.message
    assert len(res.t) > 0 and np.all(np.isfinite(res.x))
    # When: the unlimited run's |u| crosses 5 V between its 98 and 99 ms grid points; the limit is checked at
    # the solver's stages, so it trips within the step after the last accepted state (the last row kept).
    full = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.2, output_dt=1e-3)
    k = int(np.argmax(np.max(np.abs(full.u_cmd), axis=1) > 5.0))
    assert full.t[k] == pytest.approx(0.099)
    assert res.t[-1] <= full.t[k] and full.t[k - 1] <= res.diverged_at <= res.t[-1] + 0.02
    # Its past is the unlimited run's, on the grid rows before the last accepted state.
    np.testing.assert_allclose(res.x[:-1], full.x[::10][: len(res.t) - 1], rtol=0, atol=1e-12)


def test_exports(tmp_path, section4):
    res = section4["sampled"]
    path = res.to_csv(tmp_path / "run.csv")
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert {"t", "x", "e_theta", "u1", "rho_bar3", "V"} <= set(header)
    assert len(rows) == len(res.t) + 1
    np.testing.assert_allclose([float(v) for v in rows[-1][:2]], [res.t[-1], res.xi[-1, 0]], rtol=1e-9)
    d = res.to_dict()
    assert d["status"] == "ok" and d["x"].shape == (len(res.t), 6) and "rho_bar" in d["diagnostics"]
    with pytest.raises(ValueError):
        res.x[0, 0] = 1.0  # results are immutable


def test_metrics_on_known_signals():
    """A synthetic result with known answers for every metric."""
    from types import SimpleNamespace

    t = np.linspace(0, 20, 2001)
    e = np.column_stack([np.exp(-t), 0.5 * np.exp(-t), np.zeros_like(t)])
    u = np.column_stack([np.ones_like(t), np.zeros_like(t), np.where(t < 10, 0.0, 2.0)])
    m = compute_metrics(SimpleNamespace(t=t, e=e, u=u, status="ok", diverged_at=None), settle_tol=0.01)
    assert m.max_error == (1.0, 0.5, 0.0)
    assert m.final_error == pytest.approx(np.exp(-10), rel=1e-12)
    assert m.settling_time == pytest.approx(np.log(100), abs=0.01)  # first time e_x < 0.01 for good
    assert m.control_energy == pytest.approx(20 + 4 * 10, rel=1e-3)
    assert m.max_abs_voltage == 2.0 and m.total_variation == pytest.approx(2.0)
    assert m.rms_error[0] == pytest.approx(np.sqrt((1 - np.exp(-40)) / 40), rel=1e-2)


def test_lyapunov_series_matches_mass_matrix_form(section4):
    """The vectorised V of (31) against S^T M S / 2 + the estimate terms, assembled with mass_matrix."""
    from omniadapt.model import parameter_vector

    res = section4["continuous"]
    g, robot = res.controller.gains, res.robot
    for k in (0, 17, len(res.t) - 1):
        S = res.diagnostics["S"][k]
        th, a = res.xc[k, :7] - parameter_vector(robot), res.xc[k, 7:] - np.asarray(robot.physics.a)
        expected = 0.5 * (S @ mass_matrix(res.x[k, 2], robot) @ S + th @ np.linalg.solve(g.Gamma_theta, th)
                          + a @ np.linalg.solve(g.Gamma_a, a))
        assert res.V[k] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_singular_at_the_first_instant(mode, backend):
    """a_hat(0) = 0 makes the pure law non-finite at t = 0: the run ends at once, diverged, with no NaN rows."""
    robot = paper_robot()
    ctrl = PureAdaptiveLinearizing(robot.geometry, paper_gains(a_hat0=np.zeros(3)))
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 1.0, mode=mode, backend=backend)
    assert res.status == "diverged" and res.diverged_at == 0.0
    assert "non-finite" in res.message
    for arr in (res.x, res.u, *res.diagnostics.values()):
        assert np.all(np.isfinite(arr))
