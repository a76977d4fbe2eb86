"""Flatten robots, controllers and references into the float arrays the kernels read (layouts in kernels.py)."""

from __future__ import annotations

import numpy as np

from ..controllers import (
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
)
from ..model import Geometry, Robot, parameter_vector
from ..references import Circle, FigureEight, QuinticMove, RotatingCircle, WaypointSpline
from . import kernels as k

#: Diagnostics written by the kernels, in the order of each controller's ``diagnostics()``.
DIAGNOSTICS = {
    k.SF: ("S", "HS", "w", "rho_bar", "u_a", "u_r"),
    k.PURE: ("S", "HS", "w", "z"),
    k.CE: ("S", "HS", "w"),
    k.ORACLE: ("S", "HS", "w"),
    k.PID: ("omega_c", "e_w", "u_pid"),
}


def robot_params(robot: Robot) -> np.ndarray:
    p, g = robot.physics, robot.geometry
    al = np.asarray(g.alpha)
    return np.array([p.m, p.J, p.d, p.phi, *p.a, *p.b, g.r, g.l, *al, *np.cos(al), *np.sin(al), np.cos(p.phi),
                     np.sin(p.phi), 1.0 / g.r, 1.0 / p.m, 1.0 / p.J], dtype=float)


def _geometry(g: Geometry) -> list[float]:
    al = np.asarray(g.alpha)
    return [g.r, g.l, *np.cos(al), *np.sin(al)]


def controller_params(controller) -> tuple[int, np.ndarray] | None:
    """(kind, flat parameters) for a supported controller, else None."""
    if isinstance(controller, (SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive)):
        g = controller.gains
        kind = {SingularityFreeAdaptive: k.SF, PureAdaptiveLinearizing: k.PURE,
                CertaintyEquivalenceAdaptive: k.CE}[type(controller)]
        a_min = getattr(controller, "a_min", 0.0)
        flat = [*g.Lam.ravel(), g.k_s, g.delta, g.lam0, g.eps, *g.Gamma_a.ravel(), *g.Gamma_theta.ravel(), a_min,
                *_geometry(controller.geometry)]
        return kind, np.array(flat, dtype=float)
    if isinstance(controller, ComputedTorqueOracle):
        rob = controller.true_robot
        flat = [*controller.Lam.ravel(), controller.k_s, *parameter_vector(rob), *rob.physics.a,
                *_geometry(rob.geometry)]
        return k.ORACLE, np.array(flat, dtype=float)
    if isinstance(controller, InverseKinematicsPID):
        c = controller
        flat = [*c.K_pose, c.kp, c.ki, c.kd, c.tau_d, c.u_limit, c.k_aw, *_geometry(c.geometry)]
        return k.PID, np.array(flat, dtype=float)
    return None


def reference_params(reference) -> tuple[int, np.ndarray] | None:
    """(kind, flat parameters) for a supported reference, else None (e.g. a user's own callable)."""
    if isinstance(reference, Circle):  # RotatingCircle is a Circle with a heading rate
        rate = reference.heading_rate if isinstance(reference, RotatingCircle) else 0.0
        return k.REF_CIRCLE, np.array([reference.radius, reference.omega, *reference.center, reference.phase,
                                       reference.heading, rate], dtype=float)
    if isinstance(reference, FigureEight):
        return k.REF_EIGHT, np.array([reference.amplitude, reference.omega, *reference.center, reference.heading])
    if isinstance(reference, QuinticMove):
        return k.REF_QUINTIC, np.array([*reference.start, *reference.goal, reference.duration, reference.t0])
    if isinstance(reference, WaypointSpline):
        c = np.ascontiguousarray(reference._spline.c)  # (4, K-1, 3)
        return k.REF_SPLINE, np.concatenate([[len(reference.times)], reference.times, c.ravel()])
    return None
