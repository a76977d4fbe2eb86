"""The C export of the robust adaptation options (deadzone, theta_bounds, a_bounds, sigma), compiled and
called through ctypes, against ControllerStep (the compiled kernel), the NumPy reference ``evaluate`` /
``project_state`` and a sampled closed loop; and the export-c command with the options in a scenario."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniadapt import (
    CertaintyEquivalenceAdaptive,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    paper_controller,
    paper_gains,
    paper_robot,
    robust_controller,
)
from omniadapt.controllers.robust import PROJECTION_BAND, motor_box, parameter_box
from omniadapt.export import generate_c
from omniadapt.export.build import compile_c
from omniadapt.fast import ControllerStep
from test_export_c import (  # the same compiler probe, state sampler, error metric and C driver
    CC,
    REL_STEP,
    U_BLOCKS,
    XC_BLOCKS,
    _relerr,
    _run_c,
    build_all,
    c_loop_matches_sampled_simulate,
    check_against_numpy,
    needs_cc,
    random_states,
)

N_STATES = 4000
_THETA_BOX = parameter_box(paper_robot(), 2.0)  # a different width per coordinate


def controllers():
    """Each option alone on the proposed law, the robust preset, and combinations on the other two laws (the CE
    one with a_min above some of its a_bounds lower bounds: the floor of the a_hat box is their max)."""
    g = paper_robot().geometry
    rng = np.random.default_rng(11)
    A = rng.normal(size=(7, 7))
    B = rng.normal(size=(3, 3))
    full = paper_gains(Gamma_theta=0.1 * (A @ A.T / 7 + np.eye(7)), Gamma_a=0.5 * (B @ B.T / 3 + np.eye(3)),
                       theta_hat0=rng.normal(size=7), a_hat0=np.array([0.12, 0.2, 0.16]))
    return {
        "deadzone": SingularityFreeAdaptive(g, paper_gains(), deadzone=True),
        "theta_bounds": SingularityFreeAdaptive(g, paper_gains(), theta_bounds=_THETA_BOX),
        "a_bounds": SingularityFreeAdaptive(g, paper_gains(), a_bounds=((0.05, 0.06, 0.07), (0.4, 0.5, 0.6))),
        "sigma": SingularityFreeAdaptive(g, full, sigma=0.3),  # full Gamma matrices in the leak
        "robust": robust_controller(g),
        # the preset before the strict study (a_hat in [a_hat0 / 3, 3 a_hat0], sigma = 0.01): a_hat_1 sits in the
        # band of its floor for most of a Section IV run
        "robust_sigma001": robust_controller(g, sigma=0.01, a_bounds=motor_box(0.15, 3.0)),
        "pure_all": PureAdaptiveLinearizing(g, paper_gains(), deadzone=True, theta_bounds=_THETA_BOX,
                                            a_bounds=(0.02, 0.5), sigma=0.05),
        "ce_all": CertaintyEquivalenceAdaptive(g, paper_gains(Gamma_a=np.array([0.5, 1.0, 2.0])), a_min=0.06,
                                               deadzone=True, a_bounds=((0.03, 0.08, 0.05), (0.4, 0.3, 0.5)),
                                               sigma=0.02),
        "ce_theta": CertaintyEquivalenceAdaptive(g, paper_gains(), a_min=0.02, theta_bounds=_THETA_BOX),
    }


def _boxes(ctrl):
    """(slice of xc, lower, upper) of each box the controller projects onto (the a_hat box with its floor)."""
    out = []
    if ctrl.theta_bounds is not None:
        out.append((slice(0, 7), *map(np.array, ctrl.theta_bounds)))
    if ctrl.a_bounds is not None:
        lo = np.array(ctrl.a_bounds[0])
        if isinstance(ctrl, CertaintyEquivalenceAdaptive):
            lo = np.maximum(lo, ctrl.a_min)
        out.append((slice(7, 10), lo, np.array(ctrl.a_bounds[1])))
    return out


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return build_all(controllers(), tmp_path_factory)


def robust_states(rng, n, ctrl):
    """random_states, then: each box coordinate (in 85 % of the rows) inside, in the band next to either bound, on
    a bound, or outside it; and a seventh of the rows with e = 0 and ||S|| = ||e_dot|| within 20 % of eps, on both
    sides of the dead zone's layer (random_states already has ||S|| << eps, S = 0 and generic ||S|| >> eps)."""
    x, xc, ref = random_states(rng, n, ctrl)
    for sl, lo, hi in _boxes(ctrl):
        width = hi - lo
        band = PROJECTION_BAND * width
        shape = (n, lo.size)
        u = rng.uniform(size=shape)
        where = rng.integers(0, 7, size=shape)
        vals = np.choose(where, [lo + band + u * (width - 2 * band), lo + u * band, hi - u * band,
                                 np.broadcast_to(lo, shape), np.broadcast_to(hi, shape), lo - u * band, hi + u * band])
        rows = rng.uniform(size=n) < 0.85
        xc[rows, sl] = vals[rows]
    layer = np.arange(n) % 7 == 6
    v = rng.normal(size=(layer.sum(), 3))
    v *= (ctrl.gains.eps * rng.uniform(0.8, 1.2, size=(len(v), 1))) / np.linalg.norm(v, axis=1, keepdims=True)
    x[layer, :3] = ref[layer, :3]
    x[layer, 3:] = ref[layer, 3:6] + v
    return x, xc, ref


def _step_all(ctrl, x, xc, ref):
    """ControllerStep's u, dxc and S at every row."""
    step = ControllerStep(ctrl)
    u, dxc, S = np.empty((len(x), 3)), np.empty_like(xc), np.empty((len(x), 3))
    with np.errstate(all="ignore"):
        for k in range(len(x)):
            u[k], dxc[k] = step(0.3, x[k], xc[k], ref[k])
            S[k] = step.diag[:3]
    return u, dxc, S


@needs_cc
@pytest.mark.parametrize("name", list(controllers()))
def test_output_and_update_match_controller_step(built, name, rng):
    ctrl, cc, _ = built[name]
    x, xc, ref = robust_states(rng, N_STATES, ctrl)
    dt = np.where(np.arange(N_STATES) % 2 == 1, 1.0, 1e-3)  # dt = 1: xc_new - xc is dxc, undiluted
    u_ref, dxc, S = _step_all(ctrl, x, xc, ref)
    with np.errstate(all="ignore"):
        stepped = xc + dt[:, None] * dxc
        xc_ref = np.array([ctrl.project_state(row) for row in stepped])
    u, xc_new = _run_c(cc, 0.3, x, xc, ref, dt)
    err_u, err_xc = _relerr(u, u_ref, U_BLOCKS), _relerr(xc_new, xc_ref, XC_BLOCKS)
    assert err_u.max() <= REL_STEP and err_xc.max() <= REL_STEP, (err_u.max(), err_xc.max())
    # the sampler reached what each option does (else this test would not exercise it)
    plain = replace(ctrl, deadzone=False, theta_bounds=None, a_bounds=None, sigma=0.0)
    _, dxc_plain, _ = _step_all(plain, x, xc, ref)
    changed = np.sum(np.any(dxc != dxc_plain, axis=1) & np.all(np.isfinite(dxc_plain), axis=1))
    assert changed > N_STATES // 4, changed  # the options changed the rates
    if ctrl.deadzone:
        nS = np.linalg.norm(S, axis=1)
        assert np.sum((nS > 0) & (nS <= ctrl.gains.eps)) > 500  # frozen inside the layer ...
        assert np.sum((nS > ctrl.gains.eps) & (nS < 1.2 * ctrl.gains.eps)) > 200  # ... slowed just outside it
    for sl, lo, hi in _boxes(ctrl):
        band = PROJECTION_BAND * (hi - lo)
        in_band = ((xc[:, sl] >= lo) & (xc[:, sl] < lo + band)) | ((xc[:, sl] <= hi) & (xc[:, sl] > hi - band))
        assert np.sum(np.any(in_band & (dxc[:, sl] != dxc_plain[:, sl]), axis=1)) > 500  # the smooth projection
        assert np.sum(np.any(xc_ref[:, sl] != stepped[:, sl], axis=1)) > 500  # the clip after the Euler step
        inside = np.isnan(xc_new[:, sl]) | ((xc_new[:, sl] >= lo) & (xc_new[:, sl] <= hi))
        assert np.all(inside)  # and the C estimates end in their box, whatever the step


@needs_cc
@pytest.mark.parametrize("name", list(controllers()))
def test_output_and_update_match_numpy_reference(built, name, rng):
    """The C against the readable reference: evaluate (rates with the options), then project_state."""
    ctrl, cc, _ = built[name]
    check_against_numpy(ctrl, cc, *robust_states(rng, 600, ctrl))


@needs_cc
def test_option_members_hold_the_controllers_values_and_switch_at_run_time(built, rng):
    """Every member reads back bit for bit (absent boxes as -+inf); writing oa_params at run time turns an option
    off exactly as the Python controller without it (sigma = 0, deadzone = 0, a box set to -+INFINITY)."""
    for ctrl, cc, _ in built.values():
        for f in cc.fields:
            np.testing.assert_array_equal(cc.param(f.name), f.values)
        np.testing.assert_array_equal(cc.param("sigma"), [ctrl.sigma])
        np.testing.assert_array_equal(cc.param("eps"), [ctrl.gains.eps])
        lo = cc.param("a_lower")
        assert np.all(lo == (ctrl.a_bounds[0] if ctrl.a_bounds else -np.inf))  # raw; the CE floor is applied in C
    ctrl, cc, _ = built["pure_all"]
    cc.param("sigma")[:] = 0.0
    cc.param("deadzone")[:] = 0.0
    cc.param("theta_lower")[:] = -np.inf
    cc.param("theta_upper")[:] = np.inf
    try:
        off = replace(ctrl, sigma=0.0, deadzone=False, theta_bounds=None)
        x, xc, ref = robust_states(rng, 1000, ctrl)
        u_ref, dxc, _ = _step_all(off, x, xc, ref)
        with np.errstate(all="ignore"):
            xc_ref = np.array([off.project_state(row) for row in xc + dxc])
        u, xc_new = _run_c(cc, 0.3, x, xc, ref, np.ones(len(x)))
        assert _relerr(u, u_ref, U_BLOCKS).max() <= REL_STEP
        assert _relerr(xc_new, xc_ref, XC_BLOCKS).max() <= REL_STEP
    finally:
        cc._default(cc._params)  # oa_default_params: the module-scoped library back to its exported values


def test_paper_controllers_carry_no_option_code():
    """Options off cost nothing: no member, no code, no extra include (the same files as a law without options)."""
    g = paper_robot().geometry
    for ctrl in (paper_controller(g), PureAdaptiveLinearizing(g, paper_gains()),
                 CertaintyEquivalenceAdaptive(g, paper_gains())):
        files = generate_c(ctrl)
        for word in ("robust_rates", "INFINITY", "sigma", "deadzone", "theta_lower", "a_upper", "a_floor"):
            assert word not in files["oa_controller.c"] + files["oa_controller.h"], word
        assert "#include <math.h>" not in files["oa_controller.h"]
        assert generate_c(replace(ctrl, deadzone=False, sigma=0.0, theta_bounds=None, a_bounds=None)) == files
    # and the robust block is whole: one option brings every member, the others at their off values
    h = generate_c(SingularityFreeAdaptive(g, paper_gains(), sigma=0.1))["oa_controller.h"]
    for member in (".deadzone = 0.0,", ".sigma = 0.1,", ".theta_lower = {-INFINITY,", ".a_upper = {INFINITY,"):
        assert member in h, member


@needs_cc
@pytest.mark.parametrize("name, seconds, in_band_share", [("robust_sigma001", 10.0, 1 / 2), ("ce_all", 3.0, 1 / 2),
                                                         ("robust", 10.0, 1 / 10)])
def test_c_loop_matches_sampled_simulate_and_stays_in_its_boxes(built, name, seconds, in_band_share):
    """Section IV sampled at 1 kHz, the C controller driving the analytic plant; the Python controller in
    simulate(mode="sampled") gives the same run, and every C estimate stays in its box while some sit in the band
    next to a bound (so the projection acts in this loop: without it a_hat_1 falls to about 1e-8, ERRATA 15).
    The preset's leakage (sigma = 0.1) pulls a_hat_1 out of its floor's band after the first 2 s (20 % of the
    run); the previous preset's 0.01 leaves it there for most of the run."""
    ctrl, cc, _ = built[name]
    _, all_xc = c_loop_matches_sampled_simulate(ctrl, cc, seconds)
    in_band = np.zeros(len(all_xc), dtype=bool)
    for sl, lo, hi in _boxes(ctrl):
        assert np.all((all_xc[:, sl] >= lo) & (all_xc[:, sl] <= hi))
        band = PROJECTION_BAND * (hi - lo)
        in_band |= np.any((all_xc[:, sl] < lo + band) | (all_xc[:, sl] > hi - band), axis=1)
    assert in_band.sum() > in_band_share * len(all_xc), in_band.sum()  # an estimate in a band: projected


def test_cli_exports_the_options_of_a_scenario(tmp_path, capsys):
    from omniadapt.cli.main import main

    cases = {
        "preset.toml": ('[controller]\nkind = "proposed"\npreset = "robust"\nsigma = 0.02\n',
                        (".sigma = 0.02,", ".deadzone = 0.0,", ".theta_upper = {24.0,", "SingularityFreeAdaptive")),
        "keys.toml": ('[controller]\nkind = "pure_adaptive"\ndeadzone = true\nsigma = 0.5\n'
                      "theta_bounds = [-3.0, 4.0]\na_bounds = [[0.05, 0.06, 0.07], 0.9]\n",
                      (".deadzone = 1.0,", ".sigma = 0.5,", ".eps = 0.05,", ".theta_lower = {-3.0, -3.0,",
                       ".a_lower = {0.05, 0.06, 0.07},", ".a_upper = {0.9, 0.9, 0.9},")),
    }
    for name, (text, expected) in cases.items():
        (tmp_path / name).write_text(text)
        out = tmp_path / name.replace(".toml", "")
        assert main(["export-c", "--out", str(out), "--scenario", str(tmp_path / name)]) == 0, capsys.readouterr()
        h = (out / "oa_controller.h").read_text()
        for member in expected:
            assert member in h, (name, member)
        readme = (out / "README.md").read_text()
        assert "Robust adaptation" in readme and "INFINITY" in readme
        if CC is not None:  # the export compiles strictly
            compile_c([out / "oa_controller.c"], out / "c.o", flags=("-c",), libs=())
    (tmp_path / "bad.toml").write_text('[controller]\nkind = "proposed"\npreset = "robust"\nsigma = -1.0\n')
    assert main(["export-c", "--out", str(tmp_path / "bad"), "--scenario", str(tmp_path / "bad.toml")]) == 2
    assert "sigma" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
