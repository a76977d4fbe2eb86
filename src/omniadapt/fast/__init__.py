"""Compiled fast path (Numba) for the plant, the five controllers, the references and both simulation modes.

:func:`plan` returns a :class:`FastPlan` for a supported (robot, controller, reference), or None, in which case
:func:`omniadapt.simulate` falls back to the NumPy reference implementation.
"""

from __future__ import annotations

from .plan import FastPlan, plan
from .step import ControllerStep

__all__ = ["ControllerStep", "FastPlan", "plan"]
