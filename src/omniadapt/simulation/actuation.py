"""The actuation chain between a controller's command and the plant's motors: delay, saturation, PWM, dead zone.

A sampled controller computes u_k at t_k; today that voltage reaches the wheels at once and is held for one
sample (zero-order hold), clipped to ``u_max`` if one is given. A real drive adds, in this order:

1. a **command delay** of k samples (bus latency, a control loop on another processor): the plant receives
   u_{j-k} over [t_j, t_j+1], and 0 V before the first command arrives (j < k);
2. the supply's **saturation** |u_i| <= u_max (as without a chain);
3. **PWM quantization**: the bridge can only realise ``pwm_levels`` evenly spaced voltages over [-u_max, u_max],
   both ends included, step q = 2 u_max / (pwm_levels - 1); the voltage goes to the nearest one (ties upwards).
   An odd number of levels includes 0 V (e.g. 511 for an 8-bit duty cycle and a direction bit); an even
   number does not (2 levels is bang-bang);
4. a **dead zone** of width ``deadband`` [V]: the classic actuator dead-zone nonlinearity (Tao & Kokotovic),
   D(u) = u - deadband sign(u) for |u| > deadband, else 0 -- the driver and the motor's static friction swallow
   the first ``deadband`` volts of either sign.

Every element is off by default (:class:`Actuation` ``()``), and a run with none on is today's run bit for bit.
The chain is applied once per sample on the NumPy reference loops (``simulation/backends/numpy.py`` and
``plant_loop.py``) and, operation for operation, on the compiled sampled loop (``fast/loops.py``, its delay line
carried between chunks; the SoA kernel has none, so batches with the chain run on the scalar kernel). See
``docs/actuation.md``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .._checks import check_delay, describe, finite_scalar, whole_number


@dataclass(frozen=True)
class Actuation:
    """The actuation chain of a sampled run (scenario section ``[actuation]``, the same keys).

    Parameters
    ----------
    delay_samples : int
        Command delay k [samples], >= 0: the plant receives the command of k samples before (0 V before the first
        one arrives). 0, the default, is no delay.
    pwm_levels : int, optional
        Number of evenly spaced voltages over [-u_max, u_max] the drive realises, >= 2 (needs ``u_max`` in the
        run); None, the default, is a continuous voltage.
    deadband : float
        Width of the dead zone [V], >= 0: D(u) = u - deadband sign(u) beyond it, 0 within. 0, the default, is none.
    """

    delay_samples: int = 0
    pwm_levels: int | None = None
    deadband: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "delay_samples", whole_number("actuation.delay_samples", self.delay_samples, 0,
                                                               1e9))
        if self.pwm_levels is not None:
            try:
                levels = whole_number("actuation.pwm_levels", self.pwm_levels, 2, 1e15)
            except ValueError:
                raise ValueError(f"actuation.pwm_levels = {describe(self.pwm_levels)}: must be a whole number >= 2 "
                                 "(the voltages the drive can realise over [-u_max, u_max]), or absent for a "
                                 "continuous voltage") from None
            object.__setattr__(self, "pwm_levels", levels)
        deadband = finite_scalar("actuation.deadband", self.deadband)
        if deadband < 0.0:
            raise ValueError(f"actuation.deadband = {describe(self.deadband)}: must be >= 0 [V] (0 is no dead zone)")
        object.__setattr__(self, "deadband", deadband)

    @property
    def active(self) -> bool:
        """Whether any element is on (else the chain is the identity, and the run is today's)."""
        return bool(self.delay_samples or self.pwm_levels is not None or self.deadband)

    def describe(self) -> str:
        """The elements that are on, as text (for ``backend_reason``), e.g. "delay_samples = 2, pwm_levels = 255"."""
        parts = [f"delay_samples = {self.delay_samples}" if self.delay_samples else "",
                 f"pwm_levels = {self.pwm_levels}" if self.pwm_levels is not None else "",
                 f"deadband = {self.deadband:g} V" if self.deadband else ""]
        return ", ".join(p for p in parts if p)

    def check(self, u_max: float | None) -> None:
        """ValueError if the chain cannot run with this saturation (PWM levels span [-u_max, u_max]; a dead zone
        as wide as u_max leaves no voltage).

        Parameters
        ----------
        u_max : float or None
            The run's voltage saturation [V].
        """
        if self.pwm_levels is not None and u_max is None:
            raise ValueError(f"actuation.pwm_levels = {self.pwm_levels} needs u_max (the levels span [-u_max, "
                             "u_max]): set u_max = <supply voltage> ([simulation] u_max in a scenario), or drop "
                             "pwm_levels")
        if u_max is not None and self.deadband >= u_max:
            raise ValueError(f"actuation.deadband = {self.deadband:g} V >= u_max = {u_max:g} V: the dead zone would "
                             "swallow every voltage the drive can apply (the motors never move); give a deadband "
                             "below u_max")

    def check_horizon(self, sample_time: float, t_final: float) -> None:
        """ValueError if the command delay reaches past the run's horizon (the plant would never receive a
        command).

        Parameters
        ----------
        sample_time : float
            The controller's sample period T [s].
        t_final : float
            The run's horizon [s].
        """
        check_delay("actuation.delay_samples", self.delay_samples, sample_time, t_final,
                    "the plant would never receive a command")

    def record(self) -> dict:
        """The options as plain values, as a result records them."""
        return {"delay_samples": self.delay_samples, "pwm_levels": self.pwm_levels, "deadband": self.deadband}

    def start(self, n_wheels: int, u_max: float | None) -> ActuationRun:
        """The working memory of one run: the delay line, filled with 0 V.

        Parameters
        ----------
        n_wheels : int
            Number of motors N (length of u).
        u_max : float or None
            The run's voltage saturation [V] (required with ``pwm_levels``).

        Returns
        -------
        ActuationRun
        """
        self.check(u_max)
        return ActuationRun(self, n_wheels, u_max)


class ActuationRun:
    """One run's actuation chain: call it once per sample with the command u_k, it returns the voltage applied
    over [t_k, t_k+1] (the delay line advances by one sample per call).

    Parameters
    ----------
    actuation : Actuation
        The chain.
    n_wheels : int
        Number of motors N.
    u_max : float or None
        The run's voltage saturation [V].
    """

    def __init__(self, actuation: Actuation, n_wheels: int, u_max: float | None) -> None:
        self.actuation, self.u_max = actuation, u_max
        # The line holds the commands sent so far, at most delay_samples of them: its memory grows with the run
        # (which the budget bounds), never with a delay longer than the run.
        self._line: deque[np.ndarray] = deque()
        self._idle = np.zeros(n_wheels)  # what the plant receives before the first command arrives

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.array(u, dtype=float)  # a copy: the line keeps it
        if self.actuation.delay_samples:
            self._line.append(u)
            u = self._line.popleft() if len(self._line) > self.actuation.delay_samples else self._idle.copy()
        if self.u_max is not None:
            u = np.clip(u, -self.u_max, self.u_max)
        a = self.actuation
        if a.pwm_levels is not None:
            u = quantize(u, self.u_max, a.pwm_levels)
        if a.deadband:
            u = dead_zone(u, a.deadband)
        return u


def quantize(u: np.ndarray, u_max: float, levels: int) -> np.ndarray:
    """The nearest of ``levels`` evenly spaced voltages over [-u_max, u_max] (ties upwards), elementwise.

    Parameters
    ----------
    u : ndarray
        Voltages [V]; beyond [-u_max, u_max] they go to the end levels.
    u_max : float
        The half range [V], > 0.
    levels : int
        Number of levels, >= 2: -u_max + j q, j = 0 .. levels - 1, q = 2 u_max / (levels - 1).

    Returns
    -------
    ndarray
        The quantized voltages [V] (NaN stays NaN).
    """
    q = 2.0 * u_max / (levels - 1)
    j = np.clip(np.floor((np.asarray(u, dtype=float) + u_max) / q + 0.5), 0.0, levels - 1.0)
    return -u_max + j * q


def dead_zone(u: np.ndarray, width: float) -> np.ndarray:
    """D(u) = u - width sign(u) for |u| > width, else 0, elementwise.

    Parameters
    ----------
    u : ndarray
        Voltages [V].
    width : float
        The dead zone's half width [V], >= 0.

    Returns
    -------
    ndarray
        The voltages past the dead zone [V].
    """
    u = np.asarray(u, dtype=float)
    return np.sign(u) * np.maximum(np.abs(u) - width, 0.0)


def check_actuation(actuation: object, u_max: float | None, mode: str) -> Actuation | None:
    """``actuation`` validated for a run: None when absent or all off (today's run), else the Actuation.

    Parameters
    ----------
    actuation : Actuation or None
        The chain.
    u_max : float or None
        The run's voltage saturation [V].
    mode : str
        "sampled" or "continuous"; the chain acts once per sample, so it needs "sampled".

    Returns
    -------
    Actuation or None
    """
    if actuation is None:
        return None
    if not isinstance(actuation, Actuation):
        raise ValueError(f"actuation = {describe(actuation)}: must be an omniadapt.Actuation(delay_samples=..., "
                         "pwm_levels=..., deadband=...)")
    if not actuation.active:
        return None
    if mode != "sampled":
        raise ValueError(f"actuation ({actuation.describe()}) needs mode='sampled': the chain acts once per sample")
    actuation.check(u_max)
    return actuation
