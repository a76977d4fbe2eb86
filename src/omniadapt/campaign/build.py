"""From one draw's sampled values to a runnable closed loop: the scenario file of the run, and its objects.

Both come from the same tables: a run is built by parsing the tables of the scenario dict it would write
(:meth:`RunBuilder.scenario`), so that ``omniadapt campaign replay`` (which writes that dict as TOML) runs exactly
what the campaign ran. The tables a draw's controllers share are made once per draw.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from .. import registry
from ..model import Physics, Robot
from ..plants.spec import PLANT_KEYS, parse_plant
from ..references import PAPER_INITIAL_STATE
from ..scenario import (
    ScenarioError,
    controller_builder,
    geometry_table,
    parse_actuation,
    parse_reference,
    parse_robot,
    parse_sensing,
    parse_simulation,
)
from ..simulation.simulate import compiled_serves
from .spec import SENSING_WHOLE, Campaign, value_picker

# Keyword options of simulate_batch that a scenario's [simulation] table may set.
BATCH_OPTIONS = ("mode", "sample_time", "output_dt", "u_max", "noise_std", "rtol", "atol", "plant_substeps",
                 "limits")
PHYSICS = ("m", "J", "d", "phi", "I_w")
PHYSICS_KEYS = (*PHYSICS, "a", "b", "inductance", "resistance")


class RunSpec(NamedTuple):  # a campaign builds one per run: a tuple is built several times faster than a dataclass
    """One run, ready for simulate_batch: ``group`` is equal for runs one batch call can serve together. Built
    where it runs and never pickled (an executor ships ChunkJob and ChunkResult): ``options`` is a mappingproxy."""

    robot: Any  # the true robot (what the oracle is built from)
    plant: Any  # what the run drives: the robot itself, or a plant built from it ([plant])
    backend: str
    controller: Any
    reference: Any
    x0: np.ndarray  # read-only, and options a read-only mapping: both are shared by runs with the same values
    t_final: float
    options: Mapping[str, Any]
    seed: int | None  # the noise seed, None for a noise-free run
    group: tuple


def _key(value: object) -> str:
    """A hashable, order-independent form of a scenario table (cache keys, batch groups): its JSON text with sorted
    keys (built in C: a campaign keys every run's tables; other objects, such as DivergenceLimits, by repr)."""
    return json.dumps(value, sort_keys=True, default=repr)


def campaign_chains(campaign: Campaign) -> str:
    """The chains a campaign's runs may have, as :func:`omniadapt.simulation.batch.serving_kernel` takes them:
    "" none; "numpy" a sensing element the compiled loops lack (any [sensing] key or drawn ``sensing.<key>`` but
    the pure delay, ``delay_samples`` or ``latency`` drawn in seconds); else "compiled" (the pure delay, the
    actuation chain whatever it holds)."""
    n = campaign.normalized
    keys = set(n.get("sensing") or {}) | {p.key.split(".", 1)[1] for p in campaign.parameters
                                          if p.key.startswith("sensing.")}
    if keys - {"delay_samples", "latency"}:
        return "numpy"
    actuated = n.get("actuation") is not None or any(p.key.startswith("actuation.") for p in campaign.parameters)
    return "compiled" if keys or actuated else ""


class RunBuilder:
    """Builds the runs of one campaign, caching robots and controllers shared by several runs of a chunk."""

    def __init__(self, campaign: Campaign):
        n = campaign.normalized
        self.campaign = campaign
        self.base_robot = parse_robot(n["robot"])
        self.reference_spec = n["reference"]
        self.reference = parse_reference(n["reference"])
        self.plant_spec = n.get("plant")  # None: the analytic model
        self.sim = n["simulation"]
        self.overrides = n["controller"]
        self.actuation_spec = n.get("actuation")  # the fixed [actuation] table, None without one
        self.fixed = n.get("fixed", {})
        self.noisy = "noise_std" in self.sim or any(p.key == "noise_std" for p in campaign.parameters)
        self.sensing_spec = n.get("sensing")  # None: no [sensing] table
        sensing_keys = [p.key for p in campaign.parameters if p.key.startswith("sensing.")]
        # Runs whose sensing chain may draw noise get a seed, as noisy runs do.
        self.seeded = self.noisy or any(k in ("sensing.pose_std", "sensing.imu_std") for k in sensing_keys) or \
            any((self.sensing_spec or {}).get(k) for k in ("pose_std", "imu_std"))
        x0 = self.sim.get("x0", PAPER_INITIAL_STATE.tolist())
        self.x0 = [float(v) for v in x0]
        self._robots: dict[tuple, Any] = {}
        self._plants: dict[tuple, Any] = {}
        self._controllers: dict[tuple, Any] = {}
        self._makers: dict[tuple, Any] = {}  # (controller, gains) -> robot -> controller
        self._sims: dict[tuple, tuple] = {}
        self._last_draw: tuple = (None, None)  # ((values, seed), _draw_tables(params, seed)) of the last miss
        # Which sampled values each object of a run depends on (the cache keys of build).
        names = {"robot": [], "plant": [], "sim": []}
        self._gain_names: dict[str, list[str]] = {}
        for prm in campaign.parameters:
            if prm.key in PHYSICS_KEYS:
                names["robot"].append(prm.name)
            elif prm.key.startswith("plant."):
                names["plant"].append(prm.name)
            elif prm.key in ("x0", "noise_std", "sample_time", "u_max") or prm.key.startswith(("sensing.",
                                                                                                 "actuation.")):
                names["sim"].append(prm.name)
            else:  # "<controller kind>.<gain>"
                self._gain_names.setdefault(prm.key.split(".", 1)[0], []).append(prm.name)
        self._robot_values, self._plant_values, self._sim_values = map(value_picker, names.values())
        self._physics_parameters = [prm for prm in campaign.parameters if prm.key in PHYSICS_KEYS]
        self._all_values = value_picker([prm.name for prm in campaign.parameters])
        self._fixed_physics = [key for key in ("a", "b", "inductance", "resistance") if key in self.fixed]
        self._gain_values = {kind: value_picker(n) for kind, n in self._gain_names.items()}
        self._wheel_inertia = bool(self.base_robot.physics.I_w) or any(prm.key == "I_w" for prm in campaign.parameters)
        self._circuit = bool(self.base_robot.physics.inductance) or any(
            prm.key in ("inductance", "resistance") for prm in campaign.parameters)
        # Every entry of a drawn resistance is set by the draw or the list's fixed numbers (NaN until then).
        self._drawn_resistance = any(prm.key == "resistance" for prm in campaign.parameters)
        chains = campaign_chains(campaign) == "numpy"
        # Per kind, the compiled loops where they serve every run, else the NumPy reference or a plant stepped
        # from Python ("auto" picks): one backend for all runs of a kind, so that a replay asks for what its run
        # had. A kind's any-wheel form serves any layout; its three-wheel form, three wheels in the form (9).
        serves = functools.partial(compiled_serves, self.base_robot.geometry, analytic=self.plant_spec is None,
                                   wheel_inertia=self._wheel_inertia, motor_circuit=self._circuit, chains=chains)
        self._backends = {kind: "numba" if specs and (serves() or (any(s.any_wheels for s in specs)
                                                                     and serves(any_wheels=True))) else "auto"
                          for kind, specs in ((k, registry.CONTROLLERS[k].specs) for k in campaign.controllers)}

    def scenario(self, params: Mapping[str, float], controller: str, seed: int) -> dict:
        """The scenario file (as a dict) of the run of ``controller`` on the draw with values ``params``."""
        tables = self._draw_tables(params, seed)
        order = ("robot", "plant", "controller", "reference", "simulation", "sensing",
                 "actuation")  # as a scenario file reads
        tables["controller"] = self._controller_table(params, controller)
        tables["simulation"] = {**tables["simulation"], "backend": self._backend_of(controller)}
        return {k: tables[k] for k in order if k in tables}

    @property
    def backend(self) -> str:
        """"numba" when the compiled loops serve every run of every kind, else "auto" (some kind's runs go to the
        NumPy reference or to a plant stepped from Python)."""
        return "numba" if all(b == "numba" for b in self._backends.values()) else "auto"

    def _backend_of(self, controller: str) -> str:
        """The campaign's backend for one controller kind: "numba" where its compiled form serves every run,
        else "auto" (the NumPy reference, or a plant stepped from Python), so that its replay, which asks for this
        backend, runs too."""
        return self._backends[controller]

    def _controller_table(self, params: Mapping[str, float], controller: str) -> dict:
        ctrl = {"kind": controller, **self.overrides.get(controller, {})}
        for prm in self.campaign.parameters:
            kind, _, gain = prm.key.partition(".")
            if kind == controller and gain:
                ctrl[gain] = float(params[prm.name])
        return ctrl

    def _physics(self, params: Mapping[str, float]) -> dict[str, Any]:
        """The physics of the draw's [robot] table: the campaign's robot with the draw's sampled values (a and b
        as lists, as a scenario file writes them)."""
        p = self.base_robot.physics
        phys: dict[str, Any] = {"m": p.m, "J": p.J, "d": p.d, "phi": p.phi, "a": list(p.a), "b": list(p.b)}
        if self._wheel_inertia:  # only then: the scenario a campaign without it writes stays as it was
            phys["I_w"] = p.I_w
        if self._circuit:  # likewise; a drawn resistance on a robot without inductance gets 0 H (no lag), while
            # a drawn inductance without a resistance is refused by Physics (the campaign's build check names it)
            n = len(p.a)
            phys["inductance"] = list(p.inductance) or [0.0] * n
            phys["resistance"] = list(p.resistance) or ([math.nan] * n if self._drawn_resistance else [])
        for key in self._fixed_physics:
            for i, v in self.fixed[key].items():
                phys[key][int(i)] = v
        for prm in self._physics_parameters:
            v = float(params[prm.name])
            if prm.key in PHYSICS:
                phys[prm.key] = v
            elif prm.component is None:  # a or b shared: one value for every wheel
                phys[prm.key] = [v] * len(phys[prm.key])
            else:
                phys[prm.key][prm.component] = v
        return phys

    def _draw_tables(self, params: Mapping[str, float], seed: int) -> dict:
        """Every table of the scenario but [controller]: what all controllers of a draw share."""
        g = self.base_robot.geometry
        phys = self._physics(params)
        x0 = list(self.x0)
        base_noise = self.sim.get("noise_std", [0.0, 0.0])
        noise = list(base_noise)
        sim = {k: v for k, v in self.sim.items() if k not in ("x0", "noise_std")}
        plant = None if self.plant_spec is None else dict(self.plant_spec)
        sensing = dict(self.sensing_spec or {})
        actuation = dict(self.actuation_spec or {})
        vectors = {"x0": x0, "noise_std": noise}
        for key in vectors.keys() & self.fixed.keys():
            for i, v in self.fixed[key].items():
                vectors[key][int(i)] = v
        for prm in self.campaign.parameters:
            v = float(params[prm.name])
            if prm.key in PHYSICS_KEYS:
                continue  # in phys
            elif prm.key in vectors:
                vectors[prm.key][prm.component] = v
            elif prm.key in ("sample_time", "u_max"):
                sim[prm.key] = v
            elif prm.key.startswith("plant."):
                option = prm.key.split(".", 1)[1]
                plant[option] = int(v) if PLANT_KEYS[plant["kind"]][option] == "int" else v
            elif prm.key.startswith("sensing."):
                sensing[prm.key.split(".", 1)[1]] = v
            elif prm.key.startswith("actuation."):
                key = prm.key.split(".", 1)[1]
                actuation[key] = v if key in ("deadband", "latency") else int(v)
        if "latency" in sensing:  # the pure delay in seconds, as whole samples
            sensing["delay_samples"] = round(sensing.pop("latency") / sim.get("sample_time", 1e-3))
        if "latency" in actuation:  # the command delay in seconds, likewise
            actuation["delay_samples"] = round(actuation.pop("latency") / sim.get("sample_time", 1e-3))
        for key in SENSING_WHOLE:
            if key in sensing:
                sensing[key] = int(round(sensing[key]))
        sim["x0"] = x0
        if self.noisy:
            sim["noise_std"] = noise
        if self.seeded:
            sim["seed"] = int(seed)
        sim["backend"] = "auto"  # its place in the table: scenario() and build() take the kind's own (_backend_of)
        robot = {**geometry_table(g), **phys}
        mjcf = plant is not None and plant["kind"] == "mjcf"  # the model file is the robot: no [robot] table
        return {**({} if mjcf else {"robot": robot}), **({"plant": plant} if plant is not None else {}),
                "reference": self.reference_spec, "simulation": sim, **({"sensing": sensing} if sensing else {}),
                **({"actuation": actuation} if actuation else {})}

    def build(self, params: Mapping[str, float], controller: str, seed: int) -> RunSpec:
        """The objects of the run :meth:`scenario` describes (ValueError if a value is refused)."""
        # Cache keys are the sampled values each object depends on (a tuple of floats is cheap to hash; the
        # scenario dict, built only on a miss, is the same function of the same values).
        rkey = self._robot_values(params)
        pkey = (rkey, self._plant_values(params))
        gains = self._gain_values[controller](params) if controller in self._gain_values else ()
        ckey = (controller, gains, rkey if controller == "oracle" else None)  # only the oracle reads the robot
        skey = self._sim_values(params)
        robot = self._robots.get(rkey)
        if robot is None:  # a new draw, most often: only its physics table is needed
            robot = self._robots[rkey] = self._robot(self._physics(params))
        plant = robot if self.plant_spec is None else self._plants.get(pkey)  # the analytic plant is the robot
        ctrl, sim = self._controllers.get(ckey), self._sims.get(skey)
        if plant is None or sim is None:
            key = (self._all_values(params), seed)  # the draw's values, not its dict: a caller may reuse one
            if self._last_draw[0] != key:  # a draw's controllers share these tables
                self._last_draw = (key, self._draw_tables(params, seed))
            sc = self._last_draw[1]
            if plant is None:
                plant = self._plants[pkey] = parse_plant(sc.get("plant"), robot)
            if sim is None:
                sim = self._sims[skey] = self._simulation(sc["simulation"], sc.get("sensing"),
                                                          sc.get("actuation"))
        if ctrl is None:
            make = self._makers.get(ckey[:2])  # the table checked once per controller and gains, not per robot
            if make is None:
                make = self._makers[ckey[:2]] = controller_builder(self._controller_table(params, controller))
            ctrl = self._controllers[ckey] = make(robot)
        x0, t_final, options, okey = sim
        return RunSpec(robot=robot, plant=plant, backend=self._backend_of(controller), controller=ctrl,
                       reference=self.reference, x0=x0, t_final=t_final, options=options,
                       seed=int(seed) if self.seeded else None, group=(controller, okey))

    def _robot(self, table: dict) -> Robot:
        # The geometry is the campaign's own (never uncertain): only the physics of the [robot] table the scenario
        # writes is new, so only it is validated again (parse_robot would redo the geometry's rank test per
        # draw). Same floats, same Robot: replaying the scenario file gives the same bits.
        try:
            physics = Physics(m=table["m"], J=table["J"], d=table["d"], phi=table["phi"], a=tuple(table["a"]),
                              b=tuple(table["b"]), I_w=table.get("I_w", 0.0),
                              inductance=tuple(table.get("inductance", ())),
                              resistance=tuple(table.get("resistance", ())))
            return Robot(geometry=self.base_robot.geometry, physics=physics)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"[robot] {exc}") from None

    @staticmethod
    def _simulation(table: dict, sensing: dict | None = None, actuation: dict | None = None) -> tuple:
        x0, t_final, opts = parse_simulation(table)
        options = {k: opts[k] for k in BATCH_OPTIONS if k in opts}
        chain = None if sensing is None else parse_sensing(sensing, opts, t_final)
        if chain is not None:
            options["sensing"] = chain
        if actuation:
            options["actuation"] = parse_actuation(actuation, opts, t_final)
        options["mode"] = opts.get("mode", "continuous")  # simulate's default; simulate_batch's differs
        if "noise_std" in options:
            options["noise_std"] = tuple(options["noise_std"])
        x0.setflags(write=False)  # shared by the runs of every draw with these values: read-only, like options
        return x0, t_final, MappingProxyType(options), _key(options)
