"""Argument checks shared by the public functions: each failure names the argument and the rule."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def finite_scalar(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming ``name`` if it is not a finite number."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}: must be a finite number") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} = {value!r}: must be a finite number")
    return x


def positive_scalar(name: str, value: object) -> float:
    """A finite number > 0, or ``ValueError`` naming ``name`` and the value."""
    x = finite_scalar(name, value)
    if x <= 0.0:
        raise ValueError(f"{name} = {x!r}: must be > 0")
    return x


def finite_tuple(name: str, values: Sequence[object]) -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats; every entry must be a finite number."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ValueError(f"{name} = {values!r}: must be a sequence of finite numbers")
    return tuple(finite_scalar(f"{name}[{i}]", v) for i, v in enumerate(values))


def vector(name: str, value: object, n: int) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(n,)``; raise ``ValueError`` naming ``name`` otherwise."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


def broadcast_vector(name: str, value: object, n: int) -> np.ndarray:
    """A number or ``n`` numbers as a float array of shape ``(n,)``; ``ValueError`` naming ``name`` otherwise."""
    try:
        return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}: must be a number or {n} numbers") from None


def spd_matrix(name: str, value: object, n: int) -> np.ndarray:
    """A symmetric positive definite ``(n, n)`` matrix; a length-``n`` vector is taken as its diagonal."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape == (n,):
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise ValueError(f"{name} must be a scalar, a ({n},) diagonal or an ({n}, {n}) matrix, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise ValueError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(arr)[0] <= 0.0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {np.linalg.eigvalsh(arr)[0]:g})")
    return frozen(arr)


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy, so that a frozen dataclass holding it really is immutable."""
    out = np.array(arr, dtype=float, copy=True)
    out.setflags(write=False)
    return out
