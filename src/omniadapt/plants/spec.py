"""The [plant] section of scenario and campaign files: which plant a run drives, and its options.

    [plant]                 # absent, or kind = "analytic": the model of Section II (the robot itself)
    kind = "mujoco"         # the MuJoCo robot of omniadapt.plants.mujoco (needs: pip install omniadapt[mujoco])
    friction = 0.8          # any MujocoPlant option: rollers, friction, timestep, wheel_mass, com_height,
    rollers = 16            # contact_timeconst, noslip_iterations, settle_time, armature, torque_limit

    [plant]
    kind = "mjcf"           # your robot's MJCF or URDF file (omniadapt.plants.mjcf.MjcfPlant); the robot, and so
    file = "robot.xml"      # the controller's geometry, come from it (no [robot] section). file is relative to
    friction = 0.8          # the scenario file; options: wheels, timestep, integrator, friction,
                            # noslip_iterations, settle_time

A campaign draws uncertain values (friction, rollers, timestep, ...) and passes the table with them filled in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..model import Robot

#: Options of each plant kind and the type a scenario value must have ("number" or "int").
PLANT_KEYS: dict[str, dict[str, str]] = {
    "analytic": {},
    "mujoco": {"rollers": "int", "friction": "number", "timestep": "number", "wheel_mass": "number",
               "com_height": "number", "contact_timeconst": "number", "noslip_iterations": "int",
               "settle_time": "number", "armature": "number", "torque_limit": "number"},
    "mjcf": {"file": "string", "wheels": "strings", "timestep": "number", "integrator": "string",
             "friction": "number", "noslip_iterations": "int", "settle_time": "number"},
}
#: The option types a campaign can draw (numbers); the others (a file, names) are fixed.
DRAWABLE = ("number", "int")


def resolve_file(data: object, base: str | Path) -> object:
    """``data`` (a scenario or campaign dict) with a relative [plant] file made relative to ``base``, the folder
    of the file it was read from (a copy; anything else is returned as it is, for the parser to judge)."""
    plant = data.get("plant") if isinstance(data, dict) else None
    if not (isinstance(plant, dict) and plant.get("kind") == "mjcf" and isinstance(plant.get("file"), str)):
        return data
    path = Path(plant["file"]).expanduser()
    if path.is_absolute():
        return data
    return {**data, "plant": {**plant, "file": str(Path(base) / path)}}


def parse_plant(spec: object, robot: Robot) -> Any:
    """The plant a [plant] table describes, built from ``robot``: ``robot`` itself for the analytic model (the
    default), a :class:`~omniadapt.plants.mujoco.MujocoPlant` for kind = "mujoco", a
    :class:`~omniadapt.plants.mjcf.MjcfPlant` of ``file`` for kind = "mjcf" (``robot`` unused: the file has its
    own). Raises ScenarioError."""
    from .._checks import describe, to_float

    if spec is None:
        return robot
    if not isinstance(spec, dict):
        raise ScenarioError(f"[plant] must be a table with a kind ({', '.join(PLANT_KEYS)}), got {describe(spec)}")
    kind = spec.get("kind", "analytic")
    if not isinstance(kind, str) or kind not in PLANT_KEYS:
        raise ScenarioError(f"[plant] kind = {describe(kind)}: accepted: {', '.join(PLANT_KEYS)}")
    accepted = PLANT_KEYS[kind]
    params = {k: v for k, v in spec.items() if k != "kind"}
    for key, value in params.items():
        if key not in accepted:
            listed = ", ".join(accepted) if accepted else "none (the analytic plant has no options)"
            raise ScenarioError(f"[plant] unknown key {describe(key)} for kind = {kind!r}; accepted: {listed}")
        is_int = isinstance(value, int) and not isinstance(value, bool)
        if accepted[key] == "string":
            if not isinstance(value, str):
                raise ScenarioError(f"[plant] {key} = {describe(value)}: must be a string")
            continue
        if accepted[key] == "strings":
            if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
                raise ScenarioError(f"[plant] {key} = {describe(value)}: must be a list of strings")
            continue
        if accepted[key] == "int" and not is_int:
            raise ScenarioError(f"[plant] {key} = {describe(value)}: must be a whole number")
        if accepted[key] == "number" and not (is_int or isinstance(value, float)):
            raise ScenarioError(f"[plant] {key} = {describe(value)}: must be a number")
        try:
            to_float(key, value)  # a whole number too must fit a float: the plant computes with it
        except ValueError as exc:
            raise ScenarioError(f"[plant] {exc}") from None
    if kind == "analytic":
        return robot
    if kind == "mjcf" and "file" not in params:
        raise ScenarioError("[plant] kind = 'mjcf' needs file = \"<your robot's .xml or .urdf>\"")
    try:
        if kind == "mjcf":
            from .mjcf import MjcfPlant

            return MjcfPlant(params.pop("file"), **params)
        from .mujoco import MujocoPlant

        return MujocoPlant(robot, **params)
    except ImportError as exc:
        raise ScenarioError(f"[plant] kind = {kind!r}: {exc}") from None
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"[plant] {exc}") from None
