"""Argument checks shared by the public functions: each failure names the argument and the rule."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from ._format import LONG_INT_BITS, short_int

FLOAT_MAX = float(np.finfo(float).max)  # ~1.8e308: a larger integer has no float
_SHOWN = 60  # characters of a value quoted in a message (a 400-digit integer must not fill the terminal)


def describe(value: object, _depth: int = 0) -> str:
    """A short, always printable repr of ``value`` for an error message."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > LONG_INT_BITS:
        return short_int(value)
    if isinstance(value, (list, tuple)):  # element by element, so a huge entry is named, not spelled out
        if _depth >= 3:
            return "[...]"
        inner = ", ".join(describe(v, _depth + 1) for v in value[:8]) + (", ..." if len(value) > 8 else "")
        text = f"[{inner}]" if isinstance(value, list) else f"({inner})"
    else:
        try:
            text = repr(value)
        except ValueError:  # e.g. an object holding an integer beyond sys.get_int_max_str_digits()
            return f"<a {type(value).__name__} too large to print>"
    return text if len(text) <= _SHOWN else text[:_SHOWN - 3] + "..."


def to_float(name: str, value: object, want: str = "a number") -> float:
    """``float(value)``, or ``ValueError`` naming ``name``: not a number, or an integer too large for a float."""
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise ValueError(f"{name} = {describe(value)}: too large for a float (|value| <= {FLOAT_MAX:.3g})") from None
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {describe(value)}: must be {want}") from None


def finite_scalar(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming ``name`` if it is not a finite number."""
    if type(value) is float and math.isfinite(value):  # the common case, without the conversion's try
        return value
    x = to_float(name, value, "a finite number")
    if not math.isfinite(x):
        raise ValueError(f"{name} = {describe(value)}: must be a finite number")
    return x


def float_array(name: str, value: object) -> np.ndarray:
    """``np.asarray(value, dtype=float)``, or ``ValueError`` naming ``name`` (huge integers, ragged lists, text)."""
    try:
        return np.asarray(value, dtype=float)
    except OverflowError:
        raise ValueError(f"{name} = {describe(value)}: holds an integer too large for a float "
                         f"(|value| <= {FLOAT_MAX:.3g})") from None
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {describe(value)}: must be numbers in a regular (not ragged) array") from None


def positive_scalar(name: str, value: object) -> float:
    """A finite number > 0, or ``ValueError`` naming ``name`` and the value."""
    x = finite_scalar(name, value)
    if x <= 0.0:
        raise ValueError(f"{name} = {x!r}: must be > 0")
    return x


def finite_tuple(name: str, values: Sequence[object]) -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats; every entry must be a finite number."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ValueError(f"{name} = {describe(values)}: must be a sequence of finite numbers")
    if finite_floats(values):  # the common case: no names to build
        return tuple(values)
    return tuple(finite_scalar(f"{name}[{i}]", v) for i, v in enumerate(values))


def finite_floats(values: Sequence[object]) -> bool:
    """Whether every entry is a finite float (a float itself, no subclass): what the checks would return as is.
    Types are tested one by one, not as a set: a bad entry's type may be unhashable."""
    return all(type(v) is float for v in values) and all(map(math.isfinite, values))


def vector(name: str, value: object, n: int) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(n,)``; raise ``ValueError`` naming ``name`` otherwise."""
    arr = float_array(name, value)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


def broadcast_vector(name: str, value: object, n: int) -> np.ndarray:
    """A number or ``n`` numbers as a float array of shape ``(n,)``; ``ValueError`` naming ``name`` otherwise."""
    arr = float_array(name, value)
    try:
        return np.broadcast_to(arr, (n,)).copy()
    except ValueError:
        raise ValueError(f"{name} = {describe(value)}: must be a number or {n} numbers") from None


def spd_matrix(name: str, value: object, n: int) -> np.ndarray:
    """A symmetric positive definite ``(n, n)`` matrix; a length-``n`` vector is taken as its diagonal."""
    if type(value) in (float, int) and 0.0 < value <= FLOAT_MAX:  # a positive number: x I, read-only, shared
        return _scaled_identity(float(value), n)
    arr = float_array(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape not in ((n,), (n, n)):
        raise ValueError(f"{name} must be a scalar, a ({n},) diagonal or an ({n}, {n}) matrix, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if arr.ndim == 1:  # a diagonal matrix is positive definite iff its diagonal is positive (no eigvalsh per run)
        least = arr.min()
        arr = np.diag(arr)
    else:
        if not (np.abs(arr - arr.T) <= 1e-12 * np.abs(arr.T)).all():  # allclose(rtol=1e-12, atol=0), 5x cheaper
            raise ValueError(f"{name} must be symmetric")
        least = np.linalg.eigvalsh(arr)[0]
    if least <= 0.0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {least:g})")
    return frozen(arr)


@functools.lru_cache(maxsize=256)  # a gain given as a number builds the same frozen matrix for every run
def _scaled_identity(x: float, n: int) -> np.ndarray:
    return frozen(np.diag(np.full(n, x)))


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy, so that a frozen dataclass holding it really is immutable."""
    out = np.array(arr, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def whole_number(name: str, value: object, least: int, most: float = 1e15) -> int:
    """An int in [least, most], or ValueError naming ``name`` (bools, fractions and huge integers refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)) or \
            (isinstance(value, float) and not math.isfinite(value)) or value != int(value):
        raise ValueError(f"{name} = {describe(value)}: must be a whole number >= {least}")
    if not least <= value <= most:
        raise ValueError(f"{name} = {describe(value)}: must be a whole number in [{least}, {most:.0e}]")
    return int(value)


def check_delay(name: str, samples: int, sample_time: float, t_final: float, lost: str) -> None:
    """ValueError naming ``name`` if a delay of ``samples`` samples of ``sample_time`` [s] reaches the horizon
    ``t_final`` [s]: nothing would get through it during the run (``lost`` says what, e.g. "the plant would never
    receive a command"). The message gives the longest delay the run allows."""
    if not samples or samples * sample_time < t_final:
        return
    most = int(t_final // sample_time)  # the largest k with k T < t_final, in the float products the rule uses
    while most > 0 and most * sample_time >= t_final:
        most -= 1
    while (most + 1) * sample_time < t_final:
        most += 1
    raise ValueError(f"{name} = {samples}: {samples} x {sample_time:g} s = {samples * sample_time:g} s reaches past "
                     f"t_final = {t_final:g} s, so {lost}; give at most {most} samples (or a longer t_final)")
