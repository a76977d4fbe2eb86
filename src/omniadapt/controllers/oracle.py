"""The full-knowledge baseline: computed torque with the true theta and a. The one controller that reads the
true robot, and its name says so."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._checks import positive_scalar, spd_matrix
from ..lawspec import LawSpec, Layout
from ..model import Robot, balanced_wheels, parameter_vector, wheel_inertia_column
from ..model.kinematics import wheel_matrix_inverse
from ..registry import register_controller
from .base import GEOMETRY_SLOTS, ControllerViews, Reference, Signals, body_rows_slot, require_geometry, tracking


def _build(cls, params: dict, robot: Robot):
    """Scenario builder: the oracle reads the scenario's true robot (its one deliberate exception)."""
    return cls(true_robot=robot, Lam=params.get("Lam", 2.0), k_s=params.get("k_s", 2.0))


def oracle_layout() -> Layout:
    """The compiled oracle's flat parameters: its gains, the seven parameters theta of (23) and the motor
    constants a of the true robot, the geometry."""
    return Layout(("Lam", 9), ("k_s", 1), ("theta", 7), ("a", 3), *GEOMETRY_SLOTS)


#: Its compiled form: controllers/oracle_kernels.py.
LAW = LawSpec("oracle", "omniadapt.controllers.oracle_kernels", law="oracle", encode="encode", params=oracle_layout,
              refusal="refusal", lane="oracle_lane", derived="derived", n_derived=4)


def oracle_layout_n(n_wheels: int) -> Layout:
    """The flat parameters of the N-wheel compiled oracle: Lam, k_s and r, then the 4 + N parameters theta of
    (23) (I_w folded in, balanced wheels), the N motor constants a and H(0) (N x 3) of the true robot.

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    Layout
    """
    n = int(n_wheels)
    return Layout(("Lam", 9), ("k_s", 1), ("r", 1), ("theta", 4 + n), ("a", n), body_rows_slot(n))


#: ... and for N wheels and any layout: controllers/n_wheel_kernels.py, oracle_n (scalar form only).
LAW_N = LawSpec("oracle_n", "omniadapt.controllers.n_wheel_kernels", law="oracle_n", encode="encode_oracle_n",
                params=oracle_layout_n, refusal="refusal_oracle_n", any_wheels=True,
                wheel_diagnostics=("HS",))


@register_controller("oracle", keys={"Lam": "matrix", "k_s": "number"}, build=_build, kernel=(LAW, LAW_N),
                     order=3)
@dataclass(frozen=True, eq=False)
class ComputedTorqueOracle(ControllerViews):
    """u = -r I_a^-1 H^-T (k_s S + Y theta) with the true theta and a, so that in closed loop (23) becomes
    M S_dot + (V + k_s I) S = 0: the best that full knowledge buys. No controller states. For N > 3 wheels H^-T
    is the least-squares allocation (H^T)^+ (H^T (H^T)^+ = I, so the closed loop is the same).

    The true wheel inertia I_w is known too: folded into theta on balanced wheels (``parameter_vector``), and on
    other layouts added as I_w times its regressor column (``wheel_inertia_column``), so that (23) still closes
    exactly.

    Parameters
    ----------
    true_robot : Robot
        The true robot (N >= 3 wheels), physics included: the one controller allowed to read it.
    Lam : float, (3,) or (3, 3) ndarray
        Sliding-surface gain Lambda of (22) [1/s], symmetric positive definite.
    k_s : float
        Feedback gain k_s of (28), > 0.
    """

    true_robot: Robot
    Lam: np.ndarray
    k_s: float
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ("S", "HS", "w")

    def __post_init__(self) -> None:
        if not isinstance(self.true_robot, Robot):
            raise TypeError("ComputedTorqueOracle needs the true robot (an omniadapt Robot) as true_robot")
        require_geometry(type(self).__name__, self.true_robot.geometry, any_wheels=True)
        object.__setattr__(self, "Lam", spd_matrix("Lam", self.Lam, 3))
        object.__setattr__(self, "k_s", positive_scalar("k_s", self.k_s))

    @classmethod
    def example(cls):
        """An instance for tests that run every registered kind: Section IV's robot, a diagonal Lambda."""
        from ..model import paper_robot

        return cls(true_robot=paper_robot(), Lam=np.array([2.0, 1.0, 3.0]), k_s=2.0)

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def _signals(self, x: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        geom = self.true_robot.geometry
        tr = tracking(x, ref, self.Lam, geom)
        p = self.true_robot.physics
        if p.I_w and not balanced_wheels(geom):  # (24) with the I_w column
            theta = parameter_vector(self.true_robot, wheel_inertia=True)
            x = np.asarray(x, dtype=float)
            w = (self.k_s * tr.S + tr.Y @ theta[:-1]
                 + p.I_w * wheel_inertia_column(x[:3], x[3:], tr.psi, tr.psi_dot, geom))
        else:
            w = self.k_s * tr.S + tr.Y @ parameter_vector(self.true_robot)
        u = (
            -geom.r
            * (wheel_matrix_inverse(float(np.asarray(x)[2]), geom).T @ w)
            / np.asarray(self.true_robot.physics.a)
        )
        return {"S": tr.S, "HS": tr.HS, "w": w, "u": u}

    def evaluate(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> Signals:
        s = self._signals(x, ref)
        return Signals(u=s["u"], dxc=np.zeros(0), diag={k: s[k] for k in self.DIAGNOSTICS})
