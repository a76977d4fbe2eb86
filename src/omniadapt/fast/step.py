"""A compiled controller step for real-time loops: one call computes u and dxc/dt from preallocated arrays."""

from __future__ import annotations

import numpy as np

from . import kernels as k
from .encode import DIAGNOSTICS, controller_params


class ControllerStep:
    """Low-overhead evaluation of a controller from Python.

    >>> step = ControllerStep(paper_controller())
    >>> u, dxc = step(t, x, xc, ref9)        # ref9 = [xi_d, xi_d_dot, xi_d_ddot] flattened, shape (9,)

    ``step.kernel(kind, C, t, x, xc, ref9, u, dxc, diag, work)`` is the jitted function itself; calling it
    with the preallocated ``step.u``, ``step.dxc``, ``step.diag``, ``step.work`` avoids every allocation
    (see ``step.call_args``) and is what benchmarks/run.py times.
    """

    def __init__(self, controller) -> None:
        enc = controller_params(controller)
        if enc is None:
            raise ValueError(f"no compiled kernel for {type(controller).__name__}")
        self.kind, self.C = enc
        self.n_states = controller.n_states
        self.u = np.zeros(3)
        self.dxc = np.zeros(max(self.n_states, 1))
        self.diag = np.zeros(3 * len(DIAGNOSTICS[self.kind]))
        self.work = np.zeros(64)
        self.kernel = k.controller_eval

    def __call__(self, t: float, x: np.ndarray, xc: np.ndarray, ref9: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.kernel(self.kind, self.C, float(t), x, xc, ref9, self.u, self.dxc, self.diag, self.work)
        return self.u, self.dxc[: self.n_states]
