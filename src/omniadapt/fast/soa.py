"""Structure-of-arrays (SoA) kernel of the sampled mode: L runs step in lock-step, one per vector lane.

The loop is fast/loops.sampled_chunk (and simulation/backends/numpy's sampled loop), reorganised for SIMD:

- A block of L runs lives in one flat float64 buffer (:mod:`omniadapt.fast.soa_layout`). Each quantity is a
  row of L lanes at an offset that is a compile-time constant, so LLVM sees no aliasing and vectorises every
  ``for j in range(L)`` loop.
- Each stage of a sample is a straight-line lane loop without branches (:mod:`omniadapt.fast.soa_step`): the
  measurement, the controller, the divergence test, the recorded row, the RK4 stages of the plant, the Euler
  step of the controller states. A run that stops is frozen by a select on its ``alive`` row (its state stops
  changing), its status and time are kept, and the others go on. The divergence test is NaN-safe.
- sin, cos and expm1 are the branch-free polynomials of :mod:`omniadapt.fast.vecmath`: libm calls do not
  vectorise in this build.
- Every lane-loop stage asks LLVM for 512-bit vectors (:mod:`omniadapt.fast.wide`): on this AVX-512 CPU LLVM's
  tuning stops at 256 bits otherwise, and the stages are bound by µop throughput.
- The reference is the same for every run of a batch: it is tabulated once per batch (or per window of
  samples, for long runs) by the scalar kernel (libm), outside the lane loops.
- The metrics are accumulated in the loop on the output grid, as fast/loops.metrics_add does; series (t, x,
  xc, u, diagnostics) are written only when asked for.

Two builds of one source: ``fast=False`` (IEEE, no fastmath; simulate_batch's kernel "soa") equals
:func:`run_twin` bit for bit, a scalar loop over the same lane functions that stops where run_sampled stops
instead of masking; ``fast=True`` ("soa_fast") adds fastmath = {contract, arcp, nsz, afn} (never nnan/ninf:
the divergence test must see NaN). IEEE results do not depend on how LLVM inlines and schedules the code; the
fastmath build's do (a multiply-add is fused or not depending on the surrounding code): a process that compiles
it fresh and one that loads it from the cache differ in the last bits (measured: 1 ulp of one metric), so only
the IEEE build makes a run replay exactly in another process.

Lanes never interact, and every lane runs the same instructions (L is a multiple of the vector width, so no
lane falls into a remainder loop), so a run gives the same bits at any lane position and in any batch size: a
run replays alone, through the same build, with one live lane.
"""

from __future__ import annotations

import importlib.util
import sys
from concurrent.futures import wait
from pathlib import Path

import numba
import numpy as np
from numba import njit

from ..conventions import draw_noise
from . import dispatch, loops, soa_step, threads
from . import kernels as k
from .soa_layout import (
    BLOCK,
    N_C,
    N_DER,
    N_W,
    N_XC,
    RALIVE,
    RBOUND,
    RC,
    RDER,
    RENERGY,
    RFINAL,
    RFIRST,
    RLOST,
    RMAXE,
    RMAXU,
    RNROWS,
    RP,
    RPEND,
    RPK,
    RPREVSQ,
    RPREVT,
    RPREVU,
    RSAT,
    RSETTLE,
    RSROWS,
    RSTATUS,
    RSUMSQ,
    RTDIV,
    RTV,
    RX,
    RXC,
    L,
)
from .vecmath import SINCOS_RANGE  # |theta| beyond it is NaN: limits.state must stay below

WINDOW = 16384  # samples per kernel call at most: Ctrl-C is honoured between calls, noise is drawn per window
CALL_BLOCK_SAMPLES = 1 << 18  # block-samples per thread and call: ~0.25 s at ~1 us each
NOISE_FLOATS = 1 << 22  # at most 32 MB of noise per window
REF_CACHE_BYTES = 64 << 20  # the whole horizon's reference is tabulated at once below this size


def narrow_vector_features() -> str | None:
    """A NUMBA_CPU_FEATURES value without AVX-512 (None on a CPU without it): the SoA stages ask LLVM for 512-bit
    vectors (:mod:`omniadapt.fast.wide`); a process started with this value in its environment runs them at
    256 bits, for comparison (benchmarks/run.py). Numba reads it once, at start-up, and keys its cache on it."""
    import llvmlite.binding as ll

    feats = ll.get_host_cpu_features().flatten()
    return feats + ",-avx512f" if "+avx512f" in feats else None


def step_module(fast: bool):
    """The step in the fastmath build (``omniadapt.fast.soa_step_fast``: the same file loaded under a second
    name, see soa_step's docstring) or in the IEEE build (``omniadapt.fast.soa_step``)."""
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


_DRIVERS: dict[tuple[str, bool, bool], object] = {}


def driver(law, fast: bool, lockstep: bool = True):
    """The compiled loop of one (law, build, SoA or twin), made on first use; ``law`` a fast.registry.Kernel."""
    name = dispatch.family([law.spec])  # the law alone, with its module's digest
    key = (name, fast, lockstep)
    if key not in _DRIVERS:
        _DRIVERS[key] = step_module(fast).make_driver(name, lockstep)
    return _DRIVERS[key]


def unsupported(law, lim_state: float) -> str:
    """Why the SoA kernel cannot run this batch of ``law`` (a fast.registry.Kernel), or ""."""
    spec = law.spec
    if spec.any_wheels:
        return (f"the SoA kernel holds three wheels in the form (9), and {spec.name} is the any-wheel form (the "
                "scalar kernel runs it)")
    if spec.lane is None:
        return f"the SoA kernel runs laws with a lane form, and {spec.name} declares none"
    needs = (spec.params().size, law.n_states, spec.n_derived, spec.lane_rows)
    if any(a > b for a, b in zip(needs, (N_C, N_XC, N_DER, N_W), strict=True)):
        return (f"{spec.name} needs {needs} (parameters, states, derived rows, scratch rows), more than the SoA "
                f"block holds ({N_C}, {N_XC}, {N_DER}, {N_W})")
    if not lim_state < SINCOS_RANGE:
        return (f"DivergenceLimits.state = {lim_state:g} lets the heading pass {SINCOS_RANGE:g} rad, beyond the "
                "range of the SoA kernel's sin/cos")
    return ""


# ---------------------------------------------------------------------------------------------------------
# Packing, the reference table and the metrics at the end (one build: nothing here is worth vectorising).
def derived(law, C_all: np.ndarray) -> np.ndarray:
    """The per-run constants of the rows RDER.. (the law's declared ``derived``, e.g. reciprocals the lane loops
    multiply by), (runs, N_DER)."""
    D = np.zeros((C_all.shape[0], N_DER))
    fn = dispatch.compiled(law.spec, "derived")
    if fn is not None:
        own = fn(C_all)
        D[:, :own.shape[1]] = own
    return D


def plant_derived(P_all: np.ndarray) -> np.ndarray:
    """The plant's body-frame constants per run (rows RPK, RPG, RPMD). With the rows of H0 = H(0),
    [sin alpha_i, -cos alpha_i, -l] (ERRATA 2), H(theta) = H0 Q(theta) and M(theta) = Q^T M0 Q for the rotation
    Q = diag(R(-theta), 1), where M0 = M(0) of (17) holds phi. So (20), multiplied by Q, reads
    M0 a = G us - K nu + m d theta_dot^2 (cos phi, sin phi, 0) for nu = Q xi_dot and a = Q xi_ddot, with the
    constants K = H0^T diag(b) H0 / r^2 and G = H0^T diag(a) / r: one constant inverse per run. Returns
    N = M0^-1 K and P = M0^-1 G (9 each, row-major) and d (cos phi, sin phi) = M0^-1 m d (cos phi, sin phi, 0)
    (its third entry is 0: the centripetal force acts through the centre of mass)."""
    m = P_all.shape[0]
    H0 = np.empty((m, 3, 3))
    H0[:, :, 0] = P_all[:, k.P_SA:k.P_SA + 3]
    H0[:, :, 1] = -P_all[:, k.P_CA:k.P_CA + 3]
    H0[:, :, 2] = -P_all[:, k.P_L, None]
    a, b, r = P_all[:, k.P_A:k.P_A + 3], P_all[:, k.P_B:k.P_B + 3], P_all[:, k.P_R]
    K = np.einsum("nip,ni,niq->npq", H0, b, H0) / (r * r)[:, None, None]
    G = np.einsum("nip,ni->npi", H0, a) / r[:, None, None]
    # M0^-1 in closed form (kernels.plant_rhs's elimination at theta = 0): 1/m, 1/J and ds, dc = d sin, d cos phi
    im, iJ = P_all[:, k.P_IM], P_all[:, k.P_IJ]
    dc, ds = P_all[:, k.P_D] * P_all[:, k.P_CPHI], P_all[:, k.P_D] * P_all[:, k.P_SPHI]
    Mi = np.empty((m, 3, 3))
    Mi[:, 0, 0], Mi[:, 1, 1], Mi[:, 2, 2] = im + ds * ds * iJ, im + dc * dc * iJ, iJ
    Mi[:, 0, 1] = Mi[:, 1, 0] = -ds * dc * iJ
    Mi[:, 0, 2] = Mi[:, 2, 0] = ds * iJ
    Mi[:, 1, 2] = Mi[:, 2, 1] = -dc * iJ
    N = np.einsum("npq,nqs->nps", Mi, K)
    P = np.einsum("npq,nqs->nps", Mi, G)
    return np.concatenate([N.reshape(m, 9), P.reshape(m, 9), dc[:, None], ds[:, None]], axis=1)


def blocks(nb: int) -> np.ndarray:
    """nb zeroed block buffers, (nb, BLOCK), starting on a 64-byte boundary. Every row of a block is L = 16
    floats (128 bytes), so each vector load and store of a lane loop then falls within one cache line. NumPy
    aligns only to 16 bytes (a large array sits 16 bytes into its pages), and a zmm access that straddles two
    lines costs about two, so an unaligned buffer makes every run slower, by an amount that changes from process
    to process with where the allocator put it. The bits do not depend on it."""
    buf = np.zeros(nb * BLOCK + 8)
    off = (-buf.ctypes.data % 64) // 8
    return buf[off:off + nb * BLOCK].reshape(nb, BLOCK)


@njit(cache=True, error_model="numpy")
def pack(Bs, P_all, Q_all, C_all, D_all, X0, XC0, bounds, ridx):
    """Fill each block from its runs: ridx[b, j] is the run in lane j. A padding lane (past the last run)
    repeats a run and starts frozen, so it computes harmless numbers and records nothing."""
    nr = P_all.shape[0]
    for b in range(Bs.shape[0]):
        B = Bs[b]
        B[:] = 0.0
        for j in range(L):
            run = ridx[b, j]
            for i in range(P_all.shape[1]):
                B[(RP + i) * L + j] = P_all[run, i]
            for i in range(Q_all.shape[1]):
                B[(RPK + i) * L + j] = Q_all[run, i]  # the plant's body-frame constants
            for i in range(C_all.shape[1]):
                B[(RC + i) * L + j] = C_all[run, i]
            for i in range(N_DER):
                B[(RDER + i) * L + j] = D_all[run, i]
            for i in range(6):
                B[(RX + i) * L + j] = X0[run, i]
            for i in range(XC0.shape[1]):
                B[(RXC + i) * L + j] = XC0[run, i]
            B[RALIVE * L + j] = 1.0 if b * L + j < nr else 0.0
            B[RSTATUS * L + j] = k.OK
            B[RBOUND * L + j] = bounds[run]
            B[RLOST * L + j] = -1.0


def reference_table(ref, R, Ts, k0, k1, out):
    """out[k - k0] = [xi_d, xi_d_dot, xi_d_ddot] at t = k Ts for reference ``ref`` (a fast.registry.Kernel), by
    its scalar form (libm)."""
    loops.reference_table_for(ref.family)(ref.index, R, Ts, k0, k1, out)


@njit(cache=True, error_model="numpy")
def unpack(Bs, n_runs, acc, codes, tstop, rows):
    """Per run: the metrics accumulator in fast/loops' layout (A_*), the status code, when it stopped, and the rows
    of its series."""
    for run in range(n_runs):
        B, j = Bs[run // L], run % L
        a = acc[run]
        for i in range(3):
            a[loops.A_SUMSQ + i] = B[(RSUMSQ + i) * L + j]
            a[loops.A_MAXE + i] = B[(RMAXE + i) * L + j]
            a[loops.A_FINAL + i] = B[(RFINAL + i) * L + j]
            a[loops.A_PREV_U + i] = B[(RPREVU + i) * L + j]
        a[loops.A_SETTLE] = B[RSETTLE * L + j]
        a[loops.A_PENDING] = B[RPEND * L + j]
        a[loops.A_ENERGY] = B[RENERGY * L + j]
        a[loops.A_MAXU] = B[RMAXU * L + j]
        a[loops.A_TV] = B[RTV * L + j]
        a[loops.A_ROWS] = B[RNROWS * L + j]
        a[loops.A_PREV_T] = B[RPREVT * L + j]
        a[loops.A_PREV_SQ] = B[RPREVSQ * L + j]
        a[loops.A_LOST] = B[RLOST * L + j]
        a[loops.A_SAT] = B[RSAT * L + j]
        a[loops.A_FIRST_T] = B[RFIRST * L + j]
        codes[run] = int(B[RSTATUS * L + j])
        tstop[run] = B[RTDIV * L + j]
        rows[run] = int(B[RSROWS * L + j])


# ---------------------------------------------------------------------------------------------------------
# The drivers.
def reference_full(ref, R: np.ndarray, Ts: float, n: int) -> np.ndarray | None:
    """The reference at every sample 0..n if that table is small enough to keep for a whole batch, else None."""
    if (n + 1) * 9 * 8 > REF_CACHE_BYTES:
        return None
    out = np.empty((n + 1, 9))
    reference_table(ref, R, Ts, 0, n + 1, out)
    return out


def _series_arrays(m, n, stride, nc, nd, series):
    if series:
        rows_max = n // stride + 3
        return (np.zeros((m, rows_max)), np.zeros((m, rows_max, 6)), np.zeros((m, rows_max, nc)),
                np.zeros((m, rows_max, 3)), np.zeros((m, rows_max, nd)))
    return np.zeros((0, 0)), np.zeros((0, 0, 6)), np.zeros((0, 0, 0)), np.zeros((0, 0, 3)), np.zeros((0, 0, 0))


def robust_options(law, C_all: np.ndarray) -> bool:
    """Whether the optional part of the law's lane rates runs for this batch (its declared ``robust``: e.g. the
    adaptive laws' robust options, whose lane loop, with every option off, would leave each rate unchanged)."""
    fn = dispatch.compiled(law.spec, "robust")
    return False if fn is None else fn(C_all)


def run(P_all, law, C_all, ref, R, X0, XC0, bounds, Ts, n, stride, sub, u_max, lim_state, lim_volt,
        settle_tol, final_from, *, mstride=None, velocity_filter=None, noise=None, rngs=None, series=False, nd=0,
        fast=False, ref_full=None):
    """Run m sampled-mode closed loops in blocks of L lanes, the blocks split over numba.get_num_threads()
    threads.

    ``law`` and ``ref`` are the fast.registry.Kernel of the controllers and the reference; the other arguments are
    those of fast/loops' sampled_batch_chunk, per run (P_all, C_all, X0, XC0, bounds with m rows),
    with the whole horizon at once (``mstride``: the metrics' stride, default ``stride``; ``velocity_filter``: a
    simulation.filters.VelocityFilter or None): ``noise`` (the run's scale (std_xi, std_xi_dot), as RunSpec.noise) and
    ``rngs`` (one numpy Generator per run) give measurement noise, drawn window by window with
    conventions.draw_noise, so each run sees the stream simulate() would draw. Returns
    (acc (m, loops.N_ACC), status codes, stop times, rows, series) with series None or (T, X, XC, U, D) as
    sampled_batch_chunk writes them.
    """
    why = unsupported(law, lim_state)
    if why:
        raise ValueError(why)
    m = P_all.shape[0]
    nb = -(-m // L)
    ridx = np.minimum(np.arange(nb * L), m - 1).reshape(nb, L).astype(np.int64)
    Bs = blocks(nb)
    XC0 = np.ascontiguousarray(XC0, dtype=float).reshape(m, -1)
    C_all = np.ascontiguousarray(C_all, float)
    P_all = np.ascontiguousarray(P_all, float)
    pack(Bs, P_all, plant_derived(P_all), C_all, derived(law, C_all), np.ascontiguousarray(X0, float), XC0,
         np.ascontiguousarray(bounds, float), ridx)
    T, X, XC, U, D = _series_arrays(m, n, stride, XC0.shape[1], nd, series)
    drive = driver(law, fast)
    done = np.zeros(nb, dtype=np.bool_)
    scale = None if noise is None else np.concatenate(noise)
    u_lim = -1.0 if u_max is None else float(u_max)
    fkind, fcoef = loops.filter_args(velocity_filter, Ts)
    robust = robust_options(law, C_all)
    mstride = stride if mstride is None else int(mstride)
    n_threads = min(numba.get_num_threads(), nb)
    # Samples per call: each thread's share of blocks times the window stays near CALL_BLOCK_SAMPLES (~0.25 s,
    # so that Ctrl-C is honoured within a second), and the noise drawn per window under NOISE_FLOATS.
    window = max(64, min(WINDOW, CALL_BLOCK_SAMPLES // -(-nb // n_threads)))
    if scale is not None:
        window = max(64, min(window, NOISE_FLOATS // (6 * m)))
    pool = threads.thread_pool() if n_threads > 1 else None
    futures = []
    try:
        for k0 in range(0, n + 1, window):
            k1 = min(n + 1, k0 + window)
            if ref_full is not None:
                tab = ref_full[k0:k1]
            else:
                tab = np.empty((k1 - k0, 9))
                reference_table(ref, R, Ts, k0, k1, tab)
            nz = (np.stack([draw_noise(scale, g, k1 - k0) for g in rngs]) if scale is not None
                  else np.zeros((1, 0, 6)))
            args = (tab, nz, ridx, k0, k1, n, stride, mstride, sub, Ts, u_lim, fkind, fcoef, robust, lim_state,
                    lim_volt, settle_tol, final_from, series, nd, T, X, XC, U, D, done)
            if pool is None:
                drive(Bs, 0, nb, *args)
            else:
                futures.clear()  # the last window's have finished
                # appended one by one: Ctrl-C in between still waits for those submitted
                for lo, hi in threads.spans(nb, n_threads):
                    futures.append(pool.submit(drive, Bs, lo, hi, *args))
                for f in futures:
                    f.result()
            if done.all():
                break
    finally:
        wait(futures)  # Ctrl-C or an error: the blocks in flight (one window, under a second) still write Bs
    acc = np.zeros((m, loops.N_ACC))
    codes, tstop, rows = np.zeros(m, np.int64), np.zeros(m), np.zeros(m, np.int64)
    unpack(Bs, m, acc, codes, tstop, rows)
    return acc, codes, tstop, rows, ((T, X, XC, U, D) if series else None)


def run_twin(P, law, C, ref, R, x0, xc0, bound, Ts, n, stride, sub, u_max, lim_state, lim_volt, settle_tol,
             final_from, *, mstride=None, velocity_filter=None, noise=None, series=False, nd=0):
    """One run through the scalar twin (IEEE build, lane 0, stopping where run_sampled stops): what
    run(..., fast=False) equals bit for bit. ``noise`` is the run's (n + 1, 6) scaled noise, or None.
    Returns what :func:`run` returns, for one run."""
    ridx = np.zeros((1, L), dtype=np.int64)
    Bs = blocks(1)
    xc0 = np.asarray(xc0, dtype=float).reshape(1, -1)
    C = np.asarray(C, float)[None]
    P = np.asarray(P, float)[None]
    pack(Bs, P, plant_derived(P), C, derived(law, C), np.asarray(x0, float)[None], xc0,
         np.array([float(bound)]), ridx)
    tab = np.empty((n + 1, 9))
    reference_table(ref, R, Ts, 0, n + 1, tab)
    T, X, XC, U, D = _series_arrays(1, n, stride, xc0.shape[1], nd, series)
    nz = np.zeros((1, 0, 6)) if noise is None else np.ascontiguousarray(noise, dtype=float)[None]
    twin = driver(law, False, lockstep=False)
    fkind, fcoef = loops.filter_args(velocity_filter, Ts)
    twin(Bs, 0, 1, tab, nz, ridx, 0, n + 1, n, stride, stride if mstride is None else int(mstride), sub, Ts,
         -1.0 if u_max is None else float(u_max), fkind, fcoef, robust_options(law, C), lim_state,
         lim_volt, settle_tol, final_from, series, nd, T, X, XC, U, D, np.zeros(1, dtype=np.bool_))
    acc = np.zeros((1, loops.N_ACC))
    codes, tstop, rows = np.zeros(1, np.int64), np.zeros(1), np.zeros(1, np.int64)
    unpack(Bs, 1, acc, codes, tstop, rows)
    return acc, codes, tstop, rows, ((T, X, XC, U, D) if series else None)
