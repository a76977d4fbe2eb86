"""Compiled simulation loops: the sampled-data loop, the adaptive Dormand-Prince loop of the continuous mode,
streaming metrics, and their batch versions (one run at a time on each kept thread, fast/threads).

Every loop advances a bounded chunk per call (samples, or solver steps) and keeps its state in arrays the caller
owns, so a long run is many short calls: Ctrl-C is honoured between them, and measurement noise is drawn per
chunk, never for a whole run. Mirrors simulation/backends/numpy.py; tested against it.

The loops are written once, as generic bodies (:func:`omniadapt.fast.dispatch.generic`) that take a controller
family and a reference family as constants; :func:`loops_for` makes the compiled entry points for one pair of
families (the package's laws and references share one set).
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from numba import njit

from ..conventions import FILTER_ALPHA_BETA, FILTER_LOWPASS, FILTER_NONE
from ..lawspec import THREE_WHEEL_DIAGNOSTICS, diagnostic_capacity, workspace_size
from . import dispatch, threads
from .dispatch import generic, law_eval, law_project, n_inputs, ref_eval, rows_form
from .kernels import (
    BAD_STATE,
    BIG_U,
    JIT,
    KERNEL,
    MAX_STEPS,
    NONFINITE_U,
    OK,
    SMALL_STEP,
    _check,
    _peak,
    _saturate,
    plant_rhs,
    plant_rhs_rows,
)

# Slots of a streaming-metrics accumulator (simulation.metrics.compute_metrics over the recorded rows).
A_SUMSQ, A_MAXE, A_FINAL = 0, 3, 6        # sum of e_i^2, max |e_i|, max |e_i| in the final window (3 each)
A_SETTLE, A_PENDING = 9, 10               # settling time so far; 1 while the last row was above the tolerance
A_ENERGY, A_MAXU, A_TV, A_ROWS = 11, 12, 13, 14
A_PREV_T, A_PREV_SQ = 15, 16              # the previous row: time, ||u||^2
A_LOST = 17                               # first time max|e_i| passed the tracking bound, -1 if never
A_SAT, A_FIRST_T = 18, 19                 # rows with some |u_i| at u_max; the first row's time
A_PREV_U = 20                             # the previous row's u (N)


def accumulator_size(n_wheels: int) -> int:
    """The length of a metrics accumulator for N wheel voltages."""
    return A_PREV_U + n_wheels


N_ACC = accumulator_size(3)

# lawspec's sizes of diag and w for N wheels, base + N * per wheel, as module constants for the compiled code.
DIAG_BASE, DIAG_PER_WHEEL = diagnostic_capacity(0), diagnostic_capacity(1) - diagnostic_capacity(0)
WS_BASE, WS_PER_WHEEL = workspace_size(0), workspace_size(1) - workspace_size(0)
assert all(diagnostic_capacity(n) == DIAG_BASE + n * DIAG_PER_WHEEL and workspace_size(n) == WS_BASE + n * WS_PER_WHEEL
           for n in range(3, 17)), "lawspec's sizes must be affine in N"

# Slots of a velocity filter's state (simulation/filters.py): v_hat (3), its rate (3), 1 once started.
F_VHAT, F_RATE, F_STARTED = 0, 3, 6
N_FILTER = 7

# Slots of the continuous loop's carried state.
K_T, K_H, K_STEPS, K_RHS, K_GRID, K_ROWS, K_STARTED, K_PEAK = 0, 1, 2, 3, 4, 5, 6, 7  # K_PEAK: |u| that tripped
N_CARRY = 8


def new_accumulator(n_wheels: int = 3) -> np.ndarray:
    acc = np.zeros(accumulator_size(n_wheels))
    acc[A_LOST] = -1.0
    return acc


def filter_args(vfilter, sample_time: float) -> tuple[int, np.ndarray]:
    """(fkind, fcoef) of the sampled loops for a VelocityFilter or None; the state is np.zeros(N_FILTER)."""
    if vfilter is None:
        return FILTER_NONE, np.zeros(3)
    gain, beta = vfilter.coefficients(sample_time)
    return vfilter.code(), np.array([gain, beta, sample_time])


@dataclass(frozen=True)
class Chains:
    """The sensing delay and the actuation chain of the sampled loops' runs, as they take them (see
    :func:`new_chains`): the delay lines ``sline`` and ``aline`` (one run's, or (m, ...) for m runs), carried
    between calls, the PWM ``levels`` (0: none), the ``deadband`` [V], and ``chained`` (the actuation chain is
    on)."""

    sline: np.ndarray
    aline: np.ndarray
    levels: int
    deadband: float
    chained: bool


def new_chains(sensing, actuation, runs: int | None = None, n_wheels: int = 3) -> Chains:
    """The loops' chain arguments for a Sensing with only its pure delay on (or None) and an Actuation (or None),
    their lines zero; ``runs`` m gives each of m runs its own lines (the batch loop); the actuation line holds
    ``n_wheels`` voltages a sample."""
    d = 0 if sensing is None else sensing.delay_samples
    delay = 0 if actuation is None else actuation.delay_samples
    lead = () if runs is None else (runs,)
    sline = np.zeros(lead + ((d + 1 if d else 0), 6))
    aline = np.zeros(lead + (delay, n_wheels))
    if actuation is None:
        return Chains(sline, aline, 0, 0.0, False)
    return Chains(sline, aline, actuation.pwm_levels or 0, float(actuation.deadband), True)


@njit(**JIT)
def _workspace(nc, nu):
    """Scratch for one loop of nu wheels: measurement, reference, u, saturated u, dxc, diagnostics, controller
    workspace (lawspec's sizes)."""
    return (np.empty(6), np.empty(9), np.empty(nu), np.empty(nu), np.empty(max(nc, 1)),
            np.zeros(DIAG_BASE + DIAG_PER_WHEEL * nu), np.zeros(WS_BASE + WS_PER_WHEEL * nu))


@njit(**JIT)
def _filter_velocity(fkind, fcoef, fstate, meas):
    """VelocityFilterRun.update on meas[3:6] in place (simulation/filters.py, operation for operation)."""
    if fkind == FILTER_NONE:
        return
    if fstate[F_STARTED] == 0.0:
        fstate[F_STARTED] = 1.0
        for i in range(3):
            fstate[F_VHAT + i] = meas[3 + i]
            fstate[F_RATE + i] = 0.0
    elif fkind == FILTER_LOWPASS:
        for i in range(3):
            fstate[F_VHAT + i] = fstate[F_VHAT + i] + fcoef[0] * (meas[3 + i] - fstate[F_VHAT + i])
    elif fkind == FILTER_ALPHA_BETA:
        T = fcoef[2]
        for i in range(3):
            pred = fstate[F_VHAT + i] + T * fstate[F_RATE + i]
            q = meas[3 + i] - pred
            fstate[F_VHAT + i] = pred + fcoef[0] * q
            fstate[F_RATE + i] = fstate[F_RATE + i] + (fcoef[1] / T) * q
    else:
        raise ValueError("unknown velocity filter kind")
    for i in range(3):
        meas[3 + i] = fstate[F_VHAT + i]


@njit(**JIT)
def _delay_measurement(k, line, meas):
    """The sensing chain's pure delay of d = line.shape[0] - 1 samples on meas (6) in place: SensingRun.read's
    output line (simulation/sensing.py) with only the delay on. ``line`` (d + 1, 6), carried between calls, holds
    the measurements of samples k - d .. k by slot k % (d + 1); the controller reads sample k - d's (sample 0's
    before sample d)."""
    d = line.shape[0] - 1
    slot = k % (d + 1)
    for i in range(6):
        line[slot, i] = meas[i]
    src = (k - d if k >= d else 0) % (d + 1)
    for i in range(6):
        meas[i] = line[src, i]


@njit(**JIT)
def _actuate(k, u, nu, line, u_max, levels, deadband, out):
    """ActuationRun.__call__ (simulation/actuation.py, operation for operation) at sample k: the voltage applied
    over [t_k, t_k+1] for the command u (nu), into out. ``line`` (delay, nu), carried between calls and zero at the
    start, holds the last ``delay`` commands by slot k % delay: the plant receives u_k-delay, 0 V before the
    first command arrives. Then the saturation (u_max > 0), the PWM levels (levels > 0) and the dead zone
    (deadband > 0)."""
    delay = line.shape[0]
    for i in range(nu):
        v = u[i]
        if delay > 0:
            slot = k % delay
            v = line[slot, i]
            line[slot, i] = u[i]
        if u_max > 0.0:
            v = min(max(v, -u_max), u_max)
        if levels > 0:  # quantize: the nearest of levels evenly spaced voltages over [-u_max, u_max], ties upwards
            q = 2.0 * u_max / (levels - 1)
            j = min(max(np.floor((v + u_max) / q + 0.5), 0.0), levels - 1.0)
            v = -u_max + j * q
        if deadband > 0.0:  # dead_zone: sign(v) max(|v| - deadband, 0)
            sign = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
            v = sign * max(abs(v) - deadband, 0.0)
        out[i] = v


@njit(**JIT)
def metrics_add(acc, t, x, ref, u, nu, final_from, settle_tol, track_bound, u_max):
    """Add one recorded row (time t, true state x, reference, applied voltages u (nu)) to the accumulator;
    u_max > 0 counts the rows in saturation."""
    first = acc[A_ROWS] == 0.0
    worst = 0.0
    for i in range(3):
        e = abs(x[i] - ref[i])
        acc[A_SUMSQ + i] += e * e
        acc[A_MAXE + i] = max(acc[A_MAXE + i], e)
        if t >= final_from:
            acc[A_FINAL + i] = max(acc[A_FINAL + i], e)
        worst = max(worst, e)
    if first:
        acc[A_SETTLE] = t
        acc[A_FIRST_T] = t
    if u_max > 0.0 and _peak(u, nu) >= u_max:
        acc[A_SAT] += 1.0
    if worst >= settle_tol:
        acc[A_PENDING] = 1.0
    elif acc[A_PENDING] == 1.0:
        acc[A_SETTLE] = t
        acc[A_PENDING] = 0.0
    if acc[A_LOST] < 0.0 and not (worst <= track_bound):
        acc[A_LOST] = t
    sq = 0.0
    for i in range(nu):
        sq += u[i] * u[i]
        acc[A_MAXU] = max(acc[A_MAXU], abs(u[i]))
        if not first:
            acc[A_TV] += abs(u[i] - acc[A_PREV_U + i])
        acc[A_PREV_U + i] = u[i]
    if not first:
        acc[A_ENERGY] += 0.5 * (sq + acc[A_PREV_SQ]) * (t - acc[A_PREV_T])
    acc[A_PREV_SQ] = sq
    acc[A_PREV_T] = t
    acc[A_ROWS] += 1.0


@njit(**JIT)
def _plant(rows, P, x, u, out):
    """The plant's right-hand side: in rows form (rows, any N) or in the form (9) of three wheels; ``rows`` is a
    constant of each compiled loop (dispatch.rows_form), so the branch folds away."""
    if rows:
        plant_rhs_rows(P, x, u, out)
    else:
        plant_rhs(P, x, u, out)


@njit(**JIT)
def _rk4(rows, P, x, u, h, n, k1, k2, k3, k4, tmp):
    """Classical RK4, n steps of h, with u held (the sampled mode's plant, in rows form or not: _plant)."""
    for _ in range(n):
        _plant(rows, P, x, u, k1)
        for i in range(6):
            tmp[i] = x[i] + 0.5 * h * k1[i]
        _plant(rows, P, tmp, u, k2)
        for i in range(6):
            tmp[i] = x[i] + 0.5 * h * k2[i]
        _plant(rows, P, tmp, u, k3)
        for i in range(6):
            tmp[i] = x[i] + h * k3[i]
        _plant(rows, P, tmp, u, k4)
        for i in range(6):
            x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@generic
def _sampled_chunk(cf, rf, P, ckind, C, rkind, R, x, xc, k0, k1, n, Ts, stride, mstride, sub, u_max, noise, fkind,
                   fcoef, fstate, sline, aline, levels, deadband, chained, lim_state, lim_volt, out_t, out_x, out_xc,
                   out_u, out_ua, out_diag, rows, acc, final_from, settle_tol, track_bound):
    """Samples k0 <= k < k1 (k1 <= n + 1) of the sampled-data loop, advancing x and xc in place.

    ``noise`` is (k1 - k0, 6) of scaled measurement noise, or (0, 6). ``fkind`` (FILTER_*), ``fcoef`` (gain, beta,
    T) and ``fstate`` (N_FILTER, carried between calls) are the velocity filter. Rows (every ``stride``-th sample,
    the last, and the one that diverges) are written to out_* from index ``rows`` when out_t has room (a
    zero-length out_t records none); ``acc`` (N_ACC, or length 0) accumulates the metrics of the rows of the
    same rule with ``mstride`` (= stride: the metrics of the recorded rows). u_max <= 0 means no saturation.
    The chains' delays, both carried between calls (see new_chains): ``sline`` (d + 1, 6) the sensing chain's
    pure delay of d samples ((0, 6): none); ``aline`` (delay, N), ``levels`` (0: none) and ``deadband`` the
    actuation chain, on when ``chained`` (else the plant receives the saturated command). With it, the applied
    voltages are what the plant, the metrics and ``out_ua`` (rows like out_u, or length 0) see; the divergence
    checks see the command, as on the NumPy path.
    Returns (rows, code, t_stop)."""
    nc = xc.shape[0]
    nu = n_inputs(cf, P)
    meas, ref, u, us, dxc, diag, w = _workspace(nc, nu)
    k1_, k2_, k3_, k4_, tmp = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    has_noise = noise.shape[0] > 0
    record = out_t.shape[0] > 0
    record_applied = record and out_ua.shape[0] > 0
    metrics = acc.shape[0] > 0
    delayed = sline.shape[0] > 0
    for k in range(k0, k1):
        t = k * Ts
        for i in range(6):
            meas[i] = x[i] + noise[k - k0, i] if has_noise else x[i]
        if fkind != FILTER_NONE:  # here, not in the filter: the unfiltered loop pays no refcounting (kernels.JIT)
            _filter_velocity(fkind, fcoef, fstate, meas)
        if delayed:
            _delay_measurement(k, sline, meas)
        ref_eval(rf, rkind, R, t, ref)
        law_eval(cf, ckind, C, t, meas, xc, ref, u, dxc, diag, w)
        code = _check(u, nu, x, lim_state, lim_volt)
        if chained:  # every sample, the one that stops included: the delay line advances as on the NumPy path
            _actuate(k, u, nu, aline, u_max, levels, deadband, us)
        edge = (k == n or code != OK) and code != NONFINITE_U
        if metrics and (edge or (k % mstride == 0 and code != NONFINITE_U)):
            if not chained:
                _saturate(u, nu, u_max, us)
            metrics_add(acc, t, x, ref, us, nu, final_from, settle_tol, track_bound, u_max)
            if code == BIG_U:  # the peak voltage records the value that tripped the limit
                for i in range(nu):
                    acc[A_MAXU] = max(acc[A_MAXU], abs(u[i]))
        if edge or (k % stride == 0 and code != NONFINITE_U):
            if record:
                out_t[rows] = t
                for i in range(6):
                    out_x[rows, i] = x[i]
                for i in range(nc):
                    out_xc[rows, i] = xc[i]
                for i in range(nu):
                    out_u[rows, i] = u[i]
                if record_applied:
                    for i in range(nu):
                        out_ua[rows, i] = us[i]
                for i in range(out_diag.shape[1]):
                    out_diag[rows, i] = diag[i]
            rows += 1
        if code != OK:
            return rows, code, t
        if k == n:
            break
        if not chained:
            _saturate(u, nu, u_max, us)
        _rk4(rows_form(cf), P, x, us, Ts / sub, sub, k1_, k2_, k3_, k4_, tmp)
        for i in range(nc):
            xc[i] += Ts * dxc[i]
        law_project(cf, ckind, C, xc)
        for i in range(6):
            if not (abs(x[i]) <= lim_state):
                return rows, BAD_STATE, t + Ts
        for i in range(nc):
            if not math.isfinite(xc[i]):
                return rows, BAD_STATE, t + Ts
    return rows, OK, (k1 - 1) * Ts


@generic
def _closed_rhs(cf, rf, P, ckind, C, rkind, R, t, z, nc, nu, u_max, lim_state, lim_volt, out, ref, u, us, dxc, diag,
                w):
    """d/dt [x, xc] of the continuous closed loop; returns a status code (nonzero: diverged)."""
    for i in range(6):  # a stage state gone bad is the integration of the plant blowing up; the controller,
        if not (abs(z[i]) <= lim_state):  # evaluated there, would only be blamed for the voltage that follows
            return BAD_STATE
    ref_eval(rf, rkind, R, t, ref)
    xc = z[6:]
    law_eval(cf, ckind, C, t, z, xc, ref, u, dxc, diag, w)
    code = _check(u, nu, z, lim_state, lim_volt)
    if code != OK:
        return code
    _saturate(u, nu, u_max, us)
    _plant(rows_form(cf), P, z, us, out)
    for i in range(nc):
        out[6 + i] = dxc[i]
    return OK


# Dormand-Prince 5(4) tableau, error weights and quartic dense output: identical to scipy.integrate.RK45.
DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
DP_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
DP_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
DP_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
DP_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


@njit(**JIT)
def _rms(v, scale):
    acc = 0.0
    for i in range(v.shape[0]):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.shape[0])


@njit(**KERNEL)
def _last_row(t, y, rows, out_t, out_z):
    """Append the last accepted state after a divergence, if it is later than the last recorded row."""
    if rows > 0 and t > out_t[rows - 1]:
        out_t[rows] = t
        for i in range(y.shape[0]):
            out_z[rows, i] = y[i]
        return rows + 1
    return rows


@generic
def _continuous_chunk(cf, rf, P, ckind, C, rkind, R, y, f, carry, t_final, rtol, atol, grid, u_max, lim_state, lim_volt,
                     min_step, steps_per_second, max_steps_call, out_t, out_z):
    """Up to ``max_steps_call`` accepted steps of adaptive Dormand-Prince 5(4) with scipy's RK45 step control and
    initial step, dense output on ``grid``. ``y`` (state), ``f`` (its derivative) and ``carry`` (N_CARRY: t,
    h_abs, steps, rhs count, grid index, rows, started) persist between calls; start with carry all zero and
    y = z0. Stops with MAX_STEPS once steps > steps_per_second * (t + 1 s). On divergence the last accepted
    state is appended as a final row. Returns (code, t_stop); code OK with carry[K_T] < t_final: call again."""
    nz = y.shape[0]
    nc = nz - 6
    nu = n_inputs(cf, P)
    _, ref, u, us, dxc, diag, w = _workspace(nc, nu)
    K = np.zeros((7, nz))
    y_new = np.empty(nz)
    ytmp = np.empty(nz)
    f1 = np.empty(nz)
    scale = np.empty(nz)
    err = np.empty(nz)
    t, h_abs, steps, n_rhs = carry[K_T], carry[K_H], int(carry[K_STEPS]), int(carry[K_RHS])
    g, rows = int(carry[K_GRID]), int(carry[K_ROWS])
    if carry[K_STARTED] == 0.0:
        carry[K_STARTED] = 1.0
        code = _closed_rhs(cf, rf, P, ckind, C, rkind, R, t, y, nc, nu, u_max, lim_state, lim_volt, f, ref, u, us,
                           dxc, diag, w)
        carry[K_RHS] = 1.0
        out_t[0] = 0.0  # the first grid row is the initial state, kept when its evaluation diverges (as NumPy's)
        for i in range(nz):
            out_z[0, i] = y[i]
        rows, g, n_rhs = 1, 1, 1
        carry[K_ROWS], carry[K_GRID] = rows, g
        if code != OK:
            carry[K_PEAK] = _peak(u, nu)
            return code, t
        # select_initial_step (scipy.integrate._ivp.common), error-estimator order 4
        for i in range(nz):
            scale[i] = atol + abs(y[i]) * rtol
        d0 = _rms(y, scale)
        d1 = _rms(f, scale)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, t_final)
        for i in range(nz):
            ytmp[i] = y[i] + h0 * f[i]
        code = _closed_rhs(cf, rf, P, ckind, C, rkind, R, h0, ytmp, nc, nu, u_max, lim_state, lim_volt, f1, ref, u,
                           us, dxc, diag, w)
        n_rhs += 1
        carry[K_RHS], carry[K_ROWS], carry[K_GRID] = n_rhs, rows, g
        if code != OK:
            carry[K_PEAK] = _peak(u, nu)
            return code, h0
        for i in range(nz):
            err[i] = f1[i] - f[i]
        d2 = _rms(err, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
        h_abs = min(100 * h0, h1, t_final)
    code, t_stop = OK, t
    done_here = 0
    while t < t_final and done_here < max_steps_call:
        min_h = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_h:
            h_abs = min_h
        rejected = False
        failed = False
        while True:
            if h_abs < min_h:
                code, t_stop, failed = SMALL_STEP, t, True
                break
            t_new = t + h_abs
            if t_new > t_final:
                t_new = t_final
            h = t_new - t
            h_abs = abs(h)
            for i in range(nz):
                K[0, i] = f[i]
            for s in range(1, 6):
                for i in range(nz):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * DP_A[s, j]
                    ytmp[i] = y[i] + h * acc
                code = _closed_rhs(cf, rf, P, ckind, C, rkind, R, t + DP_C[s] * h, ytmp, nc, nu, u_max, lim_state,
                                   lim_volt, K[s], ref, u, us, dxc, diag, w)
                n_rhs += 1
                if code != OK:
                    t_stop, failed = t + DP_C[s] * h, True
                    break
            if failed:
                break
            for i in range(nz):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * DP_B[j]
                y_new[i] = y[i] + h * acc
            code = _closed_rhs(cf, rf, P, ckind, C, rkind, R, t_new, y_new, nc, nu, u_max, lim_state, lim_volt, K[6],
                               ref, u, us, dxc, diag, w)
            n_rhs += 1
            if code != OK:
                t_stop, failed = t_new, True
                break
            for i in range(nz):
                scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * DP_E[j]
                err[i] = acc * h
            en = _rms(err, scale)
            if en < 1.0:
                factor = 10.0 if en == 0.0 else min(10.0, 0.9 * en ** -0.2)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(0.2, 0.9 * en ** -0.2)
            rejected = True
        if failed:
            rows = _last_row(t, y, rows, out_t, out_z)
            break
        # dense output on the grid points in (t, t_new]
        while g < grid.shape[0] and grid[g] <= t_new + 1e-12:
            th = (grid[g] - t) / h
            for i in range(nz):
                q = 0.0
                pw = th
                for j in range(4):
                    acc = 0.0
                    for k in range(7):
                        acc += K[k, i] * DP_P[k, j]
                    q += acc * pw
                    pw *= th
                out_z[rows, i] = y[i] + h * q
            out_t[rows] = grid[g]
            rows += 1
            g += 1
        for i in range(nz):
            y[i] = y_new[i]
            f[i] = K[6, i]
        t = t_new
        steps += 1
        done_here += 1
        t_stop = t
        bad = False
        for i in range(6):
            if not (abs(y[i]) <= lim_state):
                bad = True
        if bad:
            code = BAD_STATE
            break
        if t < t_final and h < min_step:
            code = SMALL_STEP
            rows = _last_row(t, y, rows, out_t, out_z)
            break
        if steps > steps_per_second * (t + 1.0):
            code = MAX_STEPS
            rows = _last_row(t, y, rows, out_t, out_z)
            break
    if code == BIG_U:
        carry[K_PEAK] = _peak(u, nu)
    carry[K_T], carry[K_H], carry[K_STEPS], carry[K_RHS] = t, h_abs, steps, n_rhs
    carry[K_GRID], carry[K_ROWS] = g, rows
    return code, t_stop


@generic
def _outputs_on_rows(cf, rf, ckind, C, rkind, R, t, z, rows, out_u, out_diag):
    """Controller voltages and diagnostics at recorded rows of the continuous mode (from the true state)."""
    nc = z.shape[1] - 6
    nu = out_u.shape[1]
    _, ref, u, _, dxc, diag, w = _workspace(nc, nu)
    for k in range(rows):
        ref_eval(rf, rkind, R, t[k], ref)
        law_eval(cf, ckind, C, t[k], z[k, :6], z[k, 6:], ref, u, dxc, diag, w)
        for i in range(nu):
            out_u[k, i] = u[i]
        for i in range(out_diag.shape[1]):
            out_diag[k, i] = diag[i]


@functools.cache
def loops_for(cf: str, rf: str) -> SimpleNamespace:
    """The compiled loops for controller family ``cf`` and reference family ``rf`` (fast/dispatch): one run's
    ``sampled_chunk``, ``continuous_chunk`` and ``outputs_on_rows``, and their batch versions
    ``sampled_batch_chunk``, ``continuous_batch_chunk``, ``outputs_on_rows_batch`` (one run at a time on each of
    the kept threads; runs whose code is no longer OK, or that reached t_final, are skipped). Arguments after
    the families are those of the generic bodies above."""
    CF, RF = cf, rf

    def sampled_chunk(P, ckind, C, rkind, R, x, xc, k0, k1, n, Ts, stride, mstride, sub, u_max, noise, fkind, fcoef,
                      fstate, sline, aline, levels, deadband, chained, lim_state, lim_volt, out_t, out_x, out_xc,
                      out_u, out_ua, out_diag, rows, acc, final_from, settle_tol, track_bound):
        return _sampled_chunk(CF, RF, P, ckind, C, rkind, R, x, xc, k0, k1, n, Ts, stride, mstride, sub, u_max,
                              noise, fkind, fcoef, fstate, sline, aline, levels, deadband, chained, lim_state,
                              lim_volt, out_t, out_x, out_xc, out_u, out_ua, out_diag, rows, acc, final_from,
                              settle_tol, track_bound)

    def continuous_chunk(P, ckind, C, rkind, R, y, f, carry, t_final, rtol, atol, grid, u_max, lim_state, lim_volt,
                         min_step, steps_per_second, max_steps_call, out_t, out_z):
        return _continuous_chunk(CF, RF, P, ckind, C, rkind, R, y, f, carry, t_final, rtol, atol, grid, u_max,
                                 lim_state, lim_volt, min_step, steps_per_second, max_steps_call, out_t, out_z)

    def outputs_on_rows(ckind, C, rkind, R, t, z, rows, out_u, out_diag):
        _outputs_on_rows(CF, RF, ckind, C, rkind, R, t, z, rows, out_u, out_diag)

    # One cache file per entry point and family pair: Numba names a cache file after the function's qualified
    # name and keeps one index per file; processes that compile two entries of one index at once (campaign
    # workers on a cold cache) can pick the same data file for both, and a later load would run the other's code.
    tag = hashlib.sha256(f"{cf}|{rf}".encode()).hexdigest()[:12]
    out = {}
    for fn in (sampled_chunk, continuous_chunk, outputs_on_rows):
        fn.__qualname__ = f"{fn.__name__}_{tag}"
        out[fn.__name__] = njit(cache=True, nogil=True, error_model="numpy")(fn)
    out["sampled_batch_chunk"] = functools.partial(_sampled_batch_chunk, out["sampled_chunk"])
    out["continuous_batch_chunk"] = functools.partial(_continuous_batch_chunk, out["continuous_chunk"])
    out["outputs_on_rows_batch"] = functools.partial(_outputs_on_rows_batch, out["outputs_on_rows"])
    return SimpleNamespace(**out)


# The batch versions: one run's compiled loop per run, on the kept threads (fast/threads), in place of a
# parallel=True loop that would compile the whole loop a second time.
def _sampled_batch_chunk(one, P_all, ckind, C_all, rkind, R, X, XC, k0, k1, n, Ts, stride, mstride, sub, u_max,
                         noise_all, fkind, fcoef, fstate_all, chains, lim_state, lim_volt, out_t, out_x, out_xc, out_u,
                         out_ua, out_diag, rows, codes, tstop, acc_all, final_from, settle_tol, bounds):
    """``chains`` is a Chains of per-run lines (sline (m, d + 1, 6), aline (m, delay, N))."""
    def run(j):
        if codes[j] != OK:
            return
        rows[j], codes[j], tstop[j] = one(P_all[j], ckind, C_all[j], rkind, R, X[j], XC[j], k0, k1, n, Ts, stride,
                                          mstride, sub, u_max, noise_all[j], fkind, fcoef, fstate_all[j],
                                          chains.sline[j], chains.aline[j], chains.levels, chains.deadband,
                                          chains.chained, lim_state, lim_volt, out_t[j], out_x[j], out_xc[j],
                                          out_u[j], out_ua[j], out_diag[j], rows[j], acc_all[j], final_from,
                                          settle_tol, bounds[j])

    threads.each_item(run, P_all.shape[0])


def _continuous_batch_chunk(one, P_all, ckind, C_all, rkind, R, Y, F, CARRY, t_final, rtol, atol, grid, u_max,
                            lim_state, lim_volt, min_step, steps_per_second, max_steps_call, out_t, out_z, codes,
                            tstop):
    def run(j):
        if codes[j] != OK or CARRY[j, K_T] >= t_final:
            return
        codes[j], tstop[j] = one(P_all[j], ckind, C_all[j], rkind, R, Y[j], F[j], CARRY[j], t_final, rtol, atol,
                                 grid, u_max, lim_state, lim_volt, min_step, steps_per_second, max_steps_call,
                                 out_t[j], out_z[j])

    threads.each_item(run, P_all.shape[0])


def _outputs_on_rows_batch(one, ckind, C_all, rkind, R, T, Z, rows, out_u, out_diag):
    threads.each_item(lambda j: one(ckind, C_all[j], rkind, R, T[j], Z[j], rows[j], out_u[j], out_diag[j]),
                      T.shape[0])


def step_diagnostics(n_wheels: int, any_wheels: bool) -> int:
    """The length of ControllerStep's diag: lawspec.THREE_WHEEL_DIAGNOSTICS for a law of a three-wheel family,
    diagnostic_capacity(N) for an any-wheel one (controller_step_io below reads the same rule)."""
    return diagnostic_capacity(n_wheels) if any_wheels else THREE_WHEEL_DIAGNOSTICS


def step_buffer_size(n_states: int, n_wheels: int, any_wheels: bool) -> int:
    """The length of ControllerStep's buffer [t, x (6), xc (nc), ref (9) | u (N), dxc (nc), diag]."""
    return 16 + 2 * n_states + n_wheels + step_diagnostics(n_wheels, any_wheels)


@functools.cache
def step_for(cf: str):
    """``controller_step_io(ckind, C, io, work)`` for controller family ``cf``: law_eval on one packed buffer
    io = [t, x (6), xc (nc), ref (9) | u (N), dxc (nc), diag] (step_buffer_size) with work of
    lawspec.workspace_size(N), from which N follows (3 for a three-wheel family); four arguments keep the
    Python-to-Numba call overhead near its floor (ControllerStep.run)."""
    CF = cf
    THREE = not dispatch.any_wheels(cf)

    def controller_step_io(ckind, C, io, work):
        nu = 3 if THREE else (work.shape[0] - WS_BASE) // WS_PER_WHEEL
        n_diag = THREE_WHEEL_DIAGNOSTICS if THREE else DIAG_BASE + DIAG_PER_WHEEL * nu
        nc = (io.shape[0] - 16 - nu - n_diag) // 2
        a = 7 + nc
        b = a + 9 + nu
        law_eval(CF, ckind, C, io[0], io[1:7], io[7:a], io[a:a + 9], io[a + 9:b], io[b:b + nc], io[b + nc:], work)

    controller_step_io.__qualname__ = f"controller_step_io_{hashlib.sha256(cf.encode()).hexdigest()[:12]}"
    return njit(cache=True, error_model="numpy")(controller_step_io)


@functools.cache
def reference_table_for(rf: str):
    """``reference_table(rkind, R, Ts, k0, k1, out)`` for reference family ``rf``: out[k - k0] = [xi_d, xi_d_dot,
    xi_d_ddot] at t = k Ts (libm), the table the SoA kernel reads."""
    RF = rf

    def reference_table(rkind, R, Ts, k0, k1, out):
        ref = np.empty(9)
        for kk in range(k1 - k0):
            ref_eval(RF, rkind, R, (k0 + kk) * Ts, ref)
            for i in range(9):
                out[kk, i] = ref[i]

    reference_table.__qualname__ = f"reference_table_{hashlib.sha256(rf.encode()).hexdigest()[:12]}"
    return njit(cache=True, error_model="numpy")(reference_table)


@functools.cache
def reference_eval_for(rf: str):
    """``reference_eval(rkind, R, t, out)`` for reference family ``rf``: out (9) at one time t (tests, tools)."""
    RF = rf

    def reference_eval(rkind, R, t, out):
        ref_eval(RF, rkind, R, t, out)

    reference_eval.__qualname__ = f"reference_eval_{hashlib.sha256(rf.encode()).hexdigest()[:12]}"
    return njit(cache=True, error_model="numpy")(reference_eval)


@functools.cache
def project_for(cf: str):
    """``project(ckind, C, xc)`` for controller family ``cf``: the projection after the sampled mode's Euler
    step, in place, as the sampled loop applies it (tests, tools)."""
    CF = cf

    def project(ckind, C, xc):
        law_project(CF, ckind, C, xc)

    project.__qualname__ = f"project_{hashlib.sha256(cf.encode()).hexdigest()[:12]}"
    return njit(cache=True, error_model="numpy")(project)
