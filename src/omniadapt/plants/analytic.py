"""The analytic plant: the model of Section II, (8)-(20), integrated by classical RK4 within a sample."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model import Robot, forward_dynamics, inductive_dynamics

_RK4_WEIGHTS = np.array([1.0, 2.0, 2.0, 1.0])


@dataclass(frozen=True)
class AnalyticPlant:
    """The rigid, no-slip robot of (8)-(20); ``substeps`` RK4 steps per sample in sampled mode.

    ``simulate(robot, ...)`` means ``simulate(AnalyticPlant(robot, plant_substeps), ...)``.

    Parameters
    ----------
    robot : Robot
        The true robot, any number N >= 3 of wheels, any layout (``Geometry.from_wheels``).
    substeps : int
        RK4 steps per sample, a whole number >= 1 (with motor inductance at least ``electrical_substeps``).
    """

    robot: Robot
    substeps: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise ValueError(f"AnalyticPlant needs an omniadapt Robot, got {type(self.robot).__name__}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"plant_substeps = {self.substeps!r}: must be a whole number >= 1")

    @property
    def state_size(self) -> int:
        """Entries of the plant's state: [xi, xi_dot], and the N motor currents i when the motors have
        inductance."""
        return 6 + (self.robot.n_wheels if self.robot.physics.has_inductance else 0)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The plant's state (``state_size``,) at [xi, xi_dot] = ``x0``: the currents start at 0 A."""
        return np.concatenate([np.asarray(x0, dtype=float), np.zeros(self.state_size - 6)])

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """d/dt of the plant's state: [xi, xi_dot] of (20) with the motors (18)-(19), or, with inductance,
        [xi, xi_dot, i] with the currents' ODE (model.inductive_dynamics)."""
        if self.robot.physics.has_inductance:
            return inductive_dynamics(x, u, self.robot)
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, self.robot)])

    def start(self, x0: np.ndarray) -> _AnalyticRun:
        return _AnalyticRun(self, self.initial_state(x0))

    def steps_per_sample(self, sample_time: float) -> int:
        """RK4 steps a sample of ``sample_time`` takes: ``substeps``, and with inductance at least
        :func:`electrical_substeps` (what a run's budget is checked against before it starts)."""
        if not self.robot.physics.has_inductance:
            return self.substeps
        return max(self.substeps, electrical_substeps(self.robot, sample_time))


class _AnalyticRun:
    def __init__(self, plant: AnalyticPlant, x0: np.ndarray) -> None:
        self.plant, self.x = plant, x0
        self.phi: np.ndarray | None = None  # wheel angles, integrated once wheel_angles() has been asked for
        g = plant.robot.geometry
        self._rows = None if g.layout is None else g.body_rows()  # a general layout's H(0), read every RK4 step

    def output(self) -> np.ndarray:
        return self.x[:6].copy()

    def currents(self) -> np.ndarray:
        """The motor currents now [A], shape (N,) (motors with inductance; else empty)."""
        return self.x[6:].copy()

    def wheel_angles(self) -> np.ndarray:
        """The wheel angles [rad] (N,) since the first call (0 then): (8) integrated by the same RK4 stages as
        the state (the rigid plant does not slip)."""
        if self.phi is None:
            self.phi = np.zeros(self.plant.robot.n_wheels)
        return self.phi.copy()

    def _wheel_speeds(self, Y: np.ndarray) -> np.ndarray:
        """omega = H(theta) xi_dot / r of (8) at each row of the states Y (m, 6): (m, N). Rows of the form (9)
        from r, l and alpha; those of a general layout are H(0)'s turned by theta (model.wheel_matrix)."""
        g = self.plant.robot.geometry
        if g.layout is None:
            ang = Y[:, 2:3] + np.asarray(g.alpha)
            return (np.sin(ang) * Y[:, 3:4] - np.cos(ang) * Y[:, 4:5] - g.l * Y[:, 5:6]) / g.r
        K = self._rows
        c, s = np.cos(Y[:, 2:3]), np.sin(Y[:, 2:3])
        hx, hy = c * K[:, 0] - s * K[:, 1], s * K[:, 0] + c * K[:, 1]
        return (hx * Y[:, 3:4] + hy * Y[:, 4:5] + K[:, 2] * Y[:, 5:6]) / g.r

    def step(self, u: np.ndarray, dt: float) -> None:
        n = self.plant.steps_per_sample(dt)
        h, x, f = dt / n, self.x, lambda y: self.plant.rhs(0.0, y, u)
        for _ in range(n):
            k1 = f(x)
            x2 = x + 0.5 * h * k1
            k2 = f(x2)
            x3 = x + 0.5 * h * k2
            k3 = f(x3)
            x4 = x + h * k3
            k4 = f(x4)
            if self.phi is not None:
                self.phi = self.phi + (h / 6.0) * (_RK4_WEIGHTS @ self._wheel_speeds(np.array([x, x2, x3, x4])))
            x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        self.x = x

    def summary(self) -> dict[str, Any]:
        return {}


def electrical_substeps(robot: Robot, dt: float) -> int:
    """The fewest RK4 steps over ``dt`` that keep each step within the shortest electrical time constant L/R.

    RK4 is unstable on a mode faster than 2.8 steps (its stability bound on the negative real axis), and the
    currents' mode decays with L/R, often well below a millisecond sample: the plant takes at least this many
    steps per sample (``plant_substeps`` more if asked), so the run is stable and the current resolved.

    Parameters
    ----------
    robot : Robot
        The true robot, with inductance.
    dt : float
        The sample period [s].

    Returns
    -------
    int
        ceil(dt / min L_i/R_i) over the motors with L_i > 0 (1 without any).
    """
    taus = [tau for tau in robot.physics.electrical_time_constants if tau > 0.0]
    if not taus:
        return 1
    ratio = min(dt / min(taus), sys.float_info.max)  # not inf for a subnormal L/R: the run's budget refuses it
    return max(1, math.ceil(ratio - 1e-9))
