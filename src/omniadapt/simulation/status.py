"""Why a run stopped: one enumeration, one message per reason, shared by every backend and the batch."""

from __future__ import annotations

from enum import IntEnum


class Stop(IntEnum):
    """The reason a run ended. The values are the status codes of the compiled loops (fast/kernels.py)."""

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
        """"ok" or "diverged" (lost_track is decided from the recorded errors, see :func:`run_status`)."""
        return "ok" if self is Stop.OK else "diverged"

    def message(self, limits, value: float | None = None) -> str:
        """The one message of this reason, with the limit that tripped (``limits``: DivergenceLimits) and, where
        known, the value that tripped it."""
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


def lost_track_message(t: float, bound: float) -> str:
    return (f"lost track at t = {t:.6g} s: max |e_i| passed {bound:.3g} (m or rad), the bound of "
            "DivergenceLimits.track (or twice the initial error, if larger)")


def off_track_message(final_error: float, track: float) -> str:
    return (f"ended off track: max |e_i| over the final window is {final_error:.3g} (m or rad), above "
            f"DivergenceLimits.track = {track:.3g} (twice the initial error is allowed on the way in, not at the end)")
