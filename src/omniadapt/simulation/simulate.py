"""Closed-loop simulation: continuous (plant and controller states integrated together) or sampled-data.

The reference path here is plain NumPy; :mod:`omniadapt.fast` provides compiled kernels for the same loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau

from .._checks import finite_scalar, positive_scalar, vector
from ..controllers import Controller
from ..controllers.base import project_state
from ..model import Robot, forward_dynamics
from .lyapunov import lyapunov_series
from .result import SimResult

SOLVERS = {"RK45": RK45, "DOP853": DOP853, "RK23": RK23, "LSODA": LSODA, "Radau": Radau, "BDF": BDF}

# Default tolerances of the continuous mode: the errors of interest reach ~1e-4 m inside the boundary layer, so
# rtol 1e-8 / atol 1e-10 keep integration error several orders below every plotted or reported quantity.
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10


@dataclass(frozen=True)
class DivergenceLimits:
    """When a run counts as diverged: a state or voltage beyond these, a non-finite value, a collapsed step
    size, or more solver steps than ``max_steps`` (a run that would otherwise crawl for minutes)."""

    state: float = 1e6
    voltage: float = 1e6
    min_step: float = 1e-10
    max_steps: int = 2_000_000


class _Diverged(Exception):
    def __init__(self, t: float, reason: str):
        super().__init__(reason)
        self.t, self.reason = t, reason


def _divergence(x: np.ndarray, u: np.ndarray, limits: DivergenceLimits) -> str | None:
    """Why (x, u) counts as diverged, or None."""
    if not np.all(np.isfinite(u)):
        return f"non-finite voltage u = {u.tolist()} (control singularity)"
    if np.max(np.abs(u)) > limits.voltage:
        return (f"voltage |u| = {np.max(np.abs(u)):.3g} V beyond {limits.voltage:g} V "
                "(control singularity or instability)")
    if not np.all(np.isfinite(x)):
        return "non-finite state"
    if np.max(np.abs(x)) > limits.state:
        return f"state magnitude {np.max(np.abs(x)):.3g} beyond {limits.state:g}"
    return None


def _check_finite(t: float, x: np.ndarray, u: np.ndarray, limits: DivergenceLimits) -> None:
    reason = _divergence(x, u, limits)
    if reason is not None:
        raise _Diverged(t, reason)


def simulate(
    robot: Robot,
    controller: Controller,
    reference,
    x0: np.ndarray,
    t_final: float,
    *,
    mode: str = "continuous",
    sample_time: float = 1e-3,
    method: str = "RK45",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    output_dt: float = 0.01,
    u_max: float | None = None,
    noise_std: tuple[Any, Any] | None = None,
    rng: np.random.Generator | None = None,
    plant_substeps: int = 1,
    limits: DivergenceLimits | None = None,
    backend: str = "auto",
    progress: bool = False,
) -> SimResult:
    """Simulate ``controller`` on the true plant ``robot`` tracking ``reference`` from ``x0`` for ``t_final`` s.

    Parameters
    ----------
    robot : Robot
        The true plant. The controller never sees it.
    controller : Controller
        Any of :mod:`omniadapt.controllers`.
    reference : callable
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``; see :mod:`omniadapt.references`.
    x0 : (6,)
        Initial state [xi, xi_dot].
    mode : "continuous" or "sampled"
        continuous: plant and controller states integrated together by an adaptive solver (``method``, ``rtol``,
        ``atol``): SciPy's OdeSolver classes on the NumPy path; on the fast path (RK45 only) a compiled
        Dormand-Prince 5(4) with SciPy's step-size control and dense output.
        sampled: the controller runs every ``sample_time`` s with zero-order hold; its states advance by forward
        Euler, xc_k+1 = xc_k + T dxc/dt(t_k) (followed by the controller's ``project_state``, if any); the
        plant is integrated by classical RK4 with ``plant_substeps`` steps per sample.
    output_dt : float
        Spacing of the output grid [s] (in sampled mode rounded to a whole number of samples).
    u_max : float, optional
        Voltage saturation |u_i| <= u_max applied to the plant (off by default, as in the paper).
    noise_std : (std_xi, std_xi_dot), optional
        Standard deviations (scalars or (3,)) of Gaussian measurement noise, drawn each sample from ``rng``
        (sampled mode only: white noise has no meaning inside an adaptive ODE solver).
    rng : numpy.random.Generator
        Required with ``noise_std``.
    limits : DivergenceLimits
        When to stop a run as diverged.
    backend : "auto", "numba" or "numpy"
        "numpy" is the readable reference implementation; "numba" the compiled fast path; "auto" takes the fast
        path when it supports the controller and reference, else the reference.

    Returns
    -------
    SimResult
        With ``status`` "ok" or "diverged" (and ``diverged_at``, ``message``); what was computed up to a
        divergence is kept.
    """
    x0, t_final, output_dt, u_max, noise, limits, options = check_options(
        robot, x0, t_final, mode=mode, sample_time=sample_time, method=method, rtol=rtol, atol=atol,
        output_dt=output_dt, u_max=u_max, noise_std=noise_std, rng=rng, plant_substeps=plant_substeps,
        limits=limits, backend=backend)

    fast = None
    if backend != "numpy":
        from .. import fast as fast_mod

        fast = fast_mod.plan(robot, controller, reference, method=method if mode == "continuous" else None)
        if fast is None and backend == "numba":
            raise ValueError("backend='numba' does not support this controller, reference or method; "
                             "use backend='numpy' or 'auto'")
    options["backend"] = "numba" if fast is not None else "numpy"

    if mode == "continuous":
        runner = fast.continuous if fast is not None else _run_continuous
        raw = runner(robot, controller, reference, x0, t_final, output_dt, u_max, limits, options)
    else:
        runner = fast.sampled if fast is not None else _run_sampled
        raw = runner(robot, controller, reference, x0, t_final, output_dt, u_max, noise, rng, limits, options)
    return assemble(robot, controller, reference, options, *raw)


def check_options(robot, x0, t_final, *, mode, sample_time, method, rtol, atol, output_dt, u_max, noise_std, rng,
                  plant_substeps, limits, backend):
    """Validate the arguments of :func:`simulate` (each failure a ValueError naming the argument); return
    (x0, t_final, output_dt, u_max, noise, limits, options) with the options dict that the result records."""
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r}: must be an omniadapt Robot (the true plant)")
    if robot.n_wheels != 3:
        raise ValueError(f"the simulator drives three-wheel robots (ERRATA 14), got {robot.n_wheels} wheels")
    x0 = vector("x0", x0, 6)
    if not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 = {x0.tolist()}: must be finite")
    t_final = positive_scalar("t_final", t_final)
    output_dt = positive_scalar("output_dt", output_dt)
    if mode not in ("continuous", "sampled"):
        raise ValueError(f"mode = {mode!r}: must be 'continuous' or 'sampled'")
    if u_max is not None:
        u_max = finite_scalar("u_max", u_max)
        if u_max <= 0.0:
            raise ValueError(f"u_max = {u_max!r}: must be > 0 (or None for no saturation)")
    noise = _noise(noise_std, rng, mode)
    limits = limits or DivergenceLimits()
    options: dict[str, Any] = {"mode": mode, "t_final": t_final, "output_dt": output_dt, "u_max": u_max,
                               "noise_std": None if noise is None else [noise[0].tolist(), noise[1].tolist()],
                               "x0": x0.tolist()}
    if rng is not None:
        options["rng_state"] = rng.bit_generator.state
    if mode == "continuous":
        if method not in SOLVERS:
            raise ValueError(f"method = {method!r}: must be one of {sorted(SOLVERS)}")
        rtol, atol = finite_scalar("rtol", rtol), finite_scalar("atol", atol)
        if rtol <= 0 or atol <= 0:
            raise ValueError("rtol and atol must be > 0")
        options.update(method=method, rtol=rtol, atol=atol)
    else:
        sample_time = finite_scalar("sample_time", sample_time)
        if sample_time <= 0.0 or sample_time > t_final:
            raise ValueError(f"sample_time = {sample_time!r}: must be > 0 and <= t_final")
        if int(plant_substeps) != plant_substeps or plant_substeps < 1:
            raise ValueError(f"plant_substeps = {plant_substeps!r}: must be a whole number >= 1")
        options.update(sample_time=sample_time, plant_substeps=int(plant_substeps))
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend = {backend!r}: must be 'auto', 'numba' or 'numpy'")
    return x0, t_final, output_dt, u_max, noise, limits, options


def _noise(noise_std, rng, mode):
    if noise_std is None:
        return None
    if mode != "sampled":
        raise ValueError("noise_std needs mode='sampled': measurement noise is drawn once per sample")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("noise_std needs rng = numpy.random.default_rng(seed), a seeded Generator")
    try:
        s_xi, s_xid = noise_std
    except (TypeError, ValueError):
        raise ValueError("noise_std must be a pair (std_xi, std_xi_dot)") from None
    out = []
    for name, s in (("noise_std[0]", s_xi), ("noise_std[1]", s_xid)):
        arr = np.broadcast_to(np.asarray(s, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name} = {arr.tolist()}: must be finite and >= 0")
        out.append(arr)
    return out[0], out[1]


def _saturate(u: np.ndarray, u_max: float | None) -> np.ndarray:
    return u if u_max is None else np.clip(u, -u_max, u_max)


def output_grid(t_final: float, dt: float) -> np.ndarray:
    """Multiples of ``dt`` up to and including ``t_final`` (to round-off)."""
    n = int(math.floor(t_final / dt + 1e-9))
    return np.arange(n + 1) * dt


def _run_continuous(robot, controller, reference, x0, t_final, output_dt, u_max, limits, options):
    n_c = controller.n_states
    z0 = np.concatenate([x0, controller.initial_state()])
    evals = [0]

    def rhs(t, z):
        evals[0] += 1
        x, xc = z[:6], z[6:]
        ref = reference(t)
        u = controller.output(t, x, xc, ref)
        _check_finite(t, x, u, limits)
        u = _saturate(u, u_max)
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot),
                               controller.state_derivative(t, x, xc, ref)])

    grid = output_grid(t_final, output_dt)
    solver_cls = SOLVERS[options["method"]]
    rows_t, rows_z = [0.0], [z0]
    k = 1
    status, message, t_div = "ok", "reached t_final", None
    solver = None
    try:
        solver = solver_cls(rhs, 0.0, z0, t_final, rtol=options["rtol"], atol=options["atol"])
        steps = 0
        while solver.status == "running":
            t_prev = solver.t
            msg = solver.step()
            steps += 1
            if solver.status == "failed":
                raise _Diverged(solver.t, f"solver failed: {msg}")
            if not np.all(np.isfinite(solver.y)) or np.max(np.abs(solver.y[:6])) > limits.state:
                raise _Diverged(solver.t, "state non-finite or beyond the state limit")
            dense = None
            while k < len(grid) and grid[k] <= solver.t + 1e-12:
                dense = dense or solver.dense_output()
                rows_t.append(grid[k])
                rows_z.append(dense(grid[k]))
                k += 1
            step = solver.t - t_prev
            if solver.status == "running" and step < limits.min_step:
                raise _Diverged(solver.t, f"step size collapsed to {step:.3g} s (stiff blow-up or singularity)")
            if steps >= limits.max_steps:
                raise _Diverged(solver.t, f"more than {limits.max_steps} solver steps")
    except _Diverged as exc:
        status, message, t_div = "diverged", exc.reason, float(exc.t)
        if solver is not None and solver.t > rows_t[-1]:  # keep the last accepted state: closest to the blow-up
            rows_t.append(float(solver.t))
            rows_z.append(solver.y.copy())
    options["rhs_evaluations"] = evals[0]
    Z = np.array(rows_z)
    return np.array(rows_t), Z[:, :6], Z[:, 6:6 + n_c], status, message, t_div


def _rk4_plant(robot, x, u, h, n):
    f = lambda y: np.concatenate([y[3:], forward_dynamics(y[:3], y[3:], u, robot)])
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def sample_plan(t_final: float, sample_time: float, output_dt: float) -> tuple[int, int]:
    """Number of samples and the output stride (samples per output row) of the sampled mode."""
    n = int(math.floor(t_final / sample_time + 1e-9))
    return n, max(1, int(round(output_dt / sample_time)))


def draw_noise(noise, rng, n: int) -> np.ndarray:
    """(n + 1, 6) measurement noise for samples 0..n, drawn in the same order by both backends."""
    if noise is None:
        return np.zeros((0, 6))
    return rng.standard_normal((n + 1, 6)) * np.concatenate(noise)


def _run_sampled(robot, controller, reference, x0, t_final, output_dt, u_max, noise, rng, limits, options):
    """Sample k at t_k = k T: measure, evaluate the controller, record (every stride-th sample and the last),
    hold u over [t_k, t_k+1] while RK4 integrates the plant, advance xc by forward Euler (then the controller's
    projection, if it has one)."""
    Ts, sub = options["sample_time"], options["plant_substeps"]
    n, stride = sample_plan(t_final, Ts, output_dt)
    noise_arr = draw_noise(noise, rng, n)
    x, xc = x0.copy(), controller.initial_state()
    rows_t, rows_x, rows_xc, rows_u, rows_d = [], [], [], [], []
    status, message, t_div = "ok", "reached t_final", None
    try:
        for k in range(n + 1):
            t = k * Ts
            meas = x + noise_arr[k] if len(noise_arr) else x
            ref = reference(t)
            with np.errstate(all="ignore"):
                u = controller.output(t, meas, xc, ref)
            reason = _divergence(x, u, limits)
            # Record every stride-th sample, the last, and the one that diverges (unless its u is not finite).
            if (k % stride == 0 or k == n or reason is not None) and np.all(np.isfinite(u)):
                rows_t.append(t)
                rows_x.append(x.copy())
                rows_xc.append(xc.copy())
                rows_u.append(u)
                rows_d.append(controller.diagnostics(t, meas, xc, ref))
            if reason is not None:
                raise _Diverged(t, reason)
            if k == n:
                break
            dxc = controller.state_derivative(t, meas, xc, ref)
            x = _rk4_plant(robot, x, _saturate(u, u_max), Ts / sub, sub)
            xc = project_state(controller, xc + Ts * dxc)
            if not (np.all(np.isfinite(x)) and np.max(np.abs(x)) <= limits.state and np.all(np.isfinite(xc))):
                raise _Diverged(t + Ts, "state non-finite or beyond the state limit")
    except _Diverged as exc:
        status, message, t_div = "diverged", exc.reason, float(exc.t)
    m = len(rows_t)
    diags = {key: np.array([d[key] for d in rows_d]).reshape(m, -1) for key in (rows_d[0] if rows_d else {})}
    return (np.array(rows_t), np.array(rows_x).reshape(m, 6), np.array(rows_xc).reshape(m, controller.n_states),
            status, message, t_div, np.array(rows_u).reshape(m, 3), diags)


def assemble(robot, controller, reference, options, t, X, XC, status, message, t_div, u_cmd=None,
             diags=None) -> SimResult:
    """Reference, voltages, diagnostics and V on the output grid, from the recorded states; ``u_cmd`` and
    ``diags`` when the runner recorded them (sampled mode: what was applied, from the measured state)."""
    if hasattr(reference, "evaluate"):
        xi_d, xi_d_dot, xi_d_ddot = reference.evaluate(t)
    else:
        refs = [reference(ti) for ti in t]
        xi_d, xi_d_dot, xi_d_ddot = (np.array([r[i] for r in refs]).reshape(-1, 3) for i in range(3))
    u_max = options["u_max"]
    if u_cmd is None:
        u_cmd, diags = [], {}
        with np.errstate(all="ignore"):
            for i, ti in enumerate(t):
                ref = (xi_d[i], xi_d_dot[i], xi_d_ddot[i])
                u_cmd.append(controller.output(ti, X[i], XC[i], ref))
                for key, val in controller.diagnostics(ti, X[i], XC[i], ref).items():
                    diags.setdefault(key, []).append(val)
    u_cmd = np.array(u_cmd, dtype=float).reshape(-1, 3)
    if status == "diverged" and len(t) and not np.all(np.isfinite(u_cmd[-1])):
        # Keep every row finite: a row recorded right at the singularity is dropped, never written as NaN.
        keep = np.all(np.isfinite(u_cmd), axis=1)
        t, X, XC, u_cmd = t[keep], X[keep], XC[keep], u_cmd[keep]
        xi_d, xi_d_dot, xi_d_ddot = xi_d[keep], xi_d_dot[keep], xi_d_ddot[keep]
        diags = {k: np.array(v)[keep] for k, v in diags.items()}
    diags = {k: np.array(v, dtype=float).reshape(len(t), 3) for k, v in diags.items()}  # all are 3-vectors
    u = _saturate(u_cmd, u_max)
    V = lyapunov_series(robot, controller, X, XC, xi_d, xi_d_dot)
    return SimResult(t=t, x=X, xc=XC, u=u, u_cmd=u_cmd, xi_d=xi_d, xi_d_dot=xi_d_dot, xi_d_ddot=xi_d_ddot,
                     diagnostics=diags, V=V, status=status, message=message, diverged_at=t_div, robot=robot,
                     controller=controller, reference=reference, options=options)
