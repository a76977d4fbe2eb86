"""The fast path's view of the declarations: which exact classes have a compiled form, and where it runs.

A controller or reference class declares its compiled form where it is defined (a LawSpec or ReferenceSpec of
omniadapt.lawspec, registered with ``@register_controller(..., kernel=LAW)``); this module turns a declaration
into a :class:`Kernel`: its family (fast/dispatch), its position there, its encoder, its state count and
diagnostics. Lookups use the exact type, so a subclass, or any class without a declaration, takes the NumPy
reference path, and the reason is recorded on the result.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from .. import controllers, references, registry  # noqa: F401  (importing them registers the package's classes)
from ..controllers.base import controller_wheels
from ..lawspec import diagnostic_capacity
from . import dispatch, encode

PACKAGE = "omniadapt."  # declarations whose compiled module is in the package form one family


@dataclass(frozen=True)
class Kernel:
    """One compiled form: its declaration, the family literal its drivers are made for and its position there
    (what the family's dispatch switches on), the encoder of its flat parameters, the names of the diagnostics
    it writes (in order; ``diagnostic_sizes`` says how many entries each), its class's state count (an any-wheel
    law's instances set their own), and ``refusal(obj) -> str``, why it cannot run an instance of its class (""
    when it can; None: it runs them all)."""

    spec: object
    family: str
    index: int
    encode: Callable
    diagnostics: tuple[str, ...] = ()
    n_states: int = 0
    refusal: Callable[[object], str] | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def any_wheels(self) -> bool:
        """Whether it runs any number of wheels (on the plant in rows form), not only three in the form (9)."""
        return bool(self.spec.any_wheels)

    def diagnostic_sizes(self, n_wheels: int) -> tuple[int, ...]:
        """The entries of each diagnostic in diag, for N wheels."""
        return self.spec.diagnostic_sizes(self.diagnostics, n_wheels)

    def diagnostics_refusal(self, n_wheels: int) -> str:
        """Why the compiled loops' diag cannot hold this law's diagnostics on N wheels ("" if it can): it has
        ``lawspec.diagnostic_capacity(N)`` entries, and a law that wrote more would write past it."""
        size, room = sum(self.diagnostic_sizes(n_wheels)), diagnostic_capacity(n_wheels)
        if size <= room:
            return ""
        return (f"its {len(self.diagnostics)} diagnostics take {size} entries on {n_wheels} wheels, more than the "
                f"{room} of the compiled loops' diag (lawspec.diagnostic_capacity)")

    @property
    def lane(self) -> bool:
        """Whether it has a lane form (the SoA kernel runs it)."""
        return getattr(self.spec, "lane", None) is not None


def _specs(table: dict) -> list:
    """(spec, entry) of every declaration in ``table``."""
    return [(spec, e) for e in table.values() for spec in e.specs]


@functools.cache
def _family_of(names: tuple[str, ...], what: str) -> str:
    entries = {spec.name: (spec, e) for spec, e in _specs(registry.CONTROLLERS if what == "controller" else
                                                        registry.REFERENCES)}
    specs = []
    for name in names:  # one spec per name (two classes may share one declaration)
        if entries[name][0] not in specs:
            specs.append(entries[name][0])
    states = ({s.name: len(entries[s.name][1].cls.STATE_NAMES) for s in specs if not getattr(s, "any_wheels", False)}
              if what == "controller" else None)
    return dispatch.family(specs, states)


_KERNELS: dict = {}  # (what, spec name, id(entry)) -> Kernel: a batch looks every run's classes up


def _kernel(entry, spec, what: str) -> Kernel:
    key = (what, spec.name, id(entry))
    if key not in _KERNELS:
        _KERNELS[key] = _make_kernel(entry, spec, what)
    return _KERNELS[key]


def _make_kernel(entry, spec, what: str) -> Kernel:
    table = registry.CONTROLLERS if what == "controller" else registry.REFERENCES
    if spec.module.startswith(PACKAGE):  # the package's declarations: one family of each wheel kind
        kind = getattr(spec, "any_wheels", False)
        names = tuple(dict.fromkeys(s.name for s, _ in _specs(table) if s.module.startswith(PACKAGE)
                                    and getattr(s, "any_wheels", False) == kind))
    else:
        names = (spec.name,)
    fam = _family_of(names, what)
    diagnostics = tuple(entry.cls.DIAGNOSTICS) if what == "controller" else ()
    n_states = len(entry.cls.STATE_NAMES) if what == "controller" else 0
    refusal = dispatch.compiled(spec, "refusal") if what == "controller" else None
    return Kernel(spec=spec, family=fam, index=names.index(spec.name), encode=dispatch.compiled(spec, "encode"),
                  diagnostics=diagnostics, n_states=n_states, refusal=refusal)


def _lookup(entry, obj: object, what: str) -> tuple[Kernel | None, str]:
    if entry is None:
        registered = [e.cls for e in (registry.CONTROLLERS if what == "controller" else registry.REFERENCES).values()]
        parent = next((c.__name__ for c in registered if isinstance(obj, c)), None)
        why = f"a subclass of {parent}, and the fast path is keyed by exact type" if parent else "not registered"
        return None, f"{what} {type(obj).__name__} has no compiled kernel ({why})"
    specs = entry.specs
    if not specs:
        return None, f"{what} {type(obj).__name__} has no compiled kernel"
    reasons = []
    for spec in specs:  # the first declaration that accepts the instance runs it
        kern = _kernel(entry, spec, what)
        why = kern.refusal(obj) if kern.refusal is not None else ""
        if not (why or getattr(spec, "any_wheels", False)):
            why = encode.geometry_refusal(getattr(obj, "geometry", None))
        if not why and what == "controller":  # N: the controller's own (the robot's is checked in the plan)
            n = controller_wheels(obj) if kern.any_wheels else 3
            why = kern.diagnostics_refusal(n) if n is not None else ""
        if not why:
            return kern, ""
        reasons.append(why)
    return None, f"{what} {type(obj).__name__} has no compiled kernel for this instance: {'; '.join(reasons)}"


def controller_kernel(controller: object) -> tuple[Kernel | None, str]:
    """(kernel, "") for a controller whose exact type has a compiled form, else (None, why not).

    Parameters
    ----------
    controller : Controller
        Any controller; a subclass of a registered class does not inherit its kernel.

    Returns
    -------
    tuple of (Kernel or None, str)
    """
    return _lookup(registry.controller_entry(controller), controller, "controller")


def reference_kernel(reference: object) -> tuple[Kernel | None, str]:
    """(kernel, "") for a reference whose exact type has a compiled form, else (None, why not).

    Parameters
    ----------
    reference : callable
        Any reference; a subclass of a registered class does not inherit its kernel.

    Returns
    -------
    tuple of (Kernel or None, str)
    """
    return _lookup(registry.reference_entry(reference), reference, "reference")


def controller_params(controller):
    """(kernel, flat parameters) for a controller whose exact type has a compiled form, else None."""
    kern, _ = controller_kernel(controller)
    return None if kern is None else (kern, kern.encode(controller))


def reference_params(reference):
    """(kernel, flat parameters) for a reference whose exact type has a compiled form, else None."""
    kern, _ = reference_kernel(reference)
    return None if kern is None else (kern, kern.encode(reference))
