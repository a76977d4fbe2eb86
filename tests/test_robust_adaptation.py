"""The robust adaptation options (controllers/robust.py): validation, the projection keeps every estimate in its
box in both modes, and the compiled kernel agrees with the NumPy laws (same bars as the other kernels)."""

from __future__ import annotations

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    robust_controller,
    simulate,
)
from omniadapt.controllers import paper, robust
from omniadapt.fast import ControllerStep
from omniadapt.scenario import ScenarioError, parse_scenario

G = paper_robot().geometry
REL = 1e-10  # as tests/test_fast_equivalence.py: a few ulps of the largest term, with orders of room
# Boxes tight enough that the estimates reach them within a second of Section IV (the paper law's a_hat_1 falls
# below 0.12 within 0.1 s, its b_hat rise past 0.05 within ~1 s), so every branch of the projection runs.
TIGHT = dict(theta_bounds=(-0.05, 0.05), a_bounds=(0.12, 0.2))
COMBOS = {"deadzone": dict(deadzone=True), "sigma": dict(sigma=0.5), "theta_bounds": dict(theta_bounds=TIGHT[
    "theta_bounds"]), "a_bounds": dict(a_bounds=TIGHT["a_bounds"]), "all": dict(deadzone=True, sigma=0.5, **TIGHT)}
LAWS = {"proposed": SingularityFreeAdaptive, "pure": PureAdaptiveLinearizing, "ce": CertaintyEquivalenceAdaptive}


def _close(a, b, rel=REL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


@pytest.mark.parametrize("kwargs, message", [
    (dict(a_bounds=(0.0, 1.0)), "must be > 0"),
    (dict(a_bounds=(0.2, 0.1)), "every lower bound must be < its upper bound"),
    (dict(a_bounds=(0.2, 1.0)), "a_hat0 = .* lies outside a_bounds"),
    (dict(theta_bounds=(1.0, 2.0)), "theta_hat0 = .* lies outside theta_bounds"),
    (dict(theta_bounds=(-1.0, [1.0] * 6)), "must be a number or 7 numbers"),
    (dict(theta_bounds=(-1.0, np.inf)), "must be finite"),
    (dict(theta_bounds=3.0), "must be a pair"),
    (dict(sigma=-0.1), "sigma = -0.1: must be >= 0"),
    (dict(deadzone=1), "deadzone = 1: must be True or False"),
])
def test_bad_options_name_the_option(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SingularityFreeAdaptive(G, paper_gains(), **kwargs)


def test_options_that_need_a_layer_or_a_diagonal_gain():
    with pytest.raises(ValueError, match="deadzone=True needs a boundary layer eps > 0"):
        SingularityFreeAdaptive(G, paper_gains(eps=0.0), deadzone=True)
    full = np.eye(7) * 0.1 + 0.01
    with pytest.raises(ValueError, match="theta_bounds needs a diagonal Gamma_theta"):
        SingularityFreeAdaptive(G, paper_gains(Gamma_theta=full), theta_bounds=(-1, 1))
    SingularityFreeAdaptive(G, paper_gains(Gamma_theta=full), sigma=0.1)  # leakage takes any SPD gain
    # The CE law's own floor a_min is the floor of its a_hat box.
    ce = CertaintyEquivalenceAdaptive(G, paper_gains(), a_min=0.1, a_bounds=(0.05, 0.3))
    np.testing.assert_array_equal(ce.project_state(np.r_[np.zeros(7), 0.07, 0.5, 0.2])[7:], [0.1, 0.3, 0.2])
    with pytest.raises(ValueError, match="must exceed a_min"):
        CertaintyEquivalenceAdaptive(G, paper_gains(), a_min=0.1, a_bounds=(0.01, 0.1))


def test_smooth_projection_only_slows_outward_rates_near_a_bound():
    lo, hi = np.zeros(3), np.full(3, 10.0)  # band 0.5
    x = np.array([5.0, 9.75, 10.0])
    np.testing.assert_array_equal(robust.smooth_projection(x, np.ones(3), lo, hi), [1.0, 0.5, 0.0])
    np.testing.assert_array_equal(robust.smooth_projection(x, -np.ones(3), lo, hi), -np.ones(3))  # inward
    np.testing.assert_array_equal(robust.smooth_projection(10.0 - x, -np.ones(3), lo, hi), [-1.0, -0.5, 0.0])
    assert robust.deadzone_factor(np.array([0.03, 0.04, 0.0]), 0.05) == 0.0  # ||S|| = eps: still inside
    assert robust.deadzone_factor(np.array([0.0, 0.0, 0.2]), 0.05) == pytest.approx(0.75)


def test_no_option_no_change():
    """Off (the default) the law is the paper's (30), bit for bit; projection is then a no-op."""
    ctrl = paper_controller()
    assert not ctrl.modified and ctrl.project_state(np.ones(10)) is not None
    xc = np.r_[np.linspace(-1, 1, 7), 0.1, 0.2, 0.3]
    np.testing.assert_array_equal(ctrl.project_state(xc), xc)
    # Boxes whose bands (5 % of the width inside each bound) are far from the estimates: the rates are the
    # paper's, to the last bit. (The band scales with the width: a_bounds = (1e-6, 1e6) would slow a_hat = 0.1.)
    huge = SingularityFreeAdaptive(G, paper_gains(), theta_bounds=(-1e6, 1e6), a_bounds=(0.01, 1.0))
    x, ref = np.r_[0.2, 0.3, 0.1, 0.0, 0.1, 0.2], paper_reference()(1.0)
    np.testing.assert_array_equal(huge.evaluate(1.0, x, xc, ref).dxc, ctrl.evaluate(1.0, x, xc, ref).dxc)


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("combo", list(COMBOS))
def test_controller_step_matches_reference(law, combo, rng):
    ctrl = LAWS[law](G, paper_gains(), **COMBOS[combo])
    step = ControllerStep(ctrl)
    lo = np.r_[np.full(7, -0.06), 0.11, 0.11, 0.11]
    hi = np.r_[np.full(7, 0.06), 0.21, 0.21, 0.21]
    for _ in range(100):
        x = rng.normal(size=6) * 0.2
        xc = lo + rng.uniform(size=10) * (hi - lo)  # inside, near and just outside the tight boxes
        ref = (rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.2)
        u, dxc = step(0.0, x, xc, np.concatenate(ref))
        sig = ctrl.evaluate(0.0, x, xc, ref)
        _close(u, sig.u)
        _close(dxc, sig.dxc)


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
@pytest.mark.parametrize("combo", list(COMBOS))
def test_short_runs_agree(mode, combo):
    """0.5 s of Section IV on both backends, as test_fast_equivalence.test_short_runs_agree (1e-8: round-off
    growth over a closed loop with time constants ~0.1 s). The dead zone and the leakage keep the right-hand side
    smooth enough that the continuous runs take the same steps. The projection's rate factor is Lipschitz with
    kinks (at the band's edge and where a rate changes sign): there, as at the CE projection, the two paths'
    step sequences part on round-off and agreement drops to the integration accuracy (measured 8e-7): 1e-5,
    without equal counts."""
    robot = paper_robot()
    ctrl = SingularityFreeAdaptive(robot.geometry, paper_gains(), **COMBOS[combo])
    kw = dict(mode=mode, output_dt=0.01)
    fast = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.5, backend="numba", **kw)
    ref = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.5, backend="numpy", **kw)
    assert fast.status == ref.status == "ok" and len(fast.t) == len(ref.t)
    kinked = mode == "continuous" and (ctrl.theta_bounds is not None or ctrl.a_bounds is not None)
    rel = 1e-5 if kinked else 1e-8
    _close(fast.x, ref.x, rel=rel)
    _close(fast.xc, ref.xc, rel=rel)
    _close(fast.u_cmd, ref.u_cmd, rel=100 * rel)  # u is ~1/a_hat times the state: less well conditioned
    if mode == "continuous" and not kinked:
        assert fast.stats["rhs_evaluations"] == ref.stats["rhs_evaluations"]


@pytest.mark.parametrize("law", ["proposed", "ce"])
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_every_projected_estimate_stays_in_its_box(law, mode):
    """Tight boxes that the estimates press against: the clip after each Euler step (sampled) keeps every
    recorded estimate inside exactly. The smooth projection (continuous) makes the box forward invariant for the
    ODE; the solver's solution stays inside to its integration error (measured up to 2.5e-6 of the box width at
    rtol 1e-8, the rate factor being stiff in the band): 1e-5 of the width, and the excursion shrinks with the
    tolerances (it is integration error, not a leak of the projection)."""
    robot = paper_robot()
    ctrl = LAWS[law](robot.geometry, paper_gains(), **TIGHT)

    def outside(**kw):
        res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 4.0, mode=mode, output_dt=0.001, **kw)
        assert res.ok
        th, a = res.theta_hat, res.a_hat
        return res, max(np.max(np.abs(th)) / 0.05 - 1, np.max(a - 0.2) / 0.08, np.max(0.12 - a) / 0.08, 0.0)

    res, excess = outside()
    th, a = res.theta_hat, res.a_hat
    if mode == "sampled":
        assert excess == 0.0
    else:
        assert excess <= 1e-5
        assert outside(rtol=1e-10, atol=1e-12)[1] <= max(excess / 5, 1e-9)
    band = robust.PROJECTION_BAND * np.array([0.1, 0.08])
    assert np.max(np.abs(th)) > 0.05 - band[0]  # pressed into the band: the projection acted
    assert np.min(a) < 0.12 + band[1]
    free = simulate(robot, LAWS[law](robot.geometry, paper_gains()), paper_reference(), PAPER_INITIAL_STATE, 4.0,
                    mode=mode, output_dt=0.001)
    assert np.max(np.abs(free.theta_hat)) > 0.06 or np.min(free.a_hat) < 0.11  # without it they would leave


def test_robust_controller_is_the_documented_preset():
    ctrl = robust_controller()
    assert isinstance(ctrl, SingularityFreeAdaptive) and ctrl.gains == paper_controller().gains
    assert ctrl.theta_bounds == robust.parameter_box(paper_robot(), paper.ROBUST_THETA_UNCERTAINTY)
    assert ctrl.a_bounds == robust.motor_box(0.15, paper.ROBUST_A_FACTOR, paper.ROBUST_A_FLOOR)
    assert ctrl.a_bounds == ((paper.ROBUST_A_FLOOR,) * 3, (0.15 * paper.ROBUST_A_FACTOR,) * 3)
    assert (ctrl.deadzone, ctrl.sigma) == (paper.ROBUST_DEADZONE, paper.ROBUST_SIGMA)
    assert robust_controller(sigma=0.2, eps=0.1).sigma == 0.2
    assert robust_controller(eps=0.1).gains.eps == 0.1
    # The true parameters of the Section IV robot lie a band inside the preset's boxes (robust, item 2).
    from omniadapt.model import parameter_vector

    for true, (lo, hi) in ((parameter_vector(paper_robot()), ctrl.theta_bounds),
                           (paper_robot().physics.a, ctrl.a_bounds)):
        lo, hi = np.array(lo), np.array(hi)
        band = robust.PROJECTION_BAND * (hi - lo)
        assert np.all(true >= lo + band) and np.all(true <= hi - band)


def test_motor_box_with_a_floor():
    assert robust.motor_box(0.15, 3.0) == ((0.15 / 3.0,) * 3, (0.15 * 3.0,) * 3)
    assert robust.motor_box((0.1, 0.2, 0.3), 2.0, 1e-12) == ((1e-12,) * 3, (0.2, 0.4, 0.6))
    for floor, msg in ((0.0, r"floor = 0.0: must be > 0"), (0.2, r"floor = 0.2: must be below the nominal a")):
        with pytest.raises(ValueError, match=msg):
            robust.motor_box((0.1, 0.2, 0.3), 2.0, floor)


def test_scenario_keys_of_the_options():
    sc = parse_scenario({"controller": {"kind": "proposed", "deadzone": True, "sigma": 0.01,
                                        "theta_bounds": [-1.0, [24.0, 42.5, 3.2, 3.2, 0.6, 0.3, 0.45]],
                                        "a_bounds": [0.05, 0.45]}})
    assert sc.controller.deadzone and sc.controller.sigma == 0.01 and sc.controller.a_bounds[0] == (0.05,) * 3
    assert sc.controller.theta_bounds[1][1] == 42.5
    for bad, msg in (({"deadzone": 1}, "deadzone = 1: must be true or false"),
                     ({"a_bounds": [0.0, 1.0]},
                      r"\[controller\] a_bounds\[0\] = \[0.0, 0.0, 0.0\]: the lower bounds must be > 0"),
                     ({"sigma": "x"}, "sigma = 'x': must be a number")):
        with pytest.raises(ScenarioError, match=msg):
            parse_scenario({"controller": {"kind": "certainty_equivalence", **bad}})
