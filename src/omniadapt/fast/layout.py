"""Named memory layouts of the flat float64 arrays that the kernels read.

A :class:`Layout` lists named slots in order, with their sizes; the offsets are computed once, at import time,
from the dataclass fields they mirror. The kernels bind the offsets to module globals, which Numba compiles as
constants, so the names cost nothing at run time. The encoders pack the same layouts, so the two cannot drift.
"""

from __future__ import annotations

from dataclasses import fields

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


class Workspace:
    """Names of the slots of the scratch array ``w`` that every controller kernel shares (one size for all)."""

    S = 0           # S (22), 3
    PSI = 3         # psi (23), 3
    PSI_DOT = 6     # psi_dot, 3
    SIN = 9         # sin(theta + alpha_i), 3
    COS = 12        # cos(theta + alpha_i), 3
    HS = 15         # H S, 3
    Y = 18          # Y of (24), 3 x 7 row-major, 21
    E = 39          # e (21), 3
    W = 42          # w = k_s S + Y theta(_hat), 3
    V = 45          # H^-T w, 3
    Y_THETA = 48    # Y theta_hat, 3
    YT_S = 51       # Y^T S, 7
    RHO_OVER_Z = 58  # rho(z)/z, 3
    A_UPDATE = 61   # the vector Gamma_a multiplies in (30), 3
    SIZE = 64
