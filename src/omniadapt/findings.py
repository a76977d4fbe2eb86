"""A finding: one thing a check found, with its level, a short code and a message that holds the numbers and a
remedy. Shared by the model import (:mod:`omniadapt.plants.mjcf`) and the design checks
(:mod:`omniadapt.controllers.feasibility`); it imports nothing of the package, so either may use it."""

from __future__ import annotations

from dataclasses import dataclass

LEVELS = ("error", "warning", "info")


@dataclass(frozen=True)
class Finding:
    """One thing found in a model or a design.

    Parameters
    ----------
    level : str
        "error" (the plant or design cannot be trusted as it is), "warning" or "info".
    code : str
        A short name of the kind of finding, e.g. "rollers_locked" or "discrete_margin".
    message : str
        The numbers behind it and how to fix it.
    """

    level: str
    code: str
    message: str

    def __post_init__(self) -> None:
        if self.level not in LEVELS:
            raise ValueError(f"level = {self.level!r}: must be one of {', '.join(LEVELS)}")

    def __str__(self) -> str:
        return f"{self.level}: {self.code}: {self.message}"
