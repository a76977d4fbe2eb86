"""Scenario files (TOML): robot, controller, reference and simulation options in one place.

A :class:`ScenarioError` names the section, the key, the value and what is accepted. See ``examples/``.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import controllers as _controllers  # noqa: F401  (registers the controller kinds)
from .model import Geometry, Physics, Robot, paper_robot
from .plants.spec import parse_plant
from .references import PAPER_INITIAL_STATE, REFERENCE_KINDS
from .registry import CONTROLLERS


class ScenarioError(ValueError):
    """A scenario file that cannot be run, with a message a user can act on."""


#: Scenario keys per controller kind, read from the registry.
CONTROLLER_KEYS = {name: tuple(entry.keys) for name, entry in CONTROLLERS.items()}
ROBOT_KEYS = ("preset", "r", "l", "alpha", "m", "J", "d", "phi", "a", "b")
SIMULATION_KEYS = ("t_final", "x0", "mode", "sample_time", "method", "rtol", "atol", "output_dt", "u_max",
                   "noise_std", "seed", "plant_substeps", "velocity_filter", "backend")
SECTIONS = ("robot", "plant", "controller", "reference", "simulation")


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs: pass ``simulate(**scenario.simulate_args())``."""

    robot: Robot
    controller: Any
    reference: Any
    x0: np.ndarray
    t_final: float
    options: dict[str, Any]
    source: dict[str, Any]
    plant: Any = None  # what simulate drives: the robot itself (analytic model) unless [plant] says otherwise

    def simulate_args(self) -> dict[str, Any]:
        opts = dict(self.options)
        seed = opts.pop("seed", None)
        if seed is not None:
            opts["rng"] = np.random.default_rng(seed)
        if "noise_std" in opts:
            opts["noise_std"] = tuple(opts["noise_std"])
        plant = self.robot if self.plant is None else self.plant
        return dict(plant=plant, controller=self.controller, reference=self.reference, x0=self.x0,
                    t_final=self.t_final, **opts)


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_type(section: str, key: str, value: object, kind: str) -> None:
    ok = {
        "number": _is_number(value),
        "numbers": isinstance(value, list) and all(_is_number(v) for v in value),
        "matrix": _is_number(value) or (isinstance(value, list) and all(
            _is_number(v) or (isinstance(v, list) and all(_is_number(w) for w in v)) for v in value)),
        "string": isinstance(value, str),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "bool": isinstance(value, bool),
        "table": isinstance(value, dict),
    }[kind]
    if not ok:
        want = {"number": "a number", "numbers": "a list of numbers", "matrix": "a number, a list or a matrix",
                "string": "a string", "int": "a whole number", "bool": "true or false",
                "table": "a table"}[kind]
        raise ScenarioError(f"[{section}] {key} = {value!r}: must be {want}")


def _unknown(section: str, table: dict, accepted: tuple[str, ...]) -> None:
    for key in table:
        if key not in accepted:
            raise ScenarioError(f"[{section}] unknown key {key!r}; accepted: {', '.join(accepted)}")


def _build(section: str, factory, **kwargs):
    try:
        return factory(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"[{section}] {exc}") from None


def parse_robot(spec: object) -> Robot:
    if spec == "paper" or spec is None:
        return paper_robot()
    if isinstance(spec, str):
        raise ScenarioError(f"[robot] robot = {spec!r}: the only preset is 'paper' (or give a [robot] table)")
    if not isinstance(spec, dict):
        raise ScenarioError(f"[robot] must be 'paper' or a table with keys {', '.join(ROBOT_KEYS)}")
    _unknown("robot", spec, ROBOT_KEYS)
    preset = spec.get("preset")
    if preset not in (None, "paper"):
        raise ScenarioError(f"[robot] preset = {preset!r}: the only preset is 'paper'")
    for key, value in spec.items():
        if key != "preset":
            _check_type("robot", key, value, "numbers" if key in ("alpha", "a", "b") else "number")
    base = paper_robot() if preset == "paper" else None
    g_fields = {k: spec[k] for k in ("r", "l", "alpha") if k in spec}
    p_fields = {k: spec[k] for k in ("m", "J", "d", "phi", "a", "b") if k in spec}
    if base is None:
        missing = [k for k in ("r", "l", "m", "J", "d", "phi", "a", "b") if k not in spec]
        if missing:
            raise ScenarioError(f"[robot] missing {', '.join(missing)} (or set preset = 'paper' to start from "
                                "the Section IV robot)")
        geometry = _build("robot", Geometry, **{k: tuple(v) if isinstance(v, list) else v for k, v in g_fields.items()})
        physics = _build("robot", Physics, **{k: tuple(v) if isinstance(v, list) else v for k, v in p_fields.items()})
    else:
        geometry = _build("robot", lambda **kw: dataclasses.replace(base.geometry, **kw),
                          **{k: tuple(v) if isinstance(v, list) else v for k, v in g_fields.items()})
        physics = _build("robot", lambda **kw: dataclasses.replace(base.physics, **kw),
                         **{k: tuple(v) if isinstance(v, list) else v for k, v in p_fields.items()})
    return _build("robot", Robot, geometry=geometry, physics=physics)


def _kind_table(section: str, spec: object, default: str, kinds) -> tuple[str, dict]:
    """The ``kind`` of a [controller] or [reference] table, checked against ``kinds``, and its other keys."""
    if not isinstance(spec, dict):
        raise ScenarioError(f"[{section}] must be a table with a kind")
    kind = spec.get("kind", default)
    if kind not in kinds:
        raise ScenarioError(f"[{section}] kind = {kind!r}: accepted: {', '.join(kinds)}")
    return kind, {k: v for k, v in spec.items() if k != "kind"}


def parse_controller(spec: dict, robot: Robot):
    kind, params = _kind_table("controller", spec, "proposed", CONTROLLERS)
    entry = CONTROLLERS[kind]
    _unknown("controller", params, tuple(entry.keys))
    for key, value in params.items():
        _check_type("controller", key, value, entry.keys[key])
    return _build("controller", entry.build, cls=entry.cls, params=params, robot=robot)


def parse_reference(spec: dict):
    kind, params = _kind_table("reference", spec, "circle", REFERENCE_KINDS)
    cls = REFERENCE_KINDS[kind]
    accepted = tuple(f.name for f in dataclasses.fields(cls) if f.init)
    _unknown("reference", params, accepted)
    for key, value in params.items():
        _check_type("reference", key, value, "matrix" if isinstance(value, list) else "number")
    conv = {k: (tuple(tuple(w) if isinstance(w, list) else w for w in v) if isinstance(v, list) else v)
            for k, v in params.items()}
    return _build("reference", cls, **conv)


def parse_simulation(spec: dict) -> tuple[np.ndarray, float, dict[str, Any]]:
    if not isinstance(spec, dict):
        raise ScenarioError("[simulation] must be a table")
    _unknown("simulation", spec, SIMULATION_KEYS)
    types = {"t_final": "number", "x0": "numbers", "mode": "string", "sample_time": "number", "method": "string",
             "rtol": "number", "atol": "number", "output_dt": "number", "u_max": "number", "noise_std": "matrix",
             "seed": "int", "plant_substeps": "int", "velocity_filter": "table", "backend": "string"}
    for key, value in spec.items():
        _check_type("simulation", key, value, types[key])
    opts = dict(spec)
    x0 = np.asarray(opts.pop("x0", PAPER_INITIAL_STATE), dtype=float)
    if x0.shape != (6,):
        raise ScenarioError(f"[simulation] x0 = {spec['x0']!r}: must list 6 numbers [x, y, theta, x_dot, y_dot, "
                            "theta_dot]")
    t_final = float(opts.pop("t_final", 60.0))
    if "noise_std" in opts:
        ns = opts["noise_std"]
        if not (isinstance(ns, list) and len(ns) == 2):
            raise ScenarioError(f"[simulation] noise_std = {ns!r}: must be [std_xi, std_xi_dot] (numbers or 3-lists)")
        if "seed" not in opts:
            raise ScenarioError("[simulation] noise_std needs seed = <integer> so the noise is reproducible")
    if "velocity_filter" in opts:
        vf = opts["velocity_filter"]
        _unknown("simulation.velocity_filter", vf, ("kind", "cutoff"))
        if "kind" not in vf or "cutoff" not in vf:
            raise ScenarioError(f"[simulation] velocity_filter = {vf!r}: must be {{ kind = \"lowpass\" | "
                                "\"alpha_beta\", cutoff = <Hz> }}")
        _check_type("simulation.velocity_filter", "kind", vf["kind"], "string")
        _check_type("simulation.velocity_filter", "cutoff", vf["cutoff"], "number")
    return x0, t_final, opts


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` on any problem."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    return parse_scenario(data)


def parse_scenario(data: dict) -> Scenario:
    """Validate a scenario given as a dict (the parsed TOML)."""
    try:
        return _parse(data)
    except ScenarioError:
        raise
    except (ValueError, TypeError) as exc:  # e.g. a ragged matrix: still one message, never a traceback
        raise ScenarioError(str(exc)) from None


def _parse(data: dict) -> Scenario:
    for key in data:
        if key not in SECTIONS:
            raise ScenarioError(f"unknown section or key {key!r}; accepted: {', '.join(SECTIONS)}")
    robot = parse_robot(data.get("robot", "paper"))
    plant = parse_plant(data.get("plant"), robot)
    controller = parse_controller(data.get("controller", {"kind": "proposed"}), robot)
    reference = parse_reference(data.get("reference", {"kind": "circle"}))
    x0, t_final, options = parse_simulation(data.get("simulation", {}))
    return Scenario(robot=robot, controller=controller, reference=reference, x0=x0, t_final=t_final,
                    options=options, source=data, plant=plant)
