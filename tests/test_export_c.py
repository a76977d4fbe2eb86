"""The exported C99 controller, compiled with the system C compiler and called through ctypes, against the
compiled Python step (ControllerStep) and the NumPy reference; the sampled loop; the export-c command."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, replace

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.export import export_c, generate_c, law_of
from omniadapt.export.build import STRICT_FLAGS, CController, compile_c, compile_shared, find_compiler
from omniadapt.fast import ControllerStep
from omniadapt.model import Geometry
from omniadapt.plants import AnalyticPlant
from omniadapt.scenario import parse_controller

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang on PATH, or $CC): "
                                                  "the exported C cannot be compiled and checked here")

# The C mirrors the compiled kernel's operation order, so it agrees with ControllerStep to a few ulps even where
# sums cancel; 1e-12 (the bar) is normwise relative per block (u, theta_hat, a_hat), because one
# component of a vector may be a cancellation residue whose own relative error means nothing.
REL_STEP = 1e-12
# Against the NumPy reference the operation order differs (dense regressor products, H^-1 in closed form), so
# cancellations in w = k_s S + Y theta_hat cost more digits: the fast path's own bar, 1e-10.
REL_NUMPY = 1e-10
N_STATES = 10_000


def _full_spd(rng, n, scale):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + np.eye(n))


def controllers():
    """Each law; "proposed_full" has full SPD matrices and a non-paper geometry, to catch a transposed index."""
    g = paper_robot().geometry
    rng = np.random.default_rng(7)
    full = paper_gains(Lam=_full_spd(rng, 3, 2.0), Gamma_a=_full_spd(rng, 3, 0.7), Gamma_theta=_full_spd(rng, 7, 0.2),
                       theta_hat0=rng.normal(size=7), a_hat0=np.array([0.11, 0.2, 0.17]), k_s=3.0, delta=0.07,
                       lam0=0.04, eps=0.03)
    odd = Geometry(r=0.05, l=0.21, alpha=(0.1, 2.2, -1.9))
    return {
        "proposed": paper_controller(g),
        "proposed_exact": paper_controller(g, eps=0.0),  # the S = 0 case of Remark 2's max(||S||, eps)
        "proposed_full": SingularityFreeAdaptive(odd, full),
        "pure_adaptive": PureAdaptiveLinearizing(g, paper_gains()),
        "certainty_equivalence": CertaintyEquivalenceAdaptive(g, paper_gains(Gamma_a=np.array([0.5, 1.0, 2.0])),
                                                              a_min=0.02),
    }


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every controller exported, compiled with the strict flags into a shared library, loaded."""
    return build_all(controllers(), tmp_path_factory)


def build_all(ctrls, tmp_path_factory):
    """{name: (controller, CController, export folder)} for each controller, exported, compiled, loaded."""
    if CC is None:
        pytest.skip("no C compiler")
    out = {}
    for name, ctrl in ctrls.items():
        d = tmp_path_factory.mktemp(name)
        export_c(ctrl, d)
        out[name] = (ctrl, CController(compile_shared(d), ctrl), d)
    return out


def random_states(rng, n, ctrl):
    """(x, xc, ref9) rows: generic states, the series branch of rho(z)/z (|z/delta| < 1e-3), z = 0 exactly,
    inside the boundary layer (||S|| < eps), S = 0 exactly, and for CE a_hat near a_min."""
    x = rng.normal(size=(n, 6)) * [1, 1, np.pi, 1, 1, 1]
    ref = rng.normal(size=(n, 9))
    xc = np.concatenate([rng.normal(size=(n, 7)) * 5, rng.uniform(-0.5, 0.5, size=(n, 3))], axis=1)
    case = np.arange(n) % 6
    tiny = rng.choice([-1, 1], size=(n, 3)) * 10.0 ** rng.uniform(-300, -4, size=(n, 3))
    xc[case == 1, 7:] = tiny[case == 1]  # z = HS a_hat in the series branch
    pick = rng.integers(0, 3, n)
    xc[(case == 2), 7 + pick[case == 2]] = 0.0  # z_i = 0 exactly
    near = case == 3  # inside the boundary layer: x within 1e-3 of the reference
    x[near] = np.concatenate([ref[near, :3], ref[near, 3:6]], axis=1) + rng.normal(size=(near.sum(), 6)) * 1e-3
    zero = case == 4  # S = 0 exactly: e = 0 and e_dot = 0
    x[zero] = np.concatenate([ref[zero, :3], ref[zero, 3:6]], axis=1)
    if isinstance(ctrl, CertaintyEquivalenceAdaptive):  # a_hat > 0, and about a_min where the projection acts
        xc[:, 7:] = rng.uniform(0.05, 0.5, size=(n, 3))
        about = case % 2 == 1
        xc[about, 7:] = ctrl.a_min * (1.0 + rng.uniform(-0.5, 0.5, size=(about.sum(), 3)))
        xc[case == 3, 7 + pick[case == 3]] = ctrl.a_min  # exactly at the bound, where a projected run sits
    return x, xc, ref


def _relerr(c_val, ref_val, blocks):
    """Per row, the largest normwise relative error over the column blocks; rows where the reference is not finite
    (the singular baseline at z = 0) must be non-finite in the same entries, with the same signs, and count 0."""
    c_val, ref_val = np.asarray(c_val), np.asarray(ref_val)
    np.testing.assert_array_equal(np.isfinite(c_val), np.isfinite(ref_val), err_msg="non-finite entries differ")
    inf = np.isinf(ref_val)
    np.testing.assert_array_equal(np.sign(c_val[inf]), np.sign(ref_val[inf]))
    ok = np.all(np.isfinite(ref_val), axis=1)
    err = np.zeros(len(ref_val))
    for sl in blocks:
        a, b = c_val[ok, sl], ref_val[ok, sl]
        scale = np.max(np.abs(b), axis=1)
        diff = np.max(np.abs(a - b), axis=1)
        err[ok] = np.maximum(err[ok], np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), diff))
    return err


U_BLOCKS = (slice(0, 3),)
XC_BLOCKS = (slice(0, 7), slice(7, 10))  # theta_hat, a_hat


def _run_c(cc, t, x, xc, ref, dt):
    """oa_output, then oa_update from the same state, at every row."""
    u, xc_new = np.empty((len(x), 3)), np.empty_like(xc)
    with np.errstate(all="ignore"):
        for k in range(len(x)):
            cc.xc[:] = xc[k]
            u[k] = cc.output(t, x[k], ref[k])
            assert cc.xc[0] == xc[k, 0] or np.isnan(xc[k, 0])  # oa_output leaves the state alone
            cc.update(t, x[k], ref[k], dt[k])
            xc_new[k] = cc.xc
    return u, xc_new


@needs_cc
@pytest.mark.parametrize("name", list(controllers()))
def test_output_and_update_match_controller_step(built, name, rng):
    ctrl, cc, _ = built[name]
    step = ControllerStep(ctrl)
    x, xc, ref = random_states(rng, N_STATES, ctrl)
    dt = np.where(np.arange(N_STATES) % 2 == 1, 1.0, 1e-3)[:, None]  # dt = 1: xc_new - xc is dxc, undiluted
    u_ref, dxc, diag = np.empty((N_STATES, 3)), np.empty_like(xc), np.empty((N_STATES, 6))
    with np.errstate(all="ignore"):
        for k in range(N_STATES):
            u_ref[k], dxc[k] = step(0.3, x[k], xc[k], ref[k])
            diag[k] = step.diag[:6]
        xc_ref = xc + dt * dxc
    if hasattr(ctrl, "project_state"):
        xc_ref = np.array([ctrl.project_state(row) for row in xc_ref])
    u, xc_new = _run_c(cc, 0.3, x, xc, ref, dt[:, 0])
    err_u, err_xc = _relerr(u, u_ref, U_BLOCKS), _relerr(xc_new, xc_ref, XC_BLOCKS)
    assert err_u.max() <= REL_STEP and err_xc.max() <= REL_STEP, (err_u.max(), err_xc.max())
    # the sampler reached the branches it is meant to (else this test would not exercise them)
    g = ctrl.gains
    S, HS = diag[:, :3], diag[:, 3:6]
    z = HS * xc[:, 7:]
    assert np.sum(np.all(S == 0.0, axis=1)) > 500
    if isinstance(ctrl, SingularityFreeAdaptive):
        assert np.sum(np.any((np.abs(z / g.delta) < 1e-3) & (z != 0.0), axis=1)) > 500  # series branch
        assert np.sum(np.any(z == 0.0, axis=1) & np.any(S != 0.0, axis=1)) > 500  # z = 0 with S != 0
        norm_S = np.linalg.norm(S, axis=1)
        assert g.eps == 0.0 or np.sum((norm_S > 0) & (norm_S < g.eps)) > 500  # inside the boundary layer
    if isinstance(ctrl, CertaintyEquivalenceAdaptive):
        assert np.sum(np.any(xc_ref[:, 7:] != (xc + dt * dxc)[:, 7:], axis=1)) > 500  # the projection acted


@needs_cc
@pytest.mark.parametrize("name", list(controllers()))
def test_output_and_update_match_numpy_reference(built, name, rng):
    ctrl, cc, _ = built[name]
    check_against_numpy(ctrl, cc, *random_states(rng, 600, ctrl))


def check_against_numpy(ctrl, cc, x, xc, ref):
    """oa_output and oa_update (dt = 1) against the NumPy reference: output, state_derivative, project_state."""
    n = len(x)
    u_ref, xc_ref = np.empty((n, 3)), np.empty_like(xc)
    with np.errstate(all="ignore"):
        for k in range(n):
            r = (ref[k, :3], ref[k, 3:6], ref[k, 6:])
            u_ref[k] = ctrl.output(0.0, x[k], xc[k], r)
            xc_ref[k] = xc[k] + ctrl.state_derivative(0.0, x[k], xc[k], r)
            if hasattr(ctrl, "project_state"):
                xc_ref[k] = ctrl.project_state(xc_ref[k])
    u, xc_new = _run_c(cc, 0.0, x, xc, ref, np.ones(n))
    assert _relerr(u, u_ref, U_BLOCKS).max() <= REL_NUMPY
    assert _relerr(xc_new, xc_ref, XC_BLOCKS).max() <= REL_NUMPY


@needs_cc
def test_defaults_and_init_are_the_controllers_values(built):
    for ctrl, cc, _ in built.values():
        for f in cc.fields:  # every member read back bit for bit (round-trip literals, no struct padding)
            np.testing.assert_array_equal(cc.param(f.name), f.values)
        np.testing.assert_array_equal(cc.param("k_s"), [ctrl.gains.k_s])
        np.testing.assert_array_equal(cc.param("Lam"), ctrl.gains.Lam.ravel())  # row-major
        cc.xc[:] = np.nan
        cc.init()
        np.testing.assert_array_equal(cc.xc, ctrl.initial_state())


@needs_cc
def test_c_controller_drives_the_plant_like_sampled_simulate(built):
    """Section IV for 10 s at 1 kHz: the C controller in the loop, driving the analytic plant (its RK4 step)."""
    ctrl, cc, _ = built["proposed"]
    res, _ = c_loop_matches_sampled_simulate(ctrl, cc, 10.0)
    R = np.hstack(paper_reference().evaluate(np.array([10.0])))
    assert np.linalg.norm(res.x[-1, :3] - R[-1, :3]) < 0.05  # and it tracks: the loop is not trivially zero


def c_loop_matches_sampled_simulate(ctrl, cc, seconds, T=1e-3):
    """Section IV sampled every T: the C controller ``cc`` in the loop, driving the analytic plant (its RK4 step),
    against simulate(ctrl, mode="sampled"). Returns simulate's result and the C state at every sample."""
    robot, reference = paper_robot(), paper_reference()
    n = int(round(seconds / T))
    R = np.hstack(reference.evaluate(np.arange(n + 1) * T))
    cc.init()
    plant = AnalyticPlant(robot).start(PAPER_INITIAL_STATE)
    xs, us, xcs, all_xc = [], [], [], np.empty((n + 1, len(cc.xc)))
    for k in range(n + 1):
        t, x = k * T, plant.output()
        u = cc.output(t, x, R[k])
        all_xc[k] = cc.xc
        if k % 10 == 0:
            xs.append(x)
            us.append(u)
            xcs.append(cc.xc.copy())
        if k == n:
            break
        cc.update(t, x, R[k], T)
        plant.step(u, T)
    res = simulate(robot, ctrl, reference, PAPER_INITIAL_STATE, seconds, mode="sampled", sample_time=T,
                   output_dt=10 * T)
    assert res.status == "ok"
    # Same arithmetic to a few ulps per sample; 1e-9 (the bar) leaves room for 10,000 samples of growth.
    np.testing.assert_allclose(np.array(xs), res.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(xcs), res.xc, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(us), res.u_cmd, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(res.u_cmd))))
    return res, all_xc


@needs_cc
def test_every_kind_compiles_strictly_and_has_no_globals_or_other_headers(built, tmp_path):
    for ctrl, _, d in built.values():
        obj = tmp_path / f"{type(ctrl).__name__}.o"
        compile_c([d / "oa_controller.c"], obj, flags=("-c",), libs=())  # -std=c99 -Wall -Wextra -Werror -pedantic
        for name in ("oa_controller.c", "oa_controller.h"):
            includes = re.findall(r'#include\s*([<"][^>"]+[>"])', (d / name).read_text())
            assert set(includes) <= {"<math.h>", '"oa_controller.h"'}, includes
        if shutil.which("nm"):  # no writable data: .data/.bss symbols are D/d/B/b; the defaults are read-only
            syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
            writable = [line for line in syms.splitlines() if re.match(r"^\S*\s+[DdBbCG]\s", line)]
            assert not writable, writable
        assert "alloc" not in (d / "oa_controller.c").read_text()


@needs_cc
def test_prefix_renames_everything_and_compiles(tmp_path):
    files = export_c(paper_controller(), tmp_path, "robot2")
    assert sorted(p.name for p in files) == ["README.md", "example_main.c", "robot2_controller.c",
                                             "robot2_controller.h"]
    h = (tmp_path / "robot2_controller.h").read_text()
    for sym in ("#define ROBOT2_NXC 10", "} robot2_params;", "} robot2_state;", "void robot2_default_params(",
                "void robot2_init(", "void robot2_output(", "void robot2_update(", "ROBOT2_CONTROLLER_H"):
        assert sym in h, sym
    for p in files:
        assert not re.search(r"\b(oa|OA)_", p.read_text()), p.name
    lib = compile_shared(tmp_path, "robot2")
    cc = CController(lib, paper_controller(), "robot2")
    cc.init()
    assert np.all(np.isfinite(cc.output(0.0, PAPER_INITIAL_STATE, np.concatenate(paper_reference()(0.0)))))
    # two controllers with different prefixes link into one program
    export_c(PureAdaptiveLinearizing(paper_robot().geometry, paper_gains()), tmp_path)
    main = tmp_path / "two.c"
    main.write_text('#include "oa_controller.h"\n#include "robot2_controller.h"\nint main(void) {\n'
                    "    oa_params p; robot2_params q; oa_state s; robot2_state r;\n"
                    "    oa_default_params(&p); robot2_default_params(&q); oa_init(&p, &s); robot2_init(&q, &r);\n"
                    "    return OA_NXC == ROBOT2_NXC && s.xc[OA_A_HAT] == r.xc[ROBOT2_A_HAT] ? 0 : 1;\n}\n")
    exe = compile_c([main, tmp_path / "oa_controller.c", tmp_path / "robot2_controller.c"], tmp_path / "two")
    assert subprocess.run([str(exe)], timeout=30).returncode == 0


@needs_cc
def test_example_main_builds_strictly_and_runs(built, tmp_path):
    _, _, d = built["proposed"]
    exe = compile_c([d / "example_main.c", d / "oa_controller.c"], tmp_path / "example", flags=("-O2",))
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "after 1 s: u = [" in proc.stdout and "nan" not in proc.stdout


@pytest.mark.skipif(shutil.which("g++") is None and shutil.which("clang++") is None, reason="no C++ compiler")
def test_header_is_valid_cpp(tmp_path):
    export_c(paper_controller(), tmp_path)
    (tmp_path / "use.cpp").write_text('#include "oa_controller.h"\nint f(const oa_params *p, oa_state *s) '
                                      "{ oa_init(p, s); return OA_NXC; }\n")
    cxx = shutil.which("g++") or shutil.which("clang++")
    proc = subprocess.run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
                           str(tmp_path / "use.cpp")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_params_hold_nothing_of_the_true_robot():
    """Two robots with the same geometry and different physics export byte-identical files."""
    a = paper_robot()
    b = replace(a, physics=replace(a.physics, m=3.0, J=1.0, d=0.0, phi=0.0, a=(0.5, 0.6, 0.7), b=(0.0, 0.0, 0.0)))
    for kind in ("proposed", "pure_adaptive", "certainty_equivalence"):
        assert generate_c(parse_controller({"kind": kind}, a)) == generate_c(parse_controller({"kind": kind}, b))


def test_refuses_other_controllers_and_bad_prefixes():
    robot = paper_robot()
    for ctrl in (ComputedTorqueOracle(robot, Lam=2.0, k_s=2.0), InverseKinematicsPID(robot.geometry)):
        with pytest.raises(ValueError, match="supported are the adaptive laws SingularityFreeAdaptive"):
            law_of(ctrl)

    @dataclass(frozen=True)
    class Tweaked(SingularityFreeAdaptive):
        pass

    with pytest.raises(ValueError, match="only these exact classes"):
        law_of(Tweaked(robot.geometry, paper_gains()))
    for bad in ("Foo", "1oa", "oa-x", "a__b", "oa_", "", "x" * 32):
        with pytest.raises(ValueError, match="prefix"):
            generate_c(paper_controller(), bad)


def test_refuses_an_unknown_option_set_away_from_its_default():
    """An option the generator does not know (e.g. one a later issue adds) is refused, never dropped."""
    from omniadapt.export import generate

    @dataclass(frozen=True)
    class WithOption(SingularityFreeAdaptive):  # e-modification: an option the export does not implement
        e_modification: float = 0.0

    g = paper_robot().geometry
    generate._refuse_unknown_options(WithOption(g, paper_gains()))  # at its default: fine
    with pytest.raises(ValueError, match="option e_modification = 0.5 is not supported"):
        generate._refuse_unknown_options(WithOption(g, paper_gains(), e_modification=0.5))


def test_literals_round_trip_and_reject_non_finite():
    from omniadapt.export.generate import c_double

    for v in (0.1, 1e-5, -2.0, 1 / 3, 5e-324, 1.7976931348623157e308, 0.0):
        assert float(c_double(v)) == v
    with pytest.raises(ValueError, match="non-finite"):
        c_double(float("inf"))


# -- the command line, through its real entry point ---------------------------------------------------------

def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "omniadapt", "export-c", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


@needs_cc
def test_cli_exports_a_scenario_with_a_prefix(tmp_path):
    (tmp_path / "s.toml").write_text('robot = "paper"\n[controller]\nkind = "certainty_equivalence"\n'
                                     "k_s = 3.5\na_min = 0.03\n")
    proc = _cli("--out", "c", "--scenario", "s.toml", "--prefix", "bot", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    d = tmp_path / "c"
    h = (d / "bot_controller.h").read_text()
    assert ".k_s = 3.5," in h and ".a_min = 0.03," in h and "CertaintyEquivalenceAdaptive" in h
    assert "s.toml" in (d / "README.md").read_text()
    compile_c([d / "bot_controller.c"], d / "bot.o", flags=("-c",), libs=())
    assert not list(d.glob(".*"))  # no temporary files left behind


@pytest.mark.parametrize("args, message", [
    (("--controller", "pid"), "'pid' (it has no C export): exportable kinds are proposed, pure_adaptive"),
    (("--prefix", "Bad-Name"), "--prefix 'Bad-Name': must be a lower-case C identifier"),
])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, args, message):
    proc = _cli("--out", "c", *args, cwd=tmp_path)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


def test_cli_other_bad_input_in_process(tmp_path, capsys):
    from omniadapt.cli.main import main

    (tmp_path / "o.toml").write_text('[controller]\nkind = "oracle"\n')
    cases = [
        (["--scenario", str(tmp_path / "o.toml")], "cannot export ComputedTorqueOracle to C"),
        (["--scenario", str(tmp_path / "missing.toml")], "no such file"),
        (["--scenario", str(tmp_path / "o.toml"), "--controller", "proposed"], "not allowed with argument"),
        (["--controller", "nope"], "'nope': exportable kinds are"),
    ]
    for extra, message in cases:
        assert main(["export-c", "--out", str(tmp_path / "c"), *extra]) == 2
        assert message in capsys.readouterr().err
    assert main(["export-c"]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    assert main(["export-c", "--out", str(tmp_path / "o.toml")]) == 2
    assert capsys.readouterr().err == f"omniadapt: error: --out {tmp_path / 'o.toml'}: is a file, not a folder\n"


def test_strict_flags_are_the_promised_ones():
    assert STRICT_FLAGS == ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
