"""Many closed-loop runs in one call, in parallel over the cores (Numba ``prange``), for campaigns."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..model import Robot
from .metrics import Metrics, compute_metrics
from .simulate import DivergenceLimits, assemble, check_options, draw_noise, output_grid, sample_plan


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch: its status, the time it diverged, its metrics, and its SimResult if kept."""

    index: int
    status: str
    message: str
    diverged_at: float | None
    metrics: Metrics
    result: Any = None


@dataclass(frozen=True)
class BatchResult:
    """The runs of :func:`simulate_batch`, in input order."""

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


FINAL_WINDOW, SETTLE_TOL = 10.0, 0.01  # the defaults of compute_metrics


def _metrics_from_row(row: np.ndarray, status: str, t_div: float | None) -> Metrics:
    """A Metrics from the kernel's metrics_on_rows layout."""
    return Metrics(status=status, diverged_at=t_div, rms_error=tuple(map(float, row[0:3])),
                   max_error=tuple(map(float, row[3:6])), final_error=float(row[13]),
                   final_error_axes=tuple(map(float, row[6:9])),
                   settling_time=None if np.isnan(row[9]) else float(row[9]), control_energy=float(row[10]),
                   max_abs_voltage=float(row[11]), total_variation=float(row[12]))


def _broadcast(name: str, value, n: int) -> list:
    if isinstance(value, (list, tuple)) and not (name == "x0s" and np.ndim(value) == 1):
        if len(value) != n:
            raise ValueError(f"{name} has {len(value)} entries, expected {n} (one per run) or a single value")
        return list(value)
    return [value] * n


def simulate_batch(
    robots: Robot | Sequence[Robot],
    controllers,
    reference,
    x0s,
    t_final: float,
    *,
    n_runs: int | None = None,
    mode: str = "sampled",
    sample_time: float = 1e-3,
    output_dt: float = 0.01,
    u_max: float | None = None,
    noise_std=None,
    seed: int | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    plant_substeps: int = 1,
    limits: DivergenceLimits | None = None,
    keep_results: bool = False,
    chunk: int = 64,
) -> BatchResult:
    """Run many closed loops (different true robots, initial states, gains, noise seeds) in parallel.

    Parameters
    ----------
    robots, controllers : one, or a sequence with one per run
        All controllers must be of one kind (one compiled loop serves the batch); gains and geometry may differ.
    x0s : (6,) or (n_runs, 6)
    n_runs : int, optional
        Needed only when every other argument is a single value.
    noise_std, seed : as in :func:`simulate`; run j draws its noise from ``SeedSequence(seed).spawn(n)[j]``.
    keep_results : bool
        Also return each run's full :class:`SimResult` (memory: ~0.3 kB per output row).
    chunk : int
        Runs computed per parallel call: bounds the memory held at once.

    Other arguments are those of :func:`simulate`. Each run gets the metrics of :meth:`SimResult.metrics`.
    """
    from ..fast import kernels as k
    from ..fast.encode import controller_params, reference_params, robot_params
    from ..fast.plan import DIAGNOSTICS, _status, plan

    X0 = np.asarray(x0s, dtype=float)
    sizes = [len(v) for v in (robots, controllers) if isinstance(v, (list, tuple))]
    if X0.ndim == 2:
        sizes.append(len(X0))
    n = n_runs if n_runs is not None else (sizes[0] if sizes else None)
    if n is None:
        raise ValueError("give n_runs, or one of robots, controllers, x0s per run")
    if any(s != n for s in sizes):
        raise ValueError(f"per-run arguments disagree on the number of runs: {sizes} (n_runs = {n})")
    robots = _broadcast("robots", robots, n)
    controllers = _broadcast("controllers", controllers, n)
    X0 = np.broadcast_to(X0, (n, 6)).copy() if X0.shape in ((6,), (1, 6), (n, 6)) else None
    if X0 is None:
        raise ValueError(f"x0s must have shape (6,) or ({n}, 6), got {np.shape(x0s)}")
    limits = limits or DivergenceLimits()
    kinds = {type(c) for c in controllers}
    if len(kinds) != 1:
        raise ValueError(f"one controller kind per batch, got {sorted(t.__name__ for t in kinds)}")
    if plan(robots[0], controllers[0], reference) is None:
        raise ValueError("simulate_batch needs a controller and reference the fast path supports")
    # simulate's own checks, per run (they are cheap); the placeholder rng only lets the noise options pass,
    # the runs draw from their own SeedSequence streams below.
    probe_rng = np.random.default_rng(0) if noise_std is not None else None
    for j in range(n):
        _, _, _, _, noise, limits, _ = check_options(
            robots[j], X0[j], t_final, mode=mode, sample_time=sample_time, method="RK45", rtol=rtol, atol=atol,
            output_dt=output_dt, u_max=u_max, noise_std=noise_std, rng=probe_rng, plant_substeps=plant_substeps,
            limits=limits, backend="numba")
    if noise is not None and seed is None:
        raise ValueError("noise_std needs seed = <int>: each run draws from SeedSequence(seed).spawn(n_runs)")
    seeds = np.random.SeedSequence(seed).spawn(n) if noise is not None else [None] * n

    P_all = np.array([robot_params(r) for r in robots])
    enc = [controller_params(c) for c in controllers]
    ckind = enc[0][0]
    C_all = np.array([e[1] for e in enc])
    rkind, R = reference_params(reference)
    XC0 = np.array([c.initial_state() for c in controllers]).reshape(n, -1)
    nc, nd = XC0.shape[1], 3 * len(DIAGNOSTICS[ckind])
    u_lim = -1.0 if u_max is None else float(u_max)
    options = dict(mode=mode, t_final=t_final, output_dt=output_dt, u_max=u_max, noise_std=noise_std, seed=seed,
                   backend="numba", x0=None)
    if mode == "sampled":
        n_s, stride = sample_plan(t_final, sample_time, output_dt)
        rows_max = n_s // stride + 3
        options.update(sample_time=sample_time, plant_substeps=plant_substeps)
    else:
        grid = output_grid(t_final, output_dt)
        rows_max = len(grid) + 1
        options.update(method="RK45", rtol=rtol, atol=atol)

    runs: list[BatchRun] = []
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        m = hi - lo
        rows, codes, tdiv = np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m)
        noise_all = None
        if mode == "sampled":
            noise_all = (np.stack([draw_noise(noise, np.random.default_rng(seeds[j]), n_s) for j in range(lo, hi)])
                         if noise is not None else np.zeros((m, 0, 6)))
        if mode == "sampled" and not keep_results:
            # Metrics computed inside the parallel loop: nothing per row crosses back to Python.
            M = np.zeros((m, k.N_METRICS))
            k.run_sampled_batch_metrics(P_all[lo:hi], ckind, C_all[lo:hi], rkind, R, X0[lo:hi], XC0[lo:hi],
                                        sample_time, n_s, stride, plant_substeps, u_lim, noise_all, limits.state,
                                        limits.voltage, FINAL_WINDOW, SETTLE_TOL, M, codes, tdiv, rows_max, nd)
            for j in range(m):
                status, message = _status(int(codes[j]), limits)
                t_div = None if codes[j] == k.OK else float(tdiv[j])
                runs.append(BatchRun(index=lo + j, status=status, message=message, diverged_at=t_div,
                                     metrics=_metrics_from_row(M[j], status, t_div)))
            continue
        T, X = np.zeros((m, rows_max)), np.zeros((m, rows_max, 6))
        XC, U, D = np.zeros((m, rows_max, nc)), np.zeros((m, rows_max, 3)), np.zeros((m, rows_max, nd))
        if mode == "sampled":
            k.run_sampled_batch(P_all[lo:hi], ckind, C_all[lo:hi], rkind, R, X0[lo:hi], XC0[lo:hi], sample_time,
                                n_s, stride, plant_substeps, u_lim, noise_all, limits.state, limits.voltage, T, X,
                                XC, U, D, rows, codes, tdiv)
        else:
            Z0 = np.concatenate([X0[lo:hi], XC0[lo:hi]], axis=1)
            Z = np.zeros((m, rows_max, 6 + nc))
            k.run_continuous_batch(P_all[lo:hi], ckind, C_all[lo:hi], rkind, R, Z0, t_final, rtol, atol, grid,
                                   u_lim, limits.state, limits.voltage, limits.min_step, limits.max_steps, T, Z, U,
                                   D, rows, codes, tdiv)
            X, XC = Z[:, :, :6], Z[:, :, 6:]
        for j in range(m):
            r = int(rows[j])
            status, message = _status(int(codes[j]), limits)
            t_div = None if codes[j] == k.OK else float(tdiv[j])
            t = T[j, :r]
            diags = {name: D[j, :r, 3 * i:3 * i + 3] for i, name in enumerate(DIAGNOSTICS[ckind])}
            idx = lo + j
            if keep_results:
                opts = dict(options, x0=X0[idx].tolist())
                res = assemble(robots[idx], controllers[idx], reference, opts, t, X[j, :r], XC[j, :r], status,
                               message, t_div, U[j, :r], diags)
                metrics = res.metrics()
            else:
                res = None
                xi_d = reference.evaluate(t)[0]
                u = U[j, :r] if u_max is None else np.clip(U[j, :r], -u_max, u_max)
                metrics = compute_metrics(SimpleNamespace(t=t, e=X[j, :r, :3] - xi_d, u=u, status=status,
                                                          diverged_at=t_div))
            runs.append(BatchRun(index=idx, status=status, message=message, diverged_at=t_div, metrics=metrics,
                                 result=res))
    return BatchResult(runs=tuple(runs), options=options)
