"""Design checks: can this controller work on this robot at this sample rate and supply voltage?

:func:`check_design` compares a controller's gains with a nominal robot's dynamics before anything runs, and
returns :class:`~omniadapt.findings.Finding` s with the numbers behind them and a remedy. The derivations, with
equation numbers, are in ``docs/design.md``; in short:

1. **Velocity time constants** (18)-(20). Near rest (V = 0) the velocity obeys
   M_eff xi_ddot = -D xi_dot + H^T I_a u / r, with D = H^T I_b H / r^2 and M_eff = M + (I_w / r^2) H^T H
   (the wheels' spin inertia, rotor included, :func:`omniadapt.model.mass_matrix`). Its rates are the
   eigenvalues lambda_j of M_eff^-1 D, its time constants tau_j = 1 / lambda_j. They do not depend on theta:
   M_eff(theta) and D(theta) are R(theta) M_eff(0) R(theta)^T and R(theta) D(0) R(theta)^T, so M_eff^-1 D is
   similar to its value at 0. Scaling every inertia (m, J, I_w) by k scales every tau_j by k.
   Rule: a **warning** when tau_min < 5 T. Under a zero-order hold a mode then moves by more than
   1 - exp(-1/5) = 18 % of the way to its held value within one sample, so the continuous-time design (Theorem 1
   assumes u changes continuously) no longer describes the loop, and only the discrete margin (3.) decides.
2. **lambda_0** against the bound of (25), from :func:`~omniadapt.controllers.check_lambda0` (ERRATA 8):
   an **error** when lam0 exceeds it (Theorem 1 is not guaranteed).
3. **Discrete margin.** Each law near the track is a proportional feedback F = -K_F s on a velocity error s
   (force per unit s, world frame): the proposed law's robust term inside its boundary layer (||S|| < eps, where
   rho_bar = 0 and the adaptive term u_a has zero slope, P4), K_F = (sqrt(N)/lam0) (k_s + ||Y theta_hat||/eps)
   H^T I_a H of (28), (1/lam0) (...) H^T I_a H for the N-wheel law's (N28b) (its weight g is 1 at the track,
   where the paper's ||1 - rho_bar|| is sqrt(N)); the PID's proportional wheel-speed loop,
   K_F = (kp / r^2) H^T I_a H. With the voltage held over each sample, the exact discrete closed loop of the
   linearised velocity dynamics is s_k+1 = (Phi - G K_F) s_k, Phi = exp(-A T), G = int_0^T exp(-A t) dt M_eff^-1,
   A = M_eff^-1 D. For one mode
   (rate a, a scalar loop gain kappa = K_F / (M_eff a), the feedback's damping over the plant's) the pole is
   p = exp(-a T) - kappa (1 - exp(-a T)), and |p| < 1 if and only if kappa < coth(a T / 2) (-> 2 / (a T),
   Euler's K_F T / M_eff < 2, as a T -> 0). The gain margin g* is the factor on K_F at which the spectral
   radius of Phi - g G K_F reaches 1: an **error** when g* <= 1 (the sampled loop is unstable), a **warning**
   when g* < 2 (6 dB: the pole lies below -(1 - exp(-a T))/2, the loop rings from sample to sample).
   ||Y theta_hat|| is the larger of its value at the initial estimates and at the nominal robot's theta (where
   adaptation heads), at its peak along the reference; without a reference, 0 (the gain at rest).
4. **The adaptive part's peak gain.** u_a of (28) has zero slope at the track but an incremental gain up to
   0.638 r ||w|| / delta (rho(x)/x peaks at 0.638 / delta, at |x| = 1.12 delta), reached once |(H S)_i a_hat_i|
   is about delta: a **warning** when K_F plus that gain makes the held loop unstable (a describing-function
   estimate of the chatter of a sampled sliding mode, not a stability proof).
5. **Voltage ahead.** Holding the reference needs H^T I_a u / r = M xi_d_ddot + (V + D) xi_d_dot by (20), so
   u = I_a^-1 (r H^-T (M xi_d_ddot + V xi_d_dot) + I_b H xi_d_dot / r) (least squares for N > 3), along the
   reference with nominal parameters: an **error** when its peak exceeds u_max (saturation ahead: the reference
   cannot be held), a **warning** above 80 % of u_max (too little left for the feedback).

The plant has no motor inductance in (18): there is no electrical time constant to check.
"""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import scipy.linalg

from .._checks import positive_scalar
from ..findings import Finding
from ..model import Robot, coriolis_matrix, mass_matrix, regressor, wheel_matrix
from .paper import check_lambda0
from .pid import InverseKinematicsPID
from .singularity_free import SingularityFreeAdaptive
from .singularity_free_n import SingularityFreeN

#: The singularity-free laws the checks know: the paper's (three wheels) and the N-wheel one.
SINGULARITY_FREE = (SingularityFreeAdaptive, SingularityFreeN)

#: Rule 1: the fastest velocity time constant should span this many sample times.
SAMPLES_PER_TIME_CONSTANT = 5.0
#: Rule 3: the gain margin asked of the sampled loop (2 = 6 dB).
GAIN_MARGIN = 2.0
#: Rule 5: the share of u_max the reference may take before a warning.
VOLTAGE_HEADROOM = 0.8
#: max over x of delta rho(x)/x for rho of (26), at x = 1.1209 delta (P6).
RHO_OVER_X_PEAK = 0.6382
#: Points the reference is sampled at over its horizon (rule 5, and ||Y theta_hat|| of rule 3).
REFERENCE_SAMPLES = 64
_FALLBACK_HORIZON = 10.0  # [s] a reference that names no period or end


class DesignWarning(UserWarning):
    """A design check's error or warning, emitted by :func:`omniadapt.simulate` at the start of a run."""


def _velocity_matrices(nominal: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(M_eff, D) at theta = 0, rest: M of (17) with the wheels' I_w, D = H^T I_b H / r^2 of (20)."""
    H = wheel_matrix(0.0, nominal)
    D = H.T @ (np.asarray(nominal.physics.b)[:, None] * H) / nominal.geometry.r**2  # (20)
    return mass_matrix(0.0, nominal), D


def robust_weight(law: type, n_wheels: int) -> float:
    """The weight of the robust term u_r at the track (rho_bar = 0): ||1 - rho_bar|| = sqrt(N) in the paper's (28),
    g = 1 - sum_i rho_bar_i pi_i = 1 in the N-wheel law's (N28b); K_F = (weight / lam0) c H^T I_a H."""
    return 1.0 if issubclass(law, SingularityFreeN) else math.sqrt(n_wheels)


def adaptive_gain_unit(law: type, nominal: Robot) -> np.ndarray:
    """The adaptive part's peak incremental force gain per unit ||w|| / delta (rule 4): K_a = (||w|| / delta) K.

    The paper's u_a,i = -r R_i S_i w_i with R_i <= 0.638 / delta (P6) gives K = 0.638 H^T I_a (S_i w_i bounded by
    ||w|| |S_i|). The N-wheel law's u_a,i = -r R_i p_i has |p_i| = pi_i |S^T w| <= ||w|| q_i^2 ||S|| / ||q||^2
    <= ||w|| |q_i| / sigma_min(H) (q = H S, |q_i| <= ||q||, ||q|| >= sigma_min(H) ||S||), so |u_a,i| is at most a
    proportional law on q_i with gain 0.638 r ||w|| / (delta sigma_min(H)), whose force gain is
    K = 0.638 H^T I_a H / sigma_min(H). sigma_min(H) does not depend on theta (H(theta) = H(0) R(theta))."""
    H = wheel_matrix(0.0, nominal)
    a = np.asarray(nominal.physics.a, dtype=float)
    if issubclass(law, SingularityFreeN):
        sigma_min = float(np.linalg.svd(H, compute_uv=False)[-1])
        return (RHO_OVER_X_PEAK / sigma_min) * (H.T @ (a[:, None] * H))
    return RHO_OVER_X_PEAK * (H.T * a)


def velocity_time_constants(nominal: Robot) -> np.ndarray:
    """The mechanical time constants of the velocity, tau_j = 1 / eig(M_eff^-1 H^T I_b H / r^2), ascending [s].

    M_eff = M + (I_w / r^2) H^T H includes the wheels' spin inertia; the motors follow (18) (tau = a u - b omega),
    so the velocity near rest obeys M_eff xi_ddot = -(H^T I_b H / r^2) xi_dot + H^T I_a u / r (20). The time
    constants do not depend on theta (module docstring). A mode with no damping (b = 0) has tau = inf.

    Parameters
    ----------
    nominal : Robot
        The nominal robot (its m, J, d, phi, b and I_w are read).

    Returns
    -------
    (3,) ndarray
        tau_j [s], ascending.
    """
    M, D = _velocity_matrices(nominal)
    rates = np.sort(np.linalg.eigvals(np.linalg.solve(M, D)).real)[::-1]  # real: M SPD, D PSD
    with np.errstate(divide="ignore"):
        return np.where(rates > 1e-12 * max(rates[0], 1e-300), 1.0 / np.maximum(rates, 1e-300), np.inf)


def _held_loop(nominal: Robot, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = exp(-A T) and G = int_0^T exp(-A t) dt M_eff^-1 of the zero-order-held velocity dynamics, exactly,
    from the generalised eigenproblem D v = lambda M_eff v (V^T M_eff V = I, so A = V Lambda V^T M_eff and
    M_eff^-1 = V V^T); a mode with lambda = 0 (b = 0) integrates: its share of G is T."""
    M, D = _velocity_matrices(nominal)
    lam, V = scipy.linalg.eigh(D, M)
    lam = np.maximum(lam, 0.0)  # D is PSD: a negative eigenvalue is round-off
    decay = np.exp(-lam * sample_time)
    lt = lam * sample_time
    held = np.where(lt > 1e-9, -np.expm1(-lt) / np.where(lt > 1e-9, lam, 1.0), sample_time)  # (1 - e^-lT)/l
    return (V * decay) @ V.T @ M, (V * held) @ V.T


def gain_margin(nominal: Robot, K_F: np.ndarray, sample_time: float) -> tuple[float, float]:
    """The sampled loop s_k+1 = (Phi - G K_F) s_k of a proportional velocity feedback F = -K_F s under a zero-order
    hold: its spectral radius and its gain margin g* (the factor on K_F at which the radius reaches 1).

    For one mode of rate a the pole is p = exp(-a T) - kappa (1 - exp(-a T)) with kappa = K_F / (M_eff a), and
    g* kappa = coth(a T / 2) (module docstring, rule 3).

    Parameters
    ----------
    nominal : Robot
        The nominal robot (M_eff and D of the velocity dynamics).
    K_F : (3, 3) ndarray
        The feedback gain, force per unit velocity error [N s/m, N m s/rad].
    sample_time : float
        The controller's sample period T [s], > 0.

    Returns
    -------
    (float, float)
        The spectral radius at K_F, and g* (inf when no gain up to 1e12 K_F makes the loop unstable).
    """
    T = positive_scalar("sample_time", sample_time)
    Phi, G = _held_loop(nominal, T)
    GK = G @ np.asarray(K_F, dtype=float)
    radius = lambda g: float(np.max(np.abs(np.linalg.eigvals(Phi - g * GK))))  # noqa: E731
    # the first crossing of radius = 1 on a fine log grid of g (one stacked eigenvalue call), then bisection
    grid = np.logspace(-6.0, 12.0, 181)
    radii = np.abs(np.linalg.eigvals(Phi[None] - grid[:, None, None] * GK[None])).max(axis=1)
    over = np.flatnonzero(radii >= 1.0)
    if over.size == 0:
        return radius(1.0), math.inf
    lo, hi = (grid[over[0] - 1] if over[0] > 0 else 0.0), grid[over[0]]
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if radius(mid) >= 1.0 else (mid, hi)
    return radius(1.0), lo


def _reference_horizon(reference) -> float:
    """One period of a periodic reference, the end of a move or a spline, else a default."""
    if hasattr(reference, "duration"):
        return float(getattr(reference, "t0", 0.0)) + float(reference.duration)
    if hasattr(reference, "times"):
        return float(np.asarray(reference.times)[-1])
    omega = float(getattr(reference, "omega", 0.0) or 0.0)
    return 2.0 * math.pi / abs(omega) if omega else _FALLBACK_HORIZON


def _reference_rows(reference, t: np.ndarray):
    if hasattr(reference, "evaluate"):
        return tuple(np.asarray(v, dtype=float) for v in reference.evaluate(t))
    refs = [reference(ti) for ti in t]
    return tuple(np.array([r[i] for r in refs], dtype=float).reshape(-1, 3) for i in range(3))


def reference_demand(nominal: Robot, reference, horizon: float, theta_hat: np.ndarray | None = None) -> dict:
    """What holding ``reference`` asks of the nominal robot, sampled at REFERENCE_SAMPLES points of [0, horizon].

    The force F = M xi_d_ddot + (V + H^T I_b H / r^2) xi_d_dot of (20) on the track (e = 0), the voltage that
    gives it, u = I_a^-1 (r H^-T (M xi_d_ddot + V xi_d_dot) + I_b H xi_d_dot / r) (the solution of
    H^T I_a u / r = F; least squares for N > 3), and ||Y theta_hat|| of (24) on the track.

    Parameters
    ----------
    nominal : Robot
        The nominal robot.
    reference : callable
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``.
    horizon : float
        The span sampled [s], > 0.
    theta_hat : (7,) ndarray, optional
        An estimate of theta of (23) for ||Y theta_hat||; without it that row is zeros.

    Returns
    -------
    dict
        ``t`` (n,), ``u`` (n, N) [V], ``force`` (n,) = ||F|| [N], ``Y_theta_hat`` (n,) [N].
    """
    horizon = positive_scalar("horizon", horizon)
    t = np.linspace(0.0, horizon, REFERENCE_SAMPLES)
    xi_d, v_d, a_d = _reference_rows(reference, t)
    a = np.asarray(nominal.physics.a)
    b = np.asarray(nominal.physics.b)
    r = nominal.geometry.r
    u = np.empty((t.size, nominal.n_wheels))
    force = np.empty(t.size)
    y_theta = np.zeros(t.size)
    at_heading: dict[float, tuple] = {}  # H, M and H^T I_a / r per heading: a held heading needs them once
    for k in range(t.size):
        th = float(xi_d[k, 2])
        if th not in at_heading:
            H = wheel_matrix(th, nominal)
            at_heading[th] = (H, mass_matrix(th, nominal), H.T * a / r)
        H, M, to_force = at_heading[th]
        F = M @ a_d[k] + H.T @ (b * (H @ v_d[k])) / r**2  # (20)
        if v_d[k, 2] != 0.0 or nominal.physics.I_w:  # V of (17) vanishes at theta_dot = 0 without I_w
            F += coriolis_matrix(th, v_d[k, 2], nominal, xy_dot=v_d[k, :2]) @ v_d[k]
        u[k] = (np.linalg.lstsq(to_force, F, rcond=None)[0] if nominal.n_wheels > 3
                else np.linalg.solve(to_force, F))  # H^T I_a u / r = F
        force[k] = np.linalg.norm(F)
        if theta_hat is not None and theta_hat.any():  # on the track: psi = -xi_d_dot, psi_dot = -xi_d_ddot (23)
            y_theta[k] = np.linalg.norm(regressor(xi_d[k], v_d[k], -v_d[k], -a_d[k], nominal) @ theta_hat)
    return {"t": t, "u": u, "force": force, "Y_theta_hat": y_theta}


def _fmt_tau(tau: np.ndarray) -> str:
    return ", ".join("inf" if not np.isfinite(x) else f"{x:.3g}" for x in tau)


def _time_constant_finding(nominal: Robot, T: float) -> Finding:
    tau = velocity_time_constants(nominal)
    with_w = f" with the wheels' I_w = {nominal.physics.I_w:.3g} kg m^2" if nominal.physics.I_w else " (I_w = 0)"
    head = (f"velocity time constants {_fmt_tau(tau)} s (1/eig of M_eff^-1 H^T I_b H / r^2{with_w}, (18)-(20)); "
            f"sample time T = {T:.3g} s")
    if tau[0] < SAMPLES_PER_TIME_CONSTANT * T:
        return Finding("warning", "time_constant", f"{head}: the fastest is {tau[0] / T:.3g} T, under "
                       f"{SAMPLES_PER_TIME_CONSTANT:g} T, so the held voltage moves it "
                       f"{100 * (1 - math.exp(-T / tau[0])):.0f} % of the way within one sample and the "
                       "continuous-time design does not describe the loop: the gains must meet the discrete margin "
                       f"(below). Remedy: sample at T <= {tau[0] / SAMPLES_PER_TIME_CONSTANT:.3g} s, or keep the "
                       "loop gain inside the discrete margin")
    return Finding("info", "time_constant", f"{head}: the fastest spans {tau[0] / T:.3g} sample times "
                   f"(>= {SAMPLES_PER_TIME_CONSTANT:g})")


def _electrical_finding(nominal: Robot, T: float) -> Finding:
    """The motors' electrical time constants L/R against the sample time (motors with inductance only)."""
    tau = nominal.physics.electrical_time_constants
    head = (f"electrical time constants L/R = {_fmt_tau(np.array(tau))} s (the motor current's lag behind the "
            f"voltage, docs/actuation.md); sample time T = {T:.3g} s")
    slowest = max(tau)
    if slowest >= T:
        return Finding("warning", "electrical_time_constant", f"{head}: the slowest is {slowest / T:.3g} T, so "
                       "the torque of (18) lags the held voltage by about L/R, a delay the discrete margin (below) "
                       "does not include. Remedy: check the loop with a run on the plant with inductance, or lower "
                       "the gains until it keeps its margin")
    return Finding("info", "electrical_time_constant", f"{head}: the slowest is {slowest / T:.3g} T, so the "
                   "current settles within a sample and (18) describes the loop")


def _feedback(controller, nominal: Robot, y_theta: float) -> tuple[np.ndarray, str]:
    """The law's proportional velocity feedback K_F near the track (rule 3) and how it was formed."""
    H = wheel_matrix(0.0, nominal)
    HaH = H.T @ (np.asarray(nominal.physics.a)[:, None] * H)
    if isinstance(controller, InverseKinematicsPID):
        note = "" if controller.ki == controller.kd == 0.0 else " (its ki and kd are not in the formula)"
        how = f"K_F = (kp / r^2) H^T I_a H, kp = {controller.kp:g}{note}"
        return (controller.kp / nominal.geometry.r**2) * HaH, how
    g = controller.gains
    c = g.k_s + y_theta / g.eps
    weight = robust_weight(type(controller), nominal.n_wheels)
    name, eq = ("(1/lam0)", "N28b") if isinstance(controller, SingularityFreeN) else ("(sqrt(N)/lam0)", "28")
    return (weight / g.lam0) * c * HaH, (
        f"K_F = {name}(k_s + ||Y theta_hat||/eps) H^T I_a H ({eq}) with "
        f"lam0 = {g.lam0:g}, k_s = {g.k_s:g}, eps = {g.eps:g}, ||Y theta_hat|| = {y_theta:.3g} N")


def _stable_sample_time(nominal: Robot, K_F: np.ndarray, T: float) -> float:
    """The largest sample time (bisection on log T below T) at which K_F keeps the asked gain margin."""
    lo, hi = T * 1e-6, T
    if gain_margin(nominal, K_F, lo)[1] < GAIN_MARGIN:
        return 0.0
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if gain_margin(nominal, K_F, mid)[1] >= GAIN_MARGIN else (lo, mid)
    return lo


def _remedy(controller, g_star: float, y_theta: float) -> str:
    f = g_star / GAIN_MARGIN  # the factor the gain must shrink to
    if isinstance(controller, InverseKinematicsPID):
        return f"kp <= {controller.kp * f:.3g}"
    g = controller.gains
    target = f * (g.k_s + y_theta / g.eps)
    k_s = min(g.k_s, 0.5 * target)
    eps = y_theta / (target - k_s) if y_theta > 0.0 else g.eps
    return f"k_s + ||Y theta_hat||/eps <= {target:.3g} N s/m, e.g. k_s = {k_s:.3g} and eps >= {eps:.3g}"


def _margin_findings(controller, nominal: Robot, T: float, y_theta: float, where: str) -> list[Finding]:
    out = []
    if isinstance(controller, SINGULARITY_FREE) and controller.gains.eps == 0.0:
        return [Finding("warning", "discrete_margin", "eps = 0: the robust term of (28) switches (infinite gain at "
                        "S = 0), so no sampled loop can hold a margin; it chatters at the sample rate. Remedy: a "
                        "boundary layer eps > 0 (Remark 2, ERRATA 9)")]
    K_F, how = _feedback(controller, nominal, y_theta)
    radius, g_star = gain_margin(nominal, K_F, T)
    head = (f"discrete margin at T = {T:.3g} s: {how}{where}; the held loop s_k+1 = (Phi - G K_F) s_k has spectral "
            f"radius {radius:.3g} and gain margin g* = {g_star:.3g} (the factor on K_F at which it turns unstable; "
            "for one mode of rate a: kappa = K_F/(M_eff a) < coth(a T/2))")
    if g_star < GAIN_MARGIN:
        T_ok = _stable_sample_time(nominal, K_F, T)
        level, what = ("error", "the sampled loop is unstable") if g_star <= 1.0 else (
            "warning", f"under the {GAIN_MARGIN:g}x asked, the loop rings")
        out.append(Finding(level, "discrete_margin", f"{head}: {what}. Remedy: {_remedy(controller, g_star, y_theta)}"
                           + (f", or sample at T <= {T_ok:.3g} s" if T_ok > 0.0 else "")))
    else:
        out.append(Finding("info", "discrete_margin", f"{head}: >= {GAIN_MARGIN:g}"))
    if isinstance(controller, SINGULARITY_FREE):
        g = controller.gains
        w = y_theta + g.k_s * g.eps  # ||w|| = ||k_s S + Y theta_hat|| at ||S|| = eps
        K_a = (w / g.delta) * adaptive_gain_unit(type(controller), nominal)
        radius_a, g_a = gain_margin(nominal, K_F + K_a, T)
        form = ("H^T I_a H / sigma_min(H) (N28a)" if isinstance(controller, SingularityFreeN) else "H^T I_a (28)")
        msg = (f"the adaptive term u_a: peak incremental gain 0.638 ||w|| / delta {form} with delta = "
               f"{g.delta:g}, ||w|| = {w:.3g} N (at |(HS)_i a_hat_i| = 1.12 delta); with K_F the held loop's "
               f"radius is {radius_a:.3g}, gain margin {g_a:.3g}")
        if g_a <= 1.0:
            out.append(Finding("warning", "adaptive_gain", f"{msg}: once |(HS)_i a_hat_i| nears delta the sampled "
                               "law chatters or loses track. Remedy: a wider transition, delta >= "
                               f"{g.delta / g_a * GAIN_MARGIN if np.isfinite(g_a) and g_a > 0 else math.inf:.3g} "
                               "(the margin asked if u_a's gain were all; K_F's own remedy first, if it has one), "
                               "or a shorter sample time"))
        else:
            out.append(Finding("info", "adaptive_gain", msg))
    return out


def _voltage_finding(demand: dict, u_max: float) -> Finding:
    peak = np.abs(demand["u"])
    k, i = np.unravel_index(int(np.argmax(peak)), peak.shape)
    u_pk, t_pk = float(peak[k, i]), float(demand["t"][k])
    head = (f"holding the reference takes |u| up to {u_pk:.3g} (wheel {i + 1}, t = {t_pk:.3g} s; "
            f"u = I_a^-1 (r H^-T (M xi_d_ddot + V xi_d_dot) + I_b H xi_d_dot / r) of (17)-(20), nominal parameters, "
            f"in u's unit: V for the motors of (18), rad/s for a velocity servo) against u_max = {u_max:g}")
    if u_pk > u_max:
        return Finding("error", "saturation_ahead", f"{head}: saturation ahead, the reference cannot be held. "
                       f"Remedy: a slower reference (by about {u_pk / u_max:.2g}x in speed and acceleration) or "
                       "a higher supply")
    if u_pk > VOLTAGE_HEADROOM * u_max:
        return Finding("warning", "saturation_ahead", f"{head}: {100 * u_pk / u_max:.0f} % of it, too little left for "
                       "the feedback. Remedy: a slower reference or a higher supply")
    return Finding("info", "saturation_ahead", f"{head}: {100 * u_pk / u_max:.0f} % of it")


def check_design(nominal: Robot, controller, *, sample_time: float | None, u_max: float | None,
                 reference=None, horizon: float | None = None) -> tuple[Finding, ...]:
    """Check a controller's design against a nominal robot, a sample time and a supply, before anything runs.

    The checks, their formulas and their rules are in the module docstring and ``docs/design.md``: velocity time
    constants against the sample time (rule 1; with motor inductance the electrical ones L/R too), lambda_0 against
    (25) (rule 2), the discrete margin of the law's proportional loop (rule 3) and the adaptive part's peak gain
    (rule 4), the voltage the reference needs against u_max (rule 5). Rules 2 and 4 apply to
    :class:`SingularityFreeAdaptive` and :class:`SingularityFreeN` (any N), rule 3 to them and to
    :class:`InverseKinematicsPID`; other controllers get rules
    1 and 5 only.

    Parameters
    ----------
    nominal : Robot
        The nominal robot (a model's derived one: ``MjcfPlant(...).robot``).
    controller : Controller
        The controller, e.g. ``paper_controller()``.
    sample_time : float or None
        The controller's sample period [s]; None (continuous time) skips rules 1, 3 and 4.
    u_max : float or None
        The supply's limit on ``|u_i|`` [V, or the set-point's unit for a velocity servo]; None skips rule 5.
    reference : callable, optional
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``: rule 5 and ||Y theta_hat|| in rules 3-4 need it.
    horizon : float, optional
        The span of the reference sampled [s]; default: one period of a periodic reference, the end of a move
        or spline, else 10 s.

    Returns
    -------
    tuple of Finding
        Errors, warnings and notes, each with its numbers and a remedy.
    """
    if not isinstance(nominal, Robot):
        raise ValueError(f"nominal = {nominal!r}: must be an omniadapt Robot (a model's: MjcfPlant(...).robot)")
    T = None if sample_time is None else positive_scalar("sample_time", sample_time)
    u_lim = None if u_max is None else positive_scalar("u_max", u_max)
    findings: list[Finding] = []
    adaptive = isinstance(controller, SINGULARITY_FREE)
    if T is not None:
        findings.append(_time_constant_finding(nominal, T))
        if nominal.physics.has_inductance:
            findings.append(_electrical_finding(nominal, T))
    if adaptive:
        lam0 = controller.gains.lam0
        bound = check_lambda0(lam0, nominal, warn=False)
        if lam0 > bound:
            findings.append(Finding("error", "lambda0_bound", f"lam0 = {lam0:g} exceeds the bound {bound:.4g} of (25) "
                                    f"(the smallest eigenvalue of H^T I_a H) by a factor {lam0 / bound:.2f}: Theorem 1 "
                                    f"is not guaranteed (ERRATA 8). Remedy: lam0 <= {bound:.4g}"))
        else:
            findings.append(Finding("info", "lambda0_bound", f"lam0 = {lam0:g} <= the bound {bound:.4g} of (25)"))
    demand = None
    if reference is not None and (u_lim is not None or (T is not None and adaptive)):
        span = _reference_horizon(reference) if horizon is None else horizon
        demand = reference_demand(nominal, reference, span, controller.gains.theta_hat0 if adaptive else None)
    if T is not None and (adaptive or isinstance(controller, InverseKinematicsPID)):
        if adaptive and demand is not None:
            y_theta = float(max(demand["force"].max(), demand["Y_theta_hat"].max()))  # Y theta = -F on the track
            where = " (peak along the reference, of theta_hat0's and the nominal theta's)"
        else:
            y_theta, where = 0.0, " (no reference: the gain at rest)" if adaptive else ""
        findings.extend(_margin_findings(controller, nominal, T, y_theta, where))
    if demand is not None and u_lim is not None:
        findings.append(_voltage_finding(demand, u_lim))
    return tuple(findings)


#: Findings that :func:`design_warnings` leaves out: the lambda_0 bound is a property of the law's guarantee, not
#: of one run, and Section IV's printed lam0 = 0.1 violates it knowingly (ERRATA 8); check_design reports it.
_NOT_WARNED = ("lambda0_bound",)


def _checks_of_run(nominal, controller, sample_time, u_max, reference, horizon) -> tuple[Finding, ...]:
    with np.errstate(all="ignore"):
        return check_design(nominal, controller, sample_time=sample_time, u_max=u_max, reference=reference,
                            horizon=horizon)


_cached_checks = functools.lru_cache(maxsize=64)(_checks_of_run)


def design_warnings(plant, controller, reference, *, sample_time: float | None, u_max: float | None,
                    horizon: float) -> None:
    """Warn (:class:`DesignWarning`) with the errors and warnings of :func:`check_design` for one run.

    Only for the controllers the checks know and a three-wheel nominal robot (``plant`` or ``plant.robot``);
    a check that cannot be evaluated (say, a reference that fails at a sampled time) is skipped, so the run and
    its result are never changed.

    Parameters
    ----------
    plant : Robot or Plant
        The run's plant; its robot is the nominal one of the checks.
    controller : Controller
        The run's controller.
    reference : callable
        The run's reference.
    sample_time : float or None
        The sampled mode's period [s]; None in continuous mode.
    u_max : float or None
        The run's saturation [V], or None.
    horizon : float
        The run's length [s].
    """
    if not isinstance(controller, (*SINGULARITY_FREE, InverseKinematicsPID)):
        return
    nominal = plant if isinstance(plant, Robot) else getattr(plant, "robot", None)
    if not isinstance(nominal, Robot) or nominal.n_wheels != controller.geometry.n_wheels:
        return
    if sample_time is None and u_max is None:
        return
    args = (nominal, controller, sample_time, u_max, reference, horizon)
    try:
        try:
            found = _cached_checks(*args)  # repeated runs (sweeps, tests) of one design check it once
        except TypeError:  # an unhashable controller or reference (arrays among its fields)
            found = _checks_of_run(*args)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return
    for f in found:
        if f.level != "info" and f.code not in _NOT_WARNED:
            warnings.warn(str(f), DesignWarning, stacklevel=3)
