"""The plant contract: what the simulation loop needs of a plant, and nothing more.

Like MuJoCo's model and data, a plant is the fixed description, and :meth:`Plant.start` returns the working
memory of one run, which the loop steps. The sampled mode needs only :class:`Plant`; the continuous mode, whose
solver integrates plant and controller together, also needs a right-hand side (:class:`ContinuousPlant`).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PlantRun(Protocol):
    """One run of a plant: its mutable state.

    Parameters
    ----------
    *args, **kwargs
        None: a Protocol is not instantiated. A plant's ``start(x0)`` returns an object with these methods.
    """

    def output(self) -> np.ndarray:
        """(6,) true [xi, xi_dot] of the reference point P, world frame: what is recorded, and what the
        controller measures (plus noise)."""
        ...

    def step(self, u: np.ndarray, dt: float) -> None:
        """Advance ``dt`` seconds with the applied voltages ``u`` (3,) held (already saturated)."""
        ...

    def summary(self) -> dict[str, Any]:
        """JSON-safe diagnostics of the run so far ({} if none); recorded as ``SimResult.stats["plant"]``."""
        ...


@runtime_checkable
class Plant(Protocol):
    """A plant for the sampled mode. ``robot`` is the robot it realises (for V of (31) and reports).

    Optional: ``engine_steps(t_final) -> float``, the steps of the plant's own physics engine a run of
    ``t_final`` s takes (anything it does before t = 0 included), checked against ``Budget.engine_steps``
    before the run starts (MujocoPlant has it).

    Parameters
    ----------
    *args, **kwargs
        None: a Protocol is not instantiated. Write a class with ``robot`` and ``start(x0)``, which returns a
        :class:`PlantRun`; ``isinstance(obj, Plant)`` checks that an object has them.
    """

    robot: Any

    def start(self, x0: np.ndarray) -> PlantRun: ...


@runtime_checkable
class ContinuousPlant(Plant, Protocol):
    """A plant for the continuous mode as well: d/dt [xi, xi_dot] as a pure function.

    Optional: a plant with states beyond [xi, xi_dot] (the analytic plant's motor currents) gives
    ``state_size`` (> 6) and ``initial_state(x0)``; its ``rhs`` then maps that whole state, whose first six
    entries are [xi, xi_dot], and the solver integrates it with the controller's.

    Parameters
    ----------
    *args, **kwargs
        None: a Protocol is not instantiated. Add ``rhs(t, x, u)`` to a :class:`Plant`.
    """

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray: ...
