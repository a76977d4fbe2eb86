"""The C export for any wheel count: the N-wheel singularity-free law and certainty equivalence on four omni
wheels (the form (9)), four mecanum wheels and an irregular five-wheel layout (general layouts, H(0)'s rows),
compiled with the system C compiler and called through ctypes, against the NumPy reference; the C in the loop
against sampled ``simulate``; ``OA_NU``; the example; the export-c command on a four-wheel scenario."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from commands import ENV
from omniadapt import (
    CertaintyEquivalenceAdaptive,
    FigureEight,
    SingularityFreeN,
    mecanum4_robot,
    omni4_robot,
    paper_gains,
    simulate,
)
from omniadapt.controllers import design_controller
from omniadapt.export import export_c, generate_c
from omniadapt.export.build import CController, compile_c, compile_shared, find_compiler
from omniadapt.model import Geometry, Wheel
from omniadapt.plants import AnalyticPlant
from omniadapt.scenario import load_scenario
from omniadapt.simulation import Sensing
from test_export_c import REL_NUMPY, _relerr

CC = find_compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang on PATH, or $CC): the "
                                                    "exported C cannot be compiled and checked here")

# Five wheels, each its own distance, drive angle, radius and roller angle (two mecanum hands, three omni):
# nothing here has the symmetry of (9), so a row or a radius taken from the wrong wheel shows.
FIVE = Geometry.from_wheels([
    Wheel(0.31, 0.02, 1.7, 0.05),
    Wheel(0.05, 0.27, 3.0, 0.06, roller_angle=math.pi / 4),
    Wheel(-0.22, 0.12, -2.2, 0.045),
    Wheel(-0.10, -0.25, -0.9, 0.05, roller_angle=3 * math.pi / 4),
    Wheel(0.20, -0.18, 0.4, 0.055),
])


def _spd(rng, n, scale):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + np.eye(n))


def _gains(rng, n, *, box=False):
    """Full SPD Lam and Gamma_theta (a transposed index shows), a diagonal Gamma_a (both laws need it); with
    ``box``, a diagonal Gamma_theta (a theta_hat box needs it)."""
    Gamma_theta = np.diag(rng.uniform(0.05, 0.4, 4 + n)) if box else _spd(rng, 4 + n, 0.2)
    return paper_gains(n_wheels=n, Lam=_spd(rng, 3, 2.0), Gamma_a=np.diag(rng.uniform(0.3, 2.0, n)),
                       Gamma_theta=Gamma_theta, theta_hat0=rng.normal(size=4 + n),
                       a_hat0=rng.uniform(0.1, 0.3, n), k_s=3.0, delta=0.07, lam0=0.04, eps=0.03)


def controllers():
    rng = np.random.default_rng(25)
    omni4, mecanum4 = omni4_robot().geometry, mecanum4_robot().geometry
    box = dict(theta_bounds=(-np.full(9, 4.0), np.full(9, 4.0)), a_bounds=(0.05, 0.6), sigma=0.2, deadzone=True)
    return {
        "proposed_n-omni4": SingularityFreeN(omni4, _gains(rng, 4), a_min=0.05),
        "proposed_n-mecanum4": SingularityFreeN(mecanum4, _gains(rng, 4), a_min=0.05),
        "proposed_n-five": SingularityFreeN(FIVE, _gains(rng, 5), a_min=0.05),
        "proposed_n-five-robust": SingularityFreeN(FIVE, _gains(rng, 5, box=True), a_min=0.05, **box),
        "ce-omni4": CertaintyEquivalenceAdaptive(omni4, _gains(rng, 4), a_min=0.05),
        "ce-five": CertaintyEquivalenceAdaptive(FIVE, _gains(rng, 5), a_min=0.05),
        "ce-mecanum4-robust": CertaintyEquivalenceAdaptive(mecanum4, _gains(rng, 4, box=True), a_min=0.05,
                                                           **{**box, "theta_bounds": (-np.full(8, 4.0),
                                                                                      np.full(8, 4.0))}),
    }


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = {}
    for name, ctrl in controllers().items():
        d = tmp_path_factory.mktemp(name)
        export_c(ctrl, d)
        out[name] = (ctrl, CController(compile_shared(d), ctrl), d)
    return out


def random_states(rng, n, ctrl):
    """(x, xc, ref9): generic states, S = 0 exactly, inside the boundary layer, z = (H S)_i a_hat_i in the series
    branch of rho(z)/z, and a_hat at and about a_min (where the floor acts)."""
    nu = ctrl.geometry.n_wheels
    x = rng.normal(size=(n, 6)) * [1, 1, np.pi, 1, 1, 1]
    ref = rng.normal(size=(n, 9))
    xc = np.concatenate([rng.normal(size=(n, 4 + nu)) * 3, rng.uniform(0.06, 0.5, size=(n, nu))], axis=1)
    case = np.arange(n) % 5
    zero = case == 1  # S = 0 exactly: e = 0 and e_dot = 0
    x[zero] = np.concatenate([ref[zero, :3], ref[zero, 3:6]], axis=1)
    near = case == 2  # inside the boundary layer, and |z / delta| small: the series branch
    x[near] = np.concatenate([ref[near, :3], ref[near, 3:6]], axis=1) + rng.normal(size=(near.sum(), 6)) * 1e-5
    about = case == 3  # a_hat about a_min, one entry exactly at it
    xc[about, 4 + nu:] = ctrl.a_min * (1.0 + rng.uniform(-0.5, 0.5, size=(about.sum(), nu)))
    xc[about, 4 + nu] = ctrl.a_min
    return x, xc, ref


def _run_c(cc, x, xc, ref, dt):
    nu = len(cc.output(0.0, x[0], ref[0]))
    u, xc_new = np.empty((len(x), nu)), np.empty_like(xc)
    for k in range(len(x)):
        cc.xc[:] = xc[k]
        u[k] = cc.output(0.0, x[k], ref[k])
        np.testing.assert_array_equal(cc.xc, xc[k])  # oa_output leaves the state alone
        cc.update(0.0, x[k], ref[k], dt[k])
        xc_new[k] = cc.xc
    return u, xc_new


@pytest.mark.parametrize("name", list(controllers()))
def test_output_and_update_match_the_numpy_reference(built, name, rng):
    """oa_output and oa_update (dt = 1: the rates undiluted; dt = 1e-3: a sample) against output,
    state_derivative and project_state, to REL_NUMPY normwise per block (u, theta_hat, a_hat): the operation
    orders differ (dense products and np.linalg.pinv in NumPy), measured at about 3e-14."""
    ctrl, cc, _ = built[name]
    nu = ctrl.geometry.n_wheels
    n = 800
    x, xc, ref = random_states(rng, n, ctrl)
    dt = np.where(np.arange(n) % 2 == 1, 1.0, 1e-3)
    u_ref, xc_ref = np.empty((n, nu)), np.empty_like(xc)
    for k in range(n):
        r = (ref[k, :3], ref[k, 3:6], ref[k, 6:])
        u_ref[k] = ctrl.output(0.0, x[k], xc[k], r)
        xc_ref[k] = ctrl.project_state(xc[k] + dt[k] * ctrl.state_derivative(0.0, x[k], xc[k], r))
    u, xc_new = _run_c(cc, x, xc, ref, dt)
    blocks = (slice(0, 4 + nu), slice(4 + nu, 4 + 2 * nu))
    assert _relerr(u, u_ref, (slice(0, nu),)).max() <= REL_NUMPY
    assert _relerr(xc_new, xc_ref, blocks).max() <= REL_NUMPY
    # the sampler reached the branches it is meant to, or this test would not exercise them: the floor held
    # a_hat at a_min, and S = 0 exactly
    assert np.sum(np.any(xc_ref[:, 4 + nu:] == ctrl.a_min, axis=1)) > 20
    assert np.sum(np.all(x == np.concatenate([ref[:, :3], ref[:, 3:6]], axis=1), axis=1)) >= n // 5


def test_the_header_sizes_every_array_by_the_wheels_and_holds_the_layout(built):
    for ctrl, cc, d in built.values():
        nu = ctrl.geometry.n_wheels
        h = (d / "oa_controller.h").read_text()
        assert f"#define OA_NU {nu} " in h and f"#define OA_NXC {4 + 2 * nu}\n" in h
        assert "double u[OA_NU]" in h
        members = {f.name for f in cc.fields}
        if ctrl.geometry.layout is None:  # the form (9): r, l, alpha
            assert {"l", "cos_alpha", "sin_alpha"} <= members and "H0" not in members
        else:
            assert "H0" in members and "l" not in members
            np.testing.assert_array_equal(cc.param("H0"), ctrl.geometry.body_rows().ravel())
        for f in cc.fields:  # every member read back bit for bit
            np.testing.assert_array_equal(cc.param(f.name), f.values)
        cc.init()
        np.testing.assert_array_equal(cc.xc, ctrl.initial_state())


def test_the_three_wheel_layout_form_agrees_with_the_alpha_form(tmp_path, rng):
    """The paper's wheels given as a general layout (H(0)'s rows) and as r, l, alpha: the same controller, so the
    two exports agree to round-off (the rows are turned by theta in a different but exact-equivalent order)."""
    alpha = (0.0, 2 * np.pi / 3, -2 * np.pi / 3)
    r, l = 0.08, 0.2
    wheels = [Wheel(l * np.cos(a), l * np.sin(a), a - np.pi / 2, r) for a in alpha]  # (9): d_i = (S_a, -C_a)
    gains = _gains(rng, 3)
    pair = [SingularityFreeN(Geometry(r, l, alpha), gains, a_min=0.05),
            SingularityFreeN(Geometry.from_wheels(wheels), gains, a_min=0.05)]
    ccs = []
    for i, ctrl in enumerate(pair):
        export_c(ctrl, tmp_path / str(i))
        ccs.append(CController(compile_shared(tmp_path / str(i)), ctrl))
    x, xc, ref = random_states(rng, 300, pair[0])
    outs = [_run_c(cc, x, xc, ref, np.ones(len(x))) for cc in ccs]
    assert _relerr(outs[1][0], outs[0][0], (slice(0, 3),)).max() <= 1e-13  # H(0) from cos/sin: a few ulps
    assert _relerr(outs[1][1], outs[0][1], (slice(0, 7), slice(7, 10))).max() <= 1e-13


@pytest.mark.filterwarnings("ignore::omniadapt.DesignWarning")  # the design's own notes on mecanum4 at 500 Hz
def test_the_c_controller_in_the_loop_matches_sampled_simulate():
    """The designed N-wheel law on mecanum4, 2 s of a figure-eight at 500 Hz: the C controller driving the analytic
    plant against simulate(mode="sampled") on the NumPy path, sample for sample."""
    robot = mecanum4_robot()
    reference = FigureEight(amplitude=0.8, omega=0.3)
    T, seconds = 0.002, 2.0
    ctrl = design_controller(robot, sample_time=T, u_max=24.0, kind="proposed_n", reference=reference)
    x0 = np.array([0.3, 0.0, 0.1, 0.0, 0.0, 0.0])
    res = simulate(robot, ctrl, reference, x0, seconds, mode="sampled", sample_time=T, u_max=24.0, output_dt=T)
    assert res.status == "ok"
    with tempfile.TemporaryDirectory() as d:
        export_c(ctrl, d)
        cc = CController(compile_shared(Path(d)), ctrl)
        cc.init()
        run = AnalyticPlant(robot).start(x0)
        n = int(round(seconds / T))
        R = np.hstack(reference.evaluate(np.arange(n + 1) * T))
        xs, us = [], []
        for k in range(n + 1):
            x = run.output()
            u = cc.output(k * T, x, R[k])
            xs.append(x)
            us.append(u)
            if k == n:
                break
            cc.update(k * T, x, R[k], T)
            run.step(np.clip(u, -24.0, 24.0), T)
    # A few ulps a sample (C against NumPy) over 1,000 samples of a contracting loop: 1e-9 leaves room.
    np.testing.assert_allclose(np.array(xs), res.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(us), res.u_cmd, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(res.u_cmd))))
    assert np.max(np.abs(res.u_cmd)) > 1.0  # the loop does something


def test_the_example_builds_strictly_and_prints_every_wheel(built, tmp_path):
    ctrl, _, d = built["proposed_n-five"]
    exe = compile_c([d / "example_main.c", d / "oa_controller.c"], tmp_path / "example", flags=("-O2",))
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    u = re.search(r"u = \[([^\]]*)\] V, a_hat = \[([^\]]*)\]", proc.stdout)
    assert u and len(u.group(1).split(",")) == 5 and len(u.group(2).split(",")) == 5, proc.stdout


def test_an_estimator_for_more_than_three_wheels_is_refused_in_one_line():
    ctrl = controllers()["proposed_n-omni4"]
    with pytest.raises(ValueError, match="three wheel encoders, and this robot has 4 wheels") as exc:
        generate_c(ctrl, estimator="alpha_beta", sensing=Sensing(encoder_cpr=1024), sample_time=0.002)
    assert "\n" not in str(exc.value)


def test_cli_exports_a_four_wheel_scenario(tmp_path):
    scenario = tmp_path / "omni4.toml"
    scenario.write_text('robot = "omni4"\n\n[controller]\nkind = "proposed_n"\n\n[simulation]\nsample_time = 0.002\n',
                        encoding="utf-8")
    out = tmp_path / "fw"
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "export-c", "--scenario", str(scenario), "--out",
                           str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    h = (out / "oa_controller.h").read_text()
    assert "#define OA_NU 4 " in h and "SingularityFreeN" in h
    lib = compile_shared(out)
    ctrl = load_scenario(scenario).controller
    cc = CController(lib, ctrl)
    cc.init()
    x, ref = np.array([0.1, 0.0, 0.2, 0.0, 0.1, 0.0]), np.zeros(9)
    np.testing.assert_allclose(cc.output(0.0, x, ref), ctrl.output(0.0, x, ctrl.initial_state(), (ref[:3],) * 3),
                               rtol=1e-12, atol=1e-15)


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
