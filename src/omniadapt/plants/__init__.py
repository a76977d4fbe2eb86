"""Plants the controllers drive: the analytic model of Section II (a Robot), and (optional extra) MuJoCo.

``MujocoPlant`` is imported lazily: importing omniadapt never needs the mujoco package.
"""

from __future__ import annotations

__all__ = ["MujocoPlant"]


def __getattr__(name: str):
    if name == "MujocoPlant":  # optional extra: importing omniadapt must not need mujoco
        from .mujoco import MujocoPlant

        return MujocoPlant
    raise AttributeError(name)
