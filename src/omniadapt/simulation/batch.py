"""Many closed-loop runs in one call, in parallel over the cores (the threads of omniadapt.fast.threads), for
campaigns."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from .. import metric_table, registry
from .._checks import describe, positive_scalar, whole_number
from .._interrupt import checkpoint
from ..controllers.feasibility import DesignWarning
from ..fast import loops, soa
from ..fast.encode import geometry_refusal
from ..model import Robot
from .actuation import Actuation
from .backends import numba as numba_backend
from .metrics import FINAL_WINDOW, SETTLE_TOL, Metrics, off_track_at
from .raw import RawRun
from .sensing import as_sensing
from .simulate import assemble, prepare, simulate
from .spec import DEFAULT_ATOL, DEFAULT_RTOL, Budget, DivergenceLimits, check_plant, check_run, draw_noise, row_stride
from .status import Stop, lost_track_message, off_track_message


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch: its status, the time it diverged (or lost track), its metrics, which loop ran it
    ("scalar": the compiled loop, one run per thread; "soa": the lock-step SIMD kernel; "soa_fast": its fastmath
    build; "simulate": one simulate() call after another), and its SimResult if kept.
    Replaying a run through the same kernel (e.g. ``simulate_batch([plant], ctrl, ..., kernel=run.kernel)``)
    gives the same bits.

    Parameters
    ----------
    index : int
        Position of the run in the batch.
    status : str
        "ok", "diverged" or "lost_track".
    message : str
        What stopped the run, or why it lost track ("" when it is "ok").
    diverged_at : float or None
        Time [s] it diverged or lost track; None otherwise.
    metrics : Metrics
        Its metrics, as ``SimResult.metrics()`` gives them.
    result : SimResult or None
        Its full result, kept with ``keep_results=True``.
    kernel : str
        The loop that ran it: "scalar", "soa", "soa_fast" or "simulate".
    """

    index: int
    status: str
    message: str
    diverged_at: float | None
    metrics: Metrics
    result: Any = None
    kernel: str = "scalar"


@dataclass(frozen=True)
class BatchResult:
    """The runs of :func:`simulate_batch`, in input order.

    Parameters
    ----------
    runs : tuple of BatchRun
        One per run, in input order.
    options : dict
        The options the batch ran with.
    """

    runs: tuple[BatchRun, ...]
    options: dict

    def __len__(self) -> int:
        return len(self.runs)

    def __getitem__(self, i: int) -> BatchRun:
        return self.runs[i]

    @property
    def statuses(self) -> list[str]:
        return [r.status for r in self.runs]

    def metric(self, name: str) -> np.ndarray:
        """One metric over all runs, e.g. ``batch.metric("final_error")`` (nan where undefined)."""
        vals = [getattr(r.metrics, name) for r in self.runs]
        return np.array([np.nan if v is None else v for v in vals], dtype=float)


def _broadcast(name: str, value, n: int) -> list:
    if isinstance(value, (list, tuple)) and not (name == "x0s" and np.ndim(value) == 1):
        if len(value) != n:
            raise ValueError(f"{name} has {len(value)} entries, expected {n} (one per run) or a single value")
        return list(value)
    return [value] * n


def _seeds(seed, n: int, drawn: bool) -> list:
    """One noise seed per run (None for runs that draw no noise, ``drawn`` False): SeedSequence(seed).spawn(n)
    for an int, or the given sequence."""
    if not drawn:
        return [None] * n
    if seed is None:
        raise ValueError("noise_std (or sensing noise) needs seed = <int> (run j draws from "
                         "SeedSequence(seed).spawn(n_runs)[j]) or a sequence of one seed per run")
    if isinstance(seed, (list, tuple)):
        if len(seed) != n:
            raise ValueError(f"seed has {len(seed)} entries, expected {n} (one per run) or a single int")
        return list(seed)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r}: must be an int >= 0, or a sequence of one seed per run")
    return list(np.random.SeedSequence(int(seed)).spawn(n))


def _axes(acc: np.ndarray, slot: int) -> tuple[float, float, float]:
    return tuple(float(v) for v in acc[slot:slot + 3])  # Metrics hold Python floats


# How each metric of omniadapt.metric_table.METRICS is read out of the streaming accumulator of fast/loops (the
# compiled twin of metrics_from_arrays), from (acc, rows, span [s], reached: not diverged, u_max). A row of the table
# without its entry here is a KeyError at the first batch, never a metric silently missing.
_FROM_ACCUMULATOR = {
    "rms_error": lambda acc, rows, span, reached, u_max: tuple(
        float(np.sqrt(v / rows)) for v in acc[loops.A_SUMSQ:loops.A_SUMSQ + 3]),
    "max_error": lambda acc, rows, span, reached, u_max: _axes(acc, loops.A_MAXE),
    "final_error": lambda acc, rows, span, reached, u_max: max(_axes(acc, loops.A_FINAL)) if reached else None,
    "final_error_axes": lambda acc, rows, span, reached, u_max: _axes(acc, loops.A_FINAL) if reached else None,
    "settling_time": lambda acc, rows, span, reached, u_max: (
        float(acc[loops.A_SETTLE]) if reached and acc[loops.A_PENDING] != 1.0 else None),
    "control_energy": lambda acc, rows, span, reached, u_max: float(acc[loops.A_ENERGY]),
    "max_abs_voltage": lambda acc, rows, span, reached, u_max: float(acc[loops.A_MAXU]),
    "total_variation": lambda acc, rows, span, reached, u_max: float(acc[loops.A_TV]),
    "tv_per_second": lambda acc, rows, span, reached, u_max: float(acc[loops.A_TV]) / span if span > 0.0 else None,
    "saturation_fraction": lambda acc, rows, span, reached, u_max: (
        None if u_max is None else float(acc[loops.A_SAT] / rows)),
}


def _metrics_from_accumulator(acc: np.ndarray, status: str, t_div: float | None, t_lost: float | None,
                              u_max: float | None = None) -> Metrics:
    """Metrics from the streaming accumulator of fast/loops, one read-out per row of the metric table
    (lost_track_at is the batch's own: ``t_lost``)."""
    rows = acc[loops.A_ROWS]
    if rows == 0:
        return Metrics(status, t_div, lost_track_at=t_lost)
    span = float(acc[loops.A_PREV_T] - acc[loops.A_FIRST_T])
    reached = status != "diverged"
    values = {m.name: _FROM_ACCUMULATOR[m.name](acc, rows, span, reached, u_max)
              for m in metric_table.METRICS if m.name != "lost_track_at"}
    return Metrics(status, t_div, lost_track_at=t_lost, **values)


def simulate_batch(
    plants: Robot | Sequence[Robot],
    controllers,
    reference,
    x0s,
    t_final: float,
    *,
    n_runs: int | None = None,
    mode: str = "sampled",
    sample_time: float | None = None,
    output_dt: float = 0.01,
    u_max: float | None = None,
    noise_std=None,
    seed=None,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    plant_substeps: int = 1,
    velocity_filter: dict | None = None,
    sensing=None,
    limits: DivergenceLimits | None = None,
    budget: Budget | None = None,
    actuation: Actuation | None = None,
    keep_results: bool = False,
    metrics_dt: float | None = None,
    chunk: int = 64,
    kernel: str = "auto",
) -> BatchResult:
    """Run many closed loops (different true robots, initial states, gains, noise seeds) in parallel.

    Parameters
    ----------
    plants, controllers : one, or a sequence with one per run
        Robots (analytic plants) with controllers of one registered kind run on the compiled loop, in parallel;
        anything else (a MujocoPlant, an unregistered controller, mixed kinds) runs one :func:`simulate` call
        after another, and each BatchRun says which (``kernel``).
    reference : callable
        The reference all runs track, as in :func:`simulate`.
    x0s : (6,) or (n_runs, 6) ndarray
        Initial states [xi, xi_dot]: one for all runs, or one per run.
    t_final : float
        Length of every run [s].
    n_runs : int, optional
        Needed only when every other argument is a single value.
    mode : "sampled" or "continuous"
        As in :func:`simulate` (here the default is "sampled").
    sample_time : float, optional
        Sampled mode: the controller's sample period [s] (default 1e-3).
    output_dt : float
        Spacing of each run's output grid [s].
    u_max : float, optional
        Voltage saturation [V], as in :func:`simulate`.
    noise_std : (std_xi, std_xi_dot), optional
        Measurement noise, as in :func:`simulate`.
    seed : int or sequence, optional
        Needed with ``noise_std``: an int (run j draws its noise from ``SeedSequence(seed).spawn(n)[j]``) or a
        sequence of one int/SeedSequence per run (run j draws exactly as
        ``simulate(..., rng=np.random.default_rng(seed[j]))``).
    rtol, atol : float
        Continuous mode: the solver's tolerances, as in :func:`simulate`.
    plant_substeps : int
        Sampled mode: RK4 steps of the plant per sample.
    velocity_filter : dict, optional
        Sampled mode: the measured velocity's filter, as in :func:`simulate`.
    sensing : Sensing or dict, optional
        Sampled mode: the sensing chain, as in :func:`simulate`. The pure delay alone runs on the compiled scalar
        kernel; with any other element on, the runs go one :func:`simulate` call after another (with pose or IMU
        noise it needs ``seed``, as ``noise_std`` does).
    limits : DivergenceLimits, optional
        When a run stops as diverged, or counts as having lost track.
    budget : Budget, optional
        Resource limits, checked for every run before the batch starts.
    actuation : Actuation, optional
        Sampled mode: the actuation chain of every run, as in :func:`simulate`; it runs on the compiled scalar
        kernel (the SoA kernel has no actuation chain: "auto" takes "scalar", and ``options["kernel_reason"]`` says
        why).
    keep_results : bool
        Also return each run's full :class:`SimResult` (counted against ``budget.output_rows`` over the batch).
    metrics_dt : float, optional
        Sampled mode on the compiled loop: the spacing [s] of the samples the streaming metrics see (rounded to
        whole samples; default ``output_dt``). A long run can keep coarse rows (``output_dt = 1`` with
        ``keep_results``) while its metrics, chattering included, see every sample (``metrics_dt = sample_time``).
        The status (lost track) is then decided on that grid too.
    chunk : int
        Runs computed per parallel call: bounds the memory held at once.
    kernel : "auto", "scalar", "soa" or "soa_fast"
        The compiled sampled loop. "scalar" runs one run per thread and equals :func:`simulate` bit for bit.
        "soa" steps 16 runs in lock-step per SIMD vector (omniadapt.fast.soa: polynomial sin/cos/expm1, IEEE
        arithmetic), ~4-5x faster, equal to "scalar" to round-off; a run gives the same bits in any batch, in any
        process, so it replays alone. "soa_fast" is its fastmath build (fused multiply-adds, reciprocals), ~10 %
        faster again, but its last bits depend on how it was compiled (a fresh compile and a cached one differ by
        an ulp here and there), so it replays exactly only within one process. "auto" takes "soa" for sampled
        batches without ``keep_results`` that it serves (laws with a lane form, no sensing delay or actuation
        chain), else "scalar"; ``options["kernel_reason"]`` says why the SoA kernel does not serve a batch.

    Returns
    -------
    BatchResult
        One :class:`~omniadapt.simulation.BatchRun` per run, in input order, each with the metrics of
        ``SimResult.metrics()``.
    """
    X0 = np.asarray(x0s, dtype=float)
    sizes = [len(v) for v in (plants, controllers) if isinstance(v, (list, tuple))]
    if X0.ndim == 2:
        sizes.append(len(X0))
    n = n_runs if n_runs is not None else (sizes[0] if sizes else None)
    if n is None:
        raise ValueError("give n_runs, or one of plants, controllers, x0s per run")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_runs = {describe(n)}: the batch needs at least one run (n_runs >= 1, or non-empty "
                         "per-run lists)")
    n = whole_number("n_runs", n, 1, 1e9)
    if any(s != n for s in sizes):
        raise ValueError(f"per-run arguments disagree on the number of runs: {sizes} (n_runs = {n})")
    chunk = whole_number("chunk", chunk, 1)
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {describe(kernel)}: must be one of {', '.join(map(repr, KERNELS))}")
    plants = _broadcast("plants", plants, n)
    controllers = _broadcast("controllers", controllers, n)
    if X0.shape not in ((6,), (1, 6), (n, 6)):
        raise ValueError(f"x0s must have shape (6,) or ({n}, 6), got {np.shape(x0s)}")
    X0 = np.broadcast_to(X0, (n, 6)).copy()
    limits = limits or DivergenceLimits()
    budget = budget or Budget()
    chain = as_sensing(sensing)
    drawn = noise_std is not None or (chain is not None and chain.random)  # the runs draw noise: they need seeds
    seeds = _seeds(seed, n, drawn)
    probe_rng = np.random.default_rng(0) if drawn else None  # lets the noise options pass
    # simulate's own options: check_run validates them per run, and _one_by_one passes them on unchanged.
    opts = dict(mode=mode, sample_time=sample_time, method="RK45", rtol=rtol, atol=atol, output_dt=output_dt,
                u_max=u_max, noise_std=noise_std, plant_substeps=plant_substeps, velocity_filter=velocity_filter,
                limits=limits, budget=budget, actuation=actuation,
                **({} if sensing is None else {"sensing": sensing}))
    memo: dict = {}  # one encoding per distinct robot, controller and reference object of the batch
    prepared = [prepare(plants[j], controllers[j], reference, mode, "RK45", plant_substeps, "auto", memo, sensing,
                        actuation) for j in range(n)]
    specs = [check_run(X0[j], t_final, rng=probe_rng, numpy_path=prepared[j].plan is None,
                       **opts) for j in range(n)]
    for prep, spec in zip(prepared, specs, strict=True):
        check_plant(prep.plant, spec)
    if metrics_dt is not None:
        metrics_dt = positive_scalar("metrics_dt", metrics_dt)
        if mode != "sampled":
            raise ValueError("metrics_dt needs mode='sampled' (continuous runs compute metrics on their output grid)")
    if keep_results:
        rows = n * (specs[0].t_final / specs[0].output_dt + 3)
        budget.refuse(f"keep_results for {n} runs", rows, "output_rows", "keep fewer runs or use a larger output_dt")
    options = {**specs[0].record(), "x0": None, "seed": seed if isinstance(seed, (int, type(None))) else "per run",
               "metrics_dt": metrics_dt}
    kinds = {(p.plan.law.name, p.plan.n_wheels) if p.plan is not None else None for p in prepared}
    if None in kinds or len(kinds) != 1:
        if kernel in ("soa", "soa_fast"):
            raise ValueError(f"kernel = {kernel!r} needs runs of one controller kind with a compiled kernel on "
                             "analytic plants (Robots); use kernel='auto'")
        if metrics_dt is not None and abs(metrics_dt - output_dt) > 1e-12:
            raise ValueError("metrics_dt other than output_dt needs the compiled batch loop (analytic plants and "
                             "one registered controller kind); these runs go one simulate() call after another")
        runs = [_one_by_one(j, plants[j], controllers[j], reference, X0[j], t_final, opts, seeds[j], keep_results)
                for j in range(n)]
        return BatchResult(runs=tuple(runs), options=options)
    kinds.pop()
    chosen, options["kernel_reason"] = _choose_kernel(kernel, mode, prepared[0].plan.law, specs[0], keep_results)
    options["kernel"] = chosen
    if chosen != "scalar":
        runner = partial(_soa_chunk, fast=chosen == "soa_fast", ref=soa.reference_full(
            prepared[0].plan.ref, prepared[0].plan.R, specs[0].sample_time, specs[0].n_samples))
    else:
        runner = _sampled_chunk if mode == "sampled" else _continuous_chunk
    runs = []
    for lo in range(0, n, chunk):
        checkpoint()
        idx = range(lo, min(n, lo + chunk))
        extra = (metrics_dt,) if mode == "sampled" else ()
        runs.extend(runner(idx, prepared, controllers, reference, specs, seeds, keep_results, *extra))
    return BatchResult(runs=tuple(runs), options=options)


KERNELS = ("auto", "scalar", "soa", "soa_fast")


def serving_kernel(kernels: Sequence[object], mode: str, analytic: bool, chains: str = "", geometry=None) -> str:
    """The kernel that serves batches of these controllers by default (``kernel="auto"``), for sizing work
    before any run is prepared (a campaign's chunks).

    Parameters
    ----------
    kernels : sequence of LawSpec, tuple of LawSpec, or None
        The controllers' compiled declarations (``registry.CONTROLLERS[kind].kernel``; None: none).
    mode : str
        "sampled" or "continuous".
    analytic : bool
        Whether the plants are analytic (Robots); any other plant is stepped from Python.
    chains : str
        "" when the runs have no sensing or actuation chain; "compiled" when they may have only the chains the
        scalar kernel runs (the sensing chain's pure delay, the actuation chain), which the SoA kernel has not;
        "numpy" when a sensing element may run on the NumPy path only (:func:`.simulate.sensing_refusal`).

    geometry : Geometry, optional
        The robots' geometry: a three-wheel form of a law serves three wheels in the form (9) only, an any-wheel
        form (``LawSpec.any_wheels``) every layout. None: three wheels in the form (9).

    Returns
    -------
    str
        "simulate" (a plant stepped from Python, a controller without a compiled form for these wheels, or a
        sensing element of the NumPy path: one :func:`simulate` call after another), "soa" (sampled runs whose laws
        all have a lane form, without chains), else "scalar".
    """
    three = geometry is None or not geometry_refusal(geometry)
    serving = [next((s for s in registry.as_specs(k) if three or s.any_wheels), None) for k in kernels]
    if not analytic or any(spec is None for spec in serving) or chains == "numpy":
        return "simulate"
    if mode == "sampled" and not chains and all(getattr(spec, "lane", None) is not None for spec in serving):
        return "soa"
    return "scalar"


def runs_to_fill(kernel: str, threads: int | None = None) -> int:
    """Runs of one kind that one batch call needs to keep every thread of ``kernel`` busy.

    Parameters
    ----------
    kernel : str
        "soa" or "soa_fast" (its lanes on every thread: a padding lane costs as much as a run), "scalar" (one run
        per thread), or "simulate" (runs go one :func:`simulate` call after another: one run).
    threads : int, optional
        The batch threads; by default this process's (``numba.get_num_threads()``).

    Returns
    -------
    int
    """
    import numba

    from ..fast.soa_layout import L

    if kernel == "simulate":
        return 1
    if kernel not in KERNELS or kernel == "auto":
        raise ValueError(f"kernel = {describe(kernel)}: must be one of 'scalar', 'soa', 'soa_fast', 'simulate'")
    threads = numba.get_num_threads() if threads is None else threads
    return (L if kernel in ("soa", "soa_fast") else 1) * threads


def _choose_kernel(kernel: str, mode: str, law, spec, keep: bool) -> tuple[str, str]:
    """(the compiled loop a batch runs on, why the SoA kernel does not run it, "" when it could); a kernel asked
    for by name that cannot serve it is a ValueError."""
    why = "the SoA kernel runs the sampled mode only" if mode != "sampled" else \
        soa.unsupported(law, spec.limits.state) or soa_chain_refusal(spec)
    if kernel == "auto":
        return ("soa", "") if not why and not keep else ("scalar", why)
    if kernel != "scalar" and why:
        raise ValueError(f"kernel = {kernel!r}: {why}; use kernel='scalar' or 'auto'")
    return kernel, why


def soa_chain_refusal(spec) -> str:
    """Why the SoA kernel cannot run a sampled run's chains ("" without any): it has neither the sensing delay
    nor the actuation chain, which the scalar kernel runs."""
    parts = ([f"sensing.delay_samples = {spec.sensing.delay_samples}"] if spec.sensing is not None else []) + \
        ([f"the actuation chain ({spec.actuation.describe()})"] if spec.actuation is not None else [])
    return (f"the SoA kernel has no sensing delay or actuation chain ({' and '.join(parts)}): the scalar kernel "
            "runs them") if parts else ""


def _one_by_one(j, plant, controller, reference, x0, t_final, opts, seed, keep):
    kw = dict(opts)  # already validated by check_run for this mode
    if seed is not None:  # the run draws noise (measurement or sensing)
        kw["rng"] = np.random.default_rng(seed)
    with warnings.catch_warnings():  # a batch is many draws of one design: check_design says it once, not per run
        warnings.simplefilter("ignore", DesignWarning)
        res = simulate(plant, controller, reference, x0, t_final, **kw)
    return BatchRun(index=j, status=res.status, message=res.message, diverged_at=res.diverged_at,
                    metrics=res.metrics(), result=res if keep else None, kernel="simulate")


def _status(code: int, t_stop: float, lost_at: float | None, bound: float, limits, peak=None):
    stop = Stop(code)
    if stop is not Stop.OK:
        return stop.status, stop.message(limits, peak), float(t_stop)
    if lost_at is not None:
        return "lost_track", lost_track_message(lost_at, bound), None
    return "ok", stop.message(limits), None


def _bounds(idx, specs, reference) -> np.ndarray:
    """The lost-track bound of each run of ``idx`` (the reference is the batch's own: evaluated once)."""
    xi_d0 = np.asarray(reference(0.0)[0], dtype=float)
    return np.array([specs[j].limits.track_bound(specs[j].x0[:3] - xi_d0) for j in idx])


def _row_result(acc_i, code: int, t_stop: float, bound: float, limits):
    """(status, message, diverged_at, lost_track_at) of a run from the compiled loops' accumulator and stop."""
    lost = acc_i[loops.A_LOST]
    peak = float(acc_i[loops.A_MAXU]) if code == Stop.BIG_U else None
    status, message, t_div = _status(int(code), t_stop, lost if lost >= 0 else None, bound, limits, peak)
    if status == "ok" and acc_i[loops.A_ROWS] > 0:
        final = float(np.max(acc_i[loops.A_FINAL:loops.A_FINAL + 3]))
        t_off = off_track_at(final, acc_i[loops.A_FIRST_T], acc_i[loops.A_PREV_T], limits.track)
        if t_off is not None:
            return "lost_track", off_track_message(final, limits.track), None, t_off
    return status, message, t_div, float(lost) if status == "lost_track" else None


def _kept_result(j, prepared, controllers, reference, specs, code: int, t_stop: float, T, X, XC, U, D, UA=None):
    """The SimResult of run j from the rows a compiled sampled loop recorded (UA: the applied voltages of an
    actuation chain, None without one)."""
    stats = {"plant": {}, **({"peak_voltage": float(np.max(np.abs(U[-1])))} if code == Stop.BIG_U else {})}
    raw = RawRun(t=T, x=X, xc=XC, stop=Stop(int(code)), t_stop=None if code == Stop.OK else float(t_stop),
                 u_cmd=U, diag=prepared[j].plan.diag_dict(D), stats=stats, u_applied=UA)
    return assemble(prepared[j].plant, controllers[j], reference, specs[j], specs[j].record(), raw, "numba", "")


def _sampled_chunk(idx, prepared, controllers, reference, specs, seeds, keep, metrics_dt=None):
    """Runs ``idx`` on the compiled sampled loop, in parallel, CHUNK samples per call."""
    m, fp0, spec = len(idx), prepared[idx[0]].plan, specs[idx[0]]
    n, stride, Ts = spec.n_samples, spec.stride, spec.sample_time
    mstride = stride if metrics_dt is None else row_stride(metrics_dt, spec.t_final, Ts)
    P = np.array([prepared[j].plan.P for j in idx])
    C = np.array([prepared[j].plan.C for j in idx])
    X = np.array([specs[j].x0 for j in idx])
    XC = np.array([controllers[j].initial_state() for j in idx], dtype=float).reshape(m, -1)
    nc = XC.shape[1]
    cap = n // stride + 3 if keep else 0
    T, XR = np.zeros((m, cap)), np.zeros((m, cap, 6))
    nu = fp0.n_wheels
    XCR, U, D = np.zeros((m, cap, nc)), np.zeros((m, cap, nu)), np.zeros((m, cap, fp0.n_diag))
    rows, codes, tstop = np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m)
    acc = np.array([loops.new_accumulator(nu) for _ in idx])
    bounds = _bounds(idx, specs, reference)
    rngs = [np.random.default_rng(seeds[j]) if spec.noise is not None else None for j in idx]
    u_lim = numba_backend.u_limit(spec.u_max)
    fkind, fcoef = loops.filter_args(spec.velocity_filter, Ts)
    fstate = np.zeros((m, loops.N_FILTER))
    chains = loops.new_chains(spec.sensing, spec.actuation, m, nu)
    UA = np.zeros((m, cap if chains.chained else 0, nu))
    for k0 in range(0, n + 1, numba_backend.CHUNK):
        k1 = min(n + 1, k0 + numba_backend.CHUNK)
        noise = (np.stack([draw_noise(spec.noise, r, k1 - k0) for r in rngs]) if spec.noise is not None
                 else np.zeros((m, 0, 6)))
        fp0.loops.sampled_batch_chunk(P, fp0.ckind, C, fp0.rkind, fp0.R, X, XC, k0, k1, n, Ts, stride, mstride,
                                  spec.plant_substeps, u_lim, noise, fkind, fcoef, fstate, chains, spec.limits.state,
                                  spec.limits.voltage, T, XR, XCR, U, UA, D, rows, codes, tstop, acc,
                                  n * Ts - FINAL_WINDOW, SETTLE_TOL, bounds)
        if np.all(codes != Stop.OK):
            break
    out = []
    for i, j in enumerate(idx):
        status, message, t_div, t_lost = _row_result(acc[i], codes[i], tstop[i], bounds[i], spec.limits)
        res = None
        if keep:
            r = int(rows[i])
            res = _kept_result(j, prepared, controllers, reference, specs, codes[i], tstop[i], T[i, :r], XR[i, :r],
                               XCR[i, :r], U[i, :r], D[i, :r], UA[i, :r] if chains.chained else None)
        metrics = (res.metrics() if keep and mstride == stride
                   else _metrics_from_accumulator(acc[i], status, t_div, t_lost, spec.u_max))
        out.append(BatchRun(index=j, status=status, message=message, diverged_at=t_div, metrics=metrics,
                            result=res))
    return out


def _soa_chunk(idx, prepared, controllers, reference, specs, seeds, keep, metrics_dt=None, *, fast, ref):
    """Runs ``idx`` on the SoA kernel (omniadapt.fast.soa): blocks of 16 runs in lock-step, over the threads.

    The metrics are the kernel's accumulator with or without ``keep``, so a run replayed alone gives the same
    metrics to the last bit; with ``keep`` the result also holds the series (its own .metrics() agrees to
    round-off)."""
    m, fp0, spec = len(idx), prepared[idx[0]].plan, specs[idx[0]]
    P = np.array([prepared[j].plan.P for j in idx])
    C = np.array([prepared[j].plan.C for j in idx])
    X = np.array([specs[j].x0 for j in idx])
    XC = np.array([controllers[j].initial_state() for j in idx], dtype=float).reshape(m, -1)
    bounds = _bounds(idx, specs, reference)
    rngs = [np.random.default_rng(seeds[j]) for j in idx] if spec.noise is not None else None
    n, Ts = spec.n_samples, spec.sample_time
    mstride = spec.stride if metrics_dt is None else row_stride(metrics_dt, spec.t_final, Ts)
    acc, codes, tstop, rows, series = soa.run(
        P, fp0.law, C, fp0.ref, fp0.R, X, XC, bounds, Ts, n, spec.stride, spec.plant_substeps, spec.u_max,
        spec.limits.state, spec.limits.voltage, SETTLE_TOL, n * Ts - FINAL_WINDOW, mstride=mstride,
        velocity_filter=spec.velocity_filter, noise=spec.noise, rngs=rngs, series=keep, nd=fp0.n_diag, fast=fast,
        ref_full=ref)
    out = []
    for i, j in enumerate(idx):
        status, message, t_div, t_lost = _row_result(acc[i], codes[i], tstop[i], bounds[i], spec.limits)
        res = None
        if keep:
            res = _kept_result(j, prepared, controllers, reference, specs, codes[i], tstop[i],
                               *(a[i, :rows[i]] for a in series))
        out.append(BatchRun(index=j, status=status, message=message, diverged_at=t_div,
                            metrics=_metrics_from_accumulator(acc[i], status, t_div, t_lost, spec.u_max),
                            result=res, kernel="soa_fast" if fast else "soa"))
    return out


def _continuous_chunk(idx, prepared, controllers, reference, specs, seeds, keep):
    """Runs ``idx`` on the compiled continuous loop, in parallel, STEPS_PER_CALL steps per call."""
    m, fp0, spec = len(idx), prepared[idx[0]].plan, specs[idx[0]]
    grid = spec.grid()
    P = np.array([prepared[j].plan.P for j in idx])
    C = np.array([prepared[j].plan.C for j in idx])
    Y = np.array([np.concatenate([specs[j].x0, controllers[j].initial_state()]) for j in idx], dtype=float)
    F, CARRY = np.zeros_like(Y), np.zeros((m, loops.N_CARRY))
    T, Z = np.zeros((m, len(grid) + 1)), np.zeros((m, len(grid) + 1, Y.shape[1]))
    codes, tstop = np.zeros(m, np.int64), np.zeros(m)
    u_lim = numba_backend.u_limit(spec.u_max)
    lim = spec.limits
    while True:
        fp0.loops.continuous_batch_chunk(P, fp0.ckind, C, fp0.rkind, fp0.R, Y, F, CARRY, spec.t_final, spec.rtol,
                                     spec.atol, grid, u_lim, lim.state, lim.voltage, lim.min_step,
                                     lim.steps_per_second, numba_backend.STEPS_PER_CALL, T, Z, codes, tstop)
        if np.all((codes != Stop.OK) | (CARRY[:, loops.K_T] >= spec.t_final)):
            break
    rows = CARRY[:, loops.K_ROWS].astype(np.int64)
    U, D = np.zeros((m, T.shape[1], fp0.n_wheels)), np.zeros((m, T.shape[1], fp0.n_diag))
    fp0.loops.outputs_on_rows_batch(fp0.ckind, C, fp0.rkind, fp0.R, T, Z, rows, U, D)
    out = []
    for i, j in enumerate(idx):
        r = rows[i]
        stats = {"rhs_evaluations": int(CARRY[i, loops.K_RHS]), "steps": int(CARRY[i, loops.K_STEPS])}
        if codes[i] == Stop.BIG_U:
            stats["peak_voltage"] = float(CARRY[i, loops.K_PEAK])
        raw = RawRun(t=T[i, :r], x=Z[i, :r, :6], xc=Z[i, :r, 6:], stop=Stop(int(codes[i])),
                     t_stop=None if codes[i] == Stop.OK else float(tstop[i]), u_cmd=U[i, :r],
                     diag=prepared[j].plan.diag_dict(D[i, :r]), stats=stats)
        res = assemble(prepared[j].plant, controllers[j], reference, specs[j], specs[j].record(), raw, "numba", "")
        out.append(BatchRun(index=j, status=res.status, message=res.message, diverged_at=res.diverged_at,
                            metrics=res.metrics(), result=res if keep else None))
    return out
