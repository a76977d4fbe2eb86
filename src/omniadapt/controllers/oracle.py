"""The full-knowledge baseline: computed torque with the true theta and a. The one controller that reads the
true robot, and its name says so."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import positive_scalar, spd_matrix
from ..model import Robot, parameter_vector
from ..model.kinematics import wheel_matrix_inverse
from .base import Reference, require_geometry, tracking


@dataclass(frozen=True, eq=False)
class ComputedTorqueOracle:
    """u = -r I_a^-1 H^-T (k_s S + Y theta) with the true theta and a, so that in closed loop (23) becomes
    M S_dot + (V + k_s I) S = 0: the best that full knowledge buys. No controller states.
    """

    true_robot: Robot
    Lam: np.ndarray
    k_s: float

    def __post_init__(self) -> None:
        if not isinstance(self.true_robot, Robot):
            raise TypeError("ComputedTorqueOracle needs the true robot (an omniadapt Robot) as true_robot")
        require_geometry(type(self).__name__, self.true_robot.geometry)
        object.__setattr__(self, "Lam", spd_matrix("Lam", self.Lam, 3))
        object.__setattr__(self, "k_s", positive_scalar("k_s", self.k_s))

    @property
    def n_states(self) -> int:
        return 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def _signals(self, x: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        geom = self.true_robot.geometry
        tr = tracking(x, ref, self.Lam, geom)
        w = self.k_s * tr.S + tr.Y @ parameter_vector(self.true_robot)
        u = -geom.r * (wheel_matrix_inverse(float(np.asarray(x)[2]), geom).T @ w) / np.asarray(
            self.true_robot.physics.a)
        return {"S": tr.S, "HS": tr.HS, "w": w, "u": u}

    def output(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        return self._signals(x, ref)["u"]

    def state_derivative(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        return np.zeros(0)

    def diagnostics(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        s = self._signals(x, ref)
        return {k: s[k] for k in ("S", "HS", "w")}
