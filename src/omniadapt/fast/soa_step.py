"""The step of the SoA batch kernel (see :mod:`omniadapt.fast.soa`), in one of two builds.

This file is loaded twice, as ``omniadapt.fast.soa_step`` (IEEE arithmetic) and as
``omniadapt.fast.soa_step_fast`` (fastmath = {contract, arcp, nsz, afn}, never nnan/ninf: the divergence test
must see NaN). Numba fixes fastmath per compiled function and keys its cache by module and function name, so
the only way to cache two builds of one source is two modules; :func:`omniadapt.fast.soa.step_module` makes the
second. Lane functions are ``inline="always"`` (their IR is inlined, so the build's flags and the lane loop's
vectorisation apply to them); each stage is a separately compiled function, because Numba's inlining pass is
superlinear in the size of the function it inlines into (one fully inlined step took minutes to compile).
"""

from __future__ import annotations

import math

from numba import njit

from ..controllers.robust import PROJECTION_BAND
from . import kernels as k
from .kernels import CE, ORACLE, PURE, SF
from .loops import FILTER_LOWPASS, FILTER_NONE
from .soa_layout import (
    CA0,
    CAB,
    CAMIN,
    CCA,
    CDZ,
    CEPS,
    CGA,
    CGT,
    CKS,
    CL,
    CLAM,
    CR,
    CSIG,
    CTH0,
    CTHB,
    OCA,
    OKS,
    OL,
    OR,
    OTH,
    RACC,
    RALIVE,
    RBOUND,
    RCODE,
    RDIAG,
    RDTH,
    RDXC,
    RENERGY,
    RFINAL,
    RFIRST,
    RFR,
    RFV,
    RGU,
    RIA,
    RIDELTA,
    RIR,
    RIR2,
    RLOST,
    RMAXE,
    RMAXU,
    RMEAS,
    RNROWS,
    RNS,
    RPEND,
    RPG,
    RPK,
    RPMD,
    RPREVSQ,
    RPREVT,
    RPREVU,
    RREC,
    RRLAM0,
    RSAT,
    RSETTLE,
    RSROWS,
    RSTATUS,
    RSTG,
    RSUMSQ,
    RTDIV,
    RTH,
    RTST,
    RTV,
    RU,
    RUS,
    RX,
    RXC,
    RXN,
    RYS,
    L,
)
from .vecmath import ADD_RANGE, expm1, fma, sincos, sincos_add, sincos_round1
from .wide import inline_into_callers, prefer_wide_vectors

FAST = __name__.endswith("_fast")
SIXTH = 1.0 / 6.0
FASTMATH = {"contract", "arcp", "nsz", "afn"} if FAST else False
INF = math.inf
# Numba keys a cache entry by file, function and bytecode, not by flags, and both builds share this file: only
# the IEEE build caches its stages (the fastmath build never reads those entries). Each driver is a closure
# whose cells include the build, so both builds' drivers are cached, with their stages compiled into them: a
# warm start loads one entry per (kind, build) and compiles nothing.
jit = njit(cache=not FAST, error_model="numpy", fastmath=FASTMATH)
lane = njit(inline="always", error_model="numpy", fastmath=FASTMATH)
# Sums of products are written as explicit fused multiply-adds (vecmath.fma), in both builds: one instruction
# instead of two, and the same bits wherever the expression is compiled (lanes, twin, any process), which
# fastmath's 'contract' does not promise. It also costs less CPU per run on the IEEE build.


# ---------------------------------------------------------------------------------------------------------
# Lane functions (lane j of a block) and stages (loops over lanes 0..nl-1: nl = L in the SoA kernel, 1 in the
# twin). All are inline="always": Numba inlines their IR into each build, whose fastmath flags then apply.
@lane
def _plant_rhs(B, j, st, ct, xd, yd, thd):
    """d/dt [xi, xi_dot] of (20) at the stage state, the voltage held. The same model as kernels.plant_rhs,
    written in the body frame (fast/soa.plant_derived): with H(theta) = H0 Q(theta) (ERRATA 2) and
    M(theta) = Q^T M0 Q (17), (20) times Q is M0 Q xi_ddot = G us - K Q xi_dot + m d theta_dot^2 (cos phi,
    sin phi, 0), so Q xi_ddot = M0^-1 G us (rows RGU, per sample) - N Q xi_dot + d theta_dot^2 (cos phi, sin phi,
    0) with N = M0^-1 K per run: one rotation each way and a 3x3 product, where the world frame solves M(theta)
    at every stage. st, ct: sin and cos of the stage's heading."""
    v0 = fma(ct, xd, st * yd)  # Q xi_dot: body-frame velocity
    v1 = fma(ct, yd, -(st * xd))
    thd2 = thd * thd
    a0 = fma(B[RPMD * L + j], thd2, B[RGU * L + j] - fma(B[RPK * L + j], v0, fma(
        B[(RPK + 1) * L + j], v1, B[(RPK + 2) * L + j] * thd)))
    a1 = fma(B[(RPMD + 1) * L + j], thd2, B[(RGU + 1) * L + j] - fma(B[(RPK + 3) * L + j], v0, fma(
        B[(RPK + 4) * L + j], v1, B[(RPK + 5) * L + j] * thd)))
    thdd = B[(RGU + 2) * L + j] - fma(B[(RPK + 6) * L + j], v0, fma(B[(RPK + 7) * L + j], v1,
                                                                    B[(RPK + 8) * L + j] * thd))
    return xd, yd, thd, fma(ct, a0, -(st * a1)), fma(st, a0, ct * a1), thdd  # Q^T (a0, a1)


@lane
def _saturate(u, u_max):
    """kernels._saturate: min(max(u, -u_max), u_max) (Numba's max/min as selects), none for u_max <= 0."""
    v = -u_max if -u_max > u else u
    v = u_max if u_max < v else v
    return u if u_max <= 0.0 else v


@lane
def _rk4_stage(B, j, first, last, c, wgt, h6):
    """One stage of classical RK4 (kernels' _rk4, its sums as fused multiply-adds) for lane j: k = f(stage state)
    with the applied voltage held; acc = k1, then acc + 2 k2, + 2 k3, + k4; the next stage state x + c k, or
    after the last stage x + (h/6) acc. The stage state is x itself for the first stage. The heading's sin/cos
    are in rows RTST (one row for every stage: a select between two rows would become a select of addresses,
    which LLVM does not vectorise); the next stage's heading increment c k_theta goes to row RDTH."""
    x2, x3, x4, x5 = B[(RXN + 2) * L + j], B[(RXN + 3) * L + j], B[(RXN + 4) * L + j], B[(RXN + 5) * L + j]
    s3 = x3 if first else B[(RSTG + 3) * L + j]
    s4 = x4 if first else B[(RSTG + 4) * L + j]
    s5 = x5 if first else B[(RSTG + 5) * L + j]
    k0, k1, k2, k3, k4, k5 = _plant_rhs(B, j, B[RTST * L + j], B[(RTST + 1) * L + j], s3, s4, s5)
    a0 = k0 if first else fma(wgt, k0, B[RACC * L + j])
    a1 = k1 if first else fma(wgt, k1, B[(RACC + 1) * L + j])
    a2 = k2 if first else fma(wgt, k2, B[(RACC + 2) * L + j])
    a3 = k3 if first else fma(wgt, k3, B[(RACC + 3) * L + j])
    a4 = k4 if first else fma(wgt, k4, B[(RACC + 4) * L + j])
    a5 = k5 if first else fma(wgt, k5, B[(RACC + 5) * L + j])
    B[RACC * L + j], B[(RACC + 1) * L + j], B[(RACC + 2) * L + j] = a0, a1, a2
    B[(RACC + 3) * L + j], B[(RACC + 4) * L + j], B[(RACC + 5) * L + j] = a3, a4, a5
    dth = c * k2
    B[RDTH * L + j] = dth
    B[(RSTG + 2) * L + j] = x2 + dth
    B[(RSTG + 3) * L + j] = fma(c, k3, x3)
    B[(RSTG + 4) * L + j] = fma(c, k4, x4)
    B[(RSTG + 5) * L + j] = fma(c, k5, x5)
    if last:
        x0, x1 = B[RXN * L + j], B[(RXN + 1) * L + j]
        B[RXN * L + j] = fma(h6, a0, x0)
        B[(RXN + 1) * L + j] = fma(h6, a1, x1)
        B[(RXN + 2) * L + j] = fma(h6, a2, x2)
        B[(RXN + 3) * L + j] = fma(h6, a3, x3)
        B[(RXN + 4) * L + j] = fma(h6, a4, x4)
        B[(RXN + 5) * L + j] = fma(h6, a5, x5)


@lane
def _heading_trig(B, nl, row):
    """sin, cos of the heading in row ``row`` (the measured one for the controller, the substep's start for the
    plant) into rows RTH (the controller's, and the plant's angle additions) and RTST (the first RK4 stage).
    vecmath.sincos_round1 (one reduction round) serves the block when every lane's reduction needs only that
    round; when some lane needs more (a heading within |x| 2^-16 of a multiple of pi/2 other than 0, beyond
    SINCOS_RANGE or NaN), the block takes the full sincos in a second pass. Either way each lane gets the bits
    of sincos(its heading), whatever its block mates do (lane independence; the twin runs the same code). A
    heading held near k pi/2 (k != 0) so pays both passes, a few per cent of a sample more."""
    far = 0
    for j in range(nl):
        st, ct, exact = sincos_round1(B[row * L + j])
        B[RTH * L + j], B[(RTH + 1) * L + j] = st, ct
        B[RTST * L + j], B[(RTST + 1) * L + j] = st, ct
        far += 0 if exact else 1
    if far > 0:  # vectorised too: sincos gives the same bits as round 1 where round 1 was exact
        for j in range(nl):
            st, ct = sincos(B[row * L + j])
            B[RTH * L + j], B[(RTH + 1) * L + j] = st, ct
            B[RTST * L + j], B[(RTST + 1) * L + j] = st, ct


@lane
def _stage_trig(B, nl):
    """sin, cos of a later stage's heading theta_n + d (rows RTST), d = c h omega (row RDTH): by angle addition
    from those of theta_n (vecmath.sincos_add), a quarter of a sincos. A lane whose |d| passes ADD_RANGE
    (a heading rate above ~780 rad/s at 1 kHz), or is NaN, takes the full sincos of its stage angle instead: a
    scalar pass that only runs when some lane needs it, and gives each such lane what the twin gives it."""
    far = 0
    for j in range(nl):
        d = B[RDTH * L + j]
        st, ct = sincos_add(B[RTH * L + j], B[(RTH + 1) * L + j], d)
        B[RTST * L + j], B[(RTST + 1) * L + j] = st, ct
        far += 0 if abs(d) <= ADD_RANGE else 1
    if far > 0:
        for j in range(nl):
            if not abs(B[RDTH * L + j]) <= ADD_RANGE:
                st, ct = sincos(B[(RSTG + 2) * L + j])
                B[RTST * L + j], B[(RTST + 1) * L + j] = st, ct


@lane
def _rk4(B, nl, h, shared):
    """One classical RK4 step of length h on the rows RXN, for the twin: a loop over the four stages, each a
    lane loop (one inlined right-hand side instead of four, and fewer live registers per loop). rk4_L writes
    the stages out instead, with the same operations. ``shared``: rows RTH already hold sin/cos
    of the start heading, and rows RTST too (the controller's, of the same number: first substep, no noise)."""
    hh = 0.5 * h
    h6 = h / 6.0
    if not shared:
        _heading_trig(B, nl, RXN + 2)
    for s in range(4):
        first, last = s == 0, s == 3
        c = h if s == 2 else hh  # the next stage is at x + c k
        wgt = 1.0 if last else 2.0
        if not first:
            _stage_trig(B, nl)
        for j in range(nl):
            _rk4_stage(B, j, first, last, c, wgt, h6)


@lane
def _tracking(B, j, TH, L_, CA_, adaptive, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """(21)-(24) at the measured state, and Y theta for the theta in rows TH.. (as kernels._adaptive_common:
    the sparsity of Y written out). Returns S, sin/cos(theta + alpha_i), H S, Y theta; an adaptive law also
    gets Y^T S in the rows RYS (the input of (30))."""
    m2, m3, m4, m5 = B[(RMEAS + 2) * L + j], B[(RMEAS + 3) * L + j], B[(RMEAS + 4) * L + j], B[(RMEAS + 5) * L + j]
    e0, e1, e2 = B[RMEAS * L + j] - r0, B[(RMEAS + 1) * L + j] - r1, m2 - r2  # (21)
    d0, d1, d2 = m3 - r3, m4 - r4, m5 - r5
    l00, l01, l02 = B[CLAM * L + j], B[(CLAM + 1) * L + j], B[(CLAM + 2) * L + j]  # Lam: first in both layouts
    l10, l11, l12 = B[(CLAM + 3) * L + j], B[(CLAM + 4) * L + j], B[(CLAM + 5) * L + j]
    l20, l21, l22 = B[(CLAM + 6) * L + j], B[(CLAM + 7) * L + j], B[(CLAM + 8) * L + j]
    le0 = fma(l00, e0, fma(l01, e1, l02 * e2))
    le1 = fma(l10, e0, fma(l11, e1, l12 * e2))
    le2 = fma(l20, e0, fma(l21, e1, l22 * e2))
    S0, S1, S2 = d0 + le0, d1 + le1, d2 + le2  # (22)
    q2 = -r5 + le2  # psi_3 (23): only its rotation entry enters V psi
    p0 = fma(l00, d0, fma(l01, d1, fma(l02, d2, -r6)))  # psi_dot
    p1 = fma(l10, d0, fma(l11, d1, fma(l12, d2, -r7)))
    p2 = fma(l20, d0, fma(l21, d1, fma(l22, d2, -r8)))
    s, c = B[RTH * L + j], B[(RTH + 1) * L + j]  # sin, cos of m2 (_measure; the plant's first stage reuses them
    # when m2 is x's heading)
    l = B[L_ * L + j]
    ir2 = B[RIR2 * L + j]  # 1 / r^2
    # The inertia columns of Y (24), ERRATA 5, as model.regressor
    cq, sq = c * m5 * q2, s * m5 * q2
    y02, y03 = fma(-s, p2, -cq), fma(-c, p2, sq)
    y12, y13 = fma(c, p2, -sq), y02
    y22, y23 = fma(-s, p0, c * p1), fma(-c, p0, -(s * p1))
    t0, t2, t3 = B[TH * L + j], B[(TH + 2) * L + j], B[(TH + 3) * L + j]
    yt0 = fma(p0, t0, fma(y02, t2, y03 * t3))
    yt1 = fma(p1, t0, fma(y12, t2, y13 * t3))
    yt2 = fma(p2, B[(TH + 1) * L + j], fma(y22, t2, y23 * t3))
    ca0, ca1, ca2 = B[CA_ * L + j], B[(CA_ + 1) * L + j], B[(CA_ + 2) * L + j]
    sa0, sa1, sa2 = B[(CA_ + 3) * L + j], B[(CA_ + 4) * L + j], B[(CA_ + 5) * L + j]
    sn0, cs0 = fma(s, ca0, c * sa0), fma(c, ca0, -(s * sa0))  # sin, cos(theta + alpha_i)
    sn1, cs1 = fma(s, ca1, c * sa1), fma(c, ca1, -(s * sa1))
    sn2, cs2 = fma(s, ca2, c * sa2), fma(c, ca2, -(s * sa2))
    lS2, lm5 = l * S2, l * m5
    hs0 = fma(sn0, S0, -fma(cs0, S1, lS2))  # H S
    hs1 = fma(sn1, S0, -fma(cs1, S1, lS2))
    hs2 = fma(sn2, S0, -fma(cs2, S1, lS2))
    g0 = fma(sn0, m3, -fma(cs0, m4, lm5)) * ir2  # H_i xi_dot / r^2: the friction columns are -g_i H_i^T
    g1 = fma(sn1, m3, -fma(cs1, m4, lm5)) * ir2
    g2 = fma(sn2, m3, -fma(cs2, m4, lm5)) * ir2
    f0, f1, f2 = g0 * B[(TH + 4) * L + j], g1 * B[(TH + 5) * L + j], g2 * B[(TH + 6) * L + j]
    yt0 = yt0 - fma(f0, sn0, fma(f1, sn1, f2 * sn2))
    yt1 = yt1 + fma(f0, cs0, fma(f1, cs1, f2 * cs2))
    yt2 = fma((f0 + f1) + f2, l, yt2)
    if adaptive:  # Y^T S
        B[RYS * L + j] = fma(p0, S0, p1 * S1)
        B[(RYS + 1) * L + j] = p2 * S2
        B[(RYS + 2) * L + j] = fma(y02, S0, fma(y12, S1, y22 * S2))
        B[(RYS + 3) * L + j] = fma(y03, S0, fma(y13, S1, y23 * S2))
        B[(RYS + 4) * L + j] = -g0 * hs0
        B[(RYS + 5) * L + j] = -g1 * hs1
        B[(RYS + 6) * L + j] = -g2 * hs2
    return S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2


@lane
def _solve_HT(sn0, sn1, sn2, cs0, cs1, cs2, l, rhs0, rhs1, rhs2):
    """v = H^-T rhs by Cramer's rule on H^T (rows of H: [s_i, -c_i, -l]), as kernels._solve_HT."""
    a00, a01, a02 = sn0, sn1, sn2
    a10, a11, a12 = -cs0, -cs1, -cs2
    a20, a21, a22 = -l, -l, -l
    det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
    idet = 1.0 / det  # one division instead of three
    v0 = (rhs0 * (a11 * a22 - a12 * a21) - a01 * (rhs1 * a22 - a12 * rhs2) + a02 * (rhs1 * a21 - a11 * rhs2)) * idet
    v1 = (a00 * (rhs1 * a22 - a12 * rhs2) - rhs0 * (a10 * a22 - a12 * a20) + a02 * (a10 * rhs2 - rhs1 * a20)) * idet
    v2 = (a00 * (a11 * rhs2 - rhs1 * a21) - a01 * (a10 * rhs2 - rhs1 * a20) + rhs0 * (a10 * a21 - a11 * a20)) * idet
    return v0, v1, v2


@lane
def _rho(z, inv_delta):
    """(rho(z), rho(z)/z) of (26), as kernels._singularity_free: the series below |z/delta| = 1e-3, one expm1
    above (ERRATA 7); both are computed and one is selected."""
    q = z * inv_delta
    qq = q * q
    ro_s = (q * inv_delta) * fma(-qq, fma(-qq, SIXTH, 0.5), 1.0)
    rb_d = -expm1(-qq)
    small = abs(q) < k.SERIES_BELOW
    return (ro_s * z if small else rb_d), (ro_s if small else rb_d / z)


@lane
def _sf(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """SingularityFreeAdaptive, (27)-(30) with the Remark 2 layer (ERRATA 9), as kernels._singularity_free."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = _tracking(
        B, j, RXC, CL, CCA, True, r0, r1, r2, r3, r4, r5, r6, r7, r8)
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
    _gamma_a(B, j, -(ro0 * hs0 * S0 * w0), -(ro1 * hs1 * S1 * w1), -(ro2 * hs2 * S2 * w2))


@lane
def _gamma_a(B, j, v0, v1, v2):
    """d/dt a_hat = Gamma_a v, rows RDXC + 7..9."""
    for i in range(3):
        B[(RDXC + 7 + i) * L + j] = fma(B[(CGA + 3 * i) * L + j], v0, fma(B[(CGA + 3 * i + 1) * L + j], v1,
                                                                          B[(CGA + 3 * i + 2) * L + j] * v2))


@lane
def _pure(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """PureAdaptiveLinearizing (ERRATA 13): singular at z = 0 (inf or nan, never clipped)."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = _tracking(
        B, j, RXC, CL, CCA, True, r0, r1, r2, r3, r4, r5, r6, r7, r8)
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
    _gamma_a(B, j, -(S0 * w0 / a0), -(S1 * w1 / a1), -(S2 * w2 / a2))
    B[RNS * L + j] = math.sqrt(S0 * S0 + S1 * S1 + S2 * S2)  # for the dead zone


@lane
def _ce(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """CertaintyEquivalenceAdaptive: u = -r I_a_hat^-1 H^-T w; a_hat_dot = Gamma_a (H S * u) / r, held at 0
    when a_hat <= a_min and it would decrease (the projection; Gamma_a is diagonal)."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = _tracking(
        B, j, RXC, CL, CCA, True, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, l, ks = B[CR * L + j], B[CL * L + j], B[CKS * L + j]
    w0, w1, w2 = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    v0, v1, v2 = _solve_HT(sn0, sn1, sn2, cs0, cs1, cs2, l, w0, w1, w2)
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


@lane
def _oracle(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """ComputedTorqueOracle: u = -r I_a^-1 H^-T (k_s S + Y theta), with the true theta and a."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = _tracking(
        B, j, OTH, OL, OCA, False, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, l, ks = B[OR * L + j], B[OL * L + j], B[OKS * L + j]
    w0, w1, w2 = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    v0, v1, v2 = _solve_HT(sn0, sn1, sn2, cs0, cs1, cs2, l, w0, w1, w2)
    B[RU * L + j] = -r * v0 * B[RIA * L + j]  # 1 / a_i, the true motor constants
    B[(RU + 1) * L + j] = -r * v1 * B[(RIA + 1) * L + j]
    B[(RU + 2) * L + j] = -r * v2 * B[(RIA + 2) * L + j]
    if diag:  # the diagnostics, only when series are recorded
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2
        B[(RDIAG + 3) * L + j], B[(RDIAG + 4) * L + j], B[(RDIAG + 5) * L + j] = hs0, hs1, hs2
        B[(RDIAG + 6) * L + j], B[(RDIAG + 7) * L + j], B[(RDIAG + 8) * L + j] = w0, w1, w2


@lane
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


@lane
def _clip01(v):
    """min(max(v, 0), 1) with Numba's max/min (NaN passes)."""
    v = 0.0 if 0.0 > v else v
    return 1.0 if 1.0 < v else v


@lane
def _smooth_projection(x, q, lo, hi):
    """kernels._smooth_projection (robust.smooth_projection): an outward rate fades to 0 over the band inside
    the bound."""
    band = PROJECTION_BAND * (hi - lo)
    up = _clip01((hi - x) / band)
    down = _clip01((x - lo) / band)
    return (0.0 if 0.0 > q else q) * up + (0.0 if 0.0 < q else q) * down


@lane
def _robust(B, nl):
    """kernels._robust_rates, the options of controllers/robust.py, on the rates (30) in rows RDXC:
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
            p = _smooth_projection(B[(RXC + a) * L + j], v, B[(CTHB + a) * L + j], B[(CTHB + 7 + a) * L + j])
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
            p = _smooth_projection(B[(RXC + 7 + i) * L + j], v, lo, B[(CAB + 3 + i) * L + j])
            B[(RDXC + 7 + i) * L + j] = p if a_box else v


@lane
def _codes(B, nl, lim_state, lim_volt):
    """kernels._check per alive lane (0 for a frozen one): non-finite u, else |u| > lim_volt, else a state
    beyond lim_state. NaN-safe: NaN fails every test. Returns how many lanes have a nonzero code."""
    events = 0
    for j in range(nl):
        u0, u1, u2 = B[RU * L + j], B[(RU + 1) * L + j], B[(RU + 2) * L + j]
        finite = (abs(u0) < INF) & (abs(u1) < INF) & (abs(u2) < INF)
        big = (abs(u0) > lim_volt) | (abs(u1) > lim_volt) | (abs(u2) > lim_volt)
        ok_x = ((abs(B[RX * L + j]) <= lim_state) & (abs(B[(RX + 1) * L + j]) <= lim_state)
                & (abs(B[(RX + 2) * L + j]) <= lim_state) & (abs(B[(RX + 3) * L + j]) <= lim_state)
                & (abs(B[(RX + 4) * L + j]) <= lim_state) & (abs(B[(RX + 5) * L + j]) <= lim_state))
        code = k.NONFINITE_U if not finite else (k.BIG_U if big else (k.OK if ok_x else k.BAD_STATE))
        code = code if B[RALIVE * L + j] != 0.0 else k.OK
        B[RCODE * L + j] = code
        events += 1 if code != k.OK else 0
    return events


@lane
def _rows(B, nl, t, last, on_m, on_s, u_max, settle_tol, final_from, x_r0, x_r1, x_r2):
    """The rows of fast/loops.sampled_chunk: sample t (``last``: the final sample) is a metrics row of an alive
    lane on the metrics grid (``on_m``: k % mstride == 0), a series row on the output grid (``on_s``), and both
    where the lane stops or at the last sample; never where its u is not finite. Fold the metrics row into the
    lane's accumulator exactly as loops.metrics_add does (same operations, same order), with the applied
    (saturated) voltage; a row stopped by the voltage limit also records the |u| that tripped."""
    for j in range(nl):
        code = B[RCODE * L + j]
        alive, finite = B[RALIVE * L + j] != 0.0, code != k.NONFINITE_U
        edge = (last | (code != k.OK)) & finite
        rec = alive & (edge | (on_m & finite))
        srec = alive & (edge | (on_s & finite))
        B[RREC * L + j] = 1.0 if srec else 0.0
        B[RSROWS * L + j] = B[RSROWS * L + j] + (1.0 if srec else 0.0)
        first = B[RNROWS * L + j] == 0.0
        e0 = abs(B[RX * L + j] - x_r0)
        e1 = abs(B[(RX + 1) * L + j] - x_r1)
        e2 = abs(B[(RX + 2) * L + j] - x_r2)
        fin = t >= final_from
        v = B[RSUMSQ * L + j]
        B[RSUMSQ * L + j] = v + e0 * e0 if rec else v
        v = B[RMAXE * L + j]
        B[RMAXE * L + j] = (e0 if e0 > v else v) if rec else v
        v = B[RFINAL * L + j]
        B[RFINAL * L + j] = (e0 if e0 > v else v) if (rec & fin) else v
        v = B[(RSUMSQ + 1) * L + j]
        B[(RSUMSQ + 1) * L + j] = v + e1 * e1 if rec else v
        v = B[(RMAXE + 1) * L + j]
        B[(RMAXE + 1) * L + j] = (e1 if e1 > v else v) if rec else v
        v = B[(RFINAL + 1) * L + j]
        B[(RFINAL + 1) * L + j] = (e1 if e1 > v else v) if (rec & fin) else v
        v = B[(RSUMSQ + 2) * L + j]
        B[(RSUMSQ + 2) * L + j] = v + e2 * e2 if rec else v
        v = B[(RMAXE + 2) * L + j]
        B[(RMAXE + 2) * L + j] = (e2 if e2 > v else v) if rec else v
        v = B[(RFINAL + 2) * L + j]
        B[(RFINAL + 2) * L + j] = (e2 if e2 > v else v) if (rec & fin) else v
        worst = e0 if e0 > 0.0 else 0.0
        worst = e1 if e1 > worst else worst
        worst = e2 if e2 > worst else worst
        above = worst >= settle_tol
        pend = B[RPEND * L + j] != 0.0
        settle = B[RSETTLE * L + j]
        settle = t if first else settle
        v = B[RFIRST * L + j]
        B[RFIRST * L + j] = t if (rec & first) else v
        settle = t if (pend & (not above)) else settle
        B[RSETTLE * L + j] = settle if rec else B[RSETTLE * L + j]
        B[RPEND * L + j] = (1.0 if above else 0.0) if rec else B[RPEND * L + j]
        lost = B[RLOST * L + j]
        B[RLOST * L + j] = t if (rec & (lost < 0.0) & (not (worst <= B[RBOUND * L + j]))) else lost
        c0, c1, c2 = B[RU * L + j], B[(RU + 1) * L + j], B[(RU + 2) * L + j]
        sat = u_max > 0.0  # kernels._saturate: min(max(u, -u_max), u_max), Numba's max/min as selects
        v0 = -u_max if -u_max > c0 else c0
        v1 = -u_max if -u_max > c1 else c1
        v2 = -u_max if -u_max > c2 else c2
        us0 = (u_max if u_max < v0 else v0) if sat else c0
        us1 = (u_max if u_max < v1 else v1) if sat else c1
        us2 = (u_max if u_max < v2 else v2) if sat else c2
        sq = us0 * us0 + us1 * us1 + us2 * us2
        top = abs(us2) if abs(us2) > abs(us1) else abs(us1)
        top = top if top > abs(us0) else abs(us0)
        v = B[RSAT * L + j]
        B[RSAT * L + j] = v + 1.0 if (rec & sat & (top >= u_max)) else v  # a row in saturation
        p0, p1, p2 = B[RPREVU * L + j], B[(RPREVU + 1) * L + j], B[(RPREVU + 2) * L + j]
        both = rec & (not first)
        mu = B[RMAXU * L + j]
        m = abs(us0) if abs(us0) > mu else mu
        m = abs(us1) if abs(us1) > m else m
        m = abs(us2) if abs(us2) > m else m
        big = code == k.BIG_U  # the peak records the value that tripped the limit
        m = abs(c0) if big & (abs(c0) > m) else m
        m = abs(c1) if big & (abs(c1) > m) else m
        m = abs(c2) if big & (abs(c2) > m) else m
        B[RMAXU * L + j] = m if rec else mu
        tv = B[RTV * L + j]
        B[RTV * L + j] = ((tv + abs(us0 - p0)) + abs(us1 - p1)) + abs(us2 - p2) if both else tv
        energy = B[RENERGY * L + j]
        B[RENERGY * L + j] = energy + 0.5 * (sq + B[RPREVSQ * L + j]) * (t - B[RPREVT * L + j]) if both else energy
        B[RPREVU * L + j] = us0 if rec else p0
        B[(RPREVU + 1) * L + j] = us1 if rec else p1
        B[(RPREVU + 2) * L + j] = us2 if rec else p2
        v = B[RPREVSQ * L + j]
        B[RPREVSQ * L + j] = sq if rec else v
        v = B[RPREVT * L + j]
        B[RPREVT * L + j] = t if rec else v
        B[RNROWS * L + j] = B[RNROWS * L + j] + (1.0 if rec else 0.0)


@lane
def _stop(B, nl, t):
    """A lane with a nonzero code stops at t with that status (kernels.run_sampled returns there)."""
    for j in range(nl):
        code = B[RCODE * L + j]
        stop = code != k.OK
        st, td, al = B[RSTATUS * L + j], B[RTDIV * L + j], B[RALIVE * L + j]
        B[RSTATUS * L + j] = code if stop else st
        B[RTDIV * L + j] = t if stop else td
        B[RALIVE * L + j] = 0.0 if stop else al


@lane
def _commit(B, nl, nc, Ts, t_next, lim_state):
    """xc + Ts dxc, then the adaptive laws' project_state (kernels.controller_project: theta_hat into its box,
    a_hat into [max(a_lo, a_min), a_hi], by comparisons so that NaN stays NaN; a no-op with the boxes absent,
    -inf/+inf), the state checks of run_sampled, and the commit: an alive lane takes its new state or stops with
    BAD_STATE at t_next; a frozen lane keeps its last state. nc is a constant of each caller, so the loops over
    states unroll. Returns how many lanes stopped."""
    died_n = 0
    for j in range(nl):
        ok = ((abs(B[RXN * L + j]) <= lim_state) & (abs(B[(RXN + 1) * L + j]) <= lim_state)
              & (abs(B[(RXN + 2) * L + j]) <= lim_state) & (abs(B[(RXN + 3) * L + j]) <= lim_state)
              & (abs(B[(RXN + 4) * L + j]) <= lim_state) & (abs(B[(RXN + 5) * L + j]) <= lim_state))
        a_min = B[CAMIN * L + j]
        for i in range(nc):
            v = fma(Ts, B[(RDXC + i) * L + j], B[(RXC + i) * L + j])
            if i < 7:
                lo, hi = B[(CTHB + i) * L + j], B[(CTHB + 7 + i) * L + j]
            else:
                lo, hi = B[(CAB + i - 7) * L + j], B[(CAB + i - 4) * L + j]
                lo = a_min if a_min > lo else lo
            v = lo if v < lo else (hi if v > hi else v)
            ok = ok & (abs(v) < INF)
            B[(RDXC + i) * L + j] = v  # the candidate xc
        alive = B[RALIVE * L + j] != 0.0
        keep = alive & ok
        for i in range(6):
            old = B[(RX + i) * L + j]
            B[(RX + i) * L + j] = B[(RXN + i) * L + j] if keep else old
        for i in range(nc):
            old = B[(RXC + i) * L + j]
            B[(RXC + i) * L + j] = B[(RDXC + i) * L + j] if keep else old
        died = alive & (not ok)
        st, td = B[RSTATUS * L + j], B[RTDIV * L + j]
        B[RSTATUS * L + j] = k.BAD_STATE if died else st
        B[RTDIV * L + j] = t_next if died else td
        B[RALIVE * L + j] = 1.0 if keep else 0.0
        died_n += 1 if died else 0
    return died_n


@lane
def _measure(B, nl, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started):
    """The measured state: x plus this sample's noise (rows RMEAS), the sin and cos of its heading (rows RTH,
    RTST), then the velocity filter on its xi_dot (fast/loops._filter_velocity, operation for operation;
    ``started`` is False at a run's first sample)."""
    for i in range(6):
        if has_noise:
            for j in range(nl):
                B[(RMEAS + i) * L + j] = B[(RX + i) * L + j] + noise[ridx[j], kk, i]
        else:
            for j in range(nl):
                B[(RMEAS + i) * L + j] = B[(RX + i) * L + j]
    _heading_trig(B, nl, RMEAS + 2)  # the filter below acts on velocities only
    if fkind == FILTER_NONE:
        return
    rb = fbeta / fT
    for i in range(3):
        for j in range(nl):
            m = B[(RMEAS + 3 + i) * L + j]
            v, r = B[(RFV + i) * L + j], B[(RFR + i) * L + j]
            if not started:
                v, r = m, 0.0
            elif fkind == FILTER_LOWPASS:
                v = v + fgain * (m - v)
            else:  # FILTER_ALPHA_BETA
                pred = v + fT * r
                q = m - pred
                v = pred + fgain * q
                r = r + rb * q
            B[(RFV + i) * L + j], B[(RFR + i) * L + j] = v, r
            B[(RMEAS + 3 + i) * L + j] = v


@lane
def _write_series(B, nl, ridx, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag):
    """Append the row to each recording lane's series (after _rows counted it)."""
    for j in range(nl):
        if B[RREC * L + j] != 0.0:
            run, row = ridx[j], int(B[RSROWS * L + j]) - 1
            out_t[run, row] = t
            for i in range(6):
                out_x[run, row, i] = B[(RX + i) * L + j]
            for i in range(nc):
                out_xc[run, row, i] = B[(RXC + i) * L + j]
            for i in range(3):
                out_u[run, row, i] = B[(RU + i) * L + j]
            for i in range(nd):
                out_diag[run, row, i] = B[(RDIAG + i) * L + j]



@lane
def _start_rk4(B, nl, u_max):
    """Before the plant step: the substeps start from x (rows RXN); the applied voltage us = sat(u) and the
    body-frame acceleration it gives, M0^-1 G us (_plant_rhs), both held over the sample."""
    for j in range(nl):
        for i in range(6):
            B[(RXN + i) * L + j] = B[(RX + i) * L + j]
        us0 = _saturate(B[RU * L + j], u_max)
        us1 = _saturate(B[(RU + 1) * L + j], u_max)
        us2 = _saturate(B[(RU + 2) * L + j], u_max)
        B[RUS * L + j], B[(RUS + 1) * L + j], B[(RUS + 2) * L + j] = us0, us1, us2
        for i in range(3):
            B[(RGU + i) * L + j] = fma(B[(RPG + 3 * i) * L + j], us0, fma(B[(RPG + 3 * i + 1) * L + j], us1,
                                                                          B[(RPG + 3 * i + 2) * L + j] * us2))


@lane
def _alive(B, nl):
    n = 0
    for j in range(nl):
        n += 1 if B[RALIVE * L + j] != 0.0 else 0
    return n


# ---------------------------------------------------------------------------------------------------------
# Stages, each compiled on its own: *_L over the L lanes of a block (a compile-time trip count, so LLVM
# vectorises the lane loop without a remainder), *_1 over lane 0 alone (the twin). Three calls per sample
# (controller, plant, commit) and one per recorded row.
@jit
def sf_L(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
         r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """Measure (noise, velocity filter), the controller (u, d/dt xc with the robust options, the
    diagnostics if asked), the divergence test: returns how many lanes stop here."""
    prefer_wide_vectors()
    _measure(B, L, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    for j in range(L):
        _sf(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, L)
    if robust:
        _robust(B, L)
    return _codes(B, L, lim_state, lim_volt)


@jit
def sf_1(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
         r0, r1, r2, r3, r4, r5, r6, r7, r8):
    _measure(B, 1, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    _sf(B, 0, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, 1)
    if robust:
        _robust(B, 1)
    return _codes(B, 1, lim_state, lim_volt)


@jit
def pure_L(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
           r0, r1, r2, r3, r4, r5, r6, r7, r8):
    prefer_wide_vectors()
    _measure(B, L, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    for j in range(L):
        _pure(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, L)
    if robust:
        _robust(B, L)
    return _codes(B, L, lim_state, lim_volt)


@jit
def pure_1(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
           r0, r1, r2, r3, r4, r5, r6, r7, r8):
    _measure(B, 1, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    _pure(B, 0, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, 1)
    if robust:
        _robust(B, 1)
    return _codes(B, 1, lim_state, lim_volt)


@jit
def ce_L(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
         r0, r1, r2, r3, r4, r5, r6, r7, r8):
    prefer_wide_vectors()
    _measure(B, L, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    for j in range(L):
        _ce(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, L)
    if robust:
        _robust(B, L)
    return _codes(B, L, lim_state, lim_volt)


@jit
def ce_1(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
         r0, r1, r2, r3, r4, r5, r6, r7, r8):
    _measure(B, 1, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    _ce(B, 0, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    _gamma_theta(B, 1)
    if robust:
        _robust(B, 1)
    return _codes(B, 1, lim_state, lim_volt)


@jit
def oracle_L(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
             r0, r1, r2, r3, r4, r5, r6, r7, r8):
    prefer_wide_vectors()
    _measure(B, L, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    for j in range(L):
        _oracle(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    return _codes(B, L, lim_state, lim_volt)


@jit
def oracle_1(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state, lim_volt,
             r0, r1, r2, r3, r4, r5, r6, r7, r8):
    _measure(B, 1, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
    _oracle(B, 0, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    return _codes(B, 1, lim_state, lim_volt)


@jit
def _stage_trig_L(B):
    """_stage_trig over the L lanes, compiled once and inlined by LLVM at rk4_L's three call sites: inlined by
    Numba instead (with its sincos fix-up), it made rk4_L's cold compile 12.7 s instead of 4.3 s."""
    inline_into_callers()
    prefer_wide_vectors()
    _stage_trig(B, L)


@jit
def rk4_L(B, first, u_max, h, shared):
    """One RK4 substep of the plant; the first also saturates u and forms M0^-1 G us (held over the sample).
    ``shared``: the controller's sin/cos of the heading are those of x's (first substep, no noise). The same
    operations as _rk4, its stages written out."""
    prefer_wide_vectors()
    if first:
        _start_rk4(B, L, u_max)
    hh = 0.5 * h
    h6 = h / 6.0
    if not shared:
        _heading_trig(B, L, RXN + 2)
    for j in range(L):  # k1; the next stage is at x + (h/2) k1
        _rk4_stage(B, j, True, False, hh, 2.0, h6)
    _stage_trig_L(B)
    for j in range(L):
        _rk4_stage(B, j, False, False, hh, 2.0, h6)
    _stage_trig_L(B)
    for j in range(L):  # k3; the last stage is at x + h k3
        _rk4_stage(B, j, False, False, h, 2.0, h6)
    _stage_trig_L(B)
    for j in range(L):
        _rk4_stage(B, j, False, True, hh, 1.0, h6)


@jit
def rk4_1(B, first, u_max, h, shared):
    if first:
        _start_rk4(B, 1, u_max)
    _rk4(B, 1, h, shared)


@jit
def commit_adaptive_L(B, Ts, t_next, lim_state):
    """The Euler step of xc and its projection, the state checks, the commit: how many lanes are alive."""
    prefer_wide_vectors()
    _commit(B, L, 10, Ts, t_next, lim_state)
    return _alive(B, L)


@jit
def commit_adaptive_1(B, Ts, t_next, lim_state):
    return _commit(B, 1, 10, Ts, t_next, lim_state)  # how many stopped


@jit
def commit_oracle_L(B, Ts, t_next, lim_state):
    prefer_wide_vectors()
    _commit(B, L, 0, Ts, t_next, lim_state)
    return _alive(B, L)


@jit
def commit_oracle_1(B, Ts, t_next, lim_state):
    return _commit(B, 1, 0, Ts, t_next, lim_state)  # how many stopped


@jit
def rows_L(B, t, last, on_m, on_s, u_max, settle_tol, final_from, x_r0, x_r1, x_r2):
    prefer_wide_vectors()
    _rows(B, L, t, last, on_m, on_s, u_max, settle_tol, final_from, x_r0, x_r1, x_r2)


@jit
def rows_1(B, t, last, on_m, on_s, u_max, settle_tol, final_from, x_r0, x_r1, x_r2):
    _rows(B, 1, t, last, on_m, on_s, u_max, settle_tol, final_from, x_r0, x_r1, x_r2)


@jit
def stop_L(B, t):
    prefer_wide_vectors()
    _stop(B, L, t)


@jit
def stop_1(B, t):
    _stop(B, 1, t)


@jit
def series_L(B, ridx, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag):
    prefer_wide_vectors()
    _write_series(B, L, ridx, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag)


@jit
def series_1(B, ridx, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag):
    _write_series(B, 1, ridx, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag)


def make_driver(kind: int, lockstep: bool):
    """The sampled-mode loop of fast/loops.sampled_chunk for one controller kind, over blocks [b_lo, b_hi) and
    samples [k0, k1). lockstep=True is the SoA kernel (L lanes, masks, nogil: the caller runs disjoint block
    ranges on threads); lockstep=False is the scalar twin (one run in lane 0, stopping as soon as it stops).

    ``kind`` and ``lockstep`` are closure constants: Numba prunes the other branches before typing, so only the
    stages this kind uses are compiled, and each (kind, lockstep, build) is its own cache entry."""
    nc = 0 if kind == ORACLE else 10
    fast = FAST  # returned by the driver, hence a closure cell (part of the cache key)

    def drive(Bs, b_lo, b_hi, ref, noise, ridx, k0, k1, n, stride, mstride, sub, Ts, u_max, fkind, fcoef, robust,
              lim_state, lim_volt, settle_tol, final_from, series, nd, out_t, out_x, out_xc, out_u, out_diag, done):
        has_noise = noise.shape[1] > 0
        h = Ts / sub
        fgain, fbeta, fT = fcoef[0], fcoef[1], fcoef[2]
        for b in range(b_lo, b_hi):
            if done[b]:
                continue
            B, rid = Bs[b], ridx[b]
            for k_ in range(k0, k1):
                t = k_ * Ts
                kk = k_ - k0
                r0, r1, r2, r3, r4, r5, r6, r7, r8 = (ref[kk, 0], ref[kk, 1], ref[kk, 2], ref[kk, 3], ref[kk, 4],
                                                      ref[kk, 5], ref[kk, 6], ref[kk, 7], ref[kk, 8])
                args = (B, noise, rid, kk, has_noise, fkind, fgain, fbeta, fT, k_ > 0, series, robust, lim_state,
                        lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8)
                if lockstep:
                    if kind == SF:
                        events = sf_L(*args)
                    elif kind == PURE:
                        events = pure_L(*args)
                    elif kind == CE:
                        events = ce_L(*args)
                    elif kind == ORACLE:
                        events = oracle_L(*args)
                else:
                    if kind == SF:
                        events = sf_1(*args)
                    elif kind == PURE:
                        events = pure_1(*args)
                    elif kind == CE:
                        events = ce_1(*args)
                    elif kind == ORACLE:
                        events = oracle_1(*args)
                last = k_ == n
                on_m, on_s = k_ % mstride == 0, series and k_ % stride == 0
                if on_m or on_s or last or events > 0:
                    if lockstep:
                        rows_L(B, t, last, on_m, on_s, u_max, settle_tol, final_from, r0, r1, r2)
                        if series:
                            series_L(B, rid, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag)
                        if events > 0:
                            stop_L(B, t)
                    else:
                        rows_1(B, t, last, on_m, on_s, u_max, settle_tol, final_from, r0, r1, r2)
                        if series:
                            series_1(B, rid, t, nc, nd, out_t, out_x, out_xc, out_u, out_diag)
                        if events > 0:
                            stop_1(B, t)
                            done[b] = True
                            break
                if last:
                    done[b] = True
                    break
                for i_sub in range(sub):
                    if lockstep:
                        rk4_L(B, i_sub == 0, u_max, h, (i_sub == 0) & (not has_noise))
                    else:
                        rk4_1(B, i_sub == 0, u_max, h, (i_sub == 0) & (not has_noise))
                if lockstep:
                    if kind == ORACLE:
                        alive = commit_oracle_L(B, Ts, t + Ts, lim_state)
                    else:
                        alive = commit_adaptive_L(B, Ts, t + Ts, lim_state)
                    if alive == 0:
                        done[b] = True
                        break
                else:
                    if kind == ORACLE:
                        died = commit_oracle_1(B, Ts, t + Ts, lim_state)
                    else:
                        died = commit_adaptive_1(B, Ts, t + Ts, lim_state)
                    if died > 0:
                        done[b] = True
                        break
        return fast

    # One cache file per (kind, loop, build). Numba names a cache file after the function's qualified name and
    # keeps one index per file; processes that compile two entries of one index at once (campaign workers on a
    # cold cache) can pick the same data file for both, and a later load would run the other entry's code.
    names = {SF: "singularity_free", PURE: "pure_adaptive", CE: "certainty_equivalence", ORACLE: "oracle"}
    drive.__qualname__ = f"drive_{names[kind]}_{'soa' if lockstep else 'twin'}_{'fast' if FAST else 'ieee'}"
    return njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)(drive)
