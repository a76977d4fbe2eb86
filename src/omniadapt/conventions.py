"""What every path of the closed loop agrees on, written once: why a run stopped (:class:`Stop`), the velocity
filters' integer codes, the measurement-noise draw, and where the series of rho(z)/z takes over.

The NumPy reference (:mod:`omniadapt.simulation`), the compiled loops (:mod:`omniadapt.fast`) and the C export
(:mod:`omniadapt.export`) read these from here, so that they cannot drift apart. This module sits below every other
one (it imports nothing of omniadapt), so any layer may read it.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Stop(IntEnum):
    """The reason a run ended. The values are the status codes the compiled loops return (fast/kernels.py binds
    them to module globals, which Numba compiles as constants)."""

    OK = 0
    NONFINITE_U = 1
    BIG_U = 2
    BAD_STATE = 3
    SMALL_STEP = 4
    MAX_STEPS = 5
    SOLVER_FAILED = 6
    NONFINITE_REF = 7

    @property
    def status(self) -> str:
        """"ok" or "diverged" (lost_track is decided from the recorded errors, by simulation.simulate.assemble)."""
        return "ok" if self is Stop.OK else "diverged"

    def message(self, limits, value: float | None = None) -> str:
        """The one message of this reason.

        Parameters
        ----------
        limits : DivergenceLimits
            The limits of the run: the message names the one that tripped.
        value : float, optional
            The value that tripped it, where known (the peak |u| of a voltage trip).

        Returns
        -------
        str
            One line, the same for every backend.
        """
        seen = "" if value is None else f" (|u| = {value:.3g} V)"
        return {
            Stop.OK: "reached t_final",
            Stop.NONFINITE_U: "non-finite voltage (control singularity)",
            Stop.BIG_U: f"voltage beyond {limits.voltage:g} V{seen} (control singularity or instability)",
            Stop.BAD_STATE: f"state non-finite or beyond {limits.state:g} (the plant blew up)",
            Stop.SMALL_STEP: f"step size collapsed below {limits.min_step:g} s (stiff blow-up or singularity)",
            Stop.MAX_STEPS: (f"more than {limits.steps_per_second:g} solver steps per simulated second (a chattering "
                             "or stiff loop; raise DivergenceLimits.steps_per_second, or use mode='sampled')"),
            Stop.SOLVER_FAILED: "the ODE solver failed",
            Stop.NONFINITE_REF: "the reference returned a non-finite value (check the reference, not the controller)",
        }[self]


# The velocity filters' codes (simulation/filters.VelocityFilter.code(), the compiled loops' ``fkind``); 0 is none.
FILTER_NONE, FILTER_LOWPASS, FILTER_ALPHA_BETA = 0, 1, 2
FILTER_CODES = {"lowpass": FILTER_LOWPASS, "alpha_beta": FILTER_ALPHA_BETA}

# Below |x/delta| = SERIES_BELOW the series rho(x)/x = (x/delta^2)(1 - u^2/2 + u^4/6 - ...) of (26) is exact to
# u^6/24 < 1e-19 relative, while -expm1(-u^2)/x would lose all digits once u^2 underflows (|x| ~ 1e-300) (ERRATA 7).
SERIES_BELOW = 1e-3


def draw_noise(scale: np.ndarray, rng: np.random.Generator, n: int) -> np.ndarray:
    """The measurement noise of the next n samples.

    Drawn chunk by chunk from one Generator, the stream is the same however a run is chunked, so every backend and
    the batch kernels, calling this, see the same noise.

    Parameters
    ----------
    scale : numpy.ndarray
        (6,) standard deviations of [xi, xi_dot] (RunSpec.noise, concatenated).
    rng : numpy.random.Generator
        The run's generator.
    n : int
        Samples to draw.

    Returns
    -------
    numpy.ndarray
        (n, 6) noise, added to the measured state.
    """
    return rng.standard_normal((n, 6)) * scale
