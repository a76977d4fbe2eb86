"""Robust adaptation (ERRATA 15): the dead zone, projection onto parameter boxes and leakage, as options of the
three adaptive laws. This module is the one place that defines what the options mean; the NumPy laws
(controllers/adaptive.py) call these functions and their compiled forms (controllers/adaptive_kernels.py)
mirror them.

Each option is off by default, so the paper's law is unchanged bit for bit; any combination is allowed.

    deadzone=True                adapt with S_Delta = S - eps sat(S/eps)          (Slotine & Li, Sec. 8.5)
    theta_bounds=(lower, upper)  keep theta_hat in a box (scalars or (4+N)-vectors)  (Ioannou & Sun, Sec. 4.11, 8.5)
    a_bounds=(a_min, a_max)      keep a_hat in a box, 0 < a_min                   (smooth: Krstic, Kanellakopoulos
    sigma=0.0                    leakage towards the initial estimates             & Kokotovic, App. E)

The rates are modified in this order: r = Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0))), where tau is the
law's own update (30) (tau_theta = Gamma_theta Y^T S for every law, tau_a the law's a_hat update). In sampled
mode the forward-Euler step is followed by ``project`` (a clip onto the boxes).

Derivations from V of (31). Write V = V_S + V_p with V_S = S^T M S / 2 and
V_p = theta_tilde^T Gamma_theta^-1 theta_tilde / 2 + a_tilde^T Gamma_a^-1 a_tilde / 2 (tilde = hat - true).
The update laws (30) are exactly those that cancel the cross terms the estimates leave in V_S_dot, so for any
rates r_theta, r_a in their place

    V_dot = D + theta_tilde^T Gamma_theta^-1 (r_theta - tau_theta) + a_tilde^T Gamma_a^-1 (r_a - tau_a),     (*)

where D is V_dot under (30). D <= -k_s ||S||^2 is (36): it holds outside the boundary layer, ||S|| >= eps, when
lam0 satisfies (25) (for the CE law D = -k_s ||S||^2 everywhere). Inside the layer (36) fails; that is where the
estimates of the paper's law drift (ERRATA 15).

1. Dead zone. S_Delta = S - eps sat(S/eps) with the vector saturation sat(v) = v / max(1, ||v||), the same
   norm layer as Remark 2's HS / max(||S||, eps); so S_Delta = c S with c = max(0, 1 - eps/||S||). The error
   signal S that every rate of (30) carries (the S of V_S = S^T M S / 2) becomes S_Delta, i.e. every rate is
   multiplied by c (leakage included: inside the layer no estimate moves). c is Lipschitz in S.
   Inside the layer c = 0: the estimates are frozen, V_p_dot = 0, and nothing integrates where (36) fails.
   Outside it (c > 0) the law at that instant is (30) with the gains c Gamma, and V of (31) built with those
   gains, V_c = V_S + V_p / c, obeys (36): from (*) with r = c tau,
       c (V_S_dot + k_s ||S||^2) + V_p_dot <= 0,    i.e.  d/dt V_c <= -k_s ||S||^2 at frozen c.
   This, not V_dot <= -k_s ||S||^2 for the fixed gains Gamma, is what holds: with fixed gains V_dot picks up
   (1 - c) (theta_tilde^T Y^T S - ...), the cross term that the slowed adaptation no longer cancels. Bounds on
   the estimates: V_p changes only while ||S|| > eps, by -int c (dV_S + k_s ||S||^2 dt). If the layer were
   measured in the M-norm (c a function of V_S), W = int_0^V_S c + V_p would be non-increasing and V_p bounded
   by V(0); the controller does not know M, so with ||S|| each excursion beyond the layer may add up to
   (lambda_max(M) - lambda_min(M)) ||S||^2 / 2. The dead zone alone therefore gives no hard bound; combine it
   with projection for one.
2. Projection onto a box [lo, hi] (needs a diagonal Gamma: then a change of rate i enters V_p_dot only through
   coordinate i, and the clip is the projection in the Gamma^-1 metric). Band b_i = PROJECTION_BAND (hi_i - lo_i).
   Continuous (Lipschitz) form: an outward rate is multiplied by a factor that falls linearly from 1 at distance
   b_i from the bound to 0 at the bound,
       r_i = max(q_i, 0) clip((hi_i - x_i) / b_i, 0, 1) + min(q_i, 0) clip((x_i - lo_i) / b_i, 0, 1),
   inward rates untouched; at x_i = hi_i the rate is <= 0, so the box is forward invariant and the estimate
   never leaves it. By (*) the change adds sum_i x_tilde_i (r_i - q_i) / gamma_i to V_dot; r_i - q_i is nonzero
   only in the band and points inward, and if the true value lies at least b_i inside the box
   (lo_i + b_i <= x_i,true <= hi_i - b_i) then x_tilde_i points outward there, so each term is <= 0: the
   projection never increases V_dot, and V_dot <= -k_s ||S||^2 outside the layer still holds. Bounded: the
   estimates stay in the box. Sampled form: after the Euler step, x_hat is clipped to [lo, hi], the Euclidean
   projection, which for a diagonal Gamma is the Gamma^-1-weighted one onto a convex set holding the true value,
   so it never increases V_p. The CE law's own floor a_min (its legacy hard projection, kept as it was) joins
   the a_hat box as a lower bound max(a_min, lower).
3. Leakage (sigma-modification), sigma >= 0: r = tau - sigma Gamma (x_hat - x_hat0). It leaks towards the
   initial estimates x_hat0, not towards 0: leaking a_hat towards 0 drives z = (H S) * a_hat -> 0, where the
   singularity-free law loses u_a (rho_bar -> 0) and the pure and CE laws are singular -- the very failure the
   issue reports (a_hat_1 < 1e-86 before the blow-up). x_hat0 is the designer's nominal guess (theta_hat0 = 0 in
   Section IV, so for theta_hat this is the textbook sigma-modification). By (*), with the Gamma inside the
   leak the term is -sigma x_tilde^T (x_hat - x_hat0) <= -sigma ||x_tilde||^2 / 2 + sigma ||x - x_hat0||^2 / 2:
       V_dot <= -k_s ||S||^2 - sigma/2 (||theta_tilde||^2 + ||a_tilde||^2)
                + sigma/2 (||theta - theta_hat0||^2 + ||a - a_hat0||^2)        outside the layer.
   Inside the layer the excess over (36) grows only linearly in ||theta_tilde|| (it is at most
   ||1 - rho_bar|| ||S|| ||Y theta_hat||), so the quadratic leak wins for large errors on bounded trajectories:
   the estimates are ultimately bounded everywhere. The price is a bias: the estimates no longer converge to
   the true values, and the tracking error grows with sigma.
"""

from __future__ import annotations

import numpy as np

from .._checks import broadcast_vector, describe, finite_scalar, positive_scalar
from ..model import Robot, parameter_vector
from .gains import theta_size

#: Width of the projection's band, as a fraction of the box width: the true parameters should lie at least this
#: far inside the box for the Lyapunov argument (item 2 above).
PROJECTION_BAND = 0.05

#: The option names, in the order of the fields of AdaptiveLaw (and of the compiled layout).
OPTION_NAMES = ("deadzone", "theta_bounds", "a_bounds", "sigma")


def box(name: str, bounds, n: int, *, positive: bool = False) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    """Validate ``bounds = (lower, upper)`` (each a number or n numbers) into two tuples of n floats, or None."""
    if bounds is None:
        return None
    try:
        lower, upper = bounds
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {describe(bounds)}: must be a pair (lower, upper), each a number or {n} "
                         "numbers") from None
    out = []
    for side, v in ((0, lower), (1, upper)):  # named name[0] / name[1]: the entries of (lower, upper)
        arr = broadcast_vector(f"{name}[{side}]", v, n)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}[{side}] = {np.asarray(v).tolist()}: must be finite")
        out.append(tuple(float(x) for x in arr))
    lo, hi = np.array(out[0]), np.array(out[1])
    if np.any(lo >= hi):
        raise ValueError(f"{name} = ({list(out[0])}, {list(out[1])}): every lower bound must be < its upper bound")
    if positive and np.any(lo <= 0.0):
        raise ValueError(f"{name}[0] = {list(out[0])}: the lower bounds must be > 0 (a_hat = 0 is the laws' "
                         "singularity)")
    return out[0], out[1]


def check_options(owner: str, gains, deadzone, theta_bounds, a_bounds, sigma, a_floor: float | None):
    """The options validated and normalised: (deadzone, theta_bounds, a_bounds, sigma). ``a_floor`` is a law's
    own lower bound on a_hat (the CE law's a_min), which the a_hat box must respect."""
    if not isinstance(deadzone, (bool, np.bool_)):
        raise ValueError(f"deadzone = {describe(deadzone)}: must be True or False")
    deadzone = bool(deadzone)
    if deadzone and gains.eps <= 0.0:
        raise ValueError("deadzone=True needs a boundary layer eps > 0 (with eps = 0, S_Delta = S: no dead zone)")
    sigma = finite_scalar("sigma", sigma)
    if sigma < 0.0:
        raise ValueError(f"sigma = {sigma!r}: must be >= 0 (0: no leakage)")
    theta_bounds = box("theta_bounds", theta_bounds, theta_size(gains.n_wheels))
    a_bounds = box("a_bounds", a_bounds, gains.n_wheels, positive=True)
    for name, bounds, G, x0 in (("theta_bounds", theta_bounds, gains.Gamma_theta, gains.theta_hat0),
                                ("a_bounds", a_bounds, gains.Gamma_a, gains.a_hat0)):
        if bounds is None:
            continue
        G = np.asarray(G)
        if np.any(G != np.diag(np.diag(G))):
            raise ValueError(f"{name} needs a diagonal {'Gamma_theta' if name[0] == 't' else 'Gamma_a'} "
                             f"(the box projection is a Lyapunov projection only then)")
        lo = np.array(bounds[0])
        if name == "a_bounds" and a_floor is not None:
            lo = np.maximum(lo, a_floor)
            if np.any(lo >= np.array(bounds[1])):
                raise ValueError(f"{owner}: a_bounds upper = {list(bounds[1])} must exceed a_min = {a_floor}")
        if np.any(x0 < lo) or np.any(x0 > np.array(bounds[1])):
            init = "theta_hat0" if name[0] == "t" else "a_hat0"
            raise ValueError(f"{init} = {np.asarray(x0).tolist()} lies outside {name} = ({lo.tolist()}, "
                             f"{list(bounds[1])}): the initial estimates must start inside the box")
    return deadzone, theta_bounds, a_bounds, sigma


def deadzone_factor(S: np.ndarray, eps: float) -> float:
    """c = max(0, 1 - eps / ||S||), so that S_Delta = S - eps sat(S/eps) = c S (item 1)."""
    n = float(np.linalg.norm(S))
    return 0.0 if n <= eps else 1.0 - eps / n


def smooth_projection(x: np.ndarray, rate: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The Lipschitz projection of item 2: outward rates fade to 0 over the band inside each bound."""
    band = PROJECTION_BAND * (hi - lo)
    up = np.clip((hi - x) / band, 0.0, 1.0)
    down = np.clip((x - lo) / band, 0.0, 1.0)
    return np.maximum(rate, 0.0) * up + np.minimum(rate, 0.0) * down


def clip_box(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The sampled mode's projection: the nearest point of the box (a NaN stays NaN, so a blow-up is seen)."""
    return np.where(x < lo, lo, np.where(x > hi, hi, x))


def parameter_box(nominal: Robot, uncertainty: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """theta_bounds from a nominal robot: theta_nom +- uncertainty * scale, where theta_nom is (23) of the nominal
    robot and the scale is |theta_nom_i|, or m d for the two m d entries (their largest possible size). With
    uncertainty >= 1 the box holds theta_hat0 = 0; the true theta should lie a band inside it (item 2)."""
    uncertainty = positive_scalar("uncertainty", uncertainty)
    theta = parameter_vector(nominal)
    scale = np.abs(theta)
    scale[2:4] = nominal.physics.m * nominal.physics.d
    if np.any(scale <= 0.0):
        raise ValueError(f"the nominal robot has theta = {theta.tolist()}: a zero entry gives a zero-width box; "
                         "pass theta_bounds explicitly")
    return tuple((theta - uncertainty * scale).tolist()), tuple((theta + uncertainty * scale).tolist())


def motor_box(a_nominal, factor: float, floor: float | None = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """a_bounds from nominal motor constants: [a_nom / factor, a_nom * factor] (factor > 1), or [floor, a_nom *
    factor] with a floor 0 < floor < a_nom. A floor far below the true a keeps only the sign of a_hat (a_hat never
    reaches the laws' singularity at 0), not a margin; note that the band of the continuous projection is a
    fraction of the box width, so even a tiny floor slows a_hat from floor + PROJECTION_BAND * width down."""
    factor = positive_scalar("factor", factor)
    if factor <= 1.0:
        raise ValueError(f"factor = {factor!r}: must be > 1")
    a = np.asarray(a_nominal, dtype=float)
    a = np.broadcast_to(a, (3,)) if a.ndim == 0 else a  # a number: the paper's three wheels
    if floor is None:
        return tuple((a / factor).tolist()), tuple((a * factor).tolist())
    floor = positive_scalar("floor", floor)
    if np.any(floor >= a):
        raise ValueError(f"floor = {floor!r}: must be below the nominal a = {a.tolist()}")
    return (floor,) * a.size, tuple((a * factor).tolist())
