"""The fast path's registry: which exact classes have a compiled kernel, with their kind, encoder, diagnostics
and projection.

A controller or reference class names its kernel where it is defined (``@register_controller(...,
kernel="singularity_free")`` in omniadapt.registry); this table says what that name means here. Lookups use the
exact type, so a subclass, or any class without a kernel, takes the NumPy reference path, and the reason is
recorded on the result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .. import registry
from ..controllers import (
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
)
from . import encode
from . import kernels as k


@dataclass(frozen=True)
class Kernel:
    """One compiled kernel: the kind the dispatch switches on, the encoder of its parameter layout, the names of
    the diagnostics it writes (3 each, in order), whether the sampled loop applies its projection, and
    ``refusal(obj) -> str``, why it cannot run an instance of its class ("" when it can; None: it runs them all)."""

    kind: int
    encode: Callable
    diagnostics: tuple[str, ...] = ()
    projection: bool = False
    refusal: Callable[[object], str] | None = None


CONTROLLER_KERNELS: dict[str, Kernel] = {
    "singularity_free": Kernel(k.SF, encode.adaptive_params, SingularityFreeAdaptive.DIAGNOSTICS),
    "pure_adaptive": Kernel(k.PURE, encode.adaptive_params, PureAdaptiveLinearizing.DIAGNOSTICS),
    "certainty_equivalence": Kernel(k.CE, encode.adaptive_params, CertaintyEquivalenceAdaptive.DIAGNOSTICS,
                                    projection=True),
    "oracle": Kernel(k.ORACLE, encode.oracle_params, ComputedTorqueOracle.DIAGNOSTICS,
                     refusal=encode.oracle_refusal),
    "pid": Kernel(k.PID, encode.pid_params, InverseKinematicsPID.DIAGNOSTICS),
}

REFERENCE_KERNELS: dict[str, Kernel] = {
    "circle": Kernel(k.REF_CIRCLE, encode.circle_params),
    "figure_eight": Kernel(k.REF_EIGHT, encode.figure_eight_params),
    "quintic": Kernel(k.REF_QUINTIC, encode.quintic_params),
    "spline": Kernel(k.REF_SPLINE, encode.spline_params),
}


def _lookup(entry, table: dict[str, Kernel], obj: object, what: str) -> tuple[Kernel | None, str]:
    if entry is None:
        registered = [e.cls for e in (registry.CONTROLLERS if what == "controller" else registry.REFERENCES).values()]
        parent = next((c.__name__ for c in registered if isinstance(obj, c)), None)
        why = f"a subclass of {parent}, and the fast path is keyed by exact type" if parent else "not registered"
        return None, f"{what} {type(obj).__name__} has no compiled kernel ({why})"
    if entry.kernel is None:
        return None, f"{what} {type(obj).__name__} has no compiled kernel"
    if entry.kernel not in table:
        raise KeyError(f"{what} {type(obj).__name__} names kernel {entry.kernel!r}, which omniadapt.fast does not "
                       f"define (known: {', '.join(table)})")
    kern = table[entry.kernel]
    why = kern.refusal(obj) if kern.refusal is not None else ""
    why = why or encode.geometry_refusal(getattr(obj, "geometry", None))
    if why:
        return None, f"{what} {type(obj).__name__} has no compiled kernel for this instance: {why}"
    return kern, ""


def controller_kernel(controller: object) -> tuple[Kernel | None, str]:
    """(kernel, "") for a controller whose exact type has one, else (None, why not).

    Parameters
    ----------
    controller : Controller
        Any controller; a subclass of a registered class does not inherit its kernel.

    Returns
    -------
    tuple of (Kernel or None, str)
    """
    return _lookup(registry.controller_entry(controller), CONTROLLER_KERNELS, controller, "controller")


def reference_kernel(reference: object) -> tuple[Kernel | None, str]:
    """(kernel, "") for a reference whose exact type has one, else (None, why not).

    Parameters
    ----------
    reference : callable
        Any reference; a subclass of a registered class does not inherit its kernel.

    Returns
    -------
    tuple of (Kernel or None, str)
    """
    return _lookup(registry.reference_entry(reference), REFERENCE_KERNELS, reference, "reference")
