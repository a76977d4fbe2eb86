"""Structure-of-arrays (SoA) kernel of the sampled mode: L runs step in lock-step, one per vector lane.

The loop is simulation.simulate._run_sampled (and kernels.run_sampled), reorganised for SIMD:

- A block of L runs lives in one flat float64 buffer ``B``. Each quantity is a row of L lanes at an offset
  that is a compile-time constant (``(ROW + i) * L + j``), so LLVM sees no aliasing and vectorises every
  ``for j in range(L)`` loop.
- Each stage of a sample is one straight-line lane loop without branches: the controller, the divergence
  test, the recorded row, one RK4 substep of the plant, the Euler step of the controller states. A run that
  diverges is frozen by a select on its ``alive`` row (its state stops changing) and its status and time
  are recorded; the others go on. The divergence test is NaN-safe (``not (abs(x) <= limit)``).
- sin, cos and expm1 are the branch-free polynomials of :mod:`omniadapt.fast.vecmath`: libm calls do not
  vectorise in this build.
- The reference is the same for every run of a batch: it is tabulated once per window of samples by the
  scalar kernel (libm), outside the lane loops.
- The metrics of simulation.metrics.compute_metrics are accumulated on the output grid inside the loop. The
  final-window maximum needs the last rows of each run, whose end is only known when it stops: a ring of
  the last W rows of |e| per lane keeps them. Series (t, x, xc, u, diagnostics) are written only if asked.

Two builds of one source: ``fast=False`` (IEEE, no fastmath) equals :func:`run_twin` bit for bit, a scalar
loop over the same lane functions with early exits instead of masks; ``fast=True`` adds
fastmath = {contract, arcp, nsz, afn} (never nnan/ninf: the divergence test must see NaN).

Lanes never interact, and every lane runs the same instructions (L is a multiple of the vector width), so
a run gives the same bits at any lane position and in any batch size: a run replays alone, with one live lane.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np
from numba import njit

from . import kernels as k
from . import soa_step
from .soa_layout import (
    BLOCK,
    RALIVE,
    RC,
    RENERGY,
    RING_FIELDS,
    RMAXE,
    RMAXU,
    RNROWS,
    RP,
    RPEND,
    RSE2,
    RSETTLE,
    RSTATUS,
    RTDIV,
    RTLAST,
    RTV,
    RX,
    RXC,
    L,
    ring_size,
)

KINDS = (k.SF, k.PURE, k.CE, k.ORACLE)  # the controller kinds served (the PID runs on the scalar kernel)


def step_module(fast: bool):
    """The step in the fastmath build (``omniadapt.fast.soa_step_fast``, the same file loaded under a second
    name, see soa_step's docstring) or the IEEE build (``omniadapt.fast.soa_step``)."""
    if not fast:
        return soa_step
    name = "omniadapt.fast.soa_step_fast"
    mod = sys.modules.get(name)
    if mod is None:
        spec = importlib.util.spec_from_file_location(name, Path(soa_step.__file__))
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return mod


_DRIVERS: dict[tuple[int, bool, bool], object] = {}


def driver(kind: int, fast: bool, lockstep: bool = True):
    """The compiled loop of one (controller kind, build, SoA or twin), made on first use."""
    key = (kind, fast, lockstep)
    if key not in _DRIVERS:
        _DRIVERS[key] = step_module(fast).make_driver(kind, lockstep)
    return _DRIVERS[key]


# ---------------------------------------------------------------------------------------------------------
# Packing, the reference table and the metrics at the end (one build: no arithmetic worth vectorising).
@njit(cache=True, error_model="numpy")
def pack(Bs, rings, P_all, C_all, X0, XC0, ridx):
    """Fill each block from its runs (ridx[b, j] = the run of lane j; a padding lane repeats a run and starts
    frozen, so it computes harmless numbers and records nothing)."""
    nb = Bs.shape[0]
    nr = P_all.shape[0]
    for b in range(nb):
        B = Bs[b]
        B[:] = 0.0
        for j in range(L):
            run = ridx[b, j]
            for i in range(P_all.shape[1]):
                B[(RP + i) * L + j] = P_all[run, i]
            for i in range(C_all.shape[1]):
                B[(RC + i) * L + j] = C_all[run, i]
            for i in range(6):
                B[(RX + i) * L + j] = X0[run, i]
            for i in range(XC0.shape[1]):
                B[(RXC + i) * L + j] = XC0[run, i]
            real = (b * L + j) < nr
            B[RALIVE * L + j] = 1.0 if real else 0.0
            B[RSTATUS * L + j] = k.OK
        rings[b, :, 3, :] = -np.inf  # no row yet: never inside a final window
        rings[b, :, 0:3, :] = 0.0


@njit(cache=True, error_model="numpy")
def reference_table(rkind, R, Ts, k0, k1, out):
    """out[k - k0] = [xi_d, xi_d_dot, xi_d_ddot] at t = k Ts, by the scalar kernel (libm), once per window."""
    ref = np.empty(9)
    for kk in range(k1 - k0):
        k.reference_eval(rkind, R, (k0 + kk) * Ts, ref)
        for i in range(9):
            out[kk, i] = ref[i]


@njit(cache=True, error_model="numpy")
def finish(Bs, rings, n_runs, final_window, metrics_out, status_out, tdiv_out):
    """Per run: status, divergence time and the kernels.metrics_on_rows layout [rms 3, max 3, final axes 3,
    settling (nan: never), energy, max |u|, total variation, final, 0]."""
    W = rings.shape[1]
    for run in range(n_runs):
        b, j = run // L, run % L
        B = Bs[b]
        out = metrics_out[run]
        status_out[run] = int(B[RSTATUS * L + j])
        tdiv_out[run] = B[RTDIV * L + j]
        for i in range(k.N_METRICS):
            out[i] = 0.0
        rows = B[RNROWS * L + j]
        if rows == 0.0:  # as compute_metrics: errors undefined, effort zero
            for i in range(10):
                out[i] = math.nan
            out[13] = math.nan
            continue
        t_last = B[RTLAST * L + j]
        for i in range(3):
            out[i] = math.sqrt(B[(RSE2 + i) * L + j] / rows)
            out[3 + i] = B[(RMAXE + i) * L + j]
            acc = 0.0
            for s in range(W):
                if rings[b, s, 3, j] >= t_last - final_window:
                    acc = max(acc, rings[b, s, i, j])
            out[6 + i] = acc
        out[9] = math.nan if B[RPEND * L + j] != 0.0 else B[RSETTLE * L + j]
        out[10] = B[RENERGY * L + j]
        out[11] = B[RMAXU * L + j]
        out[12] = B[RTV * L + j]
        out[13] = max(out[6], max(out[7], out[8]))


# ---------------------------------------------------------------------------------------------------------
# The driver.
WINDOW = 8192  # samples per kernel call: bounds the reference table and the noise drawn at once
NOISE_FLOATS = 1 << 22  # at most 32 MB of noise per window
REF_CACHE_BYTES = 64 << 20  # tabulate the whole horizon's reference at once below this size


def reference_full(rkind: int, R: np.ndarray, Ts: float, n: int) -> np.ndarray | None:
    """The reference at every sample 0..n if that table is small enough to keep, else None."""
    if (n + 1) * 9 * 8 > REF_CACHE_BYTES:
        return None
    out = np.empty((n + 1, 9))
    reference_table(rkind, R, Ts, 0, n + 1, out)
    return out


def _series_arrays(m, n, stride, nc, nd, series):
    if series:
        rows_max = n // stride + 3
        return (np.zeros((m, rows_max)), np.zeros((m, rows_max, 6)), np.zeros((m, rows_max, nc)),
                np.zeros((m, rows_max, 3)), np.zeros((m, rows_max, nd)))
    return np.zeros((0, 0)), np.zeros((0, 0, 6)), np.zeros((0, 0, 0)), np.zeros((0, 0, 3)), np.zeros((0, 0, 0))


def run(P_all, ckind, C_all, rkind, R, X0, XC0, Ts, n, stride, sub, u_max, lim_state, lim_volt, final_window,
        settle_tol, *, noise_scale=None, rngs=None, series=False, nd=0, fast=True, ref_full=None):
    """Run m sampled-mode closed loops in blocks of L lanes.

    Parameters are those of kernels.run_sampled_batch_metrics, per run (P_all, C_all, X0, XC0 with m rows),
    plus ``rngs`` (one numpy Generator per run) and ``noise_scale`` (6,) for measurement noise, drawn window by
    window in the order of simulation.simulate.draw_noise. Returns (metrics (m, N_METRICS), status codes,
    divergence times, series) where series is None or (rows, T, X, XC, U, D) as run_sampled_batch writes them.
    """
    if ckind not in KINDS:
        raise ValueError(f"the SoA kernel serves controller kinds {KINDS}, got {ckind}")
    m = P_all.shape[0]
    nb = -(-m // L)
    ridx = np.minimum(np.arange(nb * L), m - 1).reshape(nb, L).astype(np.int64)
    Bs = np.zeros((nb, BLOCK))
    rings = np.zeros((nb, ring_size(final_window, Ts, stride, n), RING_FIELDS, L))
    XC0 = np.ascontiguousarray(XC0, dtype=float).reshape(m, -1)
    pack(Bs, rings, np.ascontiguousarray(P_all, float), np.ascontiguousarray(C_all, float),
         np.ascontiguousarray(X0, float), XC0, ridx)
    T, X, XC, U, D = _series_arrays(m, n, stride, XC0.shape[1], nd, series)
    advance = driver(ckind, fast)
    done = np.zeros(nb, dtype=np.bool_)
    noisy = rngs is not None
    window = WINDOW if not noisy else int(min(WINDOW, max(64, NOISE_FLOATS // (6 * m))))
    u_lim = -1.0 if u_max is None else float(u_max)
    n_threads = min(numba.get_num_threads(), nb)
    cuts = np.linspace(0, nb, n_threads + 1).round().astype(int)
    spans = [(int(lo), int(hi)) for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)]
    pool = ThreadPoolExecutor(n_threads) if n_threads > 1 else None
    try:
        for k0 in range(0, n + 1, window):
            k1 = min(n + 1, k0 + window)
            if ref_full is not None:
                ref = ref_full[k0:k1]
            else:
                ref = np.empty((k1 - k0, 9))
                reference_table(rkind, R, Ts, k0, k1, ref)
            if noisy:
                noise = np.stack([g.standard_normal((k1 - k0, 6)) * noise_scale for g in rngs])
            else:
                noise = np.zeros((1, 0, 6))
            args = (ref, noise, ridx, k0, k1, n, stride, sub, Ts, u_lim, lim_state, lim_volt, settle_tol, series,
                    nd, T, X, XC, U, D, done)
            if pool is None:
                advance(Bs, rings, 0, nb, *args)
            else:
                for f in [pool.submit(advance, Bs, rings, lo, hi, *args) for lo, hi in spans]:
                    f.result()
            if done.all():
                break
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    M = np.zeros((m, k.N_METRICS))
    codes, tdiv = np.zeros(m, np.int64), np.zeros(m)
    finish(Bs, rings, m, final_window, M, codes, tdiv)
    out = None
    if series:
        rows = np.array([int(Bs[r // L, RNROWS * L + r % L]) for r in range(m)], dtype=np.int64)
        out = (rows, T, X, XC, U, D)
    return M, codes, tdiv, out


def run_twin(P, ckind, C, rkind, R, x0, xc0, Ts, n, stride, sub, u_max, lim_state, lim_volt, final_window,
             settle_tol, *, noise=None, series=False, nd=0):
    """One run through the scalar twin (IEEE build, lane 0, early exits): what run(..., fast=False) must equal
    bit for bit. ``noise`` is the run's (n + 1, 6) pre-scaled noise (simulation.simulate.draw_noise), or None.
    Returns the metrics row, the status code, the divergence time and the series (as run)."""
    ridx = np.zeros((1, L), dtype=np.int64)
    Bs = np.zeros((1, BLOCK))
    rings = np.zeros((1, ring_size(final_window, Ts, stride, n), RING_FIELDS, L))
    xc0 = np.asarray(xc0, dtype=float).reshape(1, -1)
    pack(Bs, rings, np.asarray(P, float)[None], np.asarray(C, float)[None], np.asarray(x0, float)[None], xc0,
         ridx)
    ref = np.empty((n + 1, 9))
    reference_table(rkind, R, Ts, 0, n + 1, ref)
    T, X, XC, U, D = _series_arrays(1, n, stride, xc0.shape[1], nd, series)
    nz = np.zeros((1, 0, 6)) if noise is None else np.ascontiguousarray(noise, dtype=float)[None]
    twin = driver(ckind, False, lockstep=False)
    twin(Bs, rings, 0, 1, ref, nz, ridx, 0, n + 1, n, stride, sub, Ts, -1.0 if u_max is None else float(u_max),
         lim_state, lim_volt, settle_tol, series, nd, T, X, XC, U, D, np.zeros(1, dtype=np.bool_))
    M = np.zeros((1, k.N_METRICS))
    codes, tdiv = np.zeros(1, np.int64), np.zeros(1)
    finish(Bs, rings, 1, final_window, M, codes, tdiv)
    out = (np.array([int(Bs[0, RNROWS * L])]), T, X, XC, U, D) if series else None
    return M[0], int(codes[0]), float(tdiv[0]), out
