"""Campaign files (TOML): what to run on which uncertain robots, parsed into a frozen, picklable :class:`Campaign`.

A campaign file has the ``[robot]``, ``[reference]`` and ``[simulation]`` sections of a scenario file (same keys,
same parser, same errors), and::

    controllers = ["proposed", "pure_adaptive", "certainty_equivalence", "oracle"]
    runs = 1000          # draws; every controller runs on the same draws (common random numbers)
    seed = 7             # fixes the draws and every run's noise
    save_series = "worst"  # "none" | "worst" | "all"

    [controller.proposed]  # optional gain overrides per controller
    eps = 0.05

    [sampling]
    method = "sobol"     # "random" | "sobol" | "lhs" | "grid" | "saltelli" (Sobol indices: campaign/sobol.py)

    [uncertain]
    m = {dist = "uniform", low = 5.0, high = 11.0}
    a = {dist = "loguniform", low = [0.04, 0.08, 0.12], high = [0.16, 0.32, 0.48]}  # per wheel
    b = {dist = "uniform", low = 0.05, high = 0.3, shared = true}                     # one value, all wheels
    x0 = [{dist = "normal", mean = 0.2, std = 0.05}, 0.3, 0.1, 0.0, 0.1, 0.2]           # per component
    proposed.k_s = {dist = "loguniform", low = 0.5, high = 8.0}                        # a controller gain
    plant.friction = {dist = "uniform", low = 0.3, high = 1.2}                         # a [plant] option

Vector parameters (``a``, ``b`` per wheel, ``x0`` per component, ``noise_std`` = [pose, rate]) take either one
table -- each component independent, with ``low``/``high``/``mean``/``std`` a number or one entry per component --
or a list with a number (fixed) or a table per component. Each component is one dimension of the design, named
``a_1`` .. ``a_N`` (N: the robot's wheels), ``x0_x`` .. ``x0_theta_dot``, ``noise_std_xi``, ``noise_std_xi_dot``;
``shared = true`` on ``a`` or ``b`` draws one value for every wheel (dimension ``a``). A gain is named
``<controller>.<key>``.

A ``[plant]`` table (as in scenario files, e.g. ``kind = "mujoco"``) sets the plant every run drives, and
``plant.<option>`` draws one of its options (friction, rollers, timestep, ...). Whole-number options (rollers,
noslip_iterations) and the timestep (which must divide the sample time) take ``{dist = "choice", values = [...]}``
or grid levels.

A ``[sensing]`` table (as in scenario files) gives every run the sensing chain, and ``sensing.<key>`` draws one of
its numeric keys (``pose_rate``, ``pose_latency``, ``encoder_cpr``, ...), or ``sensing.latency``, the pure delay in
seconds (``delay_samples = round(latency / sample_time)``); whole-number keys are rounded. Runs with the pure delay
alone go on the compiled scalar kernel, runs with any other element on the NumPy path
(``omniadapt.simulation.sensing``).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import inspect
import json
import math
import operator
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from ..plants.spec import DRAWABLE, PLANT_KEYS, parse_plant, resolve_file
from ..scenario import (
    CONTROLLER_KEYS,
    ScenarioError,
    geometry_table,
    parse_controller,
    parse_reference,
    parse_robot,
    parse_sensing,
    parse_simulation,
    read_toml,
)
from .distributions import CampaignError, Distribution, Levels, is_number, parse_distribution, show

TOP_KEYS = ("description", "controllers", "runs", "seed", "save_series", "robot", "plant", "controller",
            "reference", "simulation", "sampling", "uncertain", "budget", "sensing", "actuation",
            "tune")  # [tune]: omniadapt tune's
METHODS = ("random", "sobol", "lhs", "grid", "saltelli")
SAVE_SERIES = ("none", "worst", "all")
MAX_RUNS = 10_000_000  # a bound checked before anything runs: the design alone is runs x dims floats
ROW_BYTES = 2_500  # memory per (draw, controller) of a campaign: the report holds every stored row (~1.5-2 kB as
# a dict), and the runner the pending and done pairs
CONTINUOUS_STEP = 1e-3  # [s] the nominal step of the continuous mode, for a campaign's work estimate

X0_NAMES = ("x", "y", "theta", "x_dot", "y_dot", "theta_dot")
X0_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")
NOISE_NAMES = ("xi", "xi_dot")
# Domain of each uncertain quantity: (unit, rule), checked against a distribution's support before any run.
SCALARS = {"m": ("kg", "positive"), "J": ("kg m^2", "positive"), "d": ("m", "nonneg"), "phi": ("rad", "any"),
           "I_w": ("kg m^2", "nonneg"), "sample_time": ("s", "positive"), "u_max": ("V", "positive")}
WHEELS = {"a": ("N m/V", "nonzero"), "b": ("N m s/rad", "nonneg"), "inductance": ("H", "nonneg"),
          "resistance": ("ohm", "positive")}
# The actuation chain's keys a campaign can draw ([uncertain] actuation.<key>): unit, rule, whole number or not;
# "latency" is the command delay in seconds (delay_samples = round(latency / sample_time)), which a boundary
# search can bisect.
ACTUATION_OPTIONS = {"delay_samples": ("samples", "nonneg", True), "pwm_levels": ("", "positive", True),
                     "deadband": ("V", "nonneg", False), "latency": ("s", "nonneg", False)}
PLANT_OPTIONS = {"rollers": ("", "positive"), "friction": ("", "positive"), "timestep": ("s", "positive"),
                 "wheel_mass": ("kg", "positive"), "com_height": ("m", "nonneg"),
                 "contact_timeconst": ("s", "positive"), "noslip_iterations": ("", "nonneg"),
                 "settle_time": ("s", "nonneg"), "armature": ("kg m^2", "nonneg"), "torque_limit": ("N m", "positive")}
# [uncertain] sensing.<key>: the [sensing] keys that are numbers, and "latency", the pure delay in seconds
# (delay_samples = round(latency / sample_time)). Whole-number keys are rounded to the nearest whole number.
SENSING_PARAMS = {"delay_samples": ("samples", "nonneg"), "latency": ("s", "nonneg"),
                  "encoder_cpr": ("counts/rev", "positive"), "pose_rate": ("Hz", "positive"),
                  "pose_latency": ("s", "nonneg"), "pose_std": ("m or rad", "nonneg"), "imu_std": ("rad/s", "nonneg"),
                  "imu_bias": ("rad/s", "any"), "cutoff": ("Hz", "positive"), "process_std": ("m/s^2", "positive")}
SENSING_WHOLE = ("delay_samples", "encoder_cpr")
GAIN_UNITS = {"Lam": "1/s", "k_s": "", "delta": "", "lam0": "", "eps": "", "Gamma_a": "", "Gamma_theta": "",
              "a_min": "N m/V", "kp": "V s/rad", "ki": "V/rad", "kd": "V s^2/rad", "tau_d": "s", "u_limit": "V",
              "k_aw": "", "K_pose": "1/s"}
RULES = {"positive": (lambda lo, hi: lo > 0.0, "> 0"), "nonneg": (lambda lo, hi: lo >= 0.0, ">= 0"),
         "nonzero": (lambda lo, hi: lo > 0.0 or hi < 0.0, "nonzero (one sign)"),
         "any": (lambda lo, hi: True, "finite")}
# Keys of [simulation] a campaign sets itself.
SIM_REJECTED = {"seed": "the campaign's top-level seed sets every run's noise seed",
                "backend": "campaigns run on the compiled batch kernels (numba)"}


@dataclass(frozen=True)
class CampaignBudget:
    """Limits on a whole campaign, checked before anything runs; raise them in the campaign file's ``[budget]``
    table (they do not change a result, so they are not part of the campaign's hash).

    samples : plant steps over all runs (draws x controllers x steps per run). 1e11 is about 4 CPU-hours on the
        SoA kernel (motor_and_com_uncertainty.toml, 2.4e8, takes ~35 CPU-s) and a day or more on the others.
    memory : [bytes] what the campaign holds at once, about ROW_BYTES per run (the report reads every row) plus
        the design; 2e9 allows some 800,000 runs.
    """

    samples: float = 1e11
    memory: float = 2e9

    def refuse(self, what: str, estimate: float, name: str) -> None:
        """CampaignError if ``estimate`` exceeds the limit ``name``."""
        limit = getattr(self, name)
        if estimate > limit:
            raise CampaignError(f"{what}: needs {estimate:.3g} {'plant steps' if name == 'samples' else 'bytes'}, "
                                f"beyond the campaign budget {name} = {limit:.3g}; use fewer runs or shorter runs, "
                                f"or raise it with [budget] {name} = ... in the campaign file")


@dataclass(frozen=True)
class Parameter:
    """One dimension of the design: a store column and what it sets.

    Parameters
    ----------
    name : str
        The column name, e.g. "m", "a_2", "x0_theta", "noise_std_xi", "proposed.k_s".
    key : str
        The ``[uncertain]`` key it comes from: "m", "a", "x0", "noise_std", "proposed.k_s".
    component : int or None
        Wheel, x0 or noise index; None for a scalar or a shared wheel parameter.
    dist : Distribution
        The distribution (or grid levels) its values are drawn from.
    unit : str
        Its unit, e.g. "kg" ("" if dimensionless).
    """

    name: str  # e.g. "m", "a_2", "x0_theta", "noise_std_xi", "proposed.k_s"
    key: str  # the [uncertain] key: "m", "a", "x0", "noise_std", "proposed.k_s"
    component: int | None  # wheel / x0 / noise index; None for a scalar or a shared wheel parameter
    dist: Distribution
    unit: str


@dataclass(frozen=True, eq=False)
class Campaign:
    """A validated campaign. Plain data only, so that it pickles to a worker; ``normalized`` is the content the
    manifest stores and hashes (defaults filled in, so that equal campaigns hash equal).

    Parameters
    ----------
    normalized : dict
        The validated content, defaults filled in: what the manifest stores and hashes.
    hash : str
        SHA-256 of ``normalized`` (hex).
    controllers : tuple of str
        The controllers, each run on the same draws.
    runs : int
        Number of draws.
    seed : int
        Fixes the draws and every run's noise.
    method : str
        The sampling design: "random", "sobol", "lhs", "grid" or "saltelli".
    save_series : str
        Which runs keep their time series: "none", "worst" or "all".
    parameters : tuple of Parameter
        The dimensions of the design.
    source : str
        The file it came from, if any (not hashed).
    budget : CampaignBudget
        Bounds on the campaign's total work (plant steps and memory), from ``[budget]``; not hashed, since it
        changes no result.
    """

    normalized: dict
    hash: str
    controllers: tuple[str, ...]
    runs: int
    seed: int
    method: str
    save_series: str
    parameters: tuple[Parameter, ...]
    source: str = ""  # the file it came from, if any (not hashed)
    budget: CampaignBudget = CampaignBudget()  # not hashed: it bounds the work, it changes no result

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def n_runs(self) -> int:
        """Rows of a complete store: draws x controllers."""
        return self.runs * len(self.controllers)

    @property
    def steps_per_run(self) -> float:
        """Plant steps of the longest run: t_final over the smallest step (a sample over its plant substeps, or
        the MuJoCo timestep; CONTINUOUS_STEP in continuous mode)."""
        n = self.normalized
        sim = n["simulation"]
        if sim.get("mode") != "sampled":
            return float(sim.get("t_final", 60.0)) / CONTINUOUS_STEP
        steps = {"sample_time": [float(sim.get("sample_time", 1e-3)) / int(sim.get("plant_substeps", 1))],
                 "plant.timestep": [float((n.get("plant") or {}).get("timestep", math.inf))]}
        for p in self.parameters:
            if p.key in steps:
                steps[p.key] = [p.dist.support()[0]]
        return float(sim.get("t_final", 60.0)) / min(steps["sample_time"] + steps["plant.timestep"])

    def design(self) -> np.ndarray:
        """(runs, n_parameters) sampled values, row k for draw k; a function of the campaign alone."""
        return design(self)

    def draw_params(self, draws, design: np.ndarray) -> dict[int, dict[str, float]]:
        """{draw: {parameter name: value}} for ``draws``, from rows of ``design`` (this campaign's design())."""
        draws = [int(d) for d in draws]
        names = self.parameter_names
        rows = design[draws].tolist() if draws else []  # Python floats, converted in one call
        return {d: dict(zip(names, row, strict=True)) for d, row in zip(draws, rows, strict=True)}

    def noise_seed(self, draw: int) -> int:
        return noise_seed(self.seed, draw)

    def noise_seeds(self, draws) -> dict[int, int]:
        """{draw: noise_seed(draw)} for ``draws``, computed together."""
        draws = [int(d) for d in draws]
        return dict(zip(draws, noise_seeds(self.seed, draws).tolist(), strict=True))


def value_picker(names):
    """A function: a draw's {name: value} -> the tuple of the values at ``names`` (a cache key, or a store row's
    columns; itemgetter runs in C, and gives a tuple for any number of names here)."""
    names = tuple(names)
    if not names:
        return lambda params: ()
    get = operator.itemgetter(*names)
    return get if len(names) > 1 else lambda params: (get(params),)


def canonical_hash(normalized: dict) -> str:
    text = json.dumps(normalized, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def noise_seed(seed: int, draw: int) -> int:
    """The noise seed of every run of ``draw``: a function of (campaign seed, draw) only, so it does not depend on
    chunking, executor or controller (common random numbers). A 63-bit int, so a scenario file can hold it and
    ``numpy.random.default_rng(noise_seed)`` replays the run."""
    lo, hi = np.random.SeedSequence(seed, spawn_key=(0, int(draw))).generate_state(2, np.uint32)
    return int(((int(hi) << 32) | int(lo)) & (2 ** 63 - 1))


# numpy.random.SeedSequence's hash constants (numpy/random/bit_generator.pyx): noise_seeds reproduces its
# mixing for many draws at once, in uint32 arithmetic that wraps as the C code does.
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R, _XSHIFT, _POOL = 0xCA01F9DD, 0x4973F715, 16, 4


def noise_seeds(seed: int, draws) -> np.ndarray:
    """``[noise_seed(seed, d) for d in draws]`` as an int64 array, in one vectorised pass (a SeedSequence object
    per draw costs about 8 us, as much as building the draw's robot). The same numbers: tested against
    SeedSequence itself."""
    d = np.asarray(draws, dtype=np.int64)
    # A few draws: SeedSequence itself is cheaper than the ~40 array operations. Draws beyond 2**32 take two
    # spawn-key words, a layout the code below does not assume.
    if d.size < 32 or not 0 <= d.min() <= d.max() < 2 ** 32:
        return np.array([noise_seed(seed, int(k)) for k in d.ravel()], dtype=np.int64).reshape(d.shape)
    u32 = np.uint32
    run = []  # the seed as little-endian 32-bit words, zero-padded to the pool size (SeedSequence does so when
    while True:  # a spawn key follows); then the spawn key (0, draw)
        run.append(seed & 0xFFFFFFFF)
        seed >>= 32
        if seed == 0:
            break
    run += [0] * (_POOL - len(run))
    entropy = [np.full(d.shape, w, u32) for w in run] + [np.zeros(d.shape, u32), d.astype(u32)]
    const = [u32(_INIT_A)]

    def hashmix(v):
        v = v ^ const[0]
        const[0] = const[0] * u32(_MULT_A)
        v = v * const[0]
        return v ^ (v >> u32(_XSHIFT))

    def mix(x, y):
        r = u32(_MIX_L) * x - u32(_MIX_R) * y
        return r ^ (r >> u32(_XSHIFT))

    with np.errstate(over="ignore"):
        pool = [hashmix(entropy[i]) for i in range(_POOL)]
        for src in range(_POOL):
            for dst in range(_POOL):
                if src != dst:
                    pool[dst] = mix(pool[dst], hashmix(pool[src]))
        for src in range(_POOL, len(entropy)):
            for dst in range(_POOL):
                pool[dst] = mix(pool[dst], hashmix(entropy[src]))
        state, const_b = [], u32(_INIT_B)  # generate_state(2, uint32)
        for word in pool[:2]:
            v = word ^ const_b
            const_b = const_b * u32(_MULT_B)
            v = v * const_b
            state.append((v ^ (v >> u32(_XSHIFT))).astype(np.uint64))
    return ((state[1] << np.uint64(32) | state[0]) & np.uint64(2 ** 63 - 1)).astype(np.int64)


def _design_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))


def _qmc_kw(cls) -> str:  # SciPy >= 1.15 calls the generator argument rng, before that seed
    return "rng" if "rng" in inspect.signature(cls.__init__).parameters else "seed"


def design(campaign: Campaign) -> np.ndarray:
    params, n = campaign.parameters, campaign.runs
    d = len(params)
    if d == 0:
        return np.zeros((n, 0))
    if campaign.method == "grid":
        levels = [np.asarray(p.dist.values) for p in params]
        mesh = np.meshgrid(*levels, indexing="ij")  # first parameter varies slowest
        return np.stack([m.ravel() for m in mesh], axis=1)
    if campaign.method == "saltelli":
        from .sobol import saltelli_unit_design

        u = saltelli_unit_design(d, n // (d + 2), campaign.seed)
        return np.column_stack([p.dist.ppf(u[:, j]) for j, p in enumerate(params)]).astype(float)
    rng = _design_rng(campaign.seed)
    if campaign.method == "random":
        u = rng.random((n, d))
    else:
        cls = qmc.Sobol if campaign.method == "sobol" else qmc.LatinHypercube
        engine = cls(d, scramble=True, **{_qmc_kw(cls): rng})
        with warnings.catch_warnings():  # Sobol warns when n is not a power of 2; the design is still valid
            warnings.simplefilter("ignore", UserWarning)
            u = engine.random(n)
    return np.column_stack([p.dist.ppf(u[:, j]) for j, p in enumerate(params)]).astype(float)


# ---------------------------------------------------------------------------------------------------- parsing


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file; raise :class:`CampaignError` (a ValueError) on any problem.

    Parameters
    ----------
    path : str or Path
        The campaign file (TOML); a relative [plant] file is read relative to its folder.

    Returns
    -------
    Campaign
    """
    data = resolve_file(read_toml(path, CampaignError), Path(path).parent)
    return dataclasses.replace(parse_campaign(data), source=str(path))


def parse_campaign(data: dict) -> Campaign:
    """Validate a campaign given as a dict (the parsed TOML).

    Parameters
    ----------
    data : dict
        The parsed TOML of a campaign file.

    Returns
    -------
    Campaign

    Raises
    ------
    CampaignError
        On any problem, naming the key.
    """
    try:
        return _parse(copy.deepcopy(data))
    except CampaignError:
        raise
    except ScenarioError as exc:
        raise CampaignError(str(exc)) from None


def _int(key: str, value: object, lo: int, hi: int | None = None, why: str = "") -> int:
    if not (isinstance(value, int) and not isinstance(value, bool)) or value < lo or (hi is not None and value > hi):
        bound = f">= {lo}" + ("" if hi is None else f" and <= {hi:,}")
        raise CampaignError(f"{key} = {show(value)}: must be a whole number {bound}{why}")
    return value


def _choice(key: str, value: object, accepted: tuple[str, ...]) -> str:
    if value not in accepted:
        raise CampaignError(f"{key} = {show(value)}: accepted: {', '.join(show(a) for a in accepted)}")
    return value


def _parse(data: dict) -> Campaign:
    for key in data:
        if key not in TOP_KEYS:
            raise CampaignError(f"unknown section or key {key!r}; accepted: {', '.join(TOP_KEYS)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise CampaignError(f"description = {show(description)}: must be a string")
    if "controllers" not in data:
        raise CampaignError(f"controllers: missing; give a list such as controllers = [\"proposed\", \"oracle\"] "
                            f"(accepted: {', '.join(CONTROLLER_KEYS)})")
    ctrls = data["controllers"]
    if not isinstance(ctrls, list) or not ctrls or not all(isinstance(c, str) for c in ctrls):
        raise CampaignError(f"controllers = {show(ctrls)}: must be a non-empty list of names from "
                            f"{', '.join(CONTROLLER_KEYS)}")
    for c in ctrls:
        if c not in CONTROLLER_KEYS:
            raise CampaignError(f"controllers = {show(ctrls)}: {c!r} is not a controller; accepted: "
                                f"{', '.join(CONTROLLER_KEYS)}")
    if len(set(ctrls)) != len(ctrls):
        raise CampaignError(f"controllers = {show(ctrls)}: each controller may appear once")
    if "seed" not in data:
        raise CampaignError("seed: missing; give seed = <integer> (it fixes the draws and every run's noise)")
    seed = _int("seed", data["seed"], 0)
    save_series = _choice("save_series", data.get("save_series", "worst"), SAVE_SERIES)
    sampling = data.get("sampling", {})
    if not isinstance(sampling, dict):
        raise CampaignError(f"sampling = {show(sampling)}: must be a table [sampling] with method = ...")
    for key in sampling:
        if key != "method":
            raise CampaignError(f"[sampling] unknown key {key!r}; accepted: method")
    method = _choice("[sampling] method", sampling.get("method", "random"), METHODS)

    robot_spec = data.get("robot", "paper")
    robot = parse_robot(robot_spec)
    plant_spec = _plant_table(data.get("plant"), robot)
    if plant_spec is not None and plant_spec["kind"] == "mjcf":
        # The robot is the model file's: its derived parameters stand in the manifest as the [robot] table.
        if "robot" in data:
            raise CampaignError("[robot]: with [plant] kind = 'mjcf' the robot is the model file's; remove [robot]")
        robot = parse_plant(plant_spec, robot).robot
        g, p = robot.geometry, robot.physics
        robot_spec = {**geometry_table(g), "m": p.m, "J": p.J, "d": p.d, "phi": p.phi, "a": list(p.a),
                      "b": list(p.b)}
    overrides = _controller_tables(data.get("controller", {}), ctrls, robot)
    reference_spec = data.get("reference", {"kind": "circle"})
    parse_reference(reference_spec)
    sim_spec = data.get("simulation", {})
    if not isinstance(sim_spec, dict):
        raise CampaignError("[simulation] must be a table")
    for key, why in SIM_REJECTED.items():
        if key in sim_spec:
            raise CampaignError(f"[simulation] {key} = {show(sim_spec[key])}: not accepted in a campaign ({why})")
    if sim_spec.get("method", "RK45") != "RK45":
        raise CampaignError(f"[simulation] method = {show(sim_spec['method'])}: campaigns run on the compiled batch "
                            "kernels, whose continuous mode is RK45; accepted: \"RK45\" (or mode = \"sampled\")")
    uncertain = data.get("uncertain", {})
    if not isinstance(uncertain, dict):
        raise CampaignError(f"uncertain = {show(uncertain)}: must be a table [uncertain]")
    noisy = "noise_std" in sim_spec or "noise_std" in uncertain
    _, t_final, sim_opts = parse_simulation({**sim_spec, **({"seed": 0} if noisy else {})})
    if plant_spec is not None and sim_opts.get("mode", "continuous") != "sampled":
        raise CampaignError(f"[plant] kind = {show(plant_spec['kind'])} runs only in sampled mode: set [simulation] "
                            "mode = \"sampled\"")
    sensing_spec = data.get("sensing")
    if sensing_spec is not None:
        parse_sensing(sensing_spec, {**sim_opts, "seed": 0}, t_final)  # the draws' seeds serve its noise
    params, fixed = _parameters(uncertain, ctrls, sim_opts, t_final, plant_spec, sensing_spec, robot.n_wheels)
    actuation_spec = data.get("actuation")
    if actuation_spec is not None:
        from ..scenario import parse_actuation

        parse_actuation(actuation_spec)
        for p in params:
            key = p.key.split(".", 1)[1] if p.key.startswith("actuation.") else None
            given = [k for k in _COMMAND_DELAY.get(key, (key,)) if k in actuation_spec]
            if given:
                raise CampaignError(f"[uncertain] {p.name}: [actuation] {given[0]} sets the same quantity; give it "
                                    "in one place")
    if plant_spec is not None and plant_spec["kind"] == "mjcf":
        physical = [p.name for p in params if p.key in ("m", "J", "d", "phi", "a", "b", "inductance", "resistance")]
        if physical:
            raise CampaignError(f"[uncertain] {physical[0]}: with [plant] kind = 'mjcf' the robot's physics is the "
                                "model file's; draw plant options instead (plant.friction, plant.timestep, ...)")

    if method == "grid":
        loose = [p.name for p in params if not isinstance(p.dist, Levels)]
        if loose:
            raise CampaignError(f"[sampling] method = \"grid\": every [uncertain] entry needs values = [...] alone; "
                                f"{', '.join(loose)} has a distribution (use method = random, sobol or lhs)")
        size = math.prod(len(p.dist.values) for p in params)
        if size > MAX_RUNS:
            raise CampaignError(f"[sampling] method = \"grid\": the grid has {size:,} points, more than {MAX_RUNS:,}")
        if "runs" in data and data["runs"] != size:
            raise CampaignError(f"runs = {show(data['runs'])}: the grid has {size} points (the product of the "
                                f"numbers of values); omit runs or set runs = {size}")
        runs = size
    else:
        levels = [p.name for p in params if isinstance(p.dist, Levels)]
        if levels:
            raise CampaignError(f"[uncertain] {levels[0]}: values = [...] alone is a grid axis; with method = "
                                f"\"{method}\" use {{dist = \"choice\", values = [...]}}, or set [sampling] method = "
                                "\"grid\"")
        if "runs" not in data:
            raise CampaignError("runs: missing; give runs = <number of draws>")
        runs = _int("runs", data["runs"], 1, MAX_RUNS)
        if method == "saltelli":
            from .sobol import check_saltelli_runs

            check_saltelli_runs(runs, len(params))

    normalized = {
        "description": description,
        "controllers": list(ctrls),
        "runs": runs,
        "seed": seed,
        "save_series": save_series,
        "sampling": {"method": method},
        "robot": robot_spec,
        **({"plant": plant_spec} if plant_spec is not None else {}),
        **({"actuation": dict(actuation_spec)} if actuation_spec is not None else {}),
        "controller": overrides,
        "reference": reference_spec,
        "simulation": sim_spec,
        **({"sensing": sensing_spec} if sensing_spec is not None else {}),
        "uncertain": {p.name: p.dist.as_dict() for p in params},
        "fixed": fixed,
        "parameters": [{"name": p.name, "key": p.key, "component": p.component, "unit": p.unit} for p in params],
    }
    campaign = Campaign(normalized=normalized, hash=canonical_hash(normalized), controllers=tuple(ctrls), runs=runs,
                        seed=seed, method=method, save_series=save_series, parameters=tuple(params),
                        budget=_budget(data.get("budget", {})))
    _check_builds(campaign)  # each run's own options first: the work estimate divides by them
    _check_work(campaign)
    return campaign


def _budget(table: object) -> CampaignBudget:
    if not isinstance(table, dict):
        raise CampaignError(f"budget = {show(table)}: must be a table [budget] with samples = ..., memory = ...")
    names = [f.name for f in dataclasses.fields(CampaignBudget)]
    for key, value in table.items():
        if key not in names:
            raise CampaignError(f"[budget] unknown key {key!r}; accepted: {', '.join(names)}")
        if not is_number(value) or not 0 < value < math.inf:
            raise CampaignError(f"[budget] {key} = {show(value)}: must be a positive number")
    return CampaignBudget(**{k: float(v) for k, v in table.items()})


def _check_work(campaign: Campaign) -> None:
    """The campaign's whole work and memory against its budget, before anything runs."""
    runs = campaign.n_runs
    what = f"{campaign.runs:,} draws x {len(campaign.controllers)} controllers"
    campaign.budget.refuse(f"{what} x {campaign.steps_per_run:.3g} plant steps each",
                           runs * campaign.steps_per_run, "samples")
    memory = runs * ROW_BYTES + 3 * 8 * campaign.runs * len(campaign.parameters)  # rows; design and its copies
    campaign.budget.refuse(what, memory, "memory")


def from_normalized(normalized: dict, source: str = "") -> Campaign:
    """The Campaign a store's manifest describes (its normalized content, parsed again)."""
    params = []
    for meta in normalized["parameters"]:
        dist = parse_distribution(f"[uncertain] {meta['name']}", normalized["uncertain"][meta["name"]])
        params.append(Parameter(meta["name"], meta["key"], meta["component"], dist, meta["unit"]))
    return Campaign(normalized=normalized, hash=canonical_hash(normalized),
                    controllers=tuple(normalized["controllers"]), runs=normalized["runs"], seed=normalized["seed"],
                    method=normalized["sampling"]["method"], save_series=normalized["save_series"],
                    parameters=tuple(params), source=source)


def _plant_table(spec: object, robot) -> dict | None:
    """The [plant] table, checked by the scenario parser (and built once); None for the analytic model."""
    if spec is None:
        return None
    parse_plant(spec, robot)
    if spec.get("kind", "analytic") == "analytic":
        return None  # the default: one form for the manifest, so equal campaigns hash equal
    return dict(spec)


def _plant_parameters(value: object, plant_spec: dict | None, sim_opts: dict, t_final: float) -> list[Parameter]:
    """The [uncertain] plant.<option> dimensions."""
    kind = "analytic" if plant_spec is None else plant_spec["kind"]
    if not PLANT_KEYS[kind]:
        raise CampaignError("[uncertain] plant: the analytic plant has no options; set [plant] kind = \"mujoco\" "
                            "to draw its friction, rollers, timestep, ...")
    if not isinstance(value, dict):
        raise CampaignError(f"[uncertain] plant = {show(value)}: must be a table of plant options, e.g. "
                            "plant.friction = {dist = \"uniform\", low = 0.3, high = 1.2}")
    out = []
    for option, table in value.items():
        where = f"[uncertain] plant.{option}"
        if option not in PLANT_KEYS[kind]:
            raise CampaignError(f"{where}: {option!r} is not an option of the {kind} plant; accepted: "
                                f"{', '.join(PLANT_KEYS[kind])}")
        if plant_spec is not None and option in plant_spec:
            raise CampaignError(f"{where}: also set in [plant]; give it in one place")
        if PLANT_KEYS[kind][option] not in DRAWABLE:
            raise CampaignError(f"{where}: {option!r} is not a number; set it in [plant]")
        unit, rule = PLANT_OPTIONS[option]
        dist = _dist(where, table, option, rule, t_final)
        discrete = hasattr(dist, "values")
        if PLANT_KEYS[kind][option] == "int" and not (discrete and all(v == int(v) for v in dist.values)):
            raise CampaignError(f"{where} = {show(table)}: {option} is a whole number; use {{dist = \"choice\", "
                                "values = [...]} (or grid levels) of whole numbers")
        if option == "timestep":
            dt = sim_opts.get("sample_time", 1e-3)
            bad = None if not discrete else next((v for v in dist.values if abs(dt / v - round(dt / v)) > 1e-9), None)
            if not discrete or bad is not None:
                raise CampaignError(f"{where} = {show(table)}: the timestep must divide the sample time {dt:g} s"
                                    + ("" if bad is None else f" ({bad:g} does not)") + "; use {dist = \"choice\", "
                                    "values = [...]} of divisors, e.g. [0.001, 0.0005, 0.00025]")
        out.append(Parameter(f"plant.{option}", f"plant.{option}", None, dist, unit))
    return out


def _sensing_parameters(value: object, sensing_spec: dict, t_final: float) -> list[Parameter]:
    """The [uncertain] sensing.<key> dimensions."""
    if not isinstance(value, dict):
        raise CampaignError(f"[uncertain] sensing = {show(value)}: must be a table of sensing keys, e.g. "
                            "sensing.latency = {dist = \"uniform\", low = 0.0, high = 0.05}")
    out = []
    for key, table in value.items():
        where = f"[uncertain] sensing.{key}"
        if key not in SENSING_PARAMS:
            raise CampaignError(f"{where}: not a drawable sensing key; accepted: {', '.join(SENSING_PARAMS)}")
        same = ("delay_samples", "latency") if key in ("delay_samples", "latency") else (key,)
        given = [k for k in same if k in sensing_spec] + [k for k in same if k != key and k in value]
        if given:
            raise CampaignError(f"{where}: sensing.{given[0]} sets the same quantity; give it in one place")
        unit, rule = SENSING_PARAMS[key]
        out.append(Parameter(f"sensing.{key}", f"sensing.{key}", None, _dist(where, table, key, rule, t_final), unit))
    return out


# The command delay in whole samples or in seconds: one quantity, given in one place.
_COMMAND_DELAY = {"delay_samples": ("delay_samples", "latency"), "latency": ("delay_samples", "latency")}


def _actuation_parameters(value: object, t_final: float) -> list[Parameter]:
    """The [uncertain] actuation.<key> dimensions (delay_samples, pwm_levels, deadband, latency)."""
    if not isinstance(value, dict):
        raise CampaignError(f"[uncertain] actuation = {show(value)}: must be a table of its keys, e.g. "
                            "actuation.delay_samples = {dist = \"choice\", values = [0, 2, 4]}")
    out = []
    for key, table in value.items():
        where = f"[uncertain] actuation.{key}"
        if key not in ACTUATION_OPTIONS:
            raise CampaignError(f"{where}: not a key of [actuation]; accepted: {', '.join(ACTUATION_OPTIONS)}")
        other = [k for k in _COMMAND_DELAY.get(key, ()) if k != key and k in value]
        if other:
            raise CampaignError(f"{where}: actuation.{other[0]} sets the same quantity; give it in one place")
        unit, rule, whole = ACTUATION_OPTIONS[key]
        dist = _dist(where, table, key, rule, t_final)
        if whole and not (hasattr(dist, "values") and all(v == int(v) for v in dist.values)):
            raise CampaignError(f"{where} = {show(table)}: {key} is a whole number; use {{dist = \"choice\", "
                                "values = [...]} (or grid levels) of whole numbers")
        out.append(Parameter(f"actuation.{key}", f"actuation.{key}", None, dist, unit))
    return out


def _controller_tables(tables: object, ctrls: list[str], robot) -> dict:
    if not isinstance(tables, dict):
        raise CampaignError("[controller] must hold one table per controller, e.g. [controller.proposed]")
    out = {}
    for kind, table in tables.items():
        if kind not in ctrls:
            raise CampaignError(f"[controller.{kind}]: {kind!r} is not in controllers = {show(ctrls)}")
        if not isinstance(table, dict):
            raise CampaignError(f"[controller.{kind}] = {show(table)}: must be a table of gain overrides")
        if "kind" in table:
            raise CampaignError(f"[controller.{kind}] kind = {show(table['kind'])}: the table's name gives the kind; "
                                "remove the key")
        _reprefix(f"[controller.{kind}]", lambda t=table, k=kind: parse_controller({"kind": k, **t}, robot))
        out[kind] = table
    for kind in ctrls:
        out.setdefault(kind, {})
    return out


def _reprefix(prefix: str, fn):
    try:
        return fn()
    except ScenarioError as exc:
        msg = str(exc)
        if msg.startswith("[controller]"):
            msg = prefix + msg[len("[controller]"):]
        raise CampaignError(msg) from None


def _components(where: str, value: object, n: int, what: str, shared_ok: bool) -> list[object] | None:
    """A vector parameter as n entries (a number or a scalar table each); None when ``shared = true``."""
    if isinstance(value, list):
        if len(value) != n:
            raise CampaignError(f"{where} = {show(value)}: give {n} entries (one per {what}), each a number or a "
                                "distribution table")
        return list(value)
    if not isinstance(value, dict):
        raise CampaignError(f"{where} = {show(value)}: must be a distribution table or a list of {n} entries")
    shared = value.get("shared", False)
    if "shared" in value and not shared_ok:
        raise CampaignError(f"{where} = {show(value)}: shared is accepted for a and b only")
    if not isinstance(shared, bool):
        raise CampaignError(f"{where} = {show(value)}: shared must be true or false")
    body = {k: v for k, v in value.items() if k != "shared"}
    if shared:
        for k, v in body.items():
            if isinstance(v, list) and k != "values":
                raise CampaignError(f"{where} = {show(value)}: shared = true draws one value for every {what}; "
                                    f"{k} must be a number")
        return None
    out = []
    for i in range(n):
        comp = {}
        for k, v in body.items():
            if isinstance(v, list) and k != "values":
                if len(v) != n:
                    raise CampaignError(f"{where} = {show(value)}: {k} has {len(v)} entries; give one number or "
                                        f"{n} (one per {what})")
                comp[k] = v[i]
            else:
                comp[k] = v
        out.append(comp)
    return out


def _parameters(uncertain: dict, ctrls: list[str], sim_opts: dict, t_final: float,
                plant_spec: dict | None = None, sensing_spec: dict | None = None,
                n_wheels: int = 3) -> tuple[list[Parameter], dict[str, dict[str, float]]]:
    """The design's dimensions, and the numbers fixed by a vector's list form (key -> {index: value}); a wheel
    parameter has ``n_wheels`` components, a_1 .. a_N."""
    params: list[Parameter] = []
    fixed: dict[str, dict[str, float]] = {}
    sampled = sim_opts.get("mode", "continuous") == "sampled"
    accepted = (*SCALARS, *WHEELS, "x0", "noise_std", *(f"{c}.<gain>" for c in ctrls), "plant.<option>",
                "sensing.<key>", "actuation.<key>")
    for key, value in uncertain.items():
        where = f"[uncertain] {key}"
        if key in ("r", "l", "alpha"):
            raise CampaignError(f"{where}: the geometry (r, l, alpha) is what the controller is built from and "
                                "cannot be uncertain; accepted: " + ", ".join(accepted))
        if key in ("sample_time", "noise_std") and not sampled:
            raise CampaignError(f"{where}: needs [simulation] mode = \"sampled\"")
        if key in SCALARS:
            unit, rule = SCALARS[key]
            params.append(Parameter(key, key, None, _dist(where, value, key, rule, t_final), unit))
        elif key in WHEELS:
            unit, rule = WHEELS[key]
            comps = _components(where, value, n_wheels, "wheel", shared_ok=True)
            if comps is None:
                params.append(Parameter(key, key, None, _dist(where, value, key, rule, t_final, ("shared",)), unit))
            else:
                params += _vector(where, key, value, comps, [f"{key}_{i + 1}" for i in range(n_wheels)],
                                  [unit] * n_wheels, rule, fixed)
        elif key == "x0":
            comps = _components(where, value, 6, "component of x0", shared_ok=False)
            params += _vector(where, key, value, comps, [f"x0_{n}" for n in X0_NAMES], list(X0_UNITS), "any", fixed)
        elif key == "noise_std":
            comps = _components(where, value, 2, "of [std_xi, std_xi_dot]", shared_ok=False)
            params += _vector(where, key, value, comps, [f"noise_std_{n}" for n in NOISE_NAMES],
                              ["m or rad", "m/s or rad/s"], "nonneg", fixed)
        elif key == "plant":
            params += _plant_parameters(value, plant_spec, sim_opts, t_final)
        elif key in ("sensing", "actuation") and not sampled:
            raise CampaignError(f"{where}: needs [simulation] mode = \"sampled\" (the {key} chain acts once per "
                                "sample)")
        elif key == "sensing":
            params += _sensing_parameters(value, sensing_spec or {}, t_final)
        elif key == "actuation":
            params += _actuation_parameters(value, t_final)
        elif key in ctrls:
            if not isinstance(value, dict):
                raise CampaignError(f"{where} = {show(value)}: must be a table of gains, e.g. "
                                    f"{key}.k_s = {{dist = \"uniform\", low = 1.0, high = 4.0}}")
            for gain, dist in value.items():
                if gain not in CONTROLLER_KEYS[key]:
                    raise CampaignError(f"[uncertain] {key}.{gain}: {gain!r} is not a gain of {key}; accepted: "
                                        f"{', '.join(CONTROLLER_KEYS[key])}")
                params.append(Parameter(f"{key}.{gain}", f"{key}.{gain}", None,
                                        _dist(f"[uncertain] {key}.{gain}", dist, gain, "any", t_final),
                                        GAIN_UNITS.get(gain, "")))
        elif key in CONTROLLER_KEYS:
            raise CampaignError(f"{where}: {key!r} is not in controllers = {show(ctrls)}")
        else:
            raise CampaignError(f"{where}: unknown parameter; accepted: {', '.join(accepted)}")
    names = [p.name for p in params]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CampaignError(f"[uncertain] {dup[0]}: given twice")
    return params, fixed


def _vector(where, key, value, comps, names, units, rule, fixed) -> list[Parameter]:
    out = []
    for i, (comp, name, unit) in enumerate(zip(comps, names, units, strict=True)):
        at = f"{where}[{i}]" if isinstance(value, list) else where
        if is_number(comp):
            if not math.isfinite(comp):
                raise CampaignError(f"{at} = {show(comp)}: must be a finite number")
            fixed.setdefault(key, {})[str(i)] = float(comp)  # str keys: the manifest is JSON
            continue
        out.append(Parameter(name, key, i, _dist(at, comp, name, rule, math.inf), unit))
    return out


def _dist(where: str, value: object, name: str, rule: str, t_final: float, extra: tuple[str, ...] = ()):
    dist = parse_distribution(where, value, extra=extra)
    lo, hi = dist.support()
    check, text = RULES[rule]
    if not check(lo, hi):
        raise CampaignError(f"{where} = {show(value)}: {name} must be {text}, but this distribution reaches "
                            f"[{lo:g}, {hi:g}]; bound it (low/high)")
    if name == "sample_time" and hi > t_final:
        raise CampaignError(f"{where} = {show(value)}: sample_time reaches {hi:g} s, beyond t_final = {t_final:g} s")
    return dist


def _check_simulation(spec) -> None:
    """simulate's own option and budget checks (t_final, sample_time, tolerances, ...) on one run."""
    from ..simulation.spec import check_run

    check_run(spec.x0, spec.t_final, rng=np.random.default_rng(0), **spec.options)


def _check_builds(campaign: Campaign) -> None:
    """Build the run at each end of every parameter's range (the others nominal), so that a value the robot or
    controller refuses is reported now, naming the parameter, not as failed runs later."""
    from .build import RunBuilder

    builder = RunBuilder(campaign)
    nominal = {p.name: float(p.dist.ppf(np.array([0.5]))[0]) for p in campaign.parameters}
    first = campaign.controllers[0]
    try:
        _check_simulation(builder.build(nominal, first, 0))
    except (ValueError, TypeError) as exc:
        medians = ", ".join(f"{name} = {value:g}" for name, value in list(nominal.items())[:6])
        medians += ", ..." if len(nominal) > 6 else ""
        at = f"[uncertain] at the medians ({medians}) the {first} run cannot be built: " if nominal else ""
        raise CampaignError(at + _run_error(exc)) from None
    for p in campaign.parameters:
        for u in (0.0, 1.0):
            value = float(p.dist.ppf(np.array([u]))[0])
            trial = {**nominal, p.name: value}
            for c in campaign.controllers:
                try:
                    _check_simulation(builder.build(trial, c, 0))  # domains, and simulate's budgets
                except (ValueError, TypeError) as exc:
                    raise CampaignError(f"[uncertain] {p.name} = {show(campaign.normalized['uncertain'][p.name])}: "
                                        f"at {p.name} = {value:g} the {c} run cannot be built: "
                                        f"{_run_error(exc)}") from None


def _run_error(exc: Exception) -> str:
    """Why a run cannot be built, in the campaign file's words: a ScenarioError names its section already; what
    simulate's own checks refuse are [simulation] options."""
    return str(exc) if isinstance(exc, ScenarioError) else f"[simulation] {exc}"
