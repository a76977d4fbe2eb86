"""Compiled fast path (Numba): kernels of the plant, the five controllers and the references
(``kernels``), the simulation loops (``loops``), the registry of what has a kernel (``registry``)
and a real-time controller step (:class:`ControllerStep`).

This package depends on the model, the controllers and the references, never on the simulation layer, which
drives it through omniadapt.simulation.backends.numba.

Importing it installs the cache locator of ``omniadapt._numba_cache`` before any kernel is defined (Numba binds
a function's locator when it is decorated): each compiled module's machine code is keyed by the sources it depends
on. A module outside fast/ that defines cached kernels imports omniadapt._numba_cache first, the same way.
"""

from __future__ import annotations

from .. import _numba_cache

_numba_cache.install()

from .registry import controller_kernel, reference_kernel  # noqa: E402
from .step import ControllerStep  # noqa: E402

__all__ = ["ControllerStep", "controller_kernel", "reference_kernel"]
