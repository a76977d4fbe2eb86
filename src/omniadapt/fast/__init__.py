"""Compiled fast path (Numba): kernels of the plant, the five controllers and the references
(:mod:`.kernels`), the simulation loops (:mod:`.loops`), the registry of what has a kernel (:mod:`.registry`)
and a real-time controller step (:class:`ControllerStep`).

This package depends on the model, the controllers and the references, never on the simulation layer, which
drives it through omniadapt.simulation.backends.numba.
"""

from __future__ import annotations

from .registry import controller_kernel, reference_kernel
from .step import ControllerStep

__all__ = ["ControllerStep", "controller_kernel", "reference_kernel"]
