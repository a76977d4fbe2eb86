"""Gains for a robot from its nominal parameters: the design rules of ``docs/design.md`` (section "Design rules").

:func:`design_controller` sizes every gain from the nominal robot (masses, inertias, motor constants a and b,
wheel radius), the sample time, the supply and the reference, so that :func:`~omniadapt.check_design` has no
error or warning a gain could remove. The rules, in the order they are applied (the law's near-track feedback
K_F of (28) is c K_1 with K_1 = (sqrt(N) / lam0) H^T I_a H and c = k_s + ||Y theta_hat|| / eps):

1. lam0 = LAMBDA0_SHARE x the bound of (25) (ERRATA 8).
2. c, the velocity loop's gain: the smaller of (a) the c at which the held loop's gain margin g* is DESIGN_MARGIN
   (twice check_design's 2, so a motor up to twice its nominal a keeps the asked margin: K_F is proportional to
   the true a), and (b) the c at which the fastest closed-loop velocity rate eig(M_eff^-1 (D + K_F)) reaches
   max(1 / (SAMPLES_PER_LOOP T), MOTOR_SPEEDUP x the motors' own fastest rate): ten samples per closed-loop time
   constant, or a loop up to ten times faster than the motors alone (continuous in T and in the motors).
3. Lam = min(omega_slow / POSE_SEPARATION, 1 / (SAMPLES_PER_LOOP T)): the pose loop POSE_SEPARATION times slower
   than the slowest closed-loop velocity mode, and at least SAMPLES_PER_LOOP samples per time constant.
4. k_s = c / FEEDBACK_SPLIT, eps = ||Y theta||_pk / (c - k_s): the boundary layer takes the rest of c, with
   ||Y theta||_pk the force the reference needs at its peak (on the track Y theta = -F of (20), (24)); for the
   N-wheel law k_s = c / N_WHEEL_SPLIT (below).
5. delta: the smallest transition width at which the adaptive part's peak incremental gain, with K_F, keeps the
   held loop's gain margin at check_design's 2 (rule 4 of the checks), and not below Section IV's 0.1 scaled
   by the nominal a's size.
6. Gamma_theta = (Lam / ADAPTATION_SEPARATION) K_min / ||Y||_pk^2 I: adaptation ADAPTATION_SEPARATION times slower
   than the pose loop, for the quasi-static error S = -K_F^-1 Y theta_tilde (theta_tilde_dot = -Gamma Y^T K_F^-1
   Y theta_tilde); Gamma_a = (Lam / ADAPTATION_SEPARATION) a_nom^2 / (RHO_OVER_X_PEAK eps ||Y theta||_pk) per
   wheel, the same rate for a_hat in the transition band of rho (|(H S)_i a_hat_i| near delta, ||S|| near eps).
7. theta_hat0 = 0 (as Section IV: the law learns theta; the nominal theta as the start puts its whole
   feedforward Y theta_hat, amplified by 1 / lam0 in the robust term, on the initial transient), a_hat0 = the
   nominal a (the sign and size the law divides by).

The other kinds reuse rules 1-4: ``robust`` is the proposed design with the robust preset's options (ERRATA 15)
around the same nominal robot; ``certainty_equivalence`` the same gains with its own K_F = k_s I (force per
unit S, since (1/r) H^T I_a_hat u = -(k_s S + Y theta_hat)), so k_s = c' from rule 2 for K_1 = I;
``pid`` kp from rule 2 for K_1 = H^T I_a H / r^2, K_pose = Lam, ki = kp Lam (the integral's corner at the pose
loop's rate), kd = 0 (the held loop's margin leaves no room for a derivative) and u_limit = u_max.

``proposed_n``, the N-wheel law (docs/design.md, "N wheels"), changes five rules: K_1 = H^T I_a H / lam0 (its
robust term's weight at the track is g = 1, not sqrt(N)); k_s = c / N_WHEEL_SPLIT (its layer term is weighted by
g, which vanishes once every |(H S)_i a_hat_i| >> delta, and there k_s is its only feedback); delta from its own
adaptive gain bound K_a = 0.638 ||w|| / (delta sigma_min(H)) H^T I_a H, without Section IV's floor;
theta_hat0 = the nominal theta (the 1/r^2 friction columns make rule 6's Gamma_theta slow to learn the
feedforward from 0) and the floor a_min = FLOOR_SHARE min(a); and (rule 8) theta_hat kept in the robust preset's
box, since the layer's gain ||Y theta_hat|| / eps grows with theta_hat. Certainty equivalence on N != 3 wheels
takes these gains as its base (without the box).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._checks import positive_scalar
from ..model import Robot, lambda0, paper_robot, parameter_vector, regressor, wheel_matrix
from . import robust
from .certainty_equivalence import CertaintyEquivalenceAdaptive
from .feasibility import (
    GAIN_MARGIN,
    RHO_OVER_X_PEAK,
    _reference_horizon,
    _reference_rows,
    _velocity_matrices,
    adaptive_gain_unit,
    gain_margin,
    reference_demand,
    robust_weight,
)
from .gains import AdaptiveGains, theta_size
from .paper import CHOSEN_A_HAT0, PAPER_DELTA, ROBUST_A_FACTOR, ROBUST_A_FLOOR, ROBUST_SIGMA, ROBUST_THETA_UNCERTAINTY
from .pid import InverseKinematicsPID
from .singularity_free import SingularityFreeAdaptive
from .singularity_free_n import SingularityFreeN

#: Rule 1: lam0 as a share of the bound of (25).
LAMBDA0_SHARE = 0.9
#: Rule 2(a): the held loop's gain margin designed for (check_design asks GAIN_MARGIN = 2).
DESIGN_MARGIN = 2.0 * GAIN_MARGIN
#: Rules 2(b) and 3: samples per closed-loop time constant, at least.
SAMPLES_PER_LOOP = 10.0
#: Rule 2(b): the closed loop's fastest velocity rate may be up to MOTOR_SPEEDUP times the motors' own.
MOTOR_SPEEDUP = 10.0
#: Rule 3: the pose loop's rate under the slowest closed-loop velocity mode's.
POSE_SEPARATION = 4.0
#: Rule 4: the share 1 / FEEDBACK_SPLIT of c that k_s carries (Section IV: c / k_s = 43).
FEEDBACK_SPLIT = 40.0
#: Rule 4 (N-wheel law): k_s carries 1 / N_WHEEL_SPLIT of c, the boundary layer the rest.
N_WHEEL_SPLIT = 2.0
#: Rule 6: the adaptation's rate under the pose loop's.
ADAPTATION_SEPARATION = 6.0

#: Rule 7 (N-wheel law): its floor a_min as a share of the smallest nominal a (the proof needs a_min <= a_i).
FLOOR_SHARE = 0.1

#: The kinds with a design.
KINDS = ("proposed", "robust", "certainty_equivalence", "pid", "proposed_n")
#: The kinds whose law is the paper's, defined for three wheels only (ERRATA 14).
THREE_WHEEL_KINDS = ("proposed", "robust")


@dataclass(frozen=True)
class _Loop:
    """What the velocity-loop rules need of the nominal robot at one sample time."""

    robot: Robot
    T: float
    M: np.ndarray  # M_eff at theta = 0
    D: np.ndarray  # H^T I_b H / r^2



def _brentq(f, a: float, b: float, **tolerances) -> float:
    """scipy's brentq, imported on first use: importing scipy.optimize with omniadapt (which simulate and reproduce
    do) loads its pybind11 modules, which can crash Python at exit (tests/test_cli_faults.py)."""
    from scipy.optimize import brentq

    return float(brentq(f, a, b, **tolerances))

def _largest_gain(loop: _Loop, K_1: np.ndarray) -> float:
    """Rule 2: the largest c for K_F = c K_1: the held loop's margin DESIGN_MARGIN, and the fastest closed-loop
    velocity rate at most 1 / (SAMPLES_PER_LOOP T) or MOTOR_SPEEDUP times the motors' own, whichever is faster
    (a cap continuous in T and in the motors: docs/design.md, rule 2)."""
    _, g_unit = gain_margin(loop.robot, K_1, loop.T)  # g* is the largest stable c for K_1
    c = g_unit / DESIGN_MARGIN
    fastest = lambda c_: float(scipy.linalg.eigh(loop.D + c_ * K_1, loop.M, eigvals_only=True)[-1])  # noqa: E731
    rate_cap = max(1.0 / (SAMPLES_PER_LOOP * loop.T), MOTOR_SPEEDUP * fastest(0.0))
    if fastest(c) > rate_cap:
        c = _brentq(lambda c_: fastest(c_) - rate_cap, 0.0, c, xtol=1e-12 * c, rtol=1e-10)
    return float(c)


def _pose_rate(loop: _Loop, K_F: np.ndarray) -> float:
    """Rule 3: Lam from the slowest closed-loop velocity mode and the sample time."""
    slowest = float(scipy.linalg.eigh(loop.D + K_F, loop.M, eigvals_only=True)[0])
    return min(slowest / POSE_SEPARATION, 1.0 / (SAMPLES_PER_LOOP * loop.T))


def _regressor_peak(nominal: Robot, reference, horizon: float) -> float:
    """max over the reference of ||Y||_2 (the spectral norm of (24)'s regressor on the track)."""
    t = np.linspace(0.0, horizon, 64)
    xi_d, v_d, a_d = _reference_rows(reference, t)
    return max(float(np.linalg.norm(regressor(xi_d[k], v_d[k], -v_d[k], -a_d[k], nominal), 2))
               for k in range(t.size))


def _transition_width(loop: _Loop, law: type, K_F: np.ndarray, w: float) -> float:
    """Rule 5: the smallest delta whose peak incremental gain (||w|| / delta) K (K = 0.638 H^T I_a for the paper's
    law, 0.638 H^T I_a H / sigma_min(H) for the N-wheel law: adaptive_gain_unit), added to K_F, keeps the held
    loop's gain margin at GAIN_MARGIN. For the paper's law at least Section IV's 0.1 scaled by the motors' size
    (so that its robot gets Section IV's delta); the N-wheel law has no printed delta to keep, and the width is the
    margin's alone (below it, its only feedforward, u_a, stays off: rho(z) ~ 0 for |z| << delta)."""
    a = np.asarray(loop.robot.physics.a)
    scaled = PAPER_DELTA * float(np.mean(a)) / float(np.mean(paper_robot().physics.a))
    K_unit = w * adaptive_gain_unit(law, loop.robot)  # K_a = K_unit / delta
    margin = lambda delta: gain_margin(loop.robot, K_F + K_unit / delta, loop.T)[1] - GAIN_MARGIN  # noqa: E731
    floored = not issubclass(law, SingularityFreeN)
    if w == 0.0:
        return scaled
    if margin(scaled) >= 0.0:
        if floored:
            return scaled
        lo = scaled
        while margin(lo) >= 0.0:  # K_F alone keeps the margin (rule 2), so a small enough delta breaks it
            lo /= 10.0
            if lo < 1e-12 * scaled:
                return lo
        return float(_brentq(margin, lo, lo * 10.0, rtol=1e-6))
    hi = scaled
    while margin(hi) < 0.0:
        hi *= 10.0
        if hi > 1e12 * scaled:
            raise ValueError("no transition width delta keeps the adaptive part's gain inside the sampled loop's "
                             "margin: shorten the sample time")
    return float(_brentq(margin, hi / 10.0, hi, rtol=1e-6))


def _demand(nominal: Robot, reference, u_max: float) -> tuple[float, float]:
    """(||Y theta||_pk, ||Y||_pk) along the reference, or at rest for a reference at a tenth of the motors'
    no-load wheel speed when there is none; refuses a reference whose voltage exceeds u_max."""
    if reference is None:
        from ..references import Circle

        speed = 0.1 * float(np.min(np.asarray(nominal.physics.a) / np.maximum(nominal.physics.b, 1e-12))) * u_max
        reference = Circle(radius=1.0, omega=speed * nominal.geometry.r)  # a tenth of the no-load speed, 1-m circle
    horizon = _reference_horizon(reference)
    demand = reference_demand(nominal, reference, horizon)
    peak = float(np.abs(demand["u"]).max())
    if peak > u_max:
        raise ValueError(f"holding the reference takes |u| up to {peak:.3g}, above u_max = {u_max:g}: no gains can "
                         "track it; use a slower reference or a higher supply")
    return float(demand["force"].max()), _regressor_peak(nominal, reference, horizon)


def _proposed_gains(nominal: Robot, loop: _Loop, y_theta: float, y_norm: float,
                    law: type = SingularityFreeAdaptive) -> AdaptiveGains:
    """Rules 1-7 for the paper's law or (law = SingularityFreeN) the N-wheel law: they differ in the robust term's
    weight at the track (sqrt(N) against 1, so K_1) and the adaptive part's peak gain (rule 5)."""
    H = wheel_matrix(0.0, nominal)
    a = np.asarray(nominal.physics.a, dtype=float)
    HaH = H.T @ (a[:, None] * H)
    lam0 = LAMBDA0_SHARE * lambda0(nominal)  # rule 1, (25)
    K_1 = (robust_weight(law, nominal.n_wheels) / lam0) * HaH  # (28) or (N28b) inside the boundary layer
    c = _largest_gain(loop, K_1)  # rule 2
    K_F = c * K_1
    Lam = _pose_rate(loop, K_F)  # rule 3
    n_wheel = issubclass(law, SingularityFreeN)
    # rule 4: the paper's law puts most of c in the layer (eps); the N-wheel law's layer term is weighted by g,
    # which vanishes once |(H S)_i a_hat_i| >> delta, so off that band k_s is its only feedback and carries half
    k_s = c / (N_WHEEL_SPLIT if n_wheel else FEEDBACK_SPLIT)
    eps = y_theta / (c - k_s) if y_theta > 0.0 else 0.05
    w = y_theta + k_s * eps
    delta = _transition_width(loop, law, K_F, w)  # rule 5
    rate = Lam / ADAPTATION_SEPARATION  # rule 6
    K_min = float(np.linalg.eigvalsh(K_F)[0])
    Gamma_theta = rate * K_min / max(y_norm, 1e-12) ** 2
    Gamma_a = rate * a**2 / (RHO_OVER_X_PEAK * max(eps * w, 1e-12))
    n_theta = theta_size(nominal.n_wheels)
    # rule 7: theta_hat0 = 0 for the paper's law (Section IV), the nominal theta for the N-wheel law
    theta_hat0 = parameter_vector(nominal) if issubclass(law, SingularityFreeN) else np.zeros(n_theta)
    return AdaptiveGains(Lam=np.full(3, Lam), k_s=k_s, delta=delta, lam0=lam0, eps=eps,
                         Gamma_a=Gamma_a, Gamma_theta=np.full(n_theta, Gamma_theta),
                         theta_hat0=theta_hat0, a_hat0=a)


def _theta_box(nominal: Robot) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The robust preset's theta box, nominal theta +- ROBUST_THETA_UNCERTAINTY |theta| (robust.parameter_box),
    with the m d entries' scale m max(d, l / 4): a centred nominal robot (d = 0) still leaves its centre of mass
    a quarter of the wheels' radius l to move."""
    theta = parameter_vector(nominal)
    scale = np.abs(theta)
    scale[2:4] = nominal.physics.m * max(nominal.physics.d, 0.25 * nominal.geometry.l)
    return (tuple((theta - ROBUST_THETA_UNCERTAINTY * scale).tolist()),
            tuple((theta + ROBUST_THETA_UNCERTAINTY * scale).tolist()))


def design_controller(nominal: Robot, *, sample_time: float, u_max: float, kind: str = "proposed",
                      reference=None):
    """A controller for ``nominal`` at ``sample_time`` and ``u_max``, its gains from the stated design rules.

    The rules and their derivations are in the module docstring and ``docs/design.md``: lam0 inside (25), the
    velocity loop's gain from the held loop's discrete margin (twice check_design's) and a closed-loop rate of
    at most max(1 / (10 T), 10x the motors' own), the pose loop 5x slower, the boundary layer from the force the
    reference needs, the transition width from the adaptive part's peak gain, adaptation 6x slower than the pose
    loop, theta_hat0 = 0 and the nominal a as a_hat0. Only the nominal robot is read (a designer's knowledge).

    Parameters
    ----------
    nominal : Robot
        The nominal robot (a model's derived one: ``MjcfPlant(...).robot``); N >= 3 wheels for ``proposed_n``,
        ``certainty_equivalence`` and ``pid``, three for ``proposed`` and ``robust``.
    sample_time : float
        The controller's sample period T [s], > 0.
    u_max : float
        The supply's limit on ``|u_i|`` [V, or the set-point's unit for a velocity servo], > 0.
    kind : str
        ``"proposed"`` (the singularity-free law), ``"robust"`` (it with the robust preset's options),
        ``"certainty_equivalence"``, ``"pid"`` or ``"proposed_n"`` (the N-wheel law).
    reference : callable, optional
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)`` the controller will track; it sizes the boundary layer
        and the adaptation. Default: a 1-m circle at a tenth of the motors' no-load wheel speed at u_max.

    Returns
    -------
    Controller
        A :class:`SingularityFreeAdaptive`, :class:`SingularityFreeN`, :class:`CertaintyEquivalenceAdaptive` or
        :class:`InverseKinematicsPID` on the nominal robot's geometry.

    Raises
    ------
    ValueError
        For an unknown kind, a robot that is not a Robot, the paper's law on N != 3 wheels, a bad sample time or
        supply, or a reference
        that needs more than u_max (no gains can track it).
    """
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: design_controller knows {', '.join(KINDS)}")
    if not isinstance(nominal, Robot):
        raise ValueError(f"nominal = {nominal!r}: must be an omniadapt Robot (a model's: MjcfPlant(...).robot)")
    if nominal.n_wheels != 3 and kind in THREE_WHEEL_KINDS:
        raise ValueError(f"kind = {kind!r} is the paper's law, for three wheels (ERRATA 14); nominal has "
                         f"{nominal.n_wheels}: use kind = 'proposed_n', the N-wheel law")
    T = positive_scalar("sample_time", sample_time)
    u_lim = positive_scalar("u_max", u_max)
    M, D = _velocity_matrices(nominal)
    loop = _Loop(nominal, T, M, D)
    y_theta, y_norm = _demand(nominal, reference, u_lim)
    if kind == "pid":
        H = wheel_matrix(0.0, nominal)
        HaH = H.T @ (np.asarray(nominal.physics.a)[:, None] * H)
        kp = _largest_gain(loop, HaH / nominal.geometry.r**2)  # rule 2 for K_F = (kp / r^2) H^T I_a H
        Lam = _pose_rate(loop, kp * HaH / nominal.geometry.r**2)  # rule 3
        return InverseKinematicsPID(nominal.geometry, K_pose=(Lam,) * 3, kp=kp, ki=kp * Lam, kd=0.0, u_limit=u_lim)
    if kind == "proposed_n" or nominal.n_wheels != 3:  # CE on N != 3 wheels: the N-wheel law's rules as its base
        gains = _proposed_gains(nominal, loop, y_theta, y_norm, SingularityFreeN)
        if kind == "proposed_n":  # rule 7: the floor a_min; rule 8: theta_hat in the robust preset's box
            return SingularityFreeN(nominal.geometry, gains, a_min=FLOOR_SHARE * float(np.min(gains.a_hat0)),
                                    theta_bounds=_theta_box(nominal))
    else:
        gains = _proposed_gains(nominal, loop, y_theta, y_norm)
    if kind == "proposed":
        return SingularityFreeAdaptive(nominal.geometry, gains)
    if kind == "robust":
        return SingularityFreeAdaptive(
            nominal.geometry, gains, deadzone=False, sigma=ROBUST_SIGMA,
            theta_bounds=_theta_box(nominal),
            a_bounds=robust.motor_box(gains.a_hat0, ROBUST_A_FACTOR,  # the preset's floor, relative to its a_hat0
                                      ROBUST_A_FLOOR * float(np.min(gains.a_hat0)) / CHOSEN_A_HAT0[0]))
    # certainty equivalence: its K_F is k_s I (force per unit S), rule 2 for K_1 = I
    k_s = _largest_gain(loop, np.eye(3))
    ce_gains = dataclasses.replace(gains, k_s=k_s, Lam=np.full(3, _pose_rate(loop, k_s * np.eye(3))))
    return CertaintyEquivalenceAdaptive(nominal.geometry, ce_gains)
