"""Measurement filtering of the sampled mode: a filter on the measured velocity xi_dot (the pose is passed as
measured, and the plant's true state, which is what a result records, is never filtered).

Two kinds, each with one parameter, ``cutoff`` [Hz], that places its pole(s) at p = exp(-2 pi cutoff T):

- ``"lowpass"``: first order, v_hat_k = v_hat_k-1 + (1 - p) (v_k - v_hat_k-1); unit DC gain, and a ramp is
  followed with a lag of T p / (1 - p) (about 1 / (2 pi cutoff)).
- ``"alpha_beta"``: an alpha-beta tracker of the velocity and its rate, which follows a ramp with no lag:
  predict v- = v_hat + T r_hat, innovation q = v_k - v-, then v_hat = v- + alpha q, r_hat = r_hat + (beta / T) q.
  Its error dynamics z^2 - (2 - alpha - beta) z + (1 - alpha) have a double pole at p when alpha = 1 - p^2 and
  beta = (1 - p)^2 (critically damped).

Both start at the first measurement (v_hat_0 = v_0, r_hat_0 = 0), so the filter adds no start-up transient. The
compiled sampled loop (fast/loops._filter_velocity) implements the same arithmetic, operation for operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import describe, positive_scalar
from ..conventions import FILTER_CODES

KINDS = tuple(FILTER_CODES)


@dataclass(frozen=True)
class VelocityFilter:
    """A velocity filter: ``kind`` ("lowpass" or "alpha_beta") and ``cutoff`` [Hz] (see the module)."""

    kind: str
    cutoff: float

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"velocity_filter kind = {describe(self.kind)}: must be one of {', '.join(KINDS)}")
        object.__setattr__(self, "cutoff", positive_scalar("velocity_filter cutoff", self.cutoff))

    def coefficients(self, sample_time: float) -> tuple[float, float]:
        """(gain, beta): lowpass (1 - p, 0); alpha_beta (alpha, beta)."""
        p = math.exp(-2.0 * math.pi * self.cutoff * sample_time)
        return (1.0 - p, 0.0) if self.kind == "lowpass" else (1.0 - p * p, (1.0 - p) ** 2)

    def code(self) -> int:
        """The kind as the compiled loop's integer (0 is no filter)."""
        return FILTER_CODES[self.kind]

    def record(self) -> dict:
        return {"kind": self.kind, "cutoff": self.cutoff}

    def start(self, sample_time: float) -> VelocityFilterRun:
        return VelocityFilterRun(self.kind, *self.coefficients(sample_time), sample_time)


class VelocityFilterRun:
    """The filter's working memory over one run: ``update(v)`` takes the measured velocity (3,) of one sample and
    returns its filtered value."""

    def __init__(self, kind: str, gain: float, beta: float, sample_time: float) -> None:
        self.kind, self.gain, self.beta, self.T = kind, gain, beta, sample_time
        self.v_hat: np.ndarray | None = None
        self.rate = np.zeros(3)

    def update(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if self.v_hat is None:
            self.v_hat = v.copy()
        elif self.kind == "lowpass":
            self.v_hat = self.v_hat + self.gain * (v - self.v_hat)
        else:
            pred = self.v_hat + self.T * self.rate
            q = v - pred
            self.v_hat = pred + self.gain * q
            self.rate = self.rate + (self.beta / self.T) * q
        return self.v_hat.copy()


def check_velocity_filter(spec, sample_time: float, name: str = "velocity_filter cutoff") -> VelocityFilter | None:
    """Validate the ``velocity_filter`` option: None, a VelocityFilter, or a dict {kind, cutoff}; its cutoff
    must lie below the Nyquist frequency 1 / (2 sample_time). ``name``: the cutoff's name in the message (the
    sensing chain's alpha-beta estimator calls it sensing.cutoff)."""
    if spec is None:
        return None
    if isinstance(spec, dict):
        unknown = set(spec) - {"kind", "cutoff"}
        if unknown or "kind" not in spec or "cutoff" not in spec:
            raise ValueError(f"velocity_filter = {describe(spec)}: must be {{'kind': 'lowpass' | 'alpha_beta', "
                             f"'cutoff': <Hz>}}")
        spec = VelocityFilter(spec["kind"], spec["cutoff"])
    if not isinstance(spec, VelocityFilter):
        raise ValueError(f"velocity_filter = {describe(spec)}: must be a dict {{'kind', 'cutoff'}} or a "
                         "VelocityFilter")
    nyquist = 0.5 / sample_time
    if spec.cutoff >= nyquist:
        raise ValueError(f"{name} = {spec.cutoff:g} Hz: must be below the Nyquist frequency "
                         f"1 / (2 sample_time) = {nyquist:g} Hz; lower it, or shorten sample_time")
    return spec
