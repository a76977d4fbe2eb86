"""A compiled controller step for real-time loops, callable from Python at sub-microsecond overhead."""

from __future__ import annotations

import numpy as np

from . import kernels as k
from .encode import DIAGNOSTICS, controller_params


class ControllerStep:
    """One controller evaluation per call, on a preallocated buffer.

    Fast use (what benchmarks/run.py times)::

        step = ControllerStep(paper_controller())
        step.xc[:] = step.initial_state
        loop:
            step.io[0] = t; step.x[:] = measured; step.ref[:] = ref9     # ref9 = [xi_d, xi_d_dot, xi_d_ddot]
            step.run()                                                  # fills step.u, step.dxc, step.diag
            step.xc += T * step.dxc                                     # the sampled mode's discrete rule

    Convenience use: ``u, dxc = step(t, x, xc, ref9)`` copies its inputs in first (slower, same numbers).
    The arrays ``x, xc, ref, u, dxc, diag`` are views into ``io``; write into them, do not rebind them.
    """

    def __init__(self, controller) -> None:
        enc = controller_params(controller)
        if enc is None:
            raise ValueError(f"no compiled kernel for {type(controller).__name__}")
        self.kind, self.C = enc
        self.n_states = nc = controller.n_states
        self.initial_state = controller.initial_state()
        self.io = np.zeros(37 + 2 * nc)
        a = 7 + nc
        self.x, self.xc, self.ref = self.io[1:7], self.io[7:a], self.io[a:a + 9]
        self.u, self.dxc, self.diag = self.io[a + 9:a + 12], self.io[a + 12:a + 12 + nc], self.io[a + 12 + nc:]
        self.diagnostic_names = DIAGNOSTICS[self.kind]
        self.work = np.zeros(64)
        self._kernel = k.controller_step_io

    def run(self) -> None:
        """Evaluate at the inputs in ``io``; results land in ``u``, ``dxc`` and ``diag``."""
        self._kernel(self.kind, self.C, self.io, self.work)

    def __call__(self, t: float, x: np.ndarray, xc: np.ndarray, ref9: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.io[0] = t
        self.x[:] = x
        self.xc[:] = xc
        self.ref[:] = ref9
        self.run()
        return self.u.copy(), self.dxc.copy()
