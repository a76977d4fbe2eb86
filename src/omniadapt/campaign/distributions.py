"""The distributions of a campaign's ``[uncertain]`` table, as inverse CDFs of a uniform design.

Every sampling method (random, Sobol, Latin hypercube) produces points ``u`` in the unit cube; a parameter's
value is its distribution's quantile function at ``u`` (SciPy's ``ppf``). One code path therefore serves every
method, and the grid method reads its ``values`` directly. The normal quantiles are called on SciPy's
distribution objects with their parameters, never frozen first (freezing one formats its docstring, about 0.4 ms
per parameter); the uniform and log-uniform ones are SciPy's formulas written out, which skips its argument
checks (0.1 ms a call). Both give SciPy's frozen objects' bits, as a test checks.

A distribution is an inline TOML table:
``{dist = "uniform", low, high}``, ``{dist = "loguniform", low, high}``,
``{dist = "normal", mean, std, low?, high?}`` (truncated to [low, high] when given),
``{dist = "choice", values = [...]}`` (equally likely), or ``{values = [...]}`` (the levels of a grid).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..scenario import ScenarioError


class CampaignError(ScenarioError):
    """A campaign file or store that cannot be used: one line naming the key, the value and what is accepted."""


KEYS = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std", "low", "high"),
    "choice": ("values",),
}
REQUIRED = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std"),
            "choice": ("values",)}
# Keep ppf finite for an unbounded normal when a design point sits exactly on 0 (random and Sobol include 0).
_U_EDGE = 2.0 ** -53  # 1 - 2**-53 is the largest double below 1


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")  # a TOML key written without quotes


def _quote(text: str) -> str:
    """A TOML basic string, with every character that does not print escaped: a message stays one line, and no
    terminal escape in a file reaches the terminal."""
    def esc(c: str) -> str:
        if c in '"\\':
            return "\\" + c
        if c.isprintable():
            return c
        return f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"

    return '"' + "".join(map(esc, text)) + '"'


def show(value: object) -> str:
    """A value as it reads in TOML: ``{dist = "uniform", low = 1, high = 2}``."""
    if isinstance(value, dict):
        keys = [k if isinstance(k, str) and _BARE_KEY.fullmatch(k) else _quote(str(k)) for k in value]
        return "{" + ", ".join(f"{k} = {show(v)}" for k, v in zip(keys, value.values(), strict=True)) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(show(v) for v in value) + "]"
    if isinstance(value, str):
        return _quote(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(where: str, table: dict, key: str) -> float:
    v = table[key]
    if not is_number(v) or not math.isfinite(v):
        raise CampaignError(f"{where} = {show(table)}: {key} = {show(v)} must be a finite number")
    return float(v)


@dataclass(frozen=True)
class _Interval:
    low: float
    high: float
    kind = ""

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def as_dict(self) -> dict:
        return {"dist": self.kind, "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Uniform(_Interval):
    kind = "uniform"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(u, dtype=float) * (self.high - self.low) + self.low  # SciPy's uniform: q * scale + loc


@dataclass(frozen=True)
class LogUniform(_Interval):
    kind = "loguniform"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        # SciPy's loguniform (reciprocal) ppf, with its exact support ends at u = 0 and u = 1
        u = np.asarray(u, dtype=float)
        v = np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        return np.where(u == 0.0, self.low, np.where(u == 1.0, self.high, v))


@dataclass(frozen=True)
class Normal:
    """A normal distribution, truncated to [low, high] when either is given (SciPy's truncnorm)."""

    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf
    kind = "normal"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(u, _U_EDGE, 1.0 - _U_EDGE)
        if math.isinf(self.low) and math.isinf(self.high):
            return stats.norm.ppf(u, loc=self.mean, scale=self.std)
        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return stats.truncnorm.ppf(u, a, b, loc=self.mean, scale=self.std)

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def as_dict(self) -> dict:
        out = {"dist": "normal", "mean": self.mean, "std": self.std}
        if not math.isinf(self.low):
            out["low"] = self.low
        if not math.isinf(self.high):
            out["high"] = self.high
        return out


@dataclass(frozen=True)
class Choice:
    """One of ``values``, each equally likely: the quantile function of a discrete uniform."""

    values: tuple[float, ...]
    kind = "choice"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        n = len(self.values)
        idx = np.minimum(np.floor(np.asarray(u) * n).astype(np.int64), n - 1)
        return np.asarray(self.values, dtype=float)[idx]

    def support(self) -> tuple[float, float]:
        return min(self.values), max(self.values)

    def as_dict(self) -> dict:
        return {"dist": "choice", "values": list(self.values)}


@dataclass(frozen=True)
class Levels:
    """The levels of one axis of a grid design (``{values = [...]}``)."""

    values: tuple[float, ...]
    kind = "grid"

    def ppf(self, u: np.ndarray) -> np.ndarray:  # only used for the bound checks: as a choice
        return Choice(self.values).ppf(u)

    def support(self) -> tuple[float, float]:
        return min(self.values), max(self.values)

    def as_dict(self) -> dict:
        return {"values": list(self.values)}


Distribution = Uniform | LogUniform | Normal | Choice | Levels


def _values(where: str, table: dict) -> tuple[float, ...]:
    vals = table["values"]
    if not isinstance(vals, list) or not vals or not all(is_number(v) and math.isfinite(v) for v in vals):
        raise CampaignError(f"{where} = {show(table)}: values must be a non-empty list of finite numbers")
    return tuple(float(v) for v in vals)


def parse_distribution(where: str, table: object, *, extra: tuple[str, ...] = ()) -> Distribution:
    """A distribution from its inline table; ``where`` (e.g. ``[uncertain] m``) starts every error message.

    ``extra`` names keys the caller handles itself (``shared``); they are ignored here.
    """
    accepted = ", ".join(f'"{k}"' for k in KEYS)
    if not isinstance(table, dict):
        raise CampaignError(f"{where} = {show(table)}: must be a distribution table such as "
                            '{dist = "uniform", low = 1.0, high = 2.0}')
    body = {k: v for k, v in table.items() if k not in extra}
    if "dist" not in body:
        if "values" in body and set(body) == {"values"}:
            return Levels(_values(where, body))
        raise CampaignError(f"{where} = {show(table)}: needs dist = {accepted.replace(', ', ' | ')}, "
                            "or values = [...] alone for a grid")
    kind = body["dist"]
    if not isinstance(kind, str) or kind not in KEYS:
        raise CampaignError(f"{where} = {show(table)}: dist = {show(kind)} is not known; accepted: {accepted}")
    allowed = ("dist", *KEYS[kind], *extra)
    for key in table:
        if key not in allowed:
            raise CampaignError(f"{where} = {show(table)}: unknown key {key!r} for dist = \"{kind}\"; accepted: "
                                f"{', '.join(allowed)}")
    missing = [k for k in REQUIRED[kind] if k not in body]
    if missing:
        raise CampaignError(f"{where} = {show(table)}: dist = \"{kind}\" needs {', '.join(missing)}")
    if kind == "choice":
        return Choice(_values(where, body))
    nums = {k: _number(where, body, k) for k in KEYS[kind] if k in body}
    if kind in ("uniform", "loguniform"):
        if not nums["low"] < nums["high"]:
            raise CampaignError(f"{where} = {show(table)}: needs low < high")
        if kind == "loguniform" and nums["low"] <= 0.0:
            raise CampaignError(f"{where} = {show(table)}: a log-uniform needs 0 < low < high")
        return (Uniform if kind == "uniform" else LogUniform)(nums["low"], nums["high"])
    if nums["std"] <= 0.0:
        raise CampaignError(f"{where} = {show(table)}: std must be > 0")
    dist = Normal(nums["mean"], nums["std"], nums.get("low", -math.inf), nums.get("high", math.inf))
    if not dist.low < dist.high:
        raise CampaignError(f"{where} = {show(table)}: needs low < high")
    mass = stats.norm.cdf((dist.high - dist.mean) / dist.std) - stats.norm.cdf((dist.low - dist.mean) / dist.std)
    if mass < 1e-9:
        raise CampaignError(f"{where} = {show(table)}: [low, high] holds a probability of only {mass:.2g} of "
                            "this normal; move the bounds towards the mean")
    return dist
