"""Declarations of compiled laws and references: what a controller or reference class tells the compiled path.

A class that has a compiled form declares it next to its own definition and registers it
(``@register_controller(..., kernel=LAW)``, ``@register_reference(..., kernel=REF)``)::

    LAW = LawSpec("singularity_free", "omniadapt.controllers.adaptive_kernels", law="singularity_free",
                  encode="encode", lane="singularity_free_lane")

The compiled functions live in the module ``module`` (imported only when a compiled path runs, so the NumPy path
never imports Numba); everything else the drivers need is derived: the state count and the diagnostics from the
class's ``STATE_NAMES`` and ``DIAGNOSTICS``, the parameter count from the encoder's :class:`Layout`. The
drivers (the sampled and continuous loops, ControllerStep, the SoA kernel) are generated from the declaration
by the factories of :mod:`omniadapt.fast.dispatch`; no compiled file names a particular law or reference.

The contract of the functions a declaration names (all Numba-jitted, ``inline="always"``):

- ``law(C, t, x, xc, ref, u, dxc, diag, w)``: u (N, one voltage per wheel), dxc (n_states) and diag at the
  measured state x (6) and the reference ref (9), from the flat parameters C (``encode(controller)``). diag holds
  the diagnostics in ``DIAGNOSTICS`` order, each contiguous: N entries for those in ``wheel_diagnostics``, 3 for
  the others (``diagnostic_sizes``); it has room for ``diagnostic_capacity(N)``. w is a scratch array of
  ``workspace_size(N)``. A law declared with ``any_wheels=False`` runs three wheels in the form (9) only (N = 3);
  one with ``any_wheels=True`` runs any N >= 3 and any layout, reads N from ``u.shape[0]``, and its ``params``
  takes N.
- ``project(C, xc)`` (optional): the sampled mode's projection after its Euler step (``project_state``).
- the lane form, for the SoA kernel (optional): ``lane(B, j, diag, r0, ..., r8)`` writes u, dxc and the
  diagnostics of lane j of a block (fast/soa_layout rows); ``lane_rates(B, nl, robust)`` finishes the rates of
  lanes 0..nl-1 (or None); ``lane_project(B, j, i, v)`` returns the projected i-th state (or None: v);
  ``derived(C_all)`` the per-run constants the lanes read from the rows RDER (NumPy, or None);
  ``robust(C_all)`` whether a batch needs lane_rates' optional part (NumPy, or None).

This module sits below every other one (it imports nothing of omniadapt but NumPy), so any layer may read it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np


class Layout:
    """Consecutive named slots of a flat array: ``Layout(("m", 1), ("a", 3))``; ``layout["a"]`` is an offset."""

    def __init__(self, *slots: tuple[str, int]) -> None:
        self.offsets: dict[str, int] = {}
        self.sizes: dict[str, int] = {}
        at = 0
        for name, size in slots:
            if name in self.offsets:
                raise ValueError(f"slot {name!r} appears twice")
            self.offsets[name], self.sizes[name] = at, int(size)
            at += int(size)
        self.size = at

    def __getitem__(self, name: str) -> int:
        return self.offsets[name]

    def pack(self, **values) -> np.ndarray:
        """The flat array, every slot given exactly once with its size."""
        if values.keys() != self.offsets.keys():
            missing = set(self.offsets) - set(values)
            extra = set(values) - set(self.offsets)
            raise ValueError(f"layout slots missing {sorted(missing)}, unknown {sorted(extra)}")
        flat: list[float] = []  # gathered as Python floats, one array at the end: a run packs several layouts
        for name, size in self.sizes.items():  # slot order is offset order
            value = values[name]
            if size == 1 and type(value) is float:
                flat.append(value)
                continue
            if type(value) is tuple and len(value) == size:  # e.g. Physics.a: floats already
                flat += value
                continue
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size != size:
                raise ValueError(f"slot {name!r} takes {size} values, got {arr.size}")
            flat += arr.tolist()
        return np.array(flat, dtype=float)


def dataclass_slots(instance, skip: tuple[str, ...] = ()) -> list[tuple[str, int]]:
    """(field name, size) of a dataclass instance's fields, in declaration order."""
    return [(f.name, int(np.size(getattr(instance, f.name)))) for f in fields(instance) if f.name not in skip]


@dataclass(frozen=True)
class LawSpec:
    """The compiled form of one controller class: the module holding its functions and their names there.

    Parameters
    ----------
    name : str
        The law's name on the compiled side (cache files, messages); unique among declarations.
    module : str
        Dotted name of the module that defines the functions below.
    law, encode : str
        The compiled law and ``encode(controller) -> (n_params,)`` (see the module docstring).
    params : callable
        ``params() -> Layout``: the slots of the flat parameters, derived from the class's dataclass fields.
    project : str, optional
        The projection after the sampled mode's Euler step (the class's ``project_state``).
    refusal : str, optional
        ``refusal(controller) -> str``: why an instance cannot run compiled ("" when it can).
    lane, lane_rates, lane_project, derived, robust : str, optional
        The lane form for the SoA kernel; without ``lane`` the law runs on the scalar loops only.
    n_derived, lane_rows : int
        Lane form: how many per-run constants ``derived`` gives (rows RDER..), and how many rows of scratch
        (rows RW..) the lane functions use.
    any_wheels : bool
        The law runs N >= 3 wheels of any layout (``params(n_wheels)``), on the plant in rows form; False: three
        wheels in the form (9) (``params()``). Declarations of either kind form separate families.
    wheel_diagnostics : tuple of str
        The diagnostics with one entry per wheel (the others are 3-vectors).
    """

    name: str
    module: str
    law: str
    encode: str
    params: Callable[[], Layout]
    project: str | None = None
    refusal: str | None = None
    lane: str | None = None
    lane_rates: str | None = None
    lane_project: str | None = None
    derived: str | None = None
    robust: str | None = None
    n_derived: int = 0
    lane_rows: int = 0
    any_wheels: bool = False
    wheel_diagnostics: tuple[str, ...] = ()

    def layout(self, n_wheels: int) -> Layout:
        """The parameters' layout for ``n_wheels`` wheels."""
        return self.params(n_wheels) if self.any_wheels else self.params()

    def diagnostic_sizes(self, names: tuple[str, ...], n_wheels: int) -> tuple[int, ...]:
        """How many entries each of the diagnostics ``names`` (the class's ``DIAGNOSTICS``) has in diag."""
        return tuple(n_wheels if name in self.wheel_diagnostics else 3 for name in names)


def workspace_size(n_wheels: int) -> int:
    """The length of the laws' scratch array w for N wheels: the three-wheel laws' slots
    (fast.layout.Workspace, 64) and 32 per wheel for the N-wheel laws."""
    return 64 + 32 * n_wheels


def diagnostic_capacity(n_wheels: int) -> int:
    """The length of diag for N wheels: two 3-vectors and six N-vectors (the three-wheel laws write at most
    THREE_WHEEL_DIAGNOSTICS <= 6 + 6 * 3)."""
    return 6 + 6 * n_wheels


#: The length of diag that ControllerStep gives a three-wheel law: at most six 3-vectors.
THREE_WHEEL_DIAGNOSTICS = 18


@dataclass(frozen=True)
class ReferenceSpec:
    """The compiled form of one reference class: ``evaluate(R, t, ref)`` writes ref (9) = [xi_d, xi_d_dot,
    xi_d_ddot] at t from the flat parameters R = ``encode(reference)``, both in ``module``."""

    name: str
    module: str
    evaluate: str
    encode: str
