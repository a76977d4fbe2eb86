"""The compiled scalar forms of the N-wheel laws (controllers/n_wheel_kernels.py) against each class's NumPy
``evaluate`` and ``project_state``, on two four-wheel presets, a five-wheel irregular layout, a three-wheel
general layout and the paper's three wheels, every robust option alone and together.

The laws are called directly, through one small jitted loop per law that hands each state fresh outputs and a
scratch array filled with NaN: a law that left an output entry unwritten, or read scratch it had not written,
would show a NaN.

Tolerance. The compiled form turns H(0) by theta with one sin and one cos (the addition formula for
sin(theta + alpha_i) in the form (9), where NumPy calls sin(theta + alpha_i)), solves (H^T H) v = w by Cramer's
rule where NumPy takes H^-1 or the SVD pseudo-inverse, and sums in its own order. Each evaluation is a few dozen
operations on well-conditioned matrices (cond(H^T H) < 100 here), so the two differ by a few ulps of the largest
term that enters an output: REL = 1e-12 relative to that term (the scale of each comparison below) is ~50 ulps.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

import omniadapt as oa
from omniadapt.controllers import n_wheel_kernels as K
from omniadapt.controllers.adaptive import adaptive_layout_n
from omniadapt.controllers.certainty_equivalence import LAW_N as CE_LAW_N
from omniadapt.controllers.certainty_equivalence import CertaintyEquivalenceAdaptive
from omniadapt.controllers.gains import AdaptiveGains
from omniadapt.controllers.oracle import LAW_N as ORACLE_LAW_N
from omniadapt.controllers.oracle import ComputedTorqueOracle, oracle_layout_n
from omniadapt.controllers.pid import LAW_N as PID_LAW_N
from omniadapt.controllers.pid import InverseKinematicsPID, pid_layout_n
from omniadapt.controllers.singularity_free_n import LAW_N as SFN_LAW_N
from omniadapt.controllers.singularity_free_n import SingularityFreeN
from omniadapt.lawspec import diagnostic_capacity, workspace_size
from omniadapt.model import Geometry, Physics, Robot, Wheel, balanced_wheels

REL = 1e-12  # see the module docstring
N_STATES = 1000

#: Five wheels of no symmetry: omni, both mecanum hands and a 60-degree roller, four radii, odd positions.
FIVE = (Wheel(0.27, 0.11, 1.1, 0.05), Wheel(-0.05, 0.31, 2.6, 0.06, math.pi / 4),
        Wheel(-0.22, -0.18, -2.3, 0.055, 3 * math.pi / 4), Wheel(0.12, -0.26, -0.5, 0.045),
        Wheel(0.33, -0.02, 0.3, 0.05, math.radians(60.0)))
#: Three wheels in a general layout (not the form (9)): two mecanum hands and an omni wheel.
THREE = (Wheel(0.21, 0.04, 1.7, 0.05), Wheel(-0.14, 0.18, 3.6, 0.06, math.pi / 4),
         Wheel(-0.08, -0.22, 0.2, 0.055, 3 * math.pi / 4))


def _robots() -> dict[str, Robot]:
    five = Physics(m=9.0, J=0.45, d=0.04, phi=-0.7, a=(0.3, 0.25, 0.35, 0.28, 0.32), b=(0.2, 0.15, 0.25, 0.18, 0.22))
    three = Physics(m=6.0, J=0.3, d=0.02, phi=1.1, a=(0.3, 0.27, 0.33), b=(0.1, 0.12, 0.11))
    return {"omni4": oa.omni4_robot(), "mecanum4": oa.mecanum4_robot(),
            "five": Robot(Geometry.from_wheels(FIVE), five), "three_layout": Robot(Geometry.from_wheels(THREE), three),
            "paper": oa.paper_robot()}


ROBOTS = _robots()


def test_the_layouts_are_well_conditioned():
    """The tolerance assumes cond(H^T H) < 100 (module docstring)."""
    for robot in ROBOTS.values():
        H0 = robot.geometry.body_rows()
        assert np.linalg.cond(H0.T @ H0) < 100.0


# ---------------------------------------------------------------------------------------------------------
# The jitted loops: one per law (the laws are inlined into their caller).
def _looper(law):
    @njit
    def run(C, X, XC, REF, n, cap, nw):
        m = X.shape[0]
        U = np.full((m, n), np.nan)
        DXC = np.full((m, XC.shape[1]), np.nan)
        DIAG = np.full((m, cap), np.nan)
        for j in range(m):
            w = np.full(nw, np.nan)  # undefined on entry: NaN shows a read before a write
            law(C, 0.0, X[j], XC[j], REF[j], U[j], DXC[j], DIAG[j], w)
        return U, DXC, DIAG

    return run


LAWS = ("singularity_free_n", "certainty_equivalence_n", "pid_n", "oracle_n")
RUN = {name: _looper(getattr(K, name)) for name in LAWS}


@njit
def _project_all(C, XC):
    out = XC.copy()
    for j in range(out.shape[0]):
        K.project_adaptive_n(C, out[j])
    return out


def _kernel(spec, ctrl, X, XC, REF):
    n = ctrl_wheels(ctrl)
    encode = getattr(K, spec.encode)
    C = encode(ctrl)
    assert C.size == spec.layout(n).size
    return RUN[spec.law](C, X, XC, REF, n, diagnostic_capacity(n), workspace_size(n))


def ctrl_wheels(ctrl) -> int:
    geom = getattr(ctrl, "geometry", None) or ctrl.true_robot.geometry
    return geom.n_wheels


def _reference(ctrl, X, XC, REF):
    """evaluate at every state: u, dxc and the diagnostics, concatenated in DIAGNOSTICS order."""
    U, DXC, DIAG = [], [], []
    for x, xc, ref in zip(X, XC, REF, strict=True):
        s = ctrl.evaluate(0.0, x, xc, (ref[:3], ref[3:6], ref[6:]))
        U.append(s.u)
        DXC.append(s.dxc)
        DIAG.append(np.concatenate([s.diag[k] for k in ctrl.DIAGNOSTICS]))
    return np.array(U), np.array(DXC).reshape(len(X), -1), np.array(DIAG)


def _check_diag(spec, ctrl, DIAG, ref_diag):
    """diag holds the diagnostics in their sizes (N entries for the wheel diagnostics), the rest untouched."""
    n = ctrl_wheels(ctrl)
    sizes = spec.diagnostic_sizes(ctrl.DIAGNOSTICS, n)
    used = sum(sizes)
    assert used == ref_diag.shape[1] <= diagnostic_capacity(n)
    assert np.all(np.isnan(DIAG[:, used:])), "the law wrote past its diagnostics"
    return DIAG[:, :used], np.cumsum((0, *sizes))


def _err(a, b, scale):
    """max |a - b| / scale, rows by rows (scale per row, or per entry)."""
    assert np.all(np.isfinite(a)), "an output entry was left unwritten (NaN) or is not finite"
    return float(np.max(np.abs(a - b) / scale))


def _rowmax(*arrays):
    """The per-row largest magnitude of the arrays' entries (the largest term), at least a tiny floor."""
    return np.maximum(np.max(np.column_stack([np.abs(a).reshape(len(a), -1) for a in arrays]), axis=1),
                      1e-300)[:, None]


# ---------------------------------------------------------------------------------------------------------
# Random states, drawn broadly, with the special rows appended.
def _spd(rng, n, scale=1.0):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + 0.5 * np.eye(n))


def _adaptive_states(rng, ctrl, m):
    """x, xc, ref: broad draws; 1/10 of the rows with S = 0 exactly (x = the reference), 1/10 with S tiny (the
    series branch of rho(z)/z), 1/5 with some a_hat at (or below) the floor a_min, estimates around the boxes."""
    n = ctrl.geometry.n_wheels
    k = 4 + n
    X = rng.normal(size=(m, 6)) * [1.0, 1.0, 4.0, 1.0, 1.0, 2.0]
    REF = rng.normal(size=(m, 9)) * [1.0, 1.0, 4.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0]
    g = ctrl.gains
    th = g.theta_hat0 + rng.normal(size=(m, k)) * 2.0
    a = rng.uniform(ctrl.a_min, 1.0, size=(m, n))
    if ctrl.theta_bounds is not None:  # around the box: inside, in the band, outside
        lo, hi = np.array(ctrl.theta_bounds[0]), np.array(ctrl.theta_bounds[1])
        th = lo + (hi - lo) * rng.uniform(-0.1, 1.1, size=(m, k))
    if ctrl.a_bounds is not None:
        lo, hi = max(min(ctrl.a_bounds[0]), ctrl.a_min), max(ctrl.a_bounds[1])
        a = np.maximum(lo + (hi - lo) * rng.uniform(-0.1, 1.1, size=(m, n)), 1e-3)
    XC = np.hstack([th, a])
    tenth = m // 10
    X[:tenth] = REF[:tenth, :6]  # S = 0 exactly
    X[tenth:2 * tenth] = REF[tenth:2 * tenth, :6] + 1e-7 * rng.normal(size=(tenth, 6))
    floor = slice(2 * tenth, 4 * tenth)
    pick = rng.random(size=(2 * tenth, n)) < 0.5
    XC[floor, k:] = np.where(pick, ctrl.a_min * rng.choice([1.0, 1.0, 0.5], size=pick.shape), XC[floor, k:])
    return X, XC, REF


def _gains(rng, n, *, diagonal: bool, eps: float | None = None) -> AdaptiveGains:
    """Random gains: a full SPD Lambda, Gamma_theta full (or diagonal, for a box), Gamma_a diagonal (the floor
    needs it), random initial estimates."""
    k = 4 + n
    Gt = np.diag(rng.uniform(0.05, 2.0, k)) if diagonal else _spd(rng, k)
    return oa.paper_gains(n_wheels=n, Lam=_spd(rng, 3, 2.0), k_s=rng.uniform(0.5, 4.0), delta=rng.uniform(0.05, 0.3),
                          lam0=rng.uniform(0.02, 0.2), eps=rng.uniform(0.01, 0.1) if eps is None else eps,
                          Gamma_a=np.diag(rng.uniform(0.2, 3.0, n)), Gamma_theta=Gt,
                          theta_hat0=rng.normal(size=k) * 0.5, a_hat0=rng.uniform(0.1, 0.3, n))


#: The robust variants: each option alone, all together, and the exact law (eps = 0).
VARIANTS = ("plain", "exact", "deadzone", "theta_bounds", "a_bounds", "a_bounds_under_floor", "sigma", "all")


def _adaptive(cls, geometry, variant, rng):
    n = geometry.n_wheels
    boxed = variant in ("theta_bounds", "all")
    g = _gains(rng, n, diagonal=boxed, eps=0.0 if variant == "exact" else None)
    kw = {"a_min": 0.02}
    if variant in ("deadzone", "all"):
        kw["deadzone"] = True
    if boxed:
        kw["theta_bounds"] = (g.theta_hat0 - rng.uniform(0.5, 2.0, 4 + n), g.theta_hat0 + rng.uniform(0.5, 2.0, 4 + n))
    if variant in ("a_bounds", "all"):
        kw["a_bounds"] = (0.05, 0.6)  # above a_min: the box's own lower bound acts
    if variant == "a_bounds_under_floor":
        kw["a_bounds"] = (0.005, 0.6)  # under a_min: max(a_lo, a_min) = a_min
    if variant in ("sigma", "all"):
        kw["sigma"] = rng.uniform(0.1, 2.0)
    return cls(geometry, g, **kw)


# ---------------------------------------------------------------------------------------------------------
# The largest terms. Each output is compared relative to the largest term that enters it (module docstring),
# row by row: a sum that cancels (P = S^T w, the weight g = 1 - sum rho_bar q^2 / ||q||^2 of u_r, H^-T w) is
# exact only to a few ulps of its terms, not of its value.
def _wheel_rows(geometry, X):
    return np.array([oa.model.wheel_matrix(x[2], geometry) for x in X])


def _allocation_terms(geometry, X, W, a):
    """r |H_i| . |v| / a_i with v = (H^T H)^-1 w: the terms of u_i = -r ((H^T)^+ w)_i / a_i, shape (m, N)."""
    H = _wheel_rows(geometry, X)
    v = np.linalg.solve(np.einsum("mij,mik->mjk", H, H), W[..., None])[..., 0]
    return geometry.r * np.einsum("mij,mj->mi", np.abs(H), np.abs(v)) / a


def _leak_terms(ctrl, XC):
    """sigma |Gamma| |x_hat - x_hat0| per state, (m, K + N): the leakage's own terms (0 without it)."""
    g, k = ctrl.gains, 4 + ctrl.geometry.n_wheels
    dev = np.abs(XC - np.concatenate([g.theta_hat0, g.a_hat0]))
    return ctrl.sigma * np.hstack([dev[:, :k] @ np.abs(g.Gamma_theta).T, dev[:, k:] @ np.abs(g.Gamma_a).T])


def _theta_terms(ctrl, X, REF):
    """|Gamma_theta| |Y|^T |S|: the terms of theta_hat_dot (30), (m, K)."""
    out = []
    for x, ref in zip(X, REF, strict=True):
        tr = oa.controllers.base.tracking(x, (ref[:3], ref[3:6], ref[6:]), ctrl.gains.Lam, ctrl.geometry)
        out.append(np.abs(ctrl.gains.Gamma_theta) @ (np.abs(tr.Y).T @ np.abs(tr.S)))
    return np.array(out)


def _parts(D, at):
    return [D[:, at[i]:at[i + 1]] for i in range(len(at) - 1)]


def _check_adaptive(spec, ctrl, X, XC, REF):
    """Run the law and evaluate; compare u, dxc and every diagnostic, each relative to its largest term. Returns
    (worst error, rows x wheels where the floor held a_hat, the kernel's outputs and evaluate's)."""
    k = 4 + ctrl.geometry.n_wheels
    U, DXC, DIAG = _kernel(spec, ctrl, X, XC, REF)
    U0, DXC0, D0 = _reference(ctrl, X, XC, REF)
    DIAG, at = _check_diag(spec, ctrl, DIAG, D0)
    got, ref = _parts(DIAG, at), _parts(D0, at)
    S, q, w = ref[0], ref[1], ref[2]
    g, r, a_hat = ctrl.gains, ctrl.geometry.r, XC[:, k:]
    if spec is SFN_LAW_N:
        p_terms = np.abs(S * w).sum(axis=1)[:, None] * q * q / np.maximum((q * q).sum(axis=1)[:, None], 1e-300)
        ro = np.abs(oa.controllers.switching.rho_over_x(q * a_hat, g.delta))
        layer = np.maximum(np.linalg.norm(S, axis=1), g.eps)[:, None]
        n_yt = np.linalg.norm(w - g.k_s * S, axis=1)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(layer > 0.0, np.abs(q) / layer, 0.0)
        ur_terms = (r / g.lam0) * (g.k_s * np.abs(q) + n_yt * unit)  # u_r / g: g = 1 - (terms of size 1)
        ua_terms = r * ro * p_terms
        scales = [_rowmax(S), _rowmax(q), _rowmax(w), _rowmax(p_terms), _rowmax(ref[4]), _rowmax(ua_terms),
                  _rowmax(ur_terms)]
        u_scale = _rowmax(ua_terms, ur_terms)
        a_terms = np.abs(ro * q * p_terms) @ np.abs(g.Gamma_a).T
    else:
        u_terms = _allocation_terms(ctrl.geometry, X, w, a_hat)
        scales = [_rowmax(S), _rowmax(q), _rowmax(w)]
        u_scale = _rowmax(u_terms)
        a_terms = np.diag(g.Gamma_a) * np.abs(q) * u_terms / r
    worst = max(_err(a, b, sc) for a, b, sc in zip(got, ref, scales, strict=True))
    leak = _leak_terms(ctrl, XC)
    worst = max(worst, _err(U, U0, u_scale),
                _err(DXC[:, :k], DXC0[:, :k], _rowmax(DXC0[:, :k], _theta_terms(ctrl, X, REF), leak[:, :k])),
                _err(DXC[:, k:], DXC0[:, k:], _rowmax(DXC0[:, k:], a_terms, leak[:, k:])))
    held = (a_hat <= ctrl.a_min) & (DXC[:, k:] == 0.0)
    return worst, held, (U, DXC, got), (U0, DXC0, ref)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_singularity_free_n_matches_evaluate(robot, rng):
    """SingularityFreeN: u = u_a + u_r, the rates (30) with the floor and each robust option, the diagnostics; at
    S = 0 exactly (the split at H S = 0) every share, u_a, u_r and u is 0 and g = 1."""
    geometry = ROBOTS[robot].geometry
    worst, held = 0.0, 0
    for variant in VARIANTS:
        ctrl = _adaptive(SingularityFreeN, geometry, variant, rng)
        X, XC, REF = _adaptive_states(rng, ctrl, N_STATES)
        err, floor, (U, DXC, got), (U0, DXC0, ref) = _check_adaptive(SFN_LAW_N, ctrl, X, XC, REF)
        worst, held = max(worst, err), held + int(floor.sum())
        s0 = np.all(X == REF[:, :6], axis=1)
        assert s0.sum() >= N_STATES // 10
        for D in (got[3], got[5], got[6], U):  # share, u_a, u_r, u
            assert np.all(D[s0] == 0.0)
        assert np.all(got[1][s0] == 0.0)  # H S
        k = 4 + geometry.n_wheels
        assert np.array_equal(DXC[:, k:] == 0.0, DXC0[:, k:] == 0.0)  # the floor (and dead zone) hold the same
    assert worst <= REL, f"{worst:.2e}"
    assert held > 0, "the floor never acted"


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_certainty_equivalence_n_matches_evaluate(robot, rng):
    """CertaintyEquivalenceAdaptive on N wheels, (H^T)^+ = H (H^T H)^-1 (H^-T for three wheels): u, the a_hat
    update with the floor and each robust option, the diagnostics."""
    geometry = ROBOTS[robot].geometry
    worst, held = 0.0, 0
    for variant in VARIANTS:
        ctrl = _adaptive(CertaintyEquivalenceAdaptive, geometry, variant, rng)
        X, XC, REF = _adaptive_states(rng, ctrl, N_STATES)
        err, floor, (U, DXC, _), (U0, DXC0, _) = _check_adaptive(CE_LAW_N, ctrl, X, XC, REF)
        worst, held = max(worst, err), held + int(floor.sum())
        k = 4 + geometry.n_wheels
        assert np.array_equal(DXC[:, k:] == 0.0, DXC0[:, k:] == 0.0)
    assert worst <= REL, f"{worst:.2e}"
    assert held > 0, "the floor never acted"


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_project_adaptive_n_is_project_state(robot, rng):
    """The projection after the sampled mode's Euler step, on estimates drawn far outside the boxes and below
    the floor: bit for bit project_state (comparisons only), a NaN kept."""
    geometry = ROBOTS[robot].geometry
    for cls in (SingularityFreeN, CertaintyEquivalenceAdaptive):
        for variant in VARIANTS:
            ctrl = _adaptive(cls, geometry, variant, rng)
            XC = rng.normal(size=(300, ctrl.n_states)) * 3.0
            XC[::7, 2] = np.nan
            XC[::5, -1] = ctrl.a_min * 0.5
            got = _project_all(K.encode_adaptive_n(ctrl), XC)
            want = np.array([ctrl.project_state(xc) for xc in XC])
            assert np.array_equal(got, want, equal_nan=True)
            assert np.all(got[:, 4 + geometry.n_wheels:][np.isfinite(got[:, -1])] >= ctrl.a_min)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_pid_n_matches_evaluate(robot, rng):
    """InverseKinematicsPID on N wheels: u (clipped or not), the integrators and filters, omega_c, e_w, u_pid."""
    geometry = ROBOTS[robot].geometry
    n = geometry.n_wheels
    worst, clipped = 0.0, 0
    for kw in ({}, {"kd": 0.3, "u_limit": 3.0, "K_pose": (1.0, 3.0, 0.5)}, {"u_limit": math.inf, "k_aw": 0.0},
               {"kp": 2.0, "ki": 0.0, "kd": 1.5, "tau_d": 0.05, "k_aw": 4.0}):
        ctrl = InverseKinematicsPID(geometry, **kw)
        X = rng.normal(size=(N_STATES, 6)) * [1.0, 1.0, 4.0, 1.0, 1.0, 2.0]
        REF = rng.normal(size=(N_STATES, 9)) * 2.0
        XC = rng.normal(size=(N_STATES, 2 * n)) * 2.0
        U, DXC, DIAG = _kernel(PID_LAW_N, ctrl, X, XC, REF)
        U0, DXC0, D0 = _reference(ctrl, X, XC, REF)
        DIAG, at = _check_diag(PID_LAW_N, ctrl, DIAG, D0)
        got, ref = _parts(DIAG, at), _parts(D0, at)
        # Each output relative to its own terms: omega_c's |H| (|xi_d_dot| + K |e|) / r, e_w's those and
        # |H| |xi_dot| / r, u_pid's the gains times those and the states, and so on down the law.
        H = np.abs(_wheel_rows(geometry, X))
        oc_terms = np.einsum("mij,mj->mi", H, np.abs(REF[:, 3:6]) + np.abs(ctrl.K_pose) * np.abs(X[:, :3] - REF[:, :3]))
        ew_terms = oc_terms + np.einsum("mij,mj->mi", H, np.abs(X[:, 3:]))
        oc_terms, ew_terms = oc_terms / geometry.r, ew_terms / geometry.r
        f_terms = (ew_terms + np.abs(XC[:, n:])) / ctrl.tau_d
        upid_terms = ctrl.kp * ew_terms + ctrl.ki * np.abs(XC[:, :n]) + ctrl.kd * f_terms
        i_terms = ew_terms + ctrl.k_aw * (np.abs(U0) + upid_terms)
        for a, b, terms in zip(got, ref, (oc_terms, ew_terms, upid_terms), strict=True):
            worst = max(worst, _err(a, b, _rowmax(terms)))
        worst = max(worst, _err(U, U0, _rowmax(upid_terms)), _err(DXC[:, :n], DXC0[:, :n], _rowmax(i_terms)),
                    _err(DXC[:, n:], DXC0[:, n:], _rowmax(f_terms)))
        clipped += int(np.sum(np.abs(U0) == ctrl.u_limit))
    assert worst <= REL, f"{worst:.2e}"
    assert clipped > 0, "the voltage limit never acted"


def _oracles(robot_name):
    robot = ROBOTS[robot_name]
    rng = np.random.default_rng(7)
    robots = [robot]
    if robot.physics.I_w == 0.0 and balanced_wheels(robot.geometry):  # I_w folded into theta (balanced wheels)
        robots.append(Robot(robot.geometry, robot.physics.__class__(**{**robot.physics.__dict__, "I_w": 3e-3})))
    return [ComputedTorqueOracle(rob, Lam=_spd(rng, 3, 2.0), k_s=rng.uniform(0.5, 4.0)) for rob in robots]


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_oracle_n_matches_evaluate(robot, rng):
    """ComputedTorqueOracle on N wheels: u = -r ((H^T)^+ w) / a with the true theta (I_w folded in on balanced
    wheels, as parameter_vector) and a; the diagnostics S, HS, w."""
    for ctrl in _oracles(robot):
        assert K.refusal_oracle_n(ctrl) == ""
        geom, a = ctrl.true_robot.geometry, np.asarray(ctrl.true_robot.physics.a)
        X = rng.normal(size=(N_STATES, 6)) * [1.0, 1.0, 4.0, 1.0, 1.0, 2.0]
        REF = rng.normal(size=(N_STATES, 9)) * 2.0
        XC = np.zeros((N_STATES, 0))
        U, DXC, DIAG = _kernel(ORACLE_LAW_N, ctrl, X, XC, REF)
        U0, _, D0 = _reference(ctrl, X, XC, REF)
        DIAG, at = _check_diag(ORACLE_LAW_N, ctrl, DIAG, D0)
        got, ref = _parts(DIAG, at), _parts(D0, at)
        worst = max(_err(g_, r_, _rowmax(r_)) for g_, r_ in zip(got, ref, strict=True))
        worst = max(worst, _err(U, U0, _rowmax(_allocation_terms(geom, X, ref[2], a))))
        assert DXC.shape == (N_STATES, 0)
        assert worst <= REL, f"{worst:.2e}"


def test_oracle_n_refuses_exactly_what_it_cannot_hold():
    """I_w > 0 on unbalanced wheels needs the regressor column of I_w, which the compiled form lacks: refused in
    one line naming I_w; where parameter_vector folds I_w (balanced wheels) or I_w = 0 it runs."""
    rng = np.random.default_rng(3)
    for name, robot in ROBOTS.items():
        for I_w in (0.0, 2e-3):
            rob = Robot(robot.geometry, robot.physics.__class__(**{**robot.physics.__dict__, "I_w": I_w}))
            ctrl = ComputedTorqueOracle(rob, Lam=_spd(rng, 3), k_s=1.0)
            why = K.refusal_oracle_n(ctrl)
            if I_w and not balanced_wheels(rob.geometry):
                assert "I_w" in why and "\n" not in why, name
                with pytest.raises(ValueError, match="I_w"):  # what the encoder would meet
                    K.encode_oracle_n(ctrl)
            else:
                assert why == "", name
                assert K.encode_oracle_n(ctrl).size == ORACLE_LAW_N.layout(rob.geometry.n_wheels).size
    assert not balanced_wheels(ROBOTS["five"].geometry)  # so the refusal above was met


# ---------------------------------------------------------------------------------------------------------
SPECS = {"singularity_free_n": (SFN_LAW_N, SingularityFreeN), "certainty_equivalence_n": (CE_LAW_N,
         CertaintyEquivalenceAdaptive), "pid_n": (PID_LAW_N, InverseKinematicsPID),
         "oracle_n": (ORACLE_LAW_N, ComputedTorqueOracle)}


@pytest.mark.parametrize("name", list(SPECS))
def test_declarations_name_this_module_and_fit_the_arrays(name):
    """Each LAW_N names functions of n_wheel_kernels, declares per-wheel diagnostics the class has, and its
    diagnostics and scratch fit diagnostic_capacity(N) and workspace_size(N)."""
    spec, cls = SPECS[name]
    assert spec.name == name and spec.any_wheels and spec.module == K.__name__
    for attr in ("law", "encode", "project", "refusal"):
        assert getattr(spec, attr) is None or callable(getattr(K, getattr(spec, attr)))
    assert set(spec.wheel_diagnostics) <= set(cls.DIAGNOSTICS)
    for n in range(3, 9):
        assert sum(spec.diagnostic_sizes(cls.DIAGNOSTICS, n)) <= diagnostic_capacity(n)
        assert K._wheel_slot.py_func(n, K.WH_UPD + 1) <= workspace_size(n)  # the end of the last per-wheel slot


def test_offsets_helpers_are_the_layouts():
    """The kernels' run-time offsets are the layouts' for every N, and the heads do not move with N."""
    for n in range(3, 9):
        lay = adaptive_layout_n(n)
        names = ("Gamma_a", "Gamma_theta", "theta_hat0", "a_hat0", "theta_bounds", "a_bounds", "H0")
        assert K.adaptive_offsets.py_func(n) == tuple(lay[k] for k in names)
        assert lay["H0"] + lay.sizes["H0"] == lay.size
        for key, at in (("Lam", K.A_LAM), ("k_s", K.A_KS), ("delta", K.A_DELTA), ("lam0", K.A_LAM0),
                        ("eps", K.A_EPS), ("deadzone", K.A_DZ), ("sigma", K.A_SIG), ("a_min", K.A_AMIN),
                        ("r", K.A_R)):
            assert lay[key] == at
        lay = oracle_layout_n(n)
        assert K.oracle_offsets.py_func(n) == (lay["theta"], lay["a"], lay["H0"])
        assert (lay["Lam"], lay["k_s"], lay["r"]) == (K.O_LAM, K.O_KS, K.O_R)
        lay = pid_layout_n(n)
        assert (lay["K_pose"], lay["kp"], lay["ki"], lay["kd"], lay["tau_d"], lay["u_limit"], lay["k_aw"],
                lay["r"], lay["H0"]) == (K.P_K, K.P_KP, K.P_KI, K.P_KD, K.P_TAU, K.P_ULIM, K.P_KAW, K.P_R, K.P_H0)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_encoders_pack_every_field_in_its_slot(robot, rng):
    """encode(c).size == params(N).size, and the slots hold the controller's fields: the adaptive layout names
    every field of the gains and of the law (so none is dropped), and H0 holds body_rows()."""
    geometry = ROBOTS[robot].geometry
    n = geometry.n_wheels
    ctrl = _adaptive(SingularityFreeN, geometry, "all", rng)
    lay = adaptive_layout_n(n)
    C = K.encode_adaptive_n(ctrl)
    assert C.size == SFN_LAW_N.layout(n).size == lay.size
    own = {f.name for f in dataclasses.fields(ctrl)} - {"geometry", "gains"}
    assert set(lay.offsets) == {f.name for f in dataclasses.fields(ctrl.gains)} | own | {"r", "H0"}
    at = lambda name: C[lay[name]:lay[name] + lay.sizes[name]]  # noqa: E731
    assert np.array_equal(at("H0").reshape(n, 3), geometry.body_rows()) and at("r")[0] == geometry.r
    assert np.array_equal(at("Gamma_theta").reshape(4 + n, 4 + n), ctrl.gains.Gamma_theta)
    assert np.array_equal(at("a_bounds"), np.concatenate(ctrl.a_bounds))
    plain = K.encode_adaptive_n(_adaptive(CertaintyEquivalenceAdaptive, geometry, "plain", rng))
    assert np.all(plain[lay["theta_bounds"]:lay["theta_bounds"] + 4 + n] == -np.inf)  # absent: -inf, then +inf
    assert np.all(plain[lay["a_bounds"] + n:lay["a_bounds"] + 2 * n] == np.inf)
    pid = InverseKinematicsPID(geometry)
    assert K.encode_pid_n(pid).size == PID_LAW_N.layout(n).size
