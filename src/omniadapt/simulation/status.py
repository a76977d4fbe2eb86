"""Why a run stopped: :class:`Stop` (one enumeration, one message per reason, shared by every backend and the batch;
defined in omniadapt.conventions, which the compiled loops read too) and the messages of a run that lost track."""

from __future__ import annotations

from ..conventions import Stop

__all__ = ["Stop", "lost_track_message", "off_track_message"]


def lost_track_message(t: float, bound: float) -> str:
    return (f"lost track at t = {t:.6g} s: max |e_i| passed {bound:.3g} (m or rad), the bound of "
            "DivergenceLimits.track (or twice the initial error, if larger)")


def off_track_message(final_error: float, track: float) -> str:
    return (f"ended off track: max |e_i| over the final window is {final_error:.3g} (m or rad), above "
            f"DivergenceLimits.track = {track:.3g} (twice the initial error is allowed on the way in, not at the end)")
