"""The readable reference implementation of both simulation modes, for any plant and controller that satisfy
the contracts (omniadapt.plants.base, omniadapt.controllers.base)."""

from __future__ import annotations

import numpy as np

from ..._interrupt import checkpoint
from ...controllers.base import n_states, project_state
from ..raw import RawRun, as_rows
from ..spec import RunSpec, draw_noise
from ..status import Stop

NOISE_CHUNK = 10_000  # samples of noise drawn at a time: memory stays bounded however long the run


class _Stopped(Exception):
    def __init__(self, t: float, stop: Stop, peak: float | None = None):
        super().__init__(stop.name)
        self.t, self.stop, self.peak = t, stop, peak


def divergence(x: np.ndarray, u: np.ndarray, limits) -> Stop:
    """Why (x, u) counts as diverged (Stop.OK if it does not), in the compiled loops' order."""
    if not np.all(np.isfinite(u)):
        return Stop.NONFINITE_U
    if np.max(np.abs(u)) > limits.voltage:
        return Stop.BIG_U
    if not np.all(np.abs(x) <= limits.state):
        return Stop.BAD_STATE
    return Stop.OK


def _reference(reference, t: float):
    ref = reference(t)
    if not all(np.all(np.isfinite(r)) for r in ref):
        raise _Stopped(t, Stop.NONFINITE_REF)
    return ref


def _saturate(u: np.ndarray, u_max: float | None) -> np.ndarray:
    return u if u_max is None else np.clip(u, -u_max, u_max)


def run_continuous(plant, controller, reference, spec: RunSpec) -> RawRun:
    """Plant and controller states integrated together by SciPy's ``spec.method``; outputs by dense output.

    z = [the plant's state, xc]: [xi, xi_dot], and whatever more the plant holds (``state_size``, e.g. the
    motor currents), which only the plant reads."""
    limits = spec.limits
    n_c = n_states(controller)
    n_p = getattr(plant, "state_size", 6)
    x0 = plant.initial_state(spec.x0) if n_p > 6 else spec.x0
    z0 = np.concatenate([x0, controller.initial_state()])
    evals = [0]

    def rhs(t, z):
        evals[0] += 1
        x, xc = z[:6], z[n_p:]
        if not np.all(np.abs(x) <= limits.state):  # a stage state gone bad: the plant blew up (as compiled)
            raise _Stopped(t, Stop.BAD_STATE)
        sig = controller.evaluate(t, x, xc, _reference(reference, t))
        stop = divergence(x, sig.u, limits)
        if stop is not Stop.OK:
            raise _Stopped(t, stop, float(np.max(np.abs(sig.u))) if stop is Stop.BIG_U else None)
        try:
            dx = plant.rhs(t, z[:n_p], _saturate(sig.u, spec.u_max))
        except np.linalg.LinAlgError:  # a mass matrix that overflowed to singular: the plant, not the input
            raise _Stopped(t, Stop.BAD_STATE) from None
        return np.concatenate([dx, sig.dxc])

    grid = spec.grid()
    rows_t, rows_z = [0.0], [z0]
    k, steps = 1, 0
    # LSODA and BDF start at order 1 with a step far below the problem's scale on stiff systems (the motor
    # currents: 1e-11 s) and grow it: a step under min_step counts as a collapse there only while it shrinks.
    # (Any method stuck at a tiny step still ends at DivergenceLimits.steps_per_second.)
    ramping, h_prev = spec.method in ("LSODA", "BDF"), 0.0
    stop, t_stop, peak = Stop.OK, None, None
    solver = None
    try:
        # Imported here: scipy.integrate loads scipy.optimize and its pybind11 modules (slow, and a Ctrl-C during
        # their import can crash the exit), which a sampled run does not need. spec.SOLVER_NAMES name its classes.
        import scipy.integrate

        solver = getattr(scipy.integrate, spec.method)(rhs, 0.0, z0, spec.t_final, rtol=spec.rtol, atol=spec.atol)
        while solver.status == "running":
            checkpoint()
            t_prev = solver.t
            solver.step()
            steps += 1
            if solver.status == "failed":
                raise _Stopped(solver.t, Stop.SOLVER_FAILED)
            if not np.all(np.isfinite(solver.y)) or np.max(np.abs(solver.y[:6])) > limits.state:
                raise _Stopped(solver.t, Stop.BAD_STATE)
            dense = None
            while k < len(grid) and grid[k] <= solver.t + 1e-12:
                dense = dense or solver.dense_output()
                rows_t.append(grid[k])
                rows_z.append(dense(grid[k]))
                k += 1
            h = solver.t - t_prev
            shrinking = not ramping or h < h_prev
            h_prev = h
            if solver.status == "running" and h < limits.min_step and shrinking:
                raise _Stopped(solver.t, Stop.SMALL_STEP)
            if steps > limits.steps_per_second * (solver.t + 1.0):
                raise _Stopped(solver.t, Stop.MAX_STEPS)
    except _Stopped as exc:
        stop, t_stop, peak = exc.stop, float(exc.t), exc.peak
        if solver is not None and solver.t > rows_t[-1]:  # keep the last accepted state: closest to the blow-up
            rows_t.append(float(solver.t))
            rows_z.append(solver.y.copy())
    Z = np.array(rows_z).reshape(len(rows_t), n_p + n_c)
    stats = {"rhs_evaluations": evals[0], "steps": steps}
    if peak is not None:
        stats["peak_voltage"] = peak
    return RawRun(t=np.array(rows_t), x=Z[:, :6], xc=Z[:, n_p:], stop=stop, t_stop=t_stop, stats=stats)


def run_sampled(plant, controller, reference, spec: RunSpec, rng) -> RawRun:
    """Sample k at t_k = k T: measure (true state + noise, then the velocity filter, then the sensing chain, if
    any: :mod:`omniadapt.simulation.sensing`), evaluate the
    controller, record (every stride-th sample, the last, and the one that diverges; the true state), hold u over
    [t_k, t_k+1] while the plant steps, advance xc by forward Euler (then the controller's projection, if it has
    one)."""
    limits, Ts, n, stride = spec.limits, spec.sample_time, spec.n_samples, spec.stride
    run = plant.start(spec.x0)
    xc = controller.initial_state()
    rows_t, rows_x, rows_xc, rows_u, rows_d = [], [], [], [], []
    stop, t_stop, peak = Stop.OK, None, None
    noise = np.zeros((0, 6))
    vfilter = None if spec.velocity_filter is None else spec.velocity_filter.start(Ts)
    sensing = start_sensing(spec, plant, run, rng)
    drive, rows_ua = actuation_chain(plant, spec)
    try:
        for k in range(n + 1):
            checkpoint()
            if spec.noise is not None and k % NOISE_CHUNK == 0:
                noise = draw_noise(spec.noise, rng, min(NOISE_CHUNK, n + 1 - k))
            t = k * Ts
            x = run.output()
            meas = x + noise[k % NOISE_CHUNK] if len(noise) else x
            if vfilter is not None:  # only the measured velocity; x stays the true state
                meas = np.concatenate([meas[:3], vfilter.update(meas[3:])])
            if sensing is not None:  # encoders, camera, IMU, estimator, delay: what the controller reads
                meas = sensing.read(x, meas, run)
            ref = _reference(reference, t)
            with np.errstate(all="ignore"):
                sig = controller.evaluate(t, meas, xc, ref)
            reason = divergence(x, sig.u, limits)
            u_applied = _saturate(sig.u, spec.u_max) if drive is None else drive(sig.u)
            if (k % stride == 0 or k == n or reason is not Stop.OK) and np.all(np.isfinite(sig.u)):
                rows_t.append(t)
                rows_x.append(x)
                rows_xc.append(xc.copy())
                rows_u.append(sig.u)
                rows_d.append(sig.diag)
                if drive is not None:
                    rows_ua.append(u_applied)
            if reason is not Stop.OK:
                raise _Stopped(t, reason, float(np.max(np.abs(sig.u))) if reason is Stop.BIG_U else None)
            if k == n:
                break
            try:
                run.step(u_applied, Ts)
            except np.linalg.LinAlgError:  # as in run_continuous: the plant blew up
                raise _Stopped(t + Ts, Stop.BAD_STATE) from None
            xc = project_state(controller, xc + Ts * sig.dxc)
            x_next = run.output()
            if not (np.all(np.abs(x_next) <= limits.state) and np.all(np.isfinite(xc))):
                raise _Stopped(t + Ts, Stop.BAD_STATE)
    except _Stopped as exc:
        stop, t_stop, peak = exc.stop, float(exc.t), exc.peak
    m = len(rows_t)
    diag = {key: as_rows([d[key] for d in rows_d], m) for key in type(controller).DIAGNOSTICS}
    return sampled_raw(controller, run, rows_t, rows_x, rows_xc, rows_u, diag, stop, t_stop, peak, rows_ua)


def start_sensing(spec: RunSpec, plant, run, rng):
    """The sensing chain's run (None without one): encoders need the plant run's ``wheel_angles()``."""
    if spec.sensing is None:
        return None
    if spec.sensing.encoder_cpr is not None and not hasattr(run, "wheel_angles"):
        raise ValueError(f"sensing.encoder_cpr: plant {type(plant).__name__} has no wheel angles to count "
                         "(its run has no wheel_angles()); drop the encoders")
    noise_var = np.zeros(6) if spec.noise is None else np.concatenate(spec.noise) ** 2
    return spec.sensing.start(plant.robot.geometry, spec.sample_time, noise_var, rng)


def actuation_chain(plant, spec: RunSpec):
    """(the run's actuation chain, its list of recorded applied voltages), or (None, None) with no chain on."""
    if spec.actuation is None:
        return None, None
    return spec.actuation.start(plant.robot.n_wheels, spec.u_max), []


def sampled_raw(controller, run, rows_t, rows_x, rows_xc, rows_u, diag, stop, t_stop, peak,
                rows_ua=None) -> RawRun:
    """The RawRun of a sampled loop over a PlantRun, from its recorded rows (diag: name -> (rows, 3 or N); rows_ua
    the applied voltages of an actuation chain, None without one)."""
    m = len(rows_t)
    stats = {"plant": run.summary()}
    if peak is not None:
        stats["peak_voltage"] = peak
    u_cmd = as_rows(rows_u, m)
    return RawRun(t=np.array(rows_t), x=np.array(rows_x).reshape(m, 6),
                  xc=np.array(rows_xc).reshape(m, n_states(controller)), stop=stop, t_stop=t_stop,
                  u_cmd=u_cmd, diag=diag, stats=stats,
                  u_applied=None if rows_ua is None else np.array(rows_ua, dtype=float).reshape(u_cmd.shape))
