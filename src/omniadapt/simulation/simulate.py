"""Closed-loop simulation: continuous (plant and controller states integrated together) or sampled-data.

:func:`simulate` validates the request once (:mod:`.spec`), picks a backend (:mod:`.backends`), runs it, and
assembles the one immutable :class:`SimResult` from the backend's :class:`RawRun`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..controllers.feasibility import design_warnings
from ..fast.encode import geometry_refusal
from ..model import balanced_wheels
from ..plants import as_plant
from .actuation import Actuation
from .backends import numba as numba_backend
from .backends import numpy as numpy_backend
from .backends import plant_loop
from .lyapunov import lyapunov_series
from .metrics import FINAL_WINDOW, lost_track_at, off_track_at
from .raw import RawRun, as_rows
from .result import SimResult
from .sensing import SENSING_DEFAULTS, Sensing, as_sensing
from .spec import DEFAULT_ATOL, DEFAULT_RTOL, Budget, DivergenceLimits, RunSpec, check_plant, check_run, output_grid
from .status import Stop, lost_track_message, off_track_message

__all__ = ["DEFAULT_ATOL", "DEFAULT_RTOL", "Budget", "DivergenceLimits", "output_grid", "simulate"]


def simulate(
    plant,
    controller,
    reference,
    x0: np.ndarray,
    t_final: float,
    *,
    mode: str = "continuous",
    sample_time: float | None = None,
    method: str = "RK45",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    output_dt: float = 0.01,
    u_max: float | None = None,
    noise_std: tuple[Any, Any] | None = None,
    rng: np.random.Generator | None = None,
    plant_substeps: int = 1,
    velocity_filter: dict | None = None,
    sensing: Sensing | dict | None = None,
    limits: DivergenceLimits | None = None,
    budget: Budget | None = None,
    backend: str = "auto",
    actuation: Actuation | None = None,
) -> SimResult:
    """Simulate ``controller`` on ``plant`` tracking ``reference`` from ``x0`` for ``t_final`` s.

    Parameters
    ----------
    plant : Robot or Plant
        The true plant. A :class:`~omniadapt.Robot` is the analytic model of Section II; any object
        satisfying :class:`omniadapt.plants.Plant` (e.g. ``MujocoPlant``) runs in sampled mode, and in continuous
        mode too if it has ``rhs``. The controller never sees it.
    controller : Controller
        Any object satisfying ``omniadapt.controllers.Controller`` (``evaluate``, ``initial_state``,
        ``STATE_NAMES``, ``DIAGNOSTICS``).
    reference : callable
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``; see ``omniadapt.references``.
    x0 : (6,) ndarray
        Initial state [xi, xi_dot] [m, m, rad, m/s, m/s, rad/s].
    t_final : float
        Length of the run [s], > 0.
    mode : "continuous" or "sampled"
        continuous: plant and controller states integrated together by an adaptive solver (``method``, ``rtol``,
        ``atol``): SciPy's OdeSolver classes on the NumPy path; on the compiled path (RK45 only) a Dormand-Prince
        5(4) with SciPy's step-size control and dense output.
        sampled: the controller runs every ``sample_time`` s (default 1e-3) with zero-order hold; its states
        advance by forward Euler, xc_k+1 = xc_k + T dxc/dt(t_k) (then the controller's ``project_state``, if
        any); the analytic plant is integrated by classical RK4 with ``plant_substeps`` steps per sample.
    sample_time : float, optional
        Sampled mode only: the controller's sample period [s], <= ``t_final``; default 1e-3.
    method : str
        Continuous mode: the solver, one of "RK45", "DOP853", "RK23", "LSODA", "Radau", "BDF" (the compiled path
        runs "RK45" only).
    rtol, atol : float
        Continuous mode: the solver's relative and absolute tolerances, > 0 (defaults 1e-8 and 1e-10).
    output_dt : float
        Spacing of the output grid [s] (in sampled mode rounded to a whole number of samples).
    u_max : float, optional
        Voltage saturation ``|u_i| <= u_max`` applied to the plant (off by default, as in the paper).
    noise_std : (std_xi, std_xi_dot), optional
        Standard deviations (scalars or (3,)) of Gaussian measurement noise, drawn each sample from ``rng``
        (sampled mode only: white noise has no meaning inside an adaptive ODE solver).
    rng : numpy.random.Generator, optional
        Required with ``noise_std``.
    plant_substeps : int
        Sampled mode only: RK4 steps of the plant per sample, >= 1.
    velocity_filter : {"kind": "lowpass" | "alpha_beta", "cutoff": Hz}, optional
        Sampled mode only: filter the measured velocity before the controller sees it (see
        ``omniadapt.simulation.filters``). The recorded state is the plant's true state, never filtered.
    sensing : Sensing or dict, optional
        Sampled mode only: the sensing chain between plant and controller (encoders and odometry, a pose sensor,
        an IMU, an estimator, a delay; see ``omniadapt.simulation.sensing``), with ``rng`` when it draws noise.
        A run with only the pure delay (``delay_samples``) on runs on the compiled loop; one with any other
        element on takes the NumPy path (a plant stepped from Python keeps its controller on the compiled
        kernel), and ``backend_reason`` says so.
    limits : DivergenceLimits, optional
        When a run stops as diverged, or counts as having lost track (default: ``DivergenceLimits()``).
    budget : Budget, optional
        Resource limits checked before the run starts (default: ``Budget()``).
    backend : "auto", "numba" or "numpy"
        "numpy" is the readable reference; "numba" the compiled path (an error if it cannot run this
        combination); "auto" takes the compiled path when it supports the exact plant, controller and
        reference types, else the reference, and records why in ``backend_reason``.
    actuation : Actuation, optional
        Sampled mode only: the actuation chain between the command and the plant (command delay, PWM levels,
        dead zone; see ``omniadapt.simulation.actuation``). Off by default; it runs on the compiled loop and on
        the NumPy path alike. ``SimResult.u`` is then the voltage the plant received, ``u_cmd`` the controller's.

    Warns
    -----
    omniadapt.DesignWarning
        At the start, the errors and warnings of :func:`omniadapt.check_design` for this run (sampled mode: the
        sample-time checks; with ``u_max``: the voltage the reference needs), for the proposed law and the PID on
        a three-wheel plant; never the lambda_0 bound (see ``docs/design.md``). The result is the same with or
        without them.

    Returns
    -------
    SimResult
        With ``status`` "ok", "diverged" or "lost_track" (and ``diverged_at``, ``message``); what was computed up
        to a divergence is kept.
    """
    prep = prepare(plant, controller, reference, mode, method, plant_substeps, backend, sensing=sensing,
                   actuation=actuation)
    plant, fp, backend, reason = prep.plant, prep.plan, prep.backend, prep.reason
    spec = check_run(x0, t_final, mode=mode, sample_time=sample_time, method=method, rtol=rtol, atol=atol,
                     output_dt=output_dt, u_max=u_max, noise_std=noise_std, rng=rng, plant_substeps=plant_substeps,
                     limits=limits, budget=budget, numpy_path=fp is None, velocity_filter=velocity_filter,
                     sensing=sensing, actuation=actuation)
    rng_state = rng.bit_generator.state if rng is not None else None  # before any draw: it replays the run
    design_warnings(plant, controller, reference, sample_time=spec.sample_time if mode == "sampled" else None,
                    u_max=spec.u_max, horizon=spec.t_final)  # DesignWarning only: the run is unchanged
    if mode == "continuous" and not hasattr(plant, "rhs"):
        raise ValueError(f"plant {type(plant).__name__} has no right-hand side (rhs), so it runs only in "
                         "mode='sampled'")
    check_plant(plant, spec)
    step = None
    if fp is None and mode == "sampled" and backend == "numpy" and reason:
        # A plant without a compiled loop (MuJoCo's): step it from Python, the controller on its kernel.
        step, why = plant_loop.plan(plant, controller, reference)
        if step is not None:  # still the NumPy path's loop: the reason says what ran compiled
            reason = f"{reason}: stepped from Python, the controller on its compiled kernel"
    if step is not None:
        raw = plant_loop.run_sampled(step, plant, controller, reference, spec, rng)
    elif fp is not None:
        raw = (numba_backend.run_continuous(fp, plant, controller, spec) if mode == "continuous"
               else numba_backend.run_sampled(fp, plant, controller, spec, rng))
    else:
        raw = (numpy_backend.run_continuous(plant, controller, reference, spec) if mode == "continuous"
               else numpy_backend.run_sampled(plant, controller, reference, spec, rng))
    options = spec.record()
    if rng_state is not None:
        options["rng_state"] = rng_state
    return assemble(plant, controller, reference, spec, options, raw, backend, reason)


@dataclass(frozen=True)
class Prepared:
    """What :func:`prepare` decided for one run: the plant (a Robot made an AnalyticPlant), the compiled plan
    (None: the NumPy path), the backend's name and why the compiled path does not run it ("" when it does)."""

    plant: Any
    plan: Any
    backend: str
    reason: str


def prepare(plant, controller, reference, mode, method, plant_substeps, backend, memo=None, sensing=None,
            actuation=None) -> Prepared:
    """Check the objects of a run and pick the backend; ``memo`` as in
    :func:`omniadapt.simulation.backends.numba.plan`. A sensing chain with an element other than its pure delay
    keeps the run on the NumPy path (:func:`sensing_refusal`); the pure delay and the ``actuation`` chain run
    compiled."""
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend = {backend!r}: must be 'auto', 'numba' or 'numpy'")
    check_controller(controller)
    if not callable(reference):
        raise ValueError(f"reference = {reference!r}: must be callable, reference(t) -> (xi_d, xi_d_dot, "
                         "xi_d_ddot); see omniadapt.references")
    try:
        plant = as_plant(plant, plant_substeps)
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    if backend == "numpy":
        return Prepared(plant, None, "numpy", "")
    reason = sensing_refusal(sensing) if mode == "sampled" else ""
    if reason:
        if backend == "numba":
            raise ValueError(f"backend='numba' does not support this: {reason}; use backend='numpy' or 'auto'")
        return Prepared(plant, None, "numpy", reason)
    fp, reason = numba_backend.plan(plant, controller, reference, mode, method, memo)
    if fp is None and backend == "numba":
        raise ValueError(f"backend='numba' does not support this: {reason}; use backend='numpy' or 'auto'")
    return Prepared(plant, fp, "numba" if fp is not None else "numpy", reason)


def sensing_refusal(sensing) -> str:
    """Why the compiled sampled loops cannot run a run's sensing chain, "" when they can: they have its pure
    delay (``Sensing(delay_samples=d)`` with every other element off); encoders, a pose sensor, an IMU and the
    estimators run on the NumPy path only. (They have the whole actuation chain too: delay, PWM, dead zone,
    memoryless but for the delay.)

    Parameters
    ----------
    sensing : Sensing, dict or None
        The run's ``sensing`` option.

    Returns
    -------
    str
    """
    chain = as_sensing(sensing)
    if chain is None or not replace(chain, delay_samples=0).active:
        return ""
    on = [f"{k} = {v!r}" for k, v in chain.record().items() if k != "delay_samples" and v != SENSING_DEFAULTS[k]]
    return (f"the sensing chain with {', '.join(on)} runs on the NumPy path only (of the sensing chain, the "
            "compiled loops have the pure delay, delay_samples, alone)")


def compiled_serves(geometry, *, analytic: bool, wheel_inertia: bool, motor_circuit: bool, chains: bool,
                    any_wheels: bool = False) -> bool:
    """Whether the compiled loops can run every run of a kind, answered before any run is built (a campaign picks
    one backend for all of its runs): what :func:`prepare` finds for each of them, from what the runs may hold.

    Parameters
    ----------
    geometry : Geometry
        The robots' geometry (the same in every run).
    analytic : bool
        Whether the plant is the analytic model (any other plant is stepped from Python).
    wheel_inertia : bool
        Whether a run's robot may have wheel inertia I_w > 0: the compiled plant holds it on balanced wheels only.
    motor_circuit : bool
        Whether a run's motors may have a circuit (inductance, resistance): the compiled plant has no currents.
    chains : bool
        Whether a run may have a sensing element other than the pure measurement delay (encoders, a pose sensor,
        an IMU, an estimator: :func:`sensing_refusal`); the compiled loops have the pure delay and the whole
        actuation chain, so neither counts here.
    any_wheels : bool
        Whether the kind has a compiled form for any wheels and layout (``LawSpec.any_wheels``); else its compiled
        form holds three wheels in the form (9).

    Returns
    -------
    bool
    """
    if not analytic or motor_circuit or chains or (not any_wheels and geometry_refusal(geometry)):
        return False
    return not (wheel_inertia and not balanced_wheels(geometry))


def check_controller(controller) -> None:
    """A controller must satisfy the contract (omniadapt.controllers.Controller)."""
    missing = [name for name in ("evaluate", "initial_state", "STATE_NAMES", "DIAGNOSTICS")
               if not hasattr(controller, name)]
    if missing:
        raise ValueError(f"controller = {controller!r}: must satisfy omniadapt.controllers.Controller; missing "
                         f"{', '.join(missing)}")


def _reference_rows(reference, t: np.ndarray):
    if hasattr(reference, "evaluate"):
        return reference.evaluate(t)
    refs = [reference(ti) for ti in t]
    return tuple(np.array([r[i] for r in refs], dtype=float).reshape(-1, 3) for i in range(3))


def assemble(plant, controller, reference, spec: RunSpec, options: dict, raw: RawRun, backend: str,
             reason: str) -> SimResult:
    """Reference, voltages, diagnostics, status and V on the output grid, from what the backend recorded."""
    t, X, XC = raw.t, raw.x, raw.xc
    xi_d, xi_d_dot, xi_d_ddot = _reference_rows(reference, t)
    u_cmd, diags = raw.u_cmd, raw.diag
    if u_cmd is None:  # recompute the outputs at the recorded (true) states
        u_cmd, diags = [], {k: [] for k in type(controller).DIAGNOSTICS}
        with np.errstate(all="ignore"):
            for i, ti in enumerate(t):
                sig = controller.evaluate(ti, X[i], XC[i], (xi_d[i], xi_d_dot[i], xi_d_ddot[i]))
                u_cmd.append(sig.u)
                for key in diags:
                    diags[key].append(sig.diag[key])
    u_cmd = np.array(u_cmd, dtype=float).reshape(-1, plant.robot.n_wheels)
    diags = {k: as_rows(v, len(t)) for k, v in diags.items()}
    keep = None
    if raw.stop is not Stop.OK and len(t) and not np.all(np.isfinite(u_cmd[-1])):
        # Keep every row finite: a row recorded right at the singularity is dropped, never written as NaN.
        keep = np.all(np.isfinite(u_cmd), axis=1)
        t, X, XC, u_cmd = t[keep], X[keep], XC[keep], u_cmd[keep]
        xi_d, xi_d_dot, xi_d_ddot = xi_d[keep], xi_d_dot[keep], xi_d_ddot[keep]
        diags = {k: v[keep] for k, v in diags.items()}
    u = u_cmd if spec.u_max is None else np.clip(u_cmd, -spec.u_max, spec.u_max)
    if raw.u_applied is not None:  # an actuation chain shaped it: what the plant received
        u = raw.u_applied[keep] if keep is not None else raw.u_applied
    status, message, t_div = raw.stop.status, raw.stop.message(spec.limits, raw.stats.get("peak_voltage")), raw.t_stop
    failure = (raw.stats.get("plant") or {}).get("failure")
    if raw.stop is Stop.BAD_STATE and failure:  # the plant says why its state went bad (MuJoCo: it tipped over)
        message = f"{message}: {failure}"
    t_lost = None
    if raw.stop is Stop.OK:
        xi_d0 = _reference_rows(reference, np.array([0.0]))[0][0]
        bound = spec.limits.track_bound(spec.x0[:3] - xi_d0)
        e = X[:, :3] - xi_d
        t_lost = lost_track_at(t, e, bound)
        if t_lost is not None:
            status, message = "lost_track", lost_track_message(t_lost, bound)
        elif len(t):
            final = float(np.max(np.abs(e[t >= t[-1] - FINAL_WINDOW])))  # Metrics.final_error
            t_lost = off_track_at(final, t[0], t[-1], spec.limits.track)
            if t_lost is not None:
                status, message = "lost_track", off_track_message(final, spec.limits.track)
    robot = plant.robot
    V = lyapunov_series(robot, controller, X, XC, xi_d, xi_d_dot)
    return SimResult(t=t, x=X, xc=XC, u=u, u_cmd=u_cmd, xi_d=xi_d, xi_d_dot=xi_d_dot, xi_d_ddot=xi_d_ddot,
                     diagnostics=diags, V=V, status=status, message=message, diverged_at=t_div, robot=robot,
                     controller=controller, reference=reference, options=options, plant=plant,
                     stats=dict(raw.stats), backend=backend, backend_reason=reason, lost_track_at=t_lost)
