"""Controllers of Section III and the baselines needed to judge them.

- :class:`SingularityFreeAdaptive`: the proposed law (26)-(30);
- :class:`SingularityFreeN`: a singularity-free law for N >= 3 wheels (docs/n-wheel.md);
- :class:`PureAdaptiveLinearizing`: Fig. 5's singular baseline;
- :class:`CertaintyEquivalenceAdaptive`: the textbook adaptive law with projection;
- :class:`ComputedTorqueOracle`: full knowledge of the true robot;
- :class:`InverseKinematicsPID`: inverse kinematics with wheel-speed PIDs (ref. [3]).
"""

from .base import Controller, Reference, Tracking, tracking
from .certainty_equivalence import CertaintyEquivalenceAdaptive
from .design import design_controller
from .feasibility import DesignWarning, check_design, gain_margin, reference_demand, velocity_time_constants
from .gains import AdaptiveGains
from .oracle import ComputedTorqueOracle
from .paper import LambdaBoundWarning, check_lambda0, paper_controller, paper_gains, robust_controller
from .pid import InverseKinematicsPID
from .pure_adaptive import PureAdaptiveLinearizing
from .singularity_free import SingularityFreeAdaptive
from .singularity_free_n import SingularityFreeN
from .switching import rho, rho_over_x

__all__ = [
    "AdaptiveGains",
    "CertaintyEquivalenceAdaptive",
    "ComputedTorqueOracle",
    "Controller",
    "DesignWarning",
    "InverseKinematicsPID",
    "LambdaBoundWarning",
    "PureAdaptiveLinearizing",
    "Reference",
    "SingularityFreeAdaptive",
    "SingularityFreeN",
    "Tracking",
    "check_design",
    "check_lambda0",
    "design_controller",
    "gain_margin",
    "paper_controller",
    "paper_gains",
    "reference_demand",
    "robust_controller",
    "rho",
    "rho_over_x",
    "tracking",
    "velocity_time_constants",
]
