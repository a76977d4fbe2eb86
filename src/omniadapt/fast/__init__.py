"""Compiled fast path (Numba): kernels of the plant, the five controllers and the references
(``kernels``), the simulation loops (``loops``), the registry of what has a kernel (``registry``)
and a real-time controller step (:class:`ControllerStep`).

This package depends on the model, the controllers and the references, never on the simulation layer, which
drives it through omniadapt.simulation.backends.numba.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def _cache_dir() -> Path:
    """Where the compiled kernels are cached: a folder named after a hash of the sources they depend on.

    Numba's cache checks only each function's own file, so a change in kernels.py (or in a dataclass whose fields
    define a layout) would leave loops.py's cached machine code running the old kernels, silently. Keying the
    folder by the sources makes every change recompile. NUMBA_CACHE_DIR, if set, is the base folder.
    """
    pkg = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for sub in ("fast", "controllers", "model"):
        for f in sorted((pkg / sub).glob("*.py")):
            digest.update(f.name.encode() + f.read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        local = Path(__file__).resolve().parent / "__pycache__"
        base = local if os.access(local if local.exists() else local.parent, os.W_OK) else \
            Path.home() / ".cache" / "omniadapt"
    return Path(base) / f"omniadapt-{digest.hexdigest()[:16]}"


numba.config.CACHE_DIR = str(_cache_dir())  # before any kernel is defined: its cache locator reads it then

from .registry import controller_kernel, reference_kernel  # noqa: E402
from .step import ControllerStep  # noqa: E402

__all__ = ["ControllerStep", "controller_kernel", "reference_kernel"]
