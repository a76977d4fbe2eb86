"""omniadapt: modelling, simulation and singularity-free adaptive control of uncertain omnidirectional robots.

Implements Huang & Hung, "Singularity-Free Adaptive Control for Uncertain Omnidirectional Mobile Robots",
with the corrections of ``docs/errata.md`` (cited as ERRATA n).
"""

# ruff: noqa: F401  (the TYPE_CHECKING imports at the end only tell static tools what __getattr__ serves)

__version__ = "0.4.0"

# Nothing is imported here, not even typing: the command line imports this package before its Ctrl-C handler
# is in place, and a Ctrl-C during an import then is a traceback. The public names, by the module that defines
# them, are imported on first use (PEP 562), so NumPy, SciPy and Numba load inside the handler.
TYPE_CHECKING = False  # typing.TYPE_CHECKING, which static tools read as True
_EXPORTS = {
    "controllers": ("AdaptiveGains", "CertaintyEquivalenceAdaptive", "ComputedTorqueOracle", "DesignWarning",
                    "InverseKinematicsPID", "PureAdaptiveLinearizing", "SingularityFreeAdaptive", "check_design",
                    "SingularityFreeN",
                    "check_lambda0", "design_controller", "paper_controller",
                    "paper_gains", "robust_controller"),
    "model": ("Geometry", "Physics", "Robot", "paper_robot", "Wheel", "omni4_robot", "mecanum4_robot"),
    "references": ("PAPER_INITIAL_STATE", "Circle", "FigureEight", "QuinticMove", "RotatingCircle", "WaypointSpline",
                   "paper_reference"),
    "simulation": ("Actuation", "BatchResult", "DivergenceLimits", "Metrics", "SimResult", "simulate",
                   "simulate_batch"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted([*_MODULE_OF, "__version__"])


def __getattr__(name: str):
    import importlib

    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
    elif not name.startswith("__"):  # a subpackage, as `import omniadapt; omniadapt.model` has always allowed
        try:
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module 'omniadapt' has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module 'omniadapt' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_MODULE_OF})


if TYPE_CHECKING:  # what static tools and IDEs see
    from .controllers import (
        AdaptiveGains,
        CertaintyEquivalenceAdaptive,
        ComputedTorqueOracle,
        DesignWarning,
        InverseKinematicsPID,
        PureAdaptiveLinearizing,
        SingularityFreeAdaptive,
        SingularityFreeN,
        check_design,
        check_lambda0,
        design_controller,
        paper_controller,
        paper_gains,
        robust_controller,
    )
    from .model import Geometry, Physics, Robot, Wheel, mecanum4_robot, omni4_robot, paper_robot
    from .references import (
        PAPER_INITIAL_STATE,
        Circle,
        FigureEight,
        QuinticMove,
        RotatingCircle,
        WaypointSpline,
        paper_reference,
    )
    from .simulation import Actuation, BatchResult, DivergenceLimits, Metrics, SimResult, simulate, simulate_batch
