"""Closed-loop simulation (Section IV): :func:`simulate`, its :class:`SimResult` and metrics."""

from .batch import BatchResult, BatchRun, simulate_batch
from .metrics import Metrics, compute_metrics
from .result import SimResult
from .simulate import DivergenceLimits, output_grid, simulate

__all__ = [
    "BatchResult",
    "BatchRun",
    "DivergenceLimits",
    "Metrics",
    "SimResult",
    "compute_metrics",
    "output_grid",
    "simulate",
    "simulate_batch",
]
