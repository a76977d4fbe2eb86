"""The metrics a campaign stores, computed from a single run exactly as the batch computes them.

simulate_batch accumulates a sampled run's metrics inside its compiled loop (``kernels.metrics_on_rows``, sums
in sample order); :meth:`SimResult.metrics` uses NumPy's pairwise sums, which differ in the last bits. A replay
is compared with the store through the same accumulation, so "reproduces the stored metrics" means bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..simulation.batch import FINAL_WINDOW, SETTLE_TOL, _metrics_from_row
from ..simulation.metrics import Metrics


def batch_metrics(result) -> Metrics:
    """The Metrics simulate_batch stores for this run (sampled mode: its metrics kernel on the same rows;
    continuous mode: :meth:`SimResult.metrics`, which the batch uses there too)."""
    if result.options.get("mode") != "sampled" or result.options.get("backend") != "numba":
        return result.metrics()
    from ..fast import kernels as k
    from ..fast.encode import reference_params

    rkind, R = reference_params(result.reference)
    u_max = result.options.get("u_max")
    out = np.zeros(k.N_METRICS)
    t = np.ascontiguousarray(result.t)
    k.metrics_on_rows(t, np.ascontiguousarray(result.x), np.ascontiguousarray(result.u_cmd), len(t), rkind, R,
                      FINAL_WINDOW, SETTLE_TOL, -1.0 if u_max is None else float(u_max), out)
    return _metrics_from_row(out, result.status, result.diverged_at)
