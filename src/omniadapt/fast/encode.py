"""Pack robots, controllers and references into the flat float arrays the kernels read (layouts in kernels.py)."""

from __future__ import annotations

import functools

import numpy as np

from ..model import Geometry, Physics, Robot, balanced_wheels, parameter_vector
from . import kernels as k


def compiled_plant_refusal(robot: Robot) -> str:
    """Why the compiled plant cannot run ``robot`` ("" if it can): its right-hand side has the form of (17),
    which holds the wheels' spin inertia only where H^T H is constant (balanced wheels)."""
    p, g = robot.physics, robot.geometry
    why = geometry_refusal(g)
    if why:
        return why
    if p.I_w and not balanced_wheels(g):
        return (f"I_w = {p.I_w:g} kg m^2 on unbalanced wheels (alpha = {tuple(round(a, 6) for a in g.alpha)}): "
                "H^T H depends on theta there, which the compiled plant of (17) does not model")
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


def _folded_physics(robot: Robot) -> Physics:
    """The physics without wheel inertia with the same M and V as ``robot`` (balanced wheels): H^T H =
    diag(N/2, N/2, N l^2) adds k = I_w / r^2 as m' = m + (N/2) k with m' d' = m d (the same offset terms of (17))
    and J' + m' d'^2 = J + m d^2 + N l^2 k."""
    p, g = robot.physics, robot.geometry
    if not p.I_w:
        return p
    k_w = p.I_w / g.r**2
    n = g.n_wheels
    m = p.m + 0.5 * n * k_w
    d = p.m * p.d / m
    J = p.J + p.m * p.d**2 + n * g.l**2 * k_w - m * d**2
    return Physics(m=m, J=J, d=d, phi=p.phi, a=p.a, b=p.b)


def robot_params(robot: Robot) -> np.ndarray:
    """The ROBOT layout of ``robot``, I_w folded into m, d and J (balanced wheels; see compiled_plant_refusal)."""
    g = robot.geometry
    why = compiled_plant_refusal(robot)
    if why:
        raise ValueError(f"the compiled plant cannot run this robot: {why}")
    p = _folded_physics(robot)
    return k.ROBOT.pack(m=p.m, J=p.J, d=p.d, phi=p.phi, a=p.a, b=p.b, alpha=g.alpha, **_geometry(g),
                        cos_phi=float(np.cos(p.phi)), sin_phi=float(np.sin(p.phi)), inv_r=1.0 / g.r,
                        inv_m=1.0 / p.m, inv_J=1.0 / p.J)


def _geometry(g: Geometry) -> dict:
    return dict(_geometry_slots(g))


@functools.lru_cache(maxsize=64)  # a campaign's robots and controllers share one geometry
def _geometry_slots(g: Geometry) -> tuple:
    al = np.asarray(g.alpha)
    return ("r", g.r), ("l", g.l), ("cos_alpha", tuple(np.cos(al).tolist())), ("sin_alpha", tuple(np.sin(al).tolist()))


def _law_field(value, size: int) -> np.ndarray:
    """A field of an adaptive law as its slot: a bool as 0/1, bounds (lower, upper) flattened, absent bounds
    (None) as -inf then +inf."""
    if value is None:
        return np.concatenate([np.full(size // 2, -np.inf), np.full(size // 2, np.inf)])
    return np.asarray(value, dtype=float).ravel()


def adaptive_params(controller) -> np.ndarray:
    """The three adaptive laws: their gains, their own fields (robust options; a_min, -inf for the laws without
    one), the geometry."""
    g = controller.gains
    gains = {name: getattr(g, name) for name in k.ADAPTIVE.offsets if hasattr(g, name)}
    own = {name: _law_field(getattr(controller, name, -np.inf), k.ADAPTIVE.sizes[name])
           for name in k.ADAPTIVE.offsets if name not in gains and name not in k.GEOMETRY_NAMES}
    return k.ADAPTIVE.pack(**gains, **own, **_geometry(controller.geometry))


def oracle_refusal(controller) -> str:
    """Why the compiled oracle cannot run ``controller`` ("" if it can): its theta slot holds the seven
    parameters of (23), which carry the true I_w only on balanced wheels."""
    why = compiled_plant_refusal(controller.true_robot)
    return f"the oracle's true robot has {why}" if why else ""


def oracle_params(controller) -> np.ndarray:
    rob = controller.true_robot
    return k.ORACLE_LAYOUT.pack(Lam=controller.Lam, k_s=controller.k_s, theta=parameter_vector(rob),
                                a=rob.physics.a, **_geometry(rob.geometry))


def pid_params(c) -> np.ndarray:
    return k.PID_LAYOUT.pack(K_pose=c.K_pose, kp=c.kp, ki=c.ki, kd=c.kd, tau_d=c.tau_d, u_limit=c.u_limit,
                             k_aw=c.k_aw, **_geometry(c.geometry))


def circle_params(ref) -> np.ndarray:
    """Circle and RotatingCircle (a circle with a heading rate)."""
    return np.array([ref.radius, ref.omega, *ref.center, ref.phase, ref.heading,
                     getattr(ref, "heading_rate", 0.0)], dtype=float)


def figure_eight_params(ref) -> np.ndarray:
    return np.array([ref.amplitude, ref.omega, *ref.center, ref.heading], dtype=float)


def quintic_params(ref) -> np.ndarray:
    return np.array([*ref.start, *ref.goal, ref.duration, ref.t0], dtype=float)


def spline_params(ref) -> np.ndarray:
    c = np.ascontiguousarray(ref._spline.c)  # (4, K-1, 3), scipy CubicSpline.c
    return np.concatenate([[len(ref.times)], ref.times, c.ravel()])


def controller_params(controller) -> tuple[int, np.ndarray] | None:
    """(kind, flat parameters) for a controller whose exact type has a kernel, else None."""
    from .registry import controller_kernel

    kern, _ = controller_kernel(controller)
    return None if kern is None else (kern.kind, kern.encode(controller))


def reference_params(reference) -> tuple[int, np.ndarray] | None:
    """(kind, flat parameters) for a reference whose exact type has a kernel, else None."""
    from .registry import reference_kernel

    kern, _ = reference_kernel(reference)
    return None if kern is None else (kern.kind, kern.encode(reference))


def __getattr__(name: str):
    if name == "DIAGNOSTICS":  # kind -> diagnostic names, as ControllerStep reads them
        from .registry import CONTROLLER_KERNELS

        return {kern.kind: kern.diagnostics for kern in CONTROLLER_KERNELS.values()}
    raise AttributeError(name)
