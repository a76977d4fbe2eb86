"""Closed-loop simulation (Section IV): :func:`simulate`, its :class:`SimResult` and metrics."""

from .actuation import Actuation
from .batch import BatchResult, BatchRun, simulate_batch
from .metrics import Metrics, compute_metrics
from .result import SimResult
from .sensing import Sensing
from .simulate import Budget, DivergenceLimits, output_grid, simulate
from .status import Stop

__all__ = [
    "Actuation",
    "BatchResult",
    "BatchRun",
    "Budget",
    "DivergenceLimits",
    "Metrics",
    "Sensing",
    "SimResult",
    "Stop",
    "compute_metrics",
    "output_grid",
    "simulate",
    "simulate_batch",
]
