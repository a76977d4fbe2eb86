"""Registries of the controller and reference kinds: scenario names, scenario keys, builders, compiled kernels.

Each class registers itself next to its own definition (``@register_controller`` / ``@register_reference``).
Scenario files, the CLI help and the fast path read these tables; nothing else lists the kinds. The fast path
is keyed by *exact type*: a subclass of a registered class is not registered, so it runs on the NumPy
reference path (its overrides are honoured) and the result says why.

This module sits below every other one (it imports nothing of omniadapt), so any layer may read it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ControllerEntry:
    """A controller kind: its scenario name, class, scenario keys (name -> "number" | "matrix"), the builder
    ``build(cls, params, robot)`` used by scenario files, and the declarations of its compiled law
    (an omniadapt.lawspec.LawSpec, or a tuple of them tried in order, e.g. a three-wheel form then an any-wheel
    one; None: NumPy only)."""

    name: str
    cls: type
    keys: dict[str, str]
    build: Callable[[dict[str, Any], Any], Any]
    kernel: Any
    order: int = 100

    @property
    def specs(self) -> tuple:
        """The compiled declarations, in the order they are tried (empty: NumPy only)."""
        return as_specs(self.kernel)


@dataclass(frozen=True)
class ReferenceEntry:
    """A reference kind: its scenario name, class and the declaration of its compiled form (an
    omniadapt.lawspec.ReferenceSpec; None: NumPy only)."""

    name: str
    cls: type
    kernel: Any

    @property
    def specs(self) -> tuple:
        """The compiled declaration as a tuple (empty: NumPy only)."""
        return as_specs(self.kernel)


def as_specs(kernel: Any) -> tuple:
    """A ``kernel=`` argument (a declaration, a tuple of them, or None) as a tuple."""
    if kernel is None:
        return ()
    return tuple(kernel) if isinstance(kernel, tuple) else (kernel,)


CONTROLLERS: dict[str, ControllerEntry] = {}
REFERENCES: dict[str, ReferenceEntry] = {}


def register_controller(name: str, *, keys: dict[str, str], build: Callable, kernel: Any = None,
                        order: int = 100):
    """Class decorator: register a controller kind under the scenario name ``name`` (``order`` places it in
    listings such as the CLI help and error messages)."""

    def deco(cls: type) -> type:
        if name in CONTROLLERS and CONTROLLERS[name].cls is not cls:
            raise ValueError(f"controller kind {name!r} is already registered to {CONTROLLERS[name].cls.__name__}")
        CONTROLLERS[name] = ControllerEntry(name=name, cls=cls, keys=dict(keys), build=build, kernel=kernel,
                                            order=order)
        ordered = sorted(CONTROLLERS.values(), key=lambda e: e.order)
        CONTROLLERS.clear()
        CONTROLLERS.update((e.name, e) for e in ordered)
        return cls

    return deco


def register_reference(name: str, *, kernel: Any = None):
    """Class decorator: register a reference kind under the scenario name ``name``."""

    def deco(cls: type) -> type:
        REFERENCES[name] = ReferenceEntry(name=name, cls=cls, kernel=kernel)
        return cls

    return deco


def _by_type(table: dict, obj: object):
    for entry in table.values():
        if type(obj) is entry.cls:
            return entry
    return None


def controller_entry(controller: object) -> ControllerEntry | None:
    """The entry registered for exactly ``type(controller)``, or None."""
    return _by_type(CONTROLLERS, controller)


def reference_entry(reference: object) -> ReferenceEntry | None:
    """The entry registered for exactly ``type(reference)``, or None."""
    return _by_type(REFERENCES, reference)


def kind_name(obj: object) -> str:
    """The scenario name of a controller or reference object, or its class name if it is not registered."""
    entry = controller_entry(obj) or reference_entry(obj)
    return entry.name if entry is not None else type(obj).__name__
