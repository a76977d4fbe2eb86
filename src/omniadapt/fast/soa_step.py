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
from numba.extending import overload

from . import dispatch
from . import kernels as k
from .loops import FILTER_LOWPASS, FILTER_NONE
from .soa_layout import (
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
    RLOST,
    RMAXE,
    RMAXU,
    RMEAS,
    RNROWS,
    RPEND,
    RPG,
    RPK,
    RPMD,
    RPREVSQ,
    RPREVT,
    RPREVU,
    RREC,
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
    L,
)
from .vecmath import ADD_RANGE, fma, sincos, sincos_add, sincos_round1
from .wide import inline_into_callers, prefer_wide_vectors

FAST = __name__.endswith("_fast")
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


def _commit_for(nc: int, project):
    """The commit of a law with nc states and the lane projection ``project(B, j, i, v)`` (None: none): xc + Ts dxc,
    projected (its class's project_state), the state checks of run_sampled, and the commit: an alive lane takes
    its new state or stops with BAD_STATE at t_next; a frozen lane keeps its last state. nc is a constant, so the
    loops over states unroll. Returns how many lanes stopped."""
    proj = project if project is not None else _same

    def commit(B, nl, Ts, t_next, lim_state):
        died_n = 0
        for j in range(nl):
            ok = ((abs(B[RXN * L + j]) <= lim_state) & (abs(B[(RXN + 1) * L + j]) <= lim_state)
                  & (abs(B[(RXN + 2) * L + j]) <= lim_state) & (abs(B[(RXN + 3) * L + j]) <= lim_state)
                  & (abs(B[(RXN + 4) * L + j]) <= lim_state) & (abs(B[(RXN + 5) * L + j]) <= lim_state))
            for i in range(nc):
                v = proj(B, j, i, fma(Ts, B[(RDXC + i) * L + j], B[(RXC + i) * L + j]))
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

    return lane(commit)


@lane
def _same(B, j, i, v):
    return v


@lane
def _no_rates(B, nl, robust):
    pass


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
def ctrl_L(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
           lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """Measure (noise, velocity filter), the law ``name`` (u, d/dt xc with its rates, the diagnostics if asked),
    the divergence test, over the L lanes: returns how many lanes stop here. ``ctrl_1``: lane 0 alone."""
    raise NotImplementedError("a stage of the compiled SoA driver")


def ctrl_1(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
           lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    raise NotImplementedError("a stage of the compiled SoA driver")


def _law_lanes(name):
    spec = dispatch.members(dispatch.literal(name, "the law's name"))[0]
    return dispatch.compiled(spec, "lane"), dispatch.compiled(spec, "lane_rates") or _no_rates


@overload(ctrl_L, prefer_literal=True, jit_options=dict(error_model="numpy", fastmath=FASTMATH))
def _ctrl_L(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
            lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    law, rates = _law_lanes(name)

    def impl(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
             lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
        prefer_wide_vectors()
        _measure(B, L, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
        for j in range(L):
            law(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
        rates(B, L, robust)
        return _codes(B, L, lim_state, lim_volt)

    return impl


@overload(ctrl_1, prefer_literal=True, jit_options=dict(error_model="numpy", fastmath=FASTMATH))
def _ctrl_1(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
            lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    law, rates = _law_lanes(name)

    def impl(name, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
             lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
        _measure(B, 1, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started)
        law(B, 0, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8)
        rates(B, 1, robust)
        return _codes(B, 1, lim_state, lim_volt)

    return impl


def commit_L(name, B, Ts, t_next, lim_state):
    """The Euler step of xc and its projection, the state checks, the commit over the L lanes: how many lanes
    are alive. ``commit_1``: lane 0 alone, how many stopped."""
    raise NotImplementedError("a stage of the compiled SoA driver")


def commit_1(name, B, Ts, t_next, lim_state):
    raise NotImplementedError("a stage of the compiled SoA driver")


def _law_commit(name):
    spec = dispatch.members(dispatch.literal(name, "the law's name"))[0]
    return _commit_for(dispatch.n_states(spec.name), dispatch.compiled(spec, "lane_project"))


@overload(commit_L, prefer_literal=True, jit_options=dict(error_model="numpy", fastmath=FASTMATH))
def _commit_L(name, B, Ts, t_next, lim_state):
    commit = _law_commit(name)

    def impl(name, B, Ts, t_next, lim_state):
        prefer_wide_vectors()
        commit(B, L, Ts, t_next, lim_state)
        return _alive(B, L)

    return impl


@overload(commit_1, prefer_literal=True, jit_options=dict(error_model="numpy", fastmath=FASTMATH))
def _commit_1(name, B, Ts, t_next, lim_state):
    commit = _law_commit(name)

    def impl(name, B, Ts, t_next, lim_state):
        return commit(B, 1, Ts, t_next, lim_state)

    return impl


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


def make_driver(name: str, lockstep: bool):
    """The sampled-mode loop of fast/loops' sampled chunk for one law, over blocks [b_lo, b_hi) and samples
    [k0, k1). ``name`` is the law's literal (fast/dispatch: its name and digest). lockstep=True is the SoA kernel
    (L lanes, masks, nogil: the caller runs disjoint block ranges on threads); lockstep=False is the scalar twin
    (one run in lane 0, stopping as soon as it stops).

    ``name`` and ``lockstep`` are closure constants: Numba prunes the other branches before typing, so only the
    stages this law uses are compiled, and each (law, lockstep, build) is its own cache entry."""
    spec = dispatch.members(name)[0]
    NAME = name
    nc = dispatch.n_states(spec.name)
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
                if lockstep:
                    events = ctrl_L(NAME, B, noise, rid, kk, has_noise, fkind, fgain, fbeta, fT, k_ > 0, series,
                                    robust, lim_state, lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8)
                else:
                    events = ctrl_1(NAME, B, noise, rid, kk, has_noise, fkind, fgain, fbeta, fT, k_ > 0, series,
                                    robust, lim_state, lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8)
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
                    alive = commit_L(NAME, B, Ts, t + Ts, lim_state)
                    if alive == 0:
                        done[b] = True
                        break
                else:
                    died = commit_1(NAME, B, Ts, t + Ts, lim_state)
                    if died > 0:
                        done[b] = True
                        break
        return fast

    # One cache file per (law, loop, build). Numba names a cache file after the function's qualified name and
    # keeps one index per file; processes that compile two entries of one index at once (campaign workers on a
    # cold cache) can pick the same data file for both, and a later load would run the other entry's code.
    drive.__qualname__ = f"drive_{spec.name}_{'soa' if lockstep else 'twin'}_{'fast' if FAST else 'ieee'}"
    return njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)(drive)


def controller_stage(name: str, one_lane: bool):
    """The controller stage of one law (``name``: its literal, fast/dispatch) as a function callable from Python,
    over the L lanes of a block or lane 0 alone: what the drivers run, for tests that look inside a sample."""
    NAME = name

    if one_lane:
        def stage(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
                  lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
            return ctrl_1(NAME, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust,
                          lim_state, lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    else:
        def stage(B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust, lim_state,
                  lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8):
            return ctrl_L(NAME, B, noise, ridx, kk, has_noise, fkind, fgain, fbeta, fT, started, diag, robust,
                          lim_state, lim_volt, r0, r1, r2, r3, r4, r5, r6, r7, r8)

    stage.__qualname__ = f"stage_{dispatch.members(name)[0].name}_{'1' if one_lane else 'L'}"
    return jit(stage)  # cached in the IEEE build, as the drivers (see jit)
