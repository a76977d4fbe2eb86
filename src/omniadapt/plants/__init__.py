"""Plants the controllers drive: the analytic model of Section II, and (optional extra) MuJoCo: the robot rebuilt
there (MujocoPlant), or your own robot's MJCF/URDF file (MjcfPlant).

See ``omniadapt.plants.base`` for the contract a plant satisfies.
"""

from __future__ import annotations

from .analytic import AnalyticPlant
from .base import ContinuousPlant, Plant, PlantRun

__all__ = ["AnalyticPlant", "ContinuousPlant", "Finding", "MjcfPlant", "MujocoPlant", "Plant", "PlantRun", "as_plant"]


def as_plant(plant, plant_substeps: int = 1):
    """A Robot becomes the analytic plant; anything satisfying :class:`Plant` is taken as it is.

    Parameters
    ----------
    plant : Robot or Plant
        The true plant.
    plant_substeps : int
        RK4 steps per sample of the analytic plant a Robot becomes (ignored for any other plant).

    Returns
    -------
    Plant

    Raises
    ------
    ValueError
        If ``plant`` is neither a Robot nor has ``robot`` and ``start(x0)``.
    """
    from ..model import Robot

    if isinstance(plant, Robot):
        return AnalyticPlant(plant, plant_substeps)
    if not (hasattr(plant, "start") and hasattr(plant, "robot")):
        raise ValueError(f"plant = {plant!r}: must be an omniadapt Robot (the analytic plant) or an object with "
                         "`robot` and `start(x0)` (see omniadapt.plants.Plant)")
    return plant


def __getattr__(name: str):
    if name == "MujocoPlant":  # optional extra: importing omniadapt must not need mujoco
        from .mujoco import MujocoPlant

        return MujocoPlant
    if name in ("MjcfPlant", "Finding", "MjcfError"):
        from . import mjcf

        return getattr(mjcf, name)
    raise AttributeError(name)
