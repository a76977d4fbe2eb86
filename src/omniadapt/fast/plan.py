"""Run the simulation loops of omniadapt.simulation on the Numba kernels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..simulation.simulate import draw_noise, output_grid, sample_plan
from . import kernels as k
from .encode import DIAGNOSTICS, controller_params, reference_params, robot_params

REASONS = {
    k.NONFINITE_U: "non-finite voltage (control singularity)",
    k.BIG_U: "voltage beyond the divergence limit (control singularity or instability)",
    k.BAD_STATE: "state non-finite or beyond the state limit",
    k.SMALL_STEP: "step size collapsed (stiff blow-up or singularity)",
    k.MAX_STEPS: "too many solver steps",
}


def _diag_dict(ckind: int, D: np.ndarray) -> dict[str, np.ndarray]:
    return {name: D[:, 3 * i:3 * i + 3] for i, name in enumerate(DIAGNOSTICS[ckind])}


def _status(code: int, limits) -> tuple[str, str]:
    if code == k.OK:
        return "ok", "reached t_final"
    reason = REASONS[code]
    if code == k.BIG_U:
        reason = f"voltage beyond {limits.voltage:g} V (control singularity or instability)"
    return "diverged", reason


@dataclass(frozen=True)
class FastPlan:
    """Encoded robot, controller and reference, ready for the kernels."""

    P: np.ndarray
    ckind: int
    C: np.ndarray
    rkind: int
    R: np.ndarray

    @property
    def n_diag(self) -> int:
        return 3 * len(DIAGNOSTICS[self.ckind])

    def continuous(self, robot, controller, reference, x0, t_final, output_dt, u_max, limits, options):
        grid = output_grid(t_final, output_dt)
        z0 = np.concatenate([x0, controller.initial_state()])
        n = len(grid) + 1  # room for the last accepted state of a diverged run
        T, Z = np.zeros(n), np.zeros((n, len(z0)))
        rows, code, t_div, n_rhs = k.run_continuous(
            self.P, self.ckind, self.C, self.rkind, self.R, z0, t_final, options["rtol"], options["atol"], grid,
            -1.0 if u_max is None else u_max, limits.state, limits.voltage, limits.min_step, limits.max_steps, T, Z)
        options["rhs_evaluations"] = int(n_rhs)
        U = np.zeros((rows, 3))
        D = np.zeros((rows, self.n_diag))
        k.outputs_on_rows(self.ckind, self.C, self.rkind, self.R, T[:rows], Z[:rows], rows, U, D)
        status, message = _status(code, limits)
        return (T[:rows], Z[:rows, :6], Z[:rows, 6:], status, message, None if code == k.OK else float(t_div),
                U, _diag_dict(self.ckind, D))

    def sampled(self, robot, controller, reference, x0, t_final, output_dt, u_max, noise, rng, limits, options):
        Ts, sub = options["sample_time"], options["plant_substeps"]
        n, stride = sample_plan(t_final, Ts, output_dt)
        n_rows = n // stride + 3  # strided rows, the last sample, a divergence row
        xc0 = controller.initial_state()
        T, X = np.zeros(n_rows), np.zeros((n_rows, 6))
        XC, U, D = np.zeros((n_rows, len(xc0))), np.zeros((n_rows, 3)), np.zeros((n_rows, self.n_diag))
        noise_arr = draw_noise(noise, rng, n)
        rows, code, t_div = k.run_sampled(
            self.P, self.ckind, self.C, self.rkind, self.R, x0, xc0, Ts, n, stride, sub,
            -1.0 if u_max is None else u_max, noise_arr, limits.state, limits.voltage, T, X, XC, U, D)
        status, message = _status(code, limits)
        return (T[:rows], X[:rows], XC[:rows], status, message, None if code == k.OK else float(t_div), U[:rows],
                _diag_dict(self.ckind, D[:rows]))


def plan(robot, controller, reference, method: str | None = None) -> FastPlan | None:
    """A FastPlan if the fast path supports this combination (continuous mode: method 'RK45' only)."""
    if method is not None and method != "RK45":
        return None
    c = controller_params(controller)
    r = reference_params(reference)
    if c is None or r is None:
        return None
    return FastPlan(P=robot_params(robot), ckind=c[0], C=c[1], rkind=r[0], R=r[1])
