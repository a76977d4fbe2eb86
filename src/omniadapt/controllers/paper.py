"""Section IV's controller configuration and the lambda_0 check of (25) (ERRATA 8, 10)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from .._checks import whole_number
from ..model import Geometry, Robot, lambda0, paper_geometry, paper_robot
from . import robust
from .gains import AdaptiveGains, theta_size
from .singularity_free import SingularityFreeAdaptive

#: Printed in Section IV.
PAPER_LAM = 2.0
PAPER_K_S = 2.0
PAPER_DELTA = 0.1  # ERRATA 11
PAPER_LAMBDA0 = 0.1  # violates (25) for the paper's robot: ERRATA 8

#: Not in the paper (ERRATA 10): chosen by studies/sensitivity.py, table in studies/SENSITIVITY.md.
CHOSEN_GAMMA_A = 1.0
CHOSEN_GAMMA_THETA = 0.1
CHOSEN_EPS = 0.05
CHOSEN_A_HAT0 = (0.15, 0.15, 0.15)
CHOSEN_THETA_HAT0 = (0.0,) * 7


#: Not in the paper (ERRATA 15): the robust preset, chosen by studies/long_run.py (rules in
#: omniadapt.analysis.long_run), table in studies/LONG_RUN.md.
ROBUST_THETA_UNCERTAINTY = 2.0  # theta_bounds: nominal theta +- 2 |nominal| (parameter_box)
ROBUST_A_FACTOR = 3.0  # a_bounds: ceiling 3 a_hat0 (motor_box)
ROBUST_A_FLOOR = 1e-3  # a_bounds: floor (motor_box): keeps the sign of a_hat, not a margin
ROBUST_DEADZONE = False
ROBUST_SIGMA = 0.1


class LambdaBoundWarning(UserWarning):
    """A lambda_0 larger than the smallest eigenvalue of H^T I_a H: (25), and with it Theorem 1, fails."""


def paper_gains(*, n_wheels: int = 3, **overrides: object) -> AdaptiveGains:
    """The Section IV gains with the documented choices for what the paper omits; override any field.

    For N wheels the per-wheel entries repeat Section IV's choice: Gamma_a = I_N, Gamma_theta = 0.1 I_(4+N),
    theta_hat0 = 0 and a_hat0 = 0.15 for every wheel.

    Parameters
    ----------
    n_wheels : int
        The number of wheels N >= 3 (3: the paper's robot).
    **overrides
        Fields of :class:`AdaptiveGains` to replace, e.g. ``lam0=0.04``.

    Returns
    -------
    AdaptiveGains
    """
    n = whole_number("n_wheels", n_wheels, 3, 64)
    gains = AdaptiveGains(
        Lam=np.full(3, PAPER_LAM),
        k_s=PAPER_K_S,
        delta=PAPER_DELTA,
        lam0=PAPER_LAMBDA0,
        eps=CHOSEN_EPS,
        Gamma_a=np.full(n, CHOSEN_GAMMA_A),
        Gamma_theta=np.full(theta_size(n), CHOSEN_GAMMA_THETA),
        theta_hat0=np.array(CHOSEN_THETA_HAT0 + (0.0,) * (n - 3)),
        a_hat0=np.full(n, CHOSEN_A_HAT0[0]) if n != 3 else np.array(CHOSEN_A_HAT0),
    )
    return replace(gains, **overrides) if overrides else gains


def paper_controller(geometry: Geometry | None = None, **overrides: object) -> SingularityFreeAdaptive:
    """The singularity-free adaptive controller configured for Section IV.

    Lam = 2I, k_s = 2, delta = 0.1, lam0 = 0.1 as printed (lam0 violates (25): ERRATA 8); Gamma_a, Gamma_theta,
    eps and the initial estimates as chosen in ``studies/SENSITIVITY.md`` (ERRATA 10). Keyword overrides replace
    fields of the gains, e.g. ``paper_controller(lam0=0.04, eps=0.0)``.

    Parameters
    ----------
    geometry : Geometry, optional
        The known geometry; default: the Section IV robot's.
    **overrides
        Fields of the gains to replace (see :func:`paper_gains`).

    Returns
    -------
    SingularityFreeAdaptive
    """
    return SingularityFreeAdaptive(geometry or paper_geometry(), paper_gains(**overrides))


def robust_controller(geometry: Geometry | None = None, *, nominal: Robot | None = None,
                      **overrides: object) -> SingularityFreeAdaptive:
    """paper_controller() with the robust adaptation options that the long-horizon study selects (ERRATA 15).

    theta_hat is projected onto ``parameter_box(nominal, ROBUST_THETA_UNCERTAINTY)`` (each entry of theta within
    200 % of the nominal robot's), a_hat onto ``motor_box(a_hat0, ROBUST_A_FACTOR, ROBUST_A_FLOOR)`` = [0.001,
    0.45], with leakage sigma = ROBUST_SIGMA = 0.1 towards the initial estimates and no dead zone (it fails the
    study's Section IV accuracy rule). The floor of a_hat is far below the true motor constants: it guarantees
    the sign (a_hat never crosses 0, the laws' singularity, as the paper law's long runs do), not a margin; the
    margin comes from the leakage, which pulls a_hat back towards a_hat0 (the 12,000-s runs end with a_hat within
    1 % of 0.15). A higher floor, or a leakage of 0.01, raises Section IV's peak voltage above the paper law's.
    ``nominal`` is the designer's nominal robot (default: the printed Section IV robot; the true plant must lie a
    band inside the boxes, see omniadapt.controllers.robust). Keyword overrides replace gains (as in
    paper_controller) or options (``deadzone``, ``theta_bounds``, ``a_bounds``, ``sigma``), e.g.
    ``robust_controller(sigma=0.01)``.

    Parameters
    ----------
    geometry : Geometry, optional
        The known geometry; default: the Section IV robot's.
    nominal : Robot, optional
        The designer's nominal robot, whose theta centres the theta_hat box; default: the printed Section IV robot.
    **overrides
        Fields of the gains or robust options to replace.

    Returns
    -------
    SingularityFreeAdaptive
    """
    options = {k: overrides.pop(k) for k in list(overrides) if k in robust.OPTION_NAMES}
    gains = paper_gains(**overrides)
    defaults = {"deadzone": ROBUST_DEADZONE, "sigma": ROBUST_SIGMA,
                "theta_bounds": robust.parameter_box(nominal or paper_robot(), ROBUST_THETA_UNCERTAINTY),
                "a_bounds": robust.motor_box(gains.a_hat0, ROBUST_A_FACTOR, ROBUST_A_FLOOR)}
    return SingularityFreeAdaptive(geometry or paper_geometry(), gains, **{**defaults, **options})


def check_lambda0(lam0: float, nominal_robot: Robot, *, warn: bool = True) -> float:
    """Compare a lambda_0 with the bound of (25) for a nominal robot; return the bound.

    Warns with ``LambdaBoundWarning`` when ``lam0`` exceeds it, since Theorem 1's inequality (36) then
    no longer follows. The bound depends on the motor constants a, which a real controller only knows
    nominally: use a conservative nominal robot.

    Parameters
    ----------
    lam0 : float
        The lambda_0 a controller assumes.
    nominal_robot : Robot
        The nominal robot whose motor constants give the bound.
    warn : bool
        Whether to warn when ``lam0`` exceeds the bound.

    Returns
    -------
    float
        The bound: the smallest eigenvalue of H^T I_a H (:func:`omniadapt.model.lambda0`).
    """
    bound = lambda0(nominal_robot)
    if warn and lam0 > bound:
        warnings.warn(
            f"lambda_0 = {lam0:g} exceeds the smallest eigenvalue {bound:.4g} of H^T I_a H for the nominal robot: "
            f"(25) fails by a factor {lam0 / bound:.2f} and Theorem 1 is not guaranteed (ERRATA 8). "
            f"Use lam0 <= {bound:.4g}.",
            LambdaBoundWarning,
            stacklevel=2,
        )
    return bound
