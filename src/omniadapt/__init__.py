"""omniadapt: modelling, simulation and singularity-free adaptive control of uncertain omnidirectional robots.

Implements Huang & Hung, "Singularity-Free Adaptive Control for Uncertain Omnidirectional Mobile Robots",
with the corrections of ``shared/paper/ERRATA.md``.
"""

from .controllers import (
    AdaptiveGains,
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    check_lambda0,
    paper_controller,
    paper_gains,
    robust_controller,
)
from .model import Geometry, Physics, Robot, paper_robot
from .references import (
    PAPER_INITIAL_STATE,
    Circle,
    FigureEight,
    QuinticMove,
    RotatingCircle,
    WaypointSpline,
    paper_reference,
)
from .simulation import BatchResult, DivergenceLimits, Metrics, SimResult, simulate, simulate_batch

__version__ = "0.2.0"

__all__ = [
    "PAPER_INITIAL_STATE",
    "AdaptiveGains",
    "BatchResult",
    "CertaintyEquivalenceAdaptive",
    "Circle",
    "ComputedTorqueOracle",
    "DivergenceLimits",
    "FigureEight",
    "Geometry",
    "InverseKinematicsPID",
    "Metrics",
    "Physics",
    "PureAdaptiveLinearizing",
    "QuinticMove",
    "Robot",
    "RotatingCircle",
    "SimResult",
    "SingularityFreeAdaptive",
    "WaypointSpline",
    "__version__",
    "check_lambda0",
    "paper_controller",
    "paper_gains",
    "paper_reference",
    "paper_robot",
    "robust_controller",
    "simulate",
    "simulate_batch",
]
