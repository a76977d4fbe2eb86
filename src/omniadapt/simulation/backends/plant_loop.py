"""The sampled loop for a plant without a compiled loop (e.g. ``MujocoPlant``), its controller on the compiled
kernel.

The plant is stepped from Python as in :func:`.numpy.run_sampled`, and this loop is that one line for line (the
same samples, recorded rows, noise draws, projection and stop order). Only the controller differs: one call of
its compiled kernel (:class:`omniadapt.fast.ControllerStep`, ~1 us) instead of a NumPy evaluation (~100 us), and
the reference is evaluated vectorised a chunk at a time. On MuJoCo's robot that takes a 60-s Section IV run
from 14 s to 6 s of CPU. ``SimResult.backend`` stays "numpy" (this is the NumPy path's loop) and
``backend_reason`` says that the controller ran compiled.
``tests/test_mujoco_plant.py`` checks it against the NumPy loop.
"""

from __future__ import annotations

import math

import numpy as np

from ..._interrupt import checkpoint
from ...controllers.base import project_state
from ...fast import ControllerStep
from ...fast.registry import controller_kernel, reference_kernel
from ...plants.analytic import AnalyticPlant
from ..raw import RawRun, split_diagnostics
from ..spec import RunSpec, draw_noise
from ..status import Stop
from .numpy import NOISE_CHUNK, _saturate, actuation_chain, divergence, sampled_raw, start_sensing


def plan(plant, controller, reference) -> tuple[ControllerStep | None, str]:
    """(ControllerStep, "") when the controller and reference have compiled kernels and the plant is not the
    analytic one (which has its own, fully compiled loop), else (None, why not)."""
    if isinstance(plant, AnalyticPlant):
        return None, "the analytic plant runs on the compiled loop"
    ckern, why = controller_kernel(controller)
    if ckern is None:
        return None, why
    rkern, why = reference_kernel(reference)
    if rkern is None or not hasattr(reference, "evaluate"):
        return None, why or f"reference {type(reference).__name__} has no vectorised evaluate"
    if ckern.diagnostics != type(controller).DIAGNOSTICS:
        return None, f"controller {type(controller).__name__}: its kernel writes other diagnostics"
    return ControllerStep(controller), ""


def run_sampled(step: ControllerStep, plant, controller, reference, spec: RunSpec, rng) -> RawRun:
    """:func:`.numpy.run_sampled` with ``step`` evaluating the controller."""
    limits, Ts, n, stride = spec.limits, spec.sample_time, spec.n_samples, spec.stride
    run = plant.start(spec.x0)
    xc = controller.initial_state().astype(float)
    n_d = sum(step.diagnostic_sizes)
    io_t, io_x, io_xc, io_ref, io_u, io_dxc, io_diag = step.io[:1], step.x, step.xc, step.ref, step.u, step.dxc, \
        step.diag
    rows_t, rows_x, rows_xc, rows_u, rows_d = [], [], [], [], []
    stop, t_stop, peak = Stop.OK, None, None
    noise = np.zeros((0, 6))
    refs = np.zeros((0, 9))
    vfilter = None if spec.velocity_filter is None else spec.velocity_filter.start(Ts)
    sensing = start_sensing(spec, plant, run, rng)
    drive, rows_ua = actuation_chain(plant, spec)
    for k in range(n + 1):
        checkpoint()
        c = k % NOISE_CHUNK
        if c == 0:
            m = min(NOISE_CHUNK, n + 1 - k)
            if spec.noise is not None:
                noise = draw_noise(spec.noise, rng, m)
            refs = np.hstack(reference.evaluate((k + np.arange(m)) * Ts))
            refs_ok = np.isfinite(refs).all(axis=1)
        t = k * Ts
        x = run.output()
        if not refs_ok[c]:
            stop, t_stop = Stop.NONFINITE_REF, t
            break
        io_ref[:] = refs[c]
        io_t[0] = t
        meas = x + noise[c] if len(noise) else x
        if vfilter is not None:  # only the measured velocity, as in numpy.run_sampled
            meas = np.concatenate([meas[:3], vfilter.update(meas[3:])])
        if sensing is not None:  # as in numpy.run_sampled
            meas = sensing.read(x, meas, run)
        io_x[:] = meas
        io_xc[:] = xc
        step.run()
        u = io_u.copy()
        reason = divergence(x, u, limits)
        u_applied = _saturate(u, spec.u_max) if drive is None else drive(u)
        if (k % stride == 0 or k == n or reason is not Stop.OK) and np.all(np.isfinite(u)):
            rows_t.append(t)
            rows_x.append(x)
            rows_xc.append(xc.copy())
            rows_u.append(u)
            rows_d.append(io_diag[:n_d].copy())
            if drive is not None:
                rows_ua.append(u_applied)
        if reason is not Stop.OK:
            stop, t_stop = reason, t
            peak = float(np.max(np.abs(u))) if reason is Stop.BIG_U else None
            break
        if k == n:
            break
        run.step(u_applied, Ts)
        xc = project_state(controller, xc + Ts * io_dxc)
        # max() of a NaN is NaN, which fails the comparison: one reduction checks finite and within the limit.
        if not (np.max(np.abs(run.output())) <= limits.state and math.isfinite(float(xc.sum()))):
            stop, t_stop = Stop.BAD_STATE, t + Ts
            break
    diag = split_diagnostics(np.array(rows_d).reshape(len(rows_t), n_d), step.diagnostic_names,
                             step.diagnostic_sizes)
    return sampled_raw(controller, run, rows_t, rows_x, rows_xc, rows_u, diag, stop, t_stop, peak, rows_ua)
