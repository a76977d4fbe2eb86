"""What every controller shares: the reference triple, the tracking signals (21)-(24) and the interface.

A controller is a frozen object built from what a real controller knows (geometry, gains, initial estimates).
It is evaluated as pure functions of (t, x, xc, ref):

- ``x = [xi, xi_dot]``, shape (6,): the measured state;
- ``xc``, shape (n_states,): the controller's own states (adaptive estimates, integrators);
- ``ref = (xi_d, xi_d_dot, xi_d_ddot)``: the reference and its derivatives at t.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..model import Geometry
from ..model.kinematics import wheel_matrix
from ..model.regressor import regressor

#: What a controller reads of the reference at time t: (xi_d, xi_d_dot, xi_d_ddot), each of shape (3,) (21).
Reference = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Signals:
    """Everything a controller computes at one instant, computed once: the voltages u (N,) [V], one per wheel, the
    state derivative dxc (n_states,) and the diagnostics (each a vector, (3,) or (N,), keys in the order of
    ``DIAGNOSTICS``)."""

    u: np.ndarray
    dxc: np.ndarray
    diag: dict[str, np.ndarray]


@runtime_checkable
class Controller(Protocol):
    """The controller contract used by the simulator: what a user-written controller implements.

    ``STATE_NAMES`` and ``DIAGNOSTICS`` are class attributes (an N-wheel law refines ``STATE_NAMES`` on the
    instance, to its N: read them from the object); CSV headers, ``SimResult.theta_hat``/``a_hat``
    and the Lyapunov function read them, never a shape. ``project_state(xc)`` is optional (the discrete
    projection after the sampled mode's Euler step).

    Parameters
    ----------
    *args, **kwargs
        None: a Protocol is not instantiated. Write a class with these attributes and methods (subclassing this
        Protocol is optional); ``isinstance(obj, Controller)`` checks that an object has them.
    """

    STATE_NAMES: tuple[str, ...]
    DIAGNOSTICS: tuple[str, ...]

    def initial_state(self) -> np.ndarray: ...

    def evaluate(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> Signals: ...


class ControllerViews:
    """``n_states``, ``output``, ``state_derivative`` and ``diagnostics`` as thin views on ``evaluate``."""

    STATE_NAMES: tuple[str, ...] = ()
    DIAGNOSTICS: tuple[str, ...] = ()

    @property
    def n_states(self) -> int:
        return len(self.STATE_NAMES)

    def output(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """Wheel voltages u, shape (N,) [V]."""
        return self.evaluate(t, x, xc, ref).u

    def state_derivative(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """d/dt of the controller state, shape (n_states,)."""
        return self.evaluate(t, x, xc, ref).dxc

    def diagnostics(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        """The internal signals named in ``DIAGNOSTICS`` (each a vector, (3,) or (N,))."""
        return self.evaluate(t, x, xc, ref).diag


def n_states(controller) -> int:
    """The number of controller states, from the contract's ``STATE_NAMES``."""
    return len(controller.STATE_NAMES)


def state_index(controller, prefix: str) -> list[int]:
    """Indices of the states whose names start with ``prefix`` (e.g. "theta_hat_")."""
    return [i for i, name in enumerate(controller.STATE_NAMES) if name.startswith(prefix)]


def project_state(controller: Controller, xc: np.ndarray) -> np.ndarray:
    """Apply a controller's projection after a discrete state update (``project_state`` if it defines one)."""
    project = getattr(controller, "project_state", None)
    return xc if project is None else project(xc)


@dataclass(frozen=True)
class Tracking:
    """Tracking signals at one instant: e (21), S (22), psi and psi_dot (23), H(theta), H S and Y (24).

    Parameters
    ----------
    e : (3,) ndarray
        Tracking error xi - xi_d of (21) [m, m, rad].
    e_dot : (3,) ndarray
        Its rate xi_dot - xi_d_dot [m/s, m/s, rad/s].
    S : (3,) ndarray
        Sliding variable e_dot + Lam e of (22).
    psi : (3,) ndarray
        -xi_d_dot + Lam e of (23), so that S = xi_dot + psi.
    psi_dot : (3,) ndarray
        Its derivative -xi_d_ddot + Lam e_dot.
    H : (N, 3) ndarray
        The wheel matrix H(theta) of (9).
    HS : (N,) ndarray
        H S.
    Y : (3, 4 + N) ndarray
        The regressor of (24) (ERRATA 5).
    """

    e: np.ndarray
    e_dot: np.ndarray
    S: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    H: np.ndarray
    HS: np.ndarray
    Y: np.ndarray


def tracking(x: np.ndarray, ref: Reference, Lam: np.ndarray, geometry: Geometry) -> Tracking:
    """Compute the signals of (21)-(24) from the measured state and the reference.

    Parameters
    ----------
    x : (6,) ndarray
        Measured state [xi, xi_dot].
    ref : tuple of 3 (3,) ndarray
        The reference (xi_d, xi_d_dot, xi_d_ddot) at this instant.
    Lam : (3, 3) ndarray
        Sliding-surface gain Lambda of (22) [1/s].
    geometry : Geometry
        The known geometry.

    Returns
    -------
    Tracking

    Raises
    ------
    ValueError
        If ``x`` does not have shape (6,).
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (6,):
        raise ValueError(f"x must have shape (6,) = [xi, xi_dot], got {x.shape}")
    xi, xi_dot = x[:3], x[3:]
    xi_d, xi_d_dot, xi_d_ddot = (np.asarray(r, dtype=float) for r in ref)
    e = xi - xi_d  # (21)
    e_dot = xi_dot - xi_d_dot
    S = e_dot + Lam @ e  # (22)
    psi = -xi_d_dot + Lam @ e  # (23): S = xi_dot + psi
    psi_dot = -xi_d_ddot + Lam @ e_dot
    H = wheel_matrix(xi[2], geometry)
    Y = regressor(xi, xi_dot, psi, psi_dot, geometry)  # (24), ERRATA 5
    return Tracking(e=e, e_dot=e_dot, S=S, psi=psi, psi_dot=psi_dot, H=H, HS=H @ S, Y=Y)


def require_geometry(owner: str, geometry: object, *, any_wheels: bool = False) -> Geometry:
    """Controllers are built from the known geometry only; a full Robot (with its true physics) is refused.

    Parameters
    ----------
    owner : str
        The controller's class name, for the messages.
    geometry : Geometry
        The known geometry it is built from.
    any_wheels : bool
        Whether the law is defined for N >= 3 wheels; False: exactly 3 (the paper's pairing of S_i with wheel i,
        ERRATA 14), and another N is refused with a pointer to the N-wheel law.

    Returns
    -------
    Geometry
    """
    if not isinstance(geometry, Geometry):
        raise TypeError(
            f"{owner} takes the known geometry (omniadapt.model.Geometry), got {type(geometry).__name__}: "
            "pass robot.geometry -- a controller must not see the true m, J, d, phi, a, b"
        )
    if not any_wheels and geometry.n_wheels != 3:
        raise ValueError(
            f"{owner} pairs S_i with wheel i and is defined for exactly 3 wheels (ERRATA 14), "
            f"got {geometry.n_wheels}: use SingularityFreeN (kind 'proposed_n'), the singularity-free law for N wheels"
        )
    return geometry


def controller_wheels(controller: object) -> int | None:
    """The number of wheels a controller is built for (its ``geometry``, or the oracle's ``true_robot``), or None.

    Parameters
    ----------
    controller : Controller
        Any controller.

    Returns
    -------
    int or None
        None if it carries no geometry.
    """
    geometry = getattr(controller, "geometry", None)
    if geometry is None:
        geometry = getattr(getattr(controller, "true_robot", None), "geometry", None)
    return geometry.n_wheels if isinstance(geometry, Geometry) else None


#: The slots of what a controller knows of the geometry, at the end of every compiled law's parameters:
#: r, l and cos/sin of the wheel angles alpha_i (so that one sin and one cos of theta give every angle).
GEOMETRY_SLOTS = (("r", 1), ("l", 1), ("cos_alpha", 3), ("sin_alpha", 3))


def geometry_values(geometry: Geometry) -> dict:
    """The GEOMETRY_SLOTS of ``geometry``, for Layout.pack."""
    return dict(_geometry_values(geometry))


@functools.lru_cache(maxsize=64)  # a campaign's robots and controllers share one geometry
def _geometry_values(g: Geometry) -> tuple:
    al = np.asarray(g.alpha)
    return ("r", g.r), ("l", g.l), ("cos_alpha", tuple(np.cos(al).tolist())), ("sin_alpha", tuple(np.sin(al).tolist()))


def body_rows_slot(n_wheels: int) -> tuple[str, int]:
    """The geometry slot of the N-wheel laws' parameters (their head holds r): H(0) = ``Geometry.body_rows()``,
    N x 3 row-major. Row i of H(theta) is [c kx_i - s ky_i, s kx_i + c ky_i, q_i] with (kx_i, ky_i, q_i) row i of
    H(0) (``model.kinematics.wheel_matrix``), so one sin and one cos of theta serve the form (9) and any layout.

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    tuple of (str, int)
    """
    return ("H0", 3 * int(n_wheels))
