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
from . import dispatch, encode

PACKAGE = "omniadapt."  # declarations whose compiled module is in the package form one family


@dataclass(frozen=True)
class Kernel:
    """One compiled form: its declaration, the family literal its drivers are made for and its position there
    (what the family's dispatch switches on), the encoder of its flat parameters, the names of the diagnostics
    it writes (3 each, in order), its state count, and ``refusal(obj) -> str``, why it cannot run an instance of
    its class ("" when it can; None: it runs them all)."""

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
    def lane(self) -> bool:
        """Whether it has a lane form (the SoA kernel runs it)."""
        return getattr(self.spec, "lane", None) is not None


def _entries(table: dict) -> list:
    return [e for e in table.values() if e.kernel is not None]


@functools.cache
def _family_of(names: tuple[str, ...], what: str) -> str:
    entries = {e.kernel.name: e for e in _entries(registry.CONTROLLERS if what == "controller" else
                                                  registry.REFERENCES)}
    specs = []
    for name in names:  # one spec per name (two classes may share one declaration)
        if entries[name].kernel not in specs:
            specs.append(entries[name].kernel)
    states = {s.name: len(entries[s.name].cls.STATE_NAMES) for s in specs} if what == "controller" else None
    return dispatch.family(specs, states)


_KERNELS: dict = {}  # (what, name, id(entry)) -> Kernel: a batch looks every run's classes up


def _kernel(entry, what: str) -> Kernel:
    key = (what, entry.name, id(entry))
    if key not in _KERNELS:
        _KERNELS[key] = _make_kernel(entry, what)
    return _KERNELS[key]


def _make_kernel(entry, what: str) -> Kernel:
    spec = entry.kernel
    table = registry.CONTROLLERS if what == "controller" else registry.REFERENCES
    if spec.module.startswith(PACKAGE):
        names = tuple(dict.fromkeys(e.kernel.name for e in _entries(table) if e.kernel.module.startswith(PACKAGE)))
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
    if entry.kernel is None:
        return None, f"{what} {type(obj).__name__} has no compiled kernel"
    kern = _kernel(entry, what)
    why = kern.refusal(obj) if kern.refusal is not None else ""
    why = why or encode.geometry_refusal(getattr(obj, "geometry", None))
    if why:
        return None, f"{what} {type(obj).__name__} has no compiled kernel for this instance: {why}"
    return kern, ""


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
