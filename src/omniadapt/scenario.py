"""Scenario files (TOML): robot, controller, reference and simulation options in one place.

A :class:`ScenarioError` names the section, the key, the value and what is accepted. See ``examples/``.

Input bounds, checked before anything is parsed: a file is read up to :data:`MAX_SCENARIO_BYTES` (1 MiB, a
thousand times the largest example) and must be UTF-8 text; arrays and tables nest at most :data:`MAX_NESTING`
deep (a scenario needs 3: a matrix inside a section). The parser never simulates: how long a run may take is
bounded by ``simulate`` itself.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import controllers as _controllers  # noqa: F401  (registers the controller kinds)
from ._checks import describe, float_array, positive_scalar, to_float
from .errors import ScenarioError
from .model import Geometry, Physics, Robot, mecanum4_robot, omni4_robot, paper_robot
from .plants.spec import parse_plant, resolve_file
from .references import PAPER_INITIAL_STATE, REFERENCE_KINDS
from .registry import CONTROLLERS

MAX_SCENARIO_BYTES = 1 << 20  # 1 MiB: read no more than this (``/dev/zero`` must not fill the memory)
MAX_NESTING = 16  # arrays/tables inside one another: checked before tomllib or any other code recurses
MAX_NODES = 1_000_000  # lists and tables in a dict given to parse_scenario (1 MiB of TOML holds fewer)



class _ControllerKeys(Mapping):
    """Scenario keys per controller kind, read from the registry on each look-up, so that a kind registered after
    this module's import (a law declared outside the package) is a scenario and campaign kind too."""

    def __getitem__(self, name: str) -> tuple[str, ...]:
        return tuple(CONTROLLERS[name].keys)

    def __iter__(self):
        return iter(CONTROLLERS)

    def __len__(self) -> int:
        return len(CONTROLLERS)


#: Scenario keys per controller kind, read from the registry.
CONTROLLER_KEYS = _ControllerKeys()
# inductance, resistance: the motors' circuit, per wheel or one number for every wheel.
ROBOT_KEYS = ("preset", "r", "l", "alpha", "wheels", "m", "J", "d", "phi", "a", "b", "I_w", "inductance", "resistance")
#: [robot] preset = "...", or robot = "...": the robots a scenario can start from (omniadapt.model).
ROBOT_PRESETS = {"paper": paper_robot, "omni4": omni4_robot, "mecanum4": mecanum4_robot}
WHEEL_KEYS = ("x", "y", "drive_angle", "radius", "roller_angle")
SIMULATION_KEYS = ("t_final", "x0", "mode", "sample_time", "method", "rtol", "atol", "output_dt", "u_max",
                   "noise_std", "seed", "plant_substeps", "velocity_filter", "backend", "lost_track", "budget")
SECTIONS = ("robot", "plant", "controller", "reference", "simulation", "sensing", "actuation")
# [sensing]: the keys of omniadapt.simulation.Sensing, with their TOML types.
SENSING_TYPES = {"delay_samples": "int", "encoder_cpr": "int", "pose_rate": "number", "pose_latency": "number",
                 "pose_std": "number_or_numbers", "imu_std": "number", "imu_bias": "number", "estimator": "string",
                 "cutoff": "number", "process_std": "number"}
ACTUATION_KEYS = ("delay_samples", "pwm_levels", "deadband")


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
        "number_or_numbers": _is_number(value) or (isinstance(value, list) and all(_is_number(v) for v in value)),
        "string": isinstance(value, str),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "bool": isinstance(value, bool),
        "table": isinstance(value, dict),
    }[kind]
    if not ok:
        want = {"number": "a number", "numbers": "a list of numbers", "matrix": "a number, a list or a matrix",
                "number_or_numbers": "a number or a list of numbers", "string": "a string", "int": "a whole number",
                "bool": "true or false", "table": "a table"}[kind]
        raise ScenarioError(f"[{section}] {key} = {describe(value)}: must be {want}")


def _unknown(section: str, table: dict, accepted: tuple[str, ...]) -> None:
    for key in table:
        if key not in accepted:
            raise ScenarioError(f"[{section}] unknown key {describe(key)}; accepted: {', '.join(accepted)}")


def _build(section: str, factory, **kwargs):
    """``factory(**kwargs)``, its ValueError a ScenarioError of ``section``. A class that names its keys
    "<section>.<key>" (Sensing, Actuation: they are options of simulate too) is read with the key alone, after
    the section's name."""
    try:
        return factory(**kwargs)
    except (ValueError, TypeError, ArithmeticError) as exc:
        message = re.sub(rf"(?<![\w.]){section}\.(?=\w)", "", str(exc))  # sensing.cutoff: cutoff
        raise ScenarioError(f"[{section}] {message}") from None


def _wheels(value: object) -> Geometry:
    """The geometry of ``[robot] wheels = [{x, y, drive_angle, radius, roller_angle}, ...]``."""
    if not (isinstance(value, list) and value and all(isinstance(w, dict) for w in value)):
        raise ScenarioError(f"[robot] wheels = {describe(value)}: must be a list of tables "
                            f"{{{', '.join(WHEEL_KEYS)}}} (roller_angle optional, pi/2 = omni)")
    for i, w in enumerate(value):
        where = f"[robot] wheels[{i + 1}]"
        unknown = [k for k in w if k not in WHEEL_KEYS]
        if unknown:
            raise ScenarioError(f"{where} unknown key {describe(unknown[0])}; accepted: {', '.join(WHEEL_KEYS)}")
        missing = [k for k in WHEEL_KEYS[:4] if k not in w]
        if missing:
            raise ScenarioError(f"{where} missing {', '.join(missing)}")
        for key, v in w.items():
            if not _is_number(v):
                raise ScenarioError(f"{where} {key} = {describe(v)}: must be a number")
    return _build("robot", Geometry.from_wheels, wheels=value)


def geometry_table(geometry: Geometry) -> dict[str, Any]:
    """The [robot] keys that describe ``geometry`` (r, l, alpha, or wheels for a general layout): what
    :func:`parse_robot` reads back to an equal Geometry."""
    if geometry.layout is None:
        return {"r": geometry.r, "l": geometry.l, "alpha": list(geometry.alpha)}
    return {"wheels": [dataclasses.asdict(w) for w in geometry.layout]}


def parse_robot(spec: object) -> Robot:
    if spec is None:
        return paper_robot()
    if isinstance(spec, str):
        if spec not in ROBOT_PRESETS:
            raise ScenarioError(f"[robot] robot = {describe(spec)}: accepted presets: {', '.join(ROBOT_PRESETS)} "
                                "(or give a [robot] table)")
        return ROBOT_PRESETS[spec]()
    if not isinstance(spec, dict):
        raise ScenarioError(f"[robot] must be a preset ({', '.join(ROBOT_PRESETS)}) or a table with keys "
                            f"{', '.join(ROBOT_KEYS)}")
    _unknown("robot", spec, ROBOT_KEYS)
    preset = spec.get("preset")
    if not (preset is None or (isinstance(preset, str) and preset in ROBOT_PRESETS)):
        raise ScenarioError(f"[robot] preset = {describe(preset)}: accepted: {', '.join(ROBOT_PRESETS)}")
    for key, value in spec.items():
        if key in ("inductance", "resistance"):
            _check_type("robot", key, value, "number" if _is_number(value) else "numbers")
        elif key not in ("preset", "wheels"):
            _check_type("robot", key, value, "numbers" if key in ("alpha", "a", "b") else "number")
    if "wheels" in spec and any(k in spec for k in ("r", "l", "alpha")):
        raise ScenarioError("[robot] wheels describes the whole layout: remove r, l and alpha (each wheel has its "
                            "own radius and position)")
    base = ROBOT_PRESETS[preset]() if preset is not None else None
    layout = _wheels(spec["wheels"]) if "wheels" in spec else None
    g_fields = {k: spec[k] for k in ("r", "l", "alpha") if k in spec}
    p_fields = {k: spec[k] for k in ("m", "J", "d", "phi", "a", "b", "I_w") if k in spec}  # I_w: 0 if absent
    # one inductance or resistance for every motor: as many as the wheels list, else alpha, else the preset's
    n_wheels = len(layout.alpha) if layout is not None else len(
        spec.get("alpha", base.geometry.alpha if base is not None else ()))
    for key in ("inductance", "resistance"):  # one number: the same for every motor
        if key in spec:
            p_fields[key] = [spec[key]] * n_wheels if _is_number(spec[key]) else spec[key]
    if base is None:
        needed = ("m", "J", "d", "phi", "a", "b") if layout is not None else ("r", "l", "m", "J", "d", "phi", "a", "b")
        missing = [k for k in needed if k not in spec]
        if missing:
            raise ScenarioError(f"[robot] missing {', '.join(missing)} (or set preset = 'paper' to start from "
                                "the Section IV robot)")
        geometry = layout if layout is not None else _build(
            "robot", Geometry, **{k: tuple(v) if isinstance(v, list) else v for k, v in g_fields.items()})
        physics = _build("robot", Physics, **{k: tuple(v) if isinstance(v, list) else v for k, v in p_fields.items()})
    else:
        if g_fields and base.geometry.layout is not None:
            raise ScenarioError(f"[robot] preset = {preset!r} is a wheel layout: change it with wheels = [...], not "
                                f"{', '.join(g_fields)}")
        geometry = layout if layout is not None else _build(
            "robot", lambda **kw: dataclasses.replace(base.geometry, **kw),
            **{k: tuple(v) if isinstance(v, list) else v for k, v in g_fields.items()})
        physics = _build("robot", lambda **kw: dataclasses.replace(base.physics, **kw),
                         **{k: tuple(v) if isinstance(v, list) else v for k, v in p_fields.items()})
    return _build("robot", Robot, geometry=geometry, physics=physics)


def _kind_table(section: str, spec: object, default: str, kinds) -> tuple[str, dict]:
    """The ``kind`` of a [controller] or [reference] table, checked against ``kinds``, and its other keys."""
    if not isinstance(spec, dict):
        raise ScenarioError(f"[{section}] must be a table with a kind")
    kind = spec.get("kind", default)
    if not isinstance(kind, str) or kind not in kinds:  # a list or table as kind is unhashable: say so, named
        raise ScenarioError(f"[{section}] kind = {describe(kind)}: accepted: {', '.join(kinds)}")
    return kind, {k: v for k, v in spec.items() if k != "kind"}


def parse_controller(spec: dict, robot: Robot):
    return controller_builder(spec)(robot)


def controller_builder(spec: dict):
    """The [controller] table ``spec`` checked once, as a function robot -> controller (a campaign builds one
    controller per sampled robot from the same table)."""
    kind, params = _kind_table("controller", spec, "proposed", CONTROLLERS)
    entry = CONTROLLERS[kind]
    _unknown("controller", params, tuple(entry.keys))
    for key, value in params.items():
        _check_type("controller", key, value, entry.keys[key])

    def build(robot: Robot):
        return _build("controller", entry.build, cls=entry.cls, params=params, robot=robot)

    return build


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


def parse_actuation(spec: object, options: dict[str, Any] | None = None, t_final: float = math.inf):
    """The [actuation] table as an :class:`omniadapt.Actuation` (delay_samples, pwm_levels, deadband; each off
    when absent). With the [simulation] ``options`` and ``t_final``, also checked against the run they describe:
    an active chain needs the sampled mode, pwm_levels needs u_max, the command delay must end before t_final.
    Raises ScenarioError."""
    from .simulation.actuation import Actuation

    if not isinstance(spec, dict):
        raise ScenarioError(f"[actuation] must be a table with keys {', '.join(ACTUATION_KEYS)}")
    _unknown("actuation", spec, ACTUATION_KEYS)
    for key, value in spec.items():
        _check_type("actuation", key, value, "number" if key == "deadband" else "int")
    actuation = _build("actuation", Actuation, **spec)
    if options is None:
        return actuation
    _build("actuation", actuation.check, u_max=options.get("u_max"))
    if actuation.active and options.get("mode", "continuous") != "sampled":
        raise ScenarioError("[actuation] needs [simulation] mode = \"sampled\": delays, PWM levels and dead zones act "
                            "once per sample")
    sample_time = _sample_time(options, t_final)
    if sample_time is not None:
        _build("actuation", actuation.check_horizon, sample_time=sample_time, t_final=t_final)
    return actuation


def _sample_time(options: dict[str, Any], t_final: float) -> float | None:
    """The run's sample time, if it and ``t_final`` are valid (a chain is checked against them), else None:
    simulate refuses a bad one in its own words."""
    sample_time = options.get("sample_time", 1e-3)
    valid = isinstance(sample_time, float) and math.isfinite(sample_time) and sample_time > 0.0
    return sample_time if valid and math.isfinite(t_final) and t_final > 0.0 else None


def _noise_std(ns: object) -> None:
    """noise_std = [std_xi, std_xi_dot], each a number or a list of 3 numbers, finite and >= 0."""
    if not (isinstance(ns, list) and len(ns) == 2):
        raise ScenarioError(f"[simulation] noise_std = {describe(ns)}: must be [std_xi, std_xi_dot] (numbers or "
                            "3-lists)")
    for i, entry in enumerate(ns):
        values = entry if isinstance(entry, list) else [entry]
        if not (_is_number(entry) or (len(values) == 3 and all(_is_number(v) for v in values))):
            raise ScenarioError(f"[simulation] noise_std[{i}] = {describe(entry)}: must be a number or a list of 3 "
                                "numbers")
        for v in values:
            x = _build("simulation", to_float, name=f"noise_std[{i}]", value=v)
            if not (math.isfinite(x) and x >= 0.0):
                raise ScenarioError(f"[simulation] noise_std[{i}] = {describe(entry)}: every entry must be finite "
                                    "and >= 0")


def parse_simulation(spec: dict) -> tuple[np.ndarray, float, dict[str, Any]]:
    if not isinstance(spec, dict):
        raise ScenarioError("[simulation] must be a table")
    _unknown("simulation", spec, SIMULATION_KEYS)
    types = {"t_final": "number", "x0": "numbers", "mode": "string", "sample_time": "number", "method": "string",
             "rtol": "number", "atol": "number", "output_dt": "number", "u_max": "number", "noise_std": "matrix",
             "seed": "int", "plant_substeps": "int", "velocity_filter": "table", "backend": "string",
             "lost_track": "number", "budget": "table"}
    for key, value in spec.items():
        _check_type("simulation", key, value, types[key])
    opts = dict(spec)
    for key in ("sample_time", "rtol", "atol", "output_dt", "u_max"):  # a float each; simulate checks the range
        if key in opts:
            opts[key] = _build("simulation", to_float, name=key, value=opts[key])
    if "lost_track" in opts:  # [m or rad]: DivergenceLimits.track, what a campaign counts as tracking
        from .simulation.spec import DivergenceLimits

        opts["limits"] = DivergenceLimits(track=_build("simulation", positive_scalar, name="lost_track",
                                                       value=opts.pop("lost_track")))
    if "budget" in opts:  # simulation.Budget: the limits a run is checked against before it starts
        from .simulation.spec import Budget

        accepted = tuple(f.name for f in dataclasses.fields(Budget))
        _unknown("simulation.budget", opts["budget"], accepted)
        for key, value in opts["budget"].items():
            _check_type("simulation.budget", key, value, "number")
        opts["budget"] = _build("simulation", Budget, **opts["budget"])
    if "plant_substeps" in opts:  # a whole number, but budgets multiply it as a float: it must fit one
        _build("simulation", to_float, name="plant_substeps", value=opts["plant_substeps"])
    x0 = _build("simulation", float_array, name="x0", value=opts.pop("x0", PAPER_INITIAL_STATE))
    if x0.shape != (6,):
        raise ScenarioError(f"[simulation] x0 = {describe(spec['x0'])}: must list 6 numbers [x, y, theta, x_dot, "
                            "y_dot, theta_dot]")
    t_final = _build("simulation", to_float, name="t_final", value=opts.pop("t_final", 60.0))
    if "seed" in opts and opts["seed"] < 0:
        raise ScenarioError(f"[simulation] seed = {describe(opts['seed'])}: must be a whole number >= 0 (it seeds "
                            "numpy.random.default_rng)")
    if "noise_std" in opts:
        _noise_std(opts["noise_std"])
        if "seed" not in opts:
            raise ScenarioError("[simulation] noise_std needs seed = <integer> so the noise is reproducible")
    if "velocity_filter" in opts:
        vf = opts["velocity_filter"]
        _unknown("simulation.velocity_filter", vf, ("kind", "cutoff"))
        if "kind" not in vf or "cutoff" not in vf:
            raise ScenarioError(f"[simulation] velocity_filter = {describe(vf)}: must be {{ kind = \"lowpass\" | "
                                "\"alpha_beta\", cutoff = <Hz> }}")
        _check_type("simulation.velocity_filter", "kind", vf["kind"], "string")
        _check_type("simulation.velocity_filter", "cutoff", vf["cutoff"], "number")
    return x0, t_final, opts


def parse_sensing(spec: object, options: dict[str, Any], t_final: float):
    """The [sensing] table as an ``omniadapt.simulation.Sensing`` (None if no element is on), checked against the
    [simulation] options it needs (sampled mode; a seed for its noise; its sample time and horizon)."""
    from .simulation.sensing import Sensing

    if not isinstance(spec, dict):
        raise ScenarioError(f"[sensing] must be a table with keys {', '.join(SENSING_TYPES)}")
    _unknown("sensing", spec, tuple(SENSING_TYPES))
    for key, value in spec.items():
        _check_type("sensing", key, value, SENSING_TYPES[key])
    sensing = _build("sensing", Sensing, **spec)  # a pose_std list is made a tuple there
    if not sensing.active:
        return None
    if options.get("mode", "continuous") != "sampled":
        raise ScenarioError("[sensing] needs [simulation] mode = \"sampled\": encoders, cameras, IMU, estimators "
                            "and delays are sampled by nature")
    if sensing.random and "seed" not in options:
        noisy = [key for key, on in (("pose_std", np.any(sensing.pose_std_vector)), ("imu_std", sensing.imu_std))
                 if on]
        raise ScenarioError(f"[sensing] {' and '.join(noisy)} draw{'s' * (len(noisy) == 1)} noise: set "
                            "[simulation] seed = <integer> so that it is reproducible")
    sample_time = _sample_time(options, t_final)
    if sample_time is not None:
        _build("sensing", sensing.check, sample_time=sample_time, t_final=t_final)
    return sensing


# TOML strings and comments, whose brackets do not nest (multi-line forms first, so that they win).
_NOT_CODE = re.compile(r'"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*',
                       re.DOTALL)


def _text_nesting(text: str) -> int:
    """How deep brackets and braces nest in TOML text, without parsing it (nothing here recurses)."""
    depth = deepest = 0
    for bracket in re.findall(r"[\[\]{}]", _NOT_CODE.sub("", text)):
        depth = depth + 1 if bracket in "[{" else max(depth - 1, 0)
        deepest = max(deepest, depth)
    return deepest


_SPECIAL = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
            stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket"}


def _read_text(path: Path, error: type[ScenarioError]) -> str:
    """At most MAX_SCENARIO_BYTES of ``path``, decoded as UTF-8 (a UTF-8 byte-order mark is allowed)."""
    try:
        # O_NONBLOCK: opening a FIFO without a writer would wait for ever; what is opened is then checked
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:  # permissions, a path with a NUL byte, ...
        raise error(f"{path}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):  # a FIFO, a device, a socket: reading it may block or never end
            kind = "a folder" if stat.S_ISDIR(mode) else _SPECIAL.get(stat.S_IFMT(mode), "not a regular file")
            raise error(f"{path}: is {kind}, not a regular file; give the path of a TOML file")
        raw = b""
        while len(raw) <= MAX_SCENARIO_BYTES and (more := os.read(fd, MAX_SCENARIO_BYTES + 1 - len(raw))):
            raw += more
    except OSError as exc:
        raise error(f"{path}: cannot read it ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_SCENARIO_BYTES:
        raise error(f"{path}: larger than {MAX_SCENARIO_BYTES / 2**20:g} MiB (read no further); a scenario "
                            "file is a few lines of TOML")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise error(f"{path}: is UTF-16 text; save it as UTF-8 (TOML files are UTF-8)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise error(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}, offset {exc.start});"
                            " TOML files are UTF-8") from None


def read_toml(path: str | Path, error: type[ScenarioError] = ScenarioError) -> dict:
    """The parsed TOML file at ``path``, or ``error`` (one line): missing, unreadable, larger than
    :data:`MAX_SCENARIO_BYTES`, not UTF-8, nested deeper than :data:`MAX_NESTING`, or not TOML. Shared by
    scenario and campaign files."""
    path = Path(path)
    text = _read_text(path, error)
    depth = _text_nesting(text)
    if depth > MAX_NESTING:
        raise error(f"{path}: arrays or tables nested {depth} deep; at most {MAX_NESTING} are accepted")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:  # a nesting the bracket count above missed
        raise error(f"{path}: arrays or tables nested too deep; at most {MAX_NESTING} are accepted") from None
    except ValueError as exc:  # an integer of more than sys.get_int_max_str_digits() digits
        reason = str(exc).split(":")[0]
        raise error(f"{path}: holds an integer too large for a float ({reason})") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` on any problem (see :func:`read_toml`)."""
    return parse_scenario(resolve_file(read_toml(path), Path(path).parent))


def _check_nesting(data: object) -> None:
    """Refuse a dict nested deeper than MAX_NESTING, or holding more than MAX_NODES containers, before anything
    recurses into it (an explicit stack: this walk itself cannot overflow, and a cycle ends at the depth limit)."""
    stack, nodes = [(data, 0)], 0
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            children = value.values()
        elif isinstance(value, (list, tuple)):
            children = value
        else:
            continue
        if depth >= MAX_NESTING:
            raise ScenarioError(f"arrays or tables nested more than {MAX_NESTING} deep; at most {MAX_NESTING} are "
                                "accepted")
        nodes += 1
        if nodes > MAX_NODES:
            raise ScenarioError(f"more than {MAX_NODES} arrays and tables; a scenario needs a few dozen")
        stack.extend((child, depth + 1) for child in children)


def parse_scenario(data: dict) -> Scenario:
    """Validate a scenario given as a dict (the parsed TOML); raise :class:`ScenarioError` on any problem."""
    if not isinstance(data, dict):
        raise ScenarioError(f"a scenario is a table of sections ({', '.join(SECTIONS)}), got "
                            f"{type(data).__name__}")
    _check_nesting(data)
    try:
        return _parse(data)
    except ScenarioError:
        raise
    except (ValueError, TypeError, ArithmeticError) as exc:  # still one message, never a traceback
        raise ScenarioError(str(exc)) from None


def _parse(data: dict) -> Scenario:
    for key in data:
        if key not in SECTIONS:
            raise ScenarioError(f"unknown section or key {describe(key)}; accepted: {', '.join(SECTIONS)}")
    robot = parse_robot(data.get("robot", "paper"))
    plant = parse_plant(data.get("plant"), robot)
    spec = data.get("plant")
    if isinstance(spec, dict) and spec.get("kind") == "mjcf":  # the robot is the file's: the controller's too
        if "robot" in data:
            raise ScenarioError("[robot]: with [plant] kind = 'mjcf' the robot is the model file's; remove [robot]")
        robot = plant.robot
    controller = parse_controller(data.get("controller", {"kind": "proposed"}), robot)
    reference = parse_reference(data.get("reference", {"kind": "circle"}))
    x0, t_final, options = parse_simulation(data.get("simulation", {}))
    if "sensing" in data:
        sensing = parse_sensing(data["sensing"], options, t_final)
        if sensing is not None:
            options["sensing"] = sensing
    if getattr(plant, "u_max", None) is not None and "u_max" not in options:
        options["u_max"] = plant.u_max  # the model's ctrlrange
    if "actuation" in data:
        options["actuation"] = parse_actuation(data["actuation"], options, t_final)
    return Scenario(robot=robot, controller=controller, reference=reference, x0=x0, t_final=t_final,
                    options=options, source=data, plant=plant)
