"""The early-design baseline of ref. [3]: inverse kinematics plus one PID per wheel on the speed error."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._checks import describe, finite_scalar, finite_tuple, float_array, to_float
from ..lawspec import LawSpec, Layout
from ..model import Geometry
from ..model.kinematics import wheel_matrix
from ..registry import register_controller
from .base import GEOMETRY_SLOTS, ControllerViews, Reference, Signals, body_rows_slot, require_geometry

_KEYS = {"K_pose": "matrix", "kp": "number", "ki": "number", "kd": "number", "tau_d": "number",
         "u_limit": "number", "k_aw": "number"}


def _build(cls, params: dict, robot):
    """Scenario builder: K_pose may be one number or three."""
    params = dict(params)
    if "K_pose" in params:
        K = params["K_pose"]
        if not (isinstance(K, (int, float)) or (isinstance(K, list) and len(K) == 3)):
            raise ValueError(f"K_pose = {describe(K)}: must be a number or a list of 3 numbers")
        params["K_pose"] = tuple(np.broadcast_to(float_array("K_pose", K), (3,)).tolist())
    return cls(geometry=robot.geometry, **params)

def pid_state_names(n_wheels: int) -> tuple[str, ...]:
    """The states of the wheel PIDs: integral_1..N, then rate_filter_1..N.

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    tuple of str
    """
    return (*(f"integral_{i}" for i in range(1, n_wheels + 1)), *(f"rate_filter_{i}" for i in range(1, n_wheels + 1)))



def pid_layout() -> Layout:
    """The compiled PID's flat parameters: its fields, then the geometry."""
    return Layout(("K_pose", 3), ("kp", 1), ("ki", 1), ("kd", 1), ("tau_d", 1), ("u_limit", 1), ("k_aw", 1),
                  *GEOMETRY_SLOTS)


#: Its compiled form: controllers/pid_kernels.py (scalar form only: the SoA kernel does not run it).
LAW = LawSpec("pid", "omniadapt.controllers.pid_kernels", law="pid", encode="encode", params=pid_layout)


def pid_layout_n(n_wheels: int) -> Layout:
    """The flat parameters of the N-wheel compiled PID: its fields and r, then H(0) (N x 3).

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    Layout
    """
    return Layout(("K_pose", 3), ("kp", 1), ("ki", 1), ("kd", 1), ("tau_d", 1), ("u_limit", 1), ("k_aw", 1), ("r", 1),
                  body_rows_slot(n_wheels))


#: ... and for N wheels and any layout: controllers/n_wheel_kernels.py, pid_n.
LAW_N = LawSpec("pid_n", "omniadapt.controllers.n_wheel_kernels", law="pid_n", encode="encode_pid_n",
                params=pid_layout_n, any_wheels=True, wheel_diagnostics=("omega_c", "e_w", "u_pid"))


@register_controller("pid", keys=_KEYS, build=_build, kernel=(LAW, LAW_N), order=4)
@dataclass(frozen=True)
class InverseKinematicsPID(ControllerViews):
    """Kinematic outer loop, PID inner loops, no dynamic model.

    1. Body-velocity command from the pose error: xi_dot_c = xi_d_dot - K_pose (xi - xi_d).
    2. Wheel speed commands from (8): omega_c = H(theta) xi_dot_c / r; measured omega = H(theta) xi_dot / r.
    3. Per wheel, on e_w = omega_c - omega: u_pid = kp e_w + ki I + kd (e_w - f)/tau_d, where f is e_w
       through a first-order filter (tau_d) so the derivative needs no acceleration measurement.
    4. u = clip(u_pid, -u_limit, u_limit); anti-windup by back-calculation: I_dot = e_w + k_aw (u - u_pid).

    Controller state xc = [I (N), f (N)], one integrator and one filter per wheel.

    Parameters
    ----------
    geometry : Geometry
        The known geometry (r, l, wheel angles) of a robot with N >= 3 wheels; a full Robot is refused.
    K_pose : float or tuple of 3 float
        Pose-error gain of step 1 [1/s], each > 0.
    kp : float
        Proportional gain on the wheel speed error [V s/rad], >= 0.
    ki : float
        Integral gain [V/rad], >= 0.
    kd : float
        Derivative gain [V s^2/rad], >= 0.
    tau_d : float
        Time constant of the derivative's filter [s], > 0.
    u_limit : float
        Voltage limit of step 4 [V], > 0; inf never clips.
    k_aw : float
        Back-calculation anti-windup gain [rad/(V s)], >= 0.
    """

    geometry: Geometry
    K_pose: tuple[float, float, float] = (2.0, 2.0, 2.0)
    kp: float = 6.0
    ki: float = 20.0
    kd: float = 0.0
    tau_d: float = 0.01
    u_limit: float = 24.0
    k_aw: float = 1.0
    STATE_NAMES: ClassVar[tuple[str, ...]] = pid_state_names(3)
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ("omega_c", "e_w", "u_pid")

    def __post_init__(self) -> None:
        require_geometry(type(self).__name__, self.geometry, any_wheels=True)
        n = self.geometry.n_wheels
        if n != 3:  # the class's names are the paper's three wheels
            object.__setattr__(self, "STATE_NAMES", pid_state_names(n))
        K_arr = float_array("K_pose", self.K_pose)
        if K_arr.shape not in ((), (3,)):
            raise ValueError(f"K_pose has shape {K_arr.shape}: must be a number or 3 numbers")
        K = finite_tuple("K_pose", np.broadcast_to(K_arr, (3,)).tolist())
        if min(K) <= 0.0:
            raise ValueError(f"K_pose = {K}: every entry must be > 0")
        object.__setattr__(self, "K_pose", K)
        for name in ("kp", "ki", "kd", "k_aw"):
            value = finite_scalar(name, getattr(self, name))
            if value < 0.0:
                raise ValueError(f"{name} = {value!r}: must be >= 0")
            object.__setattr__(self, name, value)
        for name in ("tau_d", "u_limit"):
            value = to_float(name, getattr(self, name))  # inf is allowed: u_limit = inf never clips
            if not value > 0.0:
                raise ValueError(f"{name} = {value!r}: must be > 0")
            object.__setattr__(self, name, value)

    @classmethod
    def example(cls):
        """An instance for tests that run every registered kind: Section IV's geometry, a derivative term."""
        from ..model import paper_robot

        return cls(paper_robot().geometry, kd=0.3)

    def initial_state(self) -> np.ndarray:
        return np.zeros(2 * self.geometry.n_wheels)

    def _signals(self, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        x, xc = np.asarray(x, dtype=float), np.asarray(xc, dtype=float)
        xi_d, xi_d_dot, _ = (np.asarray(v, dtype=float) for v in ref)
        e = x[:3] - xi_d
        H = wheel_matrix(x[2], self.geometry)
        omega_c = H @ (xi_d_dot - np.asarray(self.K_pose) * e) / self.geometry.r  # (8)
        e_w = omega_c - H @ x[3:] / self.geometry.r
        n = self.geometry.n_wheels
        integ, filt = xc[:n], xc[n:]
        u_pid = self.kp * e_w + self.ki * integ + self.kd * (e_w - filt) / self.tau_d
        u = np.clip(u_pid, -self.u_limit, self.u_limit)
        return {"e": e, "omega_c": omega_c, "e_w": e_w, "u_pid": u_pid, "u": u,
                "integ_dot": e_w + self.k_aw * (u - u_pid), "filt_dot": (e_w - filt) / self.tau_d}

    def evaluate(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> Signals:
        s = self._signals(x, xc, ref)
        return Signals(u=s["u"], dxc=np.concatenate([s["integ_dot"], s["filt_dot"]]),
                       diag={k: s[k] for k in self.DIAGNOSTICS})
