"""The compiled forms of the three adaptive laws (singularity_free.py, pure_adaptive.py,
certainty_equivalence.py), declared by ``adaptive.adaptive_law_spec``: the encoder of their shared layout, each
law in scalar form (the scalar loops, ControllerStep) and in lane form (the SoA kernel), the projection after
the sampled mode's Euler step and the robust adaptation options (controllers/robust.py).

Imported only by the compiled path (it imports Numba). Every function mirrors the ``evaluate`` of its class and
is tested against it (tests/test_fast_equivalence.py, tests/test_soa.py).
"""

from __future__ import annotations

import math

import numpy as np

from ..conventions import SERIES_BELOW
from ..fast.layout import WS_A_UPDATE, WS_COS, WS_HS, WS_RHO_OVER_Z, WS_S, WS_SIN, WS_V, WS_W, WS_Y_THETA, WS_YT_S
from ..fast.soa_layout import RC, RDER, RDIAG, RDXC, RU, RW, RXC, L
from ..fast.vecmath import expm1, fma
from .adaptive import adaptive_layout
from .base import geometry_values
from .robust import PROJECTION_BAND
from .tracking_kernels import law, solve_HT, solve_HT_lane, tracking_lane

LAYOUT = adaptive_layout()
GEOMETRY_NAMES = ("r", "l", "cos_alpha", "sin_alpha")
C_LAM, C_KS, C_DELTA, C_LAM0, C_EPS, C_GA, C_GT, C_AMIN, C_R, C_L, C_CA = (
    LAYOUT[k] for k in ("Lam", "k_s", "delta", "lam0", "eps", "Gamma_a", "Gamma_theta", "a_min", "r", "l",
                        "cos_alpha"))
C_TH0, C_A0, C_DZ, C_THB, C_AB, C_SIG = (LAYOUT[k] for k in ("theta_hat0", "a_hat0", "deadzone", "theta_bounds",
                                                             "a_bounds", "sigma"))
SIXTH = 1.0 / 6.0
INF = math.inf


def _law_field(value, size: int) -> np.ndarray:
    """A field of an adaptive law as its slot: a bool as 0/1, bounds (lower, upper) flattened, absent bounds
    (None) as -inf then +inf."""
    if value is None:
        return np.concatenate([np.full(size // 2, -np.inf), np.full(size // 2, np.inf)])
    return np.asarray(value, dtype=float).ravel()


def encode(controller) -> np.ndarray:
    """The layout of ``controller``: its gains, its own fields (robust options; a_min, -inf for the laws without
    one), the geometry."""
    g = controller.gains
    gains = {name: getattr(g, name) for name in LAYOUT.offsets if hasattr(g, name)}
    own = {name: _law_field(getattr(controller, name, -np.inf), LAYOUT.sizes[name])
           for name in LAYOUT.offsets if name not in gains and name not in GEOMETRY_NAMES}
    return LAYOUT.pack(**gains, **own, **geometry_values(controller.geometry))


# ---------------------------------------------------------------------------------------------------------
# Scalar form: C the flat parameters, w the workspace (fast.layout.Workspace).
# Inlined helpers with branches cost an atomic incref/decref pair per array argument the caller still uses after
# them (Numba's refcount pruning cannot pair them across the helper's branches), so each law ends with
# _robust_rates, the array-heavy helper with branches (measured: 85 ns per Section IV sample otherwise).
@law
def _adaptive_common(C, x, xc, ref, dxc, diag, w):
    """(21)-(24) and theta_hat_dot = Gamma_theta Y^T S (30), shared by the three adaptive laws, in scalars.

    The sparsity of Y (24) is written out: its friction columns are -(H_i xi_dot / r^2) H_i^T, so
    (Y^T S)_(4+i) = -(H_i xi_dot)(H S)_i / r^2. Leaves S, sin/cos(theta + alpha_i), H S, w = k_s S + Y theta_hat,
    Y theta_hat and Y^T S in their workspace slots; diag[0:9] = S, H S, w."""
    r, l, ks, Lm, CA = C[C_R], C[C_L], C[C_KS], C_LAM, C_CA
    e0, e1, e2 = x[0] - ref[0], x[1] - ref[1], x[2] - ref[2]
    d0, d1, d2 = x[3] - ref[3], x[4] - ref[4], x[5] - ref[5]
    le0 = C[Lm] * e0 + C[Lm + 1] * e1 + C[Lm + 2] * e2
    le1 = C[Lm + 3] * e0 + C[Lm + 4] * e1 + C[Lm + 5] * e2
    le2 = C[Lm + 6] * e0 + C[Lm + 7] * e1 + C[Lm + 8] * e2
    S0, S1, S2 = d0 + le0, d1 + le1, d2 + le2  # (22)
    q2 = -ref[5] + le2  # psi_3 (23); only its rotation entry enters V psi
    p0 = -ref[6] + C[Lm] * d0 + C[Lm + 1] * d1 + C[Lm + 2] * d2  # psi_dot
    p1 = -ref[7] + C[Lm + 3] * d0 + C[Lm + 4] * d1 + C[Lm + 5] * d2
    p2 = -ref[8] + C[Lm + 6] * d0 + C[Lm + 7] * d1 + C[Lm + 8] * d2
    th, thd = x[2], x[5]
    s, c = math.sin(th), math.cos(th)
    ir2 = 1.0 / (r * r)
    # Y theta_hat and Y^T S over the inertia columns (ERRATA 5), as model.regressor
    y02, y03 = -s * p2 - c * thd * q2, -c * p2 + s * thd * q2
    y12, y13 = c * p2 - s * thd * q2, -s * p2 - c * thd * q2
    y22, y23 = -s * p0 + c * p1, -c * p0 - s * p1
    th_hat = xc  # theta_hat, then a_hat (the controller state)
    yt0 = p0 * th_hat[0] + y02 * th_hat[2] + y03 * th_hat[3]
    yt1 = p1 * th_hat[0] + y12 * th_hat[2] + y13 * th_hat[3]
    yt2 = p2 * th_hat[1] + y22 * th_hat[2] + y23 * th_hat[3]
    w[WS_YT_S] = p0 * S0 + p1 * S1
    w[WS_YT_S + 1] = p2 * S2
    w[WS_YT_S + 2] = y02 * S0 + y12 * S1 + y22 * S2
    w[WS_YT_S + 3] = y03 * S0 + y13 * S1 + y23 * S2
    for i in range(3):
        sa = s * C[CA + i] + c * C[CA + 3 + i]  # sin(theta + alpha_i)
        ca = c * C[CA + i] - s * C[CA + 3 + i]
        hs = sa * S0 - ca * S1 - l * S2
        f = (sa * x[3] - ca * x[4] - l * x[5]) * ir2 * th_hat[4 + i]  # b_i column: -(H_i xi_dot / r^2) H_i^T
        yt0 -= f * sa
        yt1 += f * ca
        yt2 += f * l
        w[WS_YT_S + 4 + i] = -(sa * x[3] - ca * x[4] - l * x[5]) * ir2 * hs
        w[WS_SIN + i] = sa
        w[WS_COS + i] = ca
        w[WS_HS + i] = hs
    w[WS_S], w[WS_S + 1], w[WS_S + 2] = S0, S1, S2
    w[WS_Y_THETA], w[WS_Y_THETA + 1], w[WS_Y_THETA + 2] = yt0, yt1, yt2
    w[WS_W], w[WS_W + 1], w[WS_W + 2] = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    for j in range(7):  # (30): theta_hat_dot = Gamma_theta Y^T S
        acc = 0.0
        for k in range(7):
            acc += C[C_GT + 7 * j + k] * w[WS_YT_S + k]
        dxc[j] = acc
    for i in range(3):
        diag[i] = w[i]
        diag[3 + i] = w[WS_HS + i]
        diag[6 + i] = w[WS_W + i]


@law
def _smooth_projection(x, q, lo, hi):
    """One coordinate of robust.smooth_projection: an outward rate fades to 0 over the band inside the bound."""
    band = PROJECTION_BAND * (hi - lo)
    up = min(max((hi - x) / band, 0.0), 1.0)
    down = min(max((x - lo) / band, 0.0), 1.0)
    return max(q, 0.0) * up + min(q, 0.0) * down


@law
def _robust_rates(C, xc, dxc, w):
    """AdaptiveLaw._robust_rates, the options of controllers/robust.py: Proj(c(S) (tau - sigma Gamma (x_hat -
    x_hat0))) applied to the law's update (30) in dxc. A no-op when every option is off."""
    sig, dz = C[C_SIG], C[C_DZ] != 0.0
    th_box, a_box = C[C_THB] > -math.inf, C[C_AB] > -math.inf
    if not (dz or sig > 0.0 or th_box or a_box):
        return
    if sig > 0.0:  # leakage towards the initial estimates (item 3)
        for j in range(7):
            acc = 0.0
            for k in range(7):
                acc += C[C_GT + 7 * j + k] * (xc[k] - C[C_TH0 + k])
            dxc[j] = dxc[j] - sig * acc
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += C[C_GA + 3 * i + k] * (xc[7 + k] - C[C_A0 + k])
            dxc[7 + i] = dxc[7 + i] - sig * acc
    if dz:  # S_Delta = c S (item 1)
        nS = math.sqrt(w[WS_S] * w[WS_S] + w[WS_S + 1] * w[WS_S + 1] + w[WS_S + 2] * w[WS_S + 2])
        eps = C[C_EPS]
        c = 0.0 if nS <= eps else 1.0 - eps / nS
        for j in range(10):
            dxc[j] = c * dxc[j]
    if th_box:  # smooth projection (item 2)
        for j in range(7):
            dxc[j] = _smooth_projection(xc[j], dxc[j], C[C_THB + j], C[C_THB + 7 + j])
    if a_box:
        for i in range(3):
            dxc[7 + i] = _smooth_projection(xc[7 + i], dxc[7 + i], max(C[C_AB + i], C[C_AMIN]), C[C_AB + 3 + i])


@law
def _gamma_a(C, w, dxc, sign):
    """dxc[7:10] = sign * Gamma_a w[A_UPDATE]."""
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += C[C_GA + 3 * i + k] * w[WS_A_UPDATE + k]
        dxc[7 + i] = sign * acc


@law
def singularity_free(C, t, x, xc, ref, u, dxc, diag, w):
    """SingularityFreeAdaptive, (27)-(30)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, ks, delta = C[C_R], C[C_KS], C[C_DELTA]
    gap2, nS2, nY2 = 0.0, 0.0, 0.0
    for i in range(3):
        z = w[WS_HS + i] * xc[7 + i]
        q = z / delta
        if abs(q) < SERIES_BELOW:  # one expm1 serves rho (29) and rho/z, as switching.rho_over_x
            ro = (q / delta) * (1.0 - q * q * (0.5 - q * q / 6.0))
            rb = ro * z
        else:
            rb = -math.expm1(-q * q)
            ro = rb / z
        w[WS_RHO_OVER_Z + i] = ro
        u[i] = -r * ro * w[i] * w[WS_W + i]  # u_a (28)
        diag[9 + i] = rb
        diag[12 + i] = u[i]
        gap2 += (1.0 - rb) ** 2
        nS2 += w[i] * w[i]
        nY2 += w[WS_Y_THETA + i] * w[WS_Y_THETA + i]
    layer = max(math.sqrt(nS2), C[C_EPS])  # Remark 2, ERRATA 9
    gain = math.sqrt(nY2) / layer if layer > 0.0 else 0.0
    coef = -(r / C[C_LAM0]) * math.sqrt(gap2)
    for i in range(3):
        ur = coef * (ks + gain) * w[WS_HS + i]  # u_r (28)
        diag[15 + i] = ur
        u[i] += ur
        w[WS_A_UPDATE + i] = w[WS_RHO_OVER_Z + i] * w[WS_HS + i] * w[i] * w[WS_W + i]
    _gamma_a(C, w, dxc, -1.0)  # (30): a_hat_dot = -Gamma_a (rho(z)/z * HS * S * w)
    _robust_rates(C, xc, dxc, w)  # last: see above


@law
def pure_adaptive(C, t, x, xc, ref, u, dxc, diag, w):
    """PureAdaptiveLinearizing: the formula, singular at z = 0 (inf or nan, never clipped)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r = C[C_R]
    for i in range(3):
        z = w[WS_HS + i] * xc[7 + i]
        u[i] = -r * w[i] * w[WS_W + i] / z
        w[WS_A_UPDATE + i] = w[i] * w[WS_W + i] / xc[7 + i]
        diag[9 + i] = z
    _gamma_a(C, w, dxc, -1.0)
    _robust_rates(C, xc, dxc, w)  # last: see above


@law
def certainty_equivalence(C, t, x, xc, ref, u, dxc, diag, w):
    """CertaintyEquivalenceAdaptive: u = -r I_a_hat^-1 H^-T w, a_hat_dot = Gamma_a (H S * u) / r, projected."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, l = C[C_R], C[C_L]
    solve_HT(w, l, w[WS_W], w[WS_W + 1], w[WS_W + 2], w[WS_V:WS_V + 3])
    for i in range(3):
        a_hat = xc[7 + i]
        u[i] = -r * w[WS_V + i] / a_hat
        upd = C[C_GA + 4 * i] * w[WS_HS + i] * u[i] / r
        dxc[7 + i] = 0.0 if (a_hat <= C[C_AMIN] and upd < 0.0) else upd
    _robust_rates(C, xc, dxc, w)  # last: see above


@law
def project(C, xc):
    """AdaptiveLaw.project_state after a discrete update: theta_hat and a_hat clipped into their boxes, a_hat to
    the CE law's a_min (comparisons, so that a NaN stays NaN and the loop reports it)."""
    if C[C_THB] > -math.inf:
        for j in range(7):
            lo, hi = C[C_THB + j], C[C_THB + 7 + j]
            if xc[j] < lo:
                xc[j] = lo
            elif xc[j] > hi:
                xc[j] = hi
    for i in range(3):
        lo, hi = max(C[C_AB + i], C[C_AMIN]), C[C_AB + 3 + i]
        if xc[7 + i] < lo:
            xc[7 + i] = lo
        elif xc[7 + i] > hi:
            xc[7 + i] = hi


# ---------------------------------------------------------------------------------------------------------
# Lane form: lane j of an SoA block (fast/soa_layout), parameters in rows RC + the layout's offsets.
CLAM, CKS, CDELTA, CLAM0, CEPS = RC + C_LAM, RC + C_KS, RC + C_DELTA, RC + C_LAM0, RC + C_EPS
CGA, CGT, CAMIN, CR, CL, CCA = RC + C_GA, RC + C_GT, RC + C_AMIN, RC + C_R, RC + C_L, RC + C_CA
CTH0, CA0, CDZ, CTHB, CAB, CSIG = RC + C_TH0, RC + C_A0, RC + C_DZ, RC + C_THB, RC + C_AB, RC + C_SIG
# Per-run reciprocals (derived below): the lane loops multiply instead of dividing (a vector division costs
# ~10 multiplications). The law's own rows: Y^T S (7), the input of the Gamma_theta product; ||S|| (the dead zone).
RIDELTA, RIR2, RRLAM0, RIR = RDER, RDER + 1, RDER + 2, RDER + 3  # 1/delta, 1/r^2, r/lam0, 1/r
RYS = RW
RNS = RW + 7


def derived(C_all: np.ndarray) -> np.ndarray:
    """The rows RDER.. per run: 1/delta, 1/r^2, r/lam0, 1/r."""
    r = C_all[:, C_R]
    D = np.zeros((C_all.shape[0], 4))
    D[:, 0] = 1.0 / C_all[:, C_DELTA]
    D[:, 1] = 1.0 / (r * r)
    D[:, 2] = r / C_all[:, C_LAM0]
    D[:, 3] = 1.0 / r
    return D


def robust(C_all: np.ndarray) -> bool:
    """Whether any run uses a robust adaptation option (rates_lane skips their lane loop otherwise: with every
    option off it would leave each rate unchanged, bit for bit)."""
    return bool(np.any((C_all[:, C_SIG] > 0.0) | (C_all[:, C_DZ] != 0.0) | (C_all[:, C_THB] > -np.inf)
                       | (C_all[:, C_AB] > -np.inf)))


@law
def _rho(z, inv_delta):
    """(rho(z), rho(z)/z) of (26), as singularity_free: the series below |z/delta| = 1e-3, one expm1 above
    (ERRATA 7); both are computed and one is selected."""
    q = z * inv_delta
    qq = q * q
    ro_s = (q * inv_delta) * fma(-qq, fma(-qq, SIXTH, 0.5), 1.0)
    rb_d = -expm1(-qq)
    small = abs(q) < SERIES_BELOW
    return (ro_s * z if small else rb_d), (ro_s if small else rb_d / z)


@law
def _gamma_a_lane(B, j, v0, v1, v2):
    """d/dt a_hat = Gamma_a v, rows RDXC + 7..9."""
    for i in range(3):
        B[(RDXC + 7 + i) * L + j] = fma(B[(CGA + 3 * i) * L + j], v0, fma(B[(CGA + 3 * i + 1) * L + j], v1,
                                                                          B[(CGA + 3 * i + 2) * L + j] * v2))


@law
def singularity_free_lane(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """SingularityFreeAdaptive, (27)-(30) with the Remark 2 layer (ERRATA 9), as singularity_free."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = tracking_lane(
        B, j, CLAM, RXC, CL, CCA, RIR2, RYS, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, ks, idelta = B[CR * L + j], B[CKS * L + j], B[RIDELTA * L + j]
    w0, w1, w2 = fma(ks, S0, yt0), fma(ks, S1, yt1), fma(ks, S2, yt2)
    rb0, ro0 = _rho(hs0 * B[(RXC + 7) * L + j], idelta)  # z = (H S) * a_hat
    rb1, ro1 = _rho(hs1 * B[(RXC + 8) * L + j], idelta)
    rb2, ro2 = _rho(hs2 * B[(RXC + 9) * L + j], idelta)
    ua0, ua1, ua2 = -r * ro0 * S0 * w0, -r * ro1 * S1 * w1, -r * ro2 * S2 * w2  # u_a (28)
    gp0, gp1, gp2 = 1.0 - rb0, 1.0 - rb1, 1.0 - rb2
    gap2 = fma(gp0, gp0, fma(gp1, gp1, gp2 * gp2))
    nS = math.sqrt(fma(S0, S0, fma(S1, S1, S2 * S2)))
    B[RNS * L + j] = nS
    eps = B[CEPS * L + j]
    layer = eps if eps > nS else nS  # max(||S||, eps): Remark 2, ERRATA 9
    gain = math.sqrt(fma(yt0, yt0, fma(yt1, yt1, yt2 * yt2))) / layer
    gain = gain if layer > 0.0 else 0.0
    cg = -B[RRLAM0 * L + j] * math.sqrt(gap2) * (ks + gain)
    ur0, ur1, ur2 = cg * hs0, cg * hs1, cg * hs2  # u_r (28)
    B[RU * L + j] = fma(cg, hs0, ua0)  # (27): u_a + u_r
    B[(RU + 1) * L + j] = fma(cg, hs1, ua1)
    B[(RU + 2) * L + j] = fma(cg, hs2, ua2)
    if diag:  # the diagnostics, only when series are recorded
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2
        B[(RDIAG + 3) * L + j], B[(RDIAG + 4) * L + j], B[(RDIAG + 5) * L + j] = hs0, hs1, hs2
        B[(RDIAG + 6) * L + j], B[(RDIAG + 7) * L + j], B[(RDIAG + 8) * L + j] = w0, w1, w2
        B[(RDIAG + 9) * L + j], B[(RDIAG + 10) * L + j], B[(RDIAG + 11) * L + j] = rb0, rb1, rb2
        B[(RDIAG + 12) * L + j], B[(RDIAG + 13) * L + j], B[(RDIAG + 14) * L + j] = ua0, ua1, ua2
        B[(RDIAG + 15) * L + j], B[(RDIAG + 16) * L + j], B[(RDIAG + 17) * L + j] = ur0, ur1, ur2
    # (30): a_hat_dot = -Gamma_a (rho(z)/z * HS * S * w), ERRATA 7
    _gamma_a_lane(B, j, -(ro0 * hs0 * S0 * w0), -(ro1 * hs1 * S1 * w1), -(ro2 * hs2 * S2 * w2))


@law
def pure_adaptive_lane(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """PureAdaptiveLinearizing (ERRATA 13): singular at z = 0 (inf or nan, never clipped)."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = tracking_lane(
        B, j, CLAM, RXC, CL, CCA, RIR2, RYS, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, ks = B[CR * L + j], B[CKS * L + j]
    w0, w1, w2 = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    a0, a1, a2 = B[(RXC + 7) * L + j], B[(RXC + 8) * L + j], B[(RXC + 9) * L + j]
    z0, z1, z2 = hs0 * a0, hs1 * a1, hs2 * a2
    B[RU * L + j] = -r * S0 * w0 / z0
    B[(RU + 1) * L + j] = -r * S1 * w1 / z1
    B[(RU + 2) * L + j] = -r * S2 * w2 / z2
    if diag:  # the diagnostics, only when series are recorded
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2
        B[(RDIAG + 3) * L + j], B[(RDIAG + 4) * L + j], B[(RDIAG + 5) * L + j] = hs0, hs1, hs2
        B[(RDIAG + 6) * L + j], B[(RDIAG + 7) * L + j], B[(RDIAG + 8) * L + j] = w0, w1, w2
        B[(RDIAG + 9) * L + j], B[(RDIAG + 10) * L + j], B[(RDIAG + 11) * L + j] = z0, z1, z2
    _gamma_a_lane(B, j, -(S0 * w0 / a0), -(S1 * w1 / a1), -(S2 * w2 / a2))
    B[RNS * L + j] = math.sqrt(S0 * S0 + S1 * S1 + S2 * S2)  # for the dead zone


@law
def certainty_equivalence_lane(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """CertaintyEquivalenceAdaptive: u = -r I_a_hat^-1 H^-T w; a_hat_dot = Gamma_a (H S * u) / r, held at 0
    when a_hat <= a_min and it would decrease (the projection; Gamma_a is diagonal)."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = tracking_lane(
        B, j, CLAM, RXC, CL, CCA, RIR2, RYS, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, l, ks = B[CR * L + j], B[CL * L + j], B[CKS * L + j]
    w0, w1, w2 = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    v0, v1, v2 = solve_HT_lane(sn0, sn1, sn2, cs0, cs1, cs2, l, w0, w1, w2)
    a_min = B[CAMIN * L + j]
    a0, a1, a2 = B[(RXC + 7) * L + j], B[(RXC + 8) * L + j], B[(RXC + 9) * L + j]
    u0, u1, u2 = -r * v0 / a0, -r * v1 / a1, -r * v2 / a2
    B[RU * L + j], B[(RU + 1) * L + j], B[(RU + 2) * L + j] = u0, u1, u2
    ir = B[RIR * L + j]
    d0 = B[CGA * L + j] * hs0 * u0 * ir
    d1 = B[(CGA + 4) * L + j] * hs1 * u1 * ir
    d2 = B[(CGA + 8) * L + j] * hs2 * u2 * ir
    B[(RDXC + 7) * L + j] = 0.0 if (a0 <= a_min) & (d0 < 0.0) else d0
    B[(RDXC + 8) * L + j] = 0.0 if (a1 <= a_min) & (d1 < 0.0) else d1
    B[(RDXC + 9) * L + j] = 0.0 if (a2 <= a_min) & (d2 < 0.0) else d2
    B[RNS * L + j] = math.sqrt(S0 * S0 + S1 * S1 + S2 * S2)  # for the dead zone
    if diag:  # the diagnostics, only when series are recorded
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2
        B[(RDIAG + 3) * L + j], B[(RDIAG + 4) * L + j], B[(RDIAG + 5) * L + j] = hs0, hs1, hs2
        B[(RDIAG + 6) * L + j], B[(RDIAG + 7) * L + j], B[(RDIAG + 8) * L + j] = w0, w1, w2


@law
def _gamma_theta(B, nl):
    """d/dt theta_hat = Gamma_theta Y^T S (30), rows RDXC + 0..6, summed as a chain of
    fused multiply-adds from the last term. The loops over a and c have constant trip counts: LLVM unrolls them,
    so every offset in the lane loop is a constant."""
    for j in range(nl):
        y0, y1, y2, y3 = B[RYS * L + j], B[(RYS + 1) * L + j], B[(RYS + 2) * L + j], B[(RYS + 3) * L + j]
        y4, y5, y6 = B[(RYS + 4) * L + j], B[(RYS + 5) * L + j], B[(RYS + 6) * L + j]
        for a in range(7):
            g = CGT + 7 * a
            acc = B[(g + 6) * L + j] * y6
            acc = fma(B[(g + 5) * L + j], y5, acc)
            acc = fma(B[(g + 4) * L + j], y4, acc)
            acc = fma(B[(g + 3) * L + j], y3, acc)
            acc = fma(B[(g + 2) * L + j], y2, acc)
            acc = fma(B[(g + 1) * L + j], y1, acc)
            B[(RDXC + a) * L + j] = fma(B[g * L + j], y0, acc)


@law
def _clip01(v):
    """min(max(v, 0), 1) with Numba's max/min (NaN passes)."""
    v = 0.0 if 0.0 > v else v
    return 1.0 if 1.0 < v else v


@law
def _smooth_projection_lane(x, q, lo, hi):
    """_smooth_projection (robust.smooth_projection) with selects: an outward rate fades to 0 over the band
    inside the bound."""
    band = PROJECTION_BAND * (hi - lo)
    up = _clip01((hi - x) / band)
    down = _clip01((x - lo) / band)
    return (0.0 if 0.0 > q else q) * up + (0.0 if 0.0 < q else q) * down


@law
def _robust_lane(B, nl):
    """_robust_rates, the options of controllers/robust.py, on the rates (30) in rows RDXC:
    Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0))). Each option is a select on the lane's own parameter, so a
    lane with every option off keeps its rates bit for bit, whatever its block mates use (lane independence)."""
    for j in range(nl):
        sig = B[CSIG * L + j]
        leak = sig > 0.0
        dz = B[CDZ * L + j] != 0.0
        nS, eps = B[RNS * L + j], B[CEPS * L + j]
        c = 0.0 if nS <= eps else 1.0 - eps / nS  # S_Delta = c S (item 1)
        th_box = B[CTHB * L + j] > -INF
        for a in range(7):  # theta_hat
            acc = 0.0
            for q in range(7):
                acc += B[(CGT + 7 * a + q) * L + j] * (B[(RXC + q) * L + j] - B[(CTH0 + q) * L + j])
            v = B[(RDXC + a) * L + j]
            v = v - sig * acc if leak else v  # leakage towards the initial estimates (item 3)
            v = c * v if dz else v
            p = _smooth_projection_lane(B[(RXC + a) * L + j], v, B[(CTHB + a) * L + j], B[(CTHB + 7 + a) * L + j])
            B[(RDXC + a) * L + j] = p if th_box else v  # smooth projection (item 2)
        a_box = B[CAB * L + j] > -INF
        a_min = B[CAMIN * L + j]
        for i in range(3):  # a_hat
            acc = 0.0
            for q in range(3):
                acc += B[(CGA + 3 * i + q) * L + j] * (B[(RXC + 7 + q) * L + j] - B[(CA0 + q) * L + j])
            v = B[(RDXC + 7 + i) * L + j]
            v = v - sig * acc if leak else v
            v = c * v if dz else v
            lo = B[(CAB + i) * L + j]
            lo = a_min if a_min > lo else lo  # max(a_lo, a_min)
            p = _smooth_projection_lane(B[(RXC + 7 + i) * L + j], v, lo, B[(CAB + 3 + i) * L + j])
            B[(RDXC + 7 + i) * L + j] = p if a_box else v


@law
def rates_lane(B, nl, robust):
    """After the law's lane loop: theta_hat_dot of (30), then the robust options when some run uses one."""
    _gamma_theta(B, nl)
    if robust:
        _robust_lane(B, nl)


@law
def project_lane(B, j, i, v):
    """project on state i of lane j: theta_hat into its box, a_hat into [max(a_lo, a_min), a_hi], by comparisons
    so that NaN stays NaN (a no-op with the boxes absent, -inf/+inf)."""
    if i < 7:
        lo, hi = B[(CTHB + i) * L + j], B[(CTHB + 7 + i) * L + j]
    else:
        lo, hi = B[(CAB + i - 7) * L + j], B[(CAB + i - 4) * L + j]
        a_min = B[CAMIN * L + j]
        lo = a_min if a_min > lo else lo
    return lo if v < lo else (hi if v > hi else v)
