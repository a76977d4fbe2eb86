"""Pack robots into the flat float arrays the plant kernel reads (kernels.ROBOT); controllers and references
are packed by the encoders their declarations name (omniadapt.lawspec; fast.registry.controller_params)."""

from __future__ import annotations

import numpy as np

from ..controllers.base import geometry_values
from ..model import Geometry, Physics, Robot, balanced_wheels
from ..model.kinematics import wheel_gram
from . import kernels as k


def compiled_plant_refusal(robot: Robot, rows: bool = False) -> str:
    """Why the compiled plant cannot run ``robot`` ("" if it can): its right-hand side has the form of (17),
    which holds the wheels' spin inertia only where H^T H is constant (balanced wheels). ``rows``: the plant in
    rows form (any N, any layout; the any-wheel laws' loops), else the form (9) of three wheels."""
    p, g = robot.physics, robot.geometry
    why = "" if rows else geometry_refusal(g)
    if why:
        return why
    if p.I_w and not balanced_wheels(g):
        return (f"I_w = {p.I_w:g} kg m^2 on unbalanced wheels ({_wheels_text(g)}): H^T H depends on theta there, "
                "which the compiled plant of (17) does not model")
    if p.has_inductance:  # the compiled plant's state is [xi, xi_dot]: the motor currents are not in it
        return (f"motor inductance (L/R = {max(p.electrical_time_constants):.3g} s) makes the currents states, "
                "which the compiled plant does not have (the NumPy plant does)")
    return ""


def geometry_refusal(geometry: object) -> str:
    """Why the compiled kernels cannot take ``geometry`` ("" if they can, or if it is no Geometry): they hold three
    wheels in the form (9), r, l and alpha."""
    if not isinstance(geometry, Geometry):
        return ""
    if geometry.layout is not None:
        return ("a general wheel layout (Geometry.from_wheels): the compiled kernels hold the rows of (9), from r, l "
                "and alpha")
    if geometry.n_wheels != 3:
        return f"{geometry.n_wheels} wheels: the compiled kernels hold three"
    return ""


def _wheels_text(g: Geometry) -> str:
    if g.layout is not None:
        return f"a layout of {g.n_wheels} wheels"
    return f"alpha = {tuple(round(a, 6) for a in g.alpha)}"


def _folded_physics(robot: Robot) -> Physics:
    """The physics without wheel inertia with the same M and V as ``robot`` (balanced wheels): H^T H =
    diag(w, w, w_theta) (diag(N/2, N/2, N l^2) in the form (9)) adds k = I_w / r^2 as m' = m + w k with
    m' d' = m d (the same offset terms of (17)) and J' + m' d'^2 = J + m d^2 + w_theta k."""
    p, g = robot.physics, robot.geometry
    if not p.I_w:
        return p
    k_w = p.I_w / g.r**2
    n = g.n_wheels
    if g.layout is None:
        w, w_theta = 0.5 * n, n * g.l**2
    else:
        W = wheel_gram(g)
        w, w_theta = float(W[0, 0]), float(W[2, 2])
    m = p.m + w * k_w
    d = p.m * p.d / m
    J = p.J + p.m * p.d**2 + w_theta * k_w - m * d**2
    return Physics(m=m, J=J, d=d, phi=p.phi, a=p.a, b=p.b)


def robot_params(robot: Robot, rows: bool = False) -> np.ndarray:
    """The ROBOT layout of ``robot``, I_w folded into m, d and J (balanced wheels; see compiled_plant_refusal);
    ``rows``: the rows form (kernels.ROWS, then a, b and H(0)) that the any-wheel laws' plant reads."""
    g = robot.geometry
    why = compiled_plant_refusal(robot, rows)
    if why:
        raise ValueError(f"the compiled plant cannot run this robot: {why}")
    p = _folded_physics(robot)
    if rows:
        head = k.ROWS.pack(m=p.m, J=p.J, d=p.d, phi=p.phi, r=g.r, cos_phi=float(np.cos(p.phi)),
                           sin_phi=float(np.sin(p.phi)), inv_r=1.0 / g.r, inv_m=1.0 / p.m, inv_J=1.0 / p.J,
                           n_wheels=float(g.n_wheels))
        return np.concatenate([head, p.a, p.b, g.body_rows().ravel()])
    return k.ROBOT.pack(m=p.m, J=p.J, d=p.d, phi=p.phi, a=p.a, b=p.b, alpha=g.alpha, **geometry_values(g),
                        cos_phi=float(np.cos(p.phi)), sin_phi=float(np.sin(p.phi)), inv_r=1.0 / g.r,
                        inv_m=1.0 / p.m, inv_J=1.0 / p.J)

