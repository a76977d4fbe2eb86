"""What a run asks for, validated once: :class:`RunSpec`, the divergence limits and the resource budget.

Every request is checked, and its cost estimated, before any work starts: a request past the budget is refused
with a ValueError that names the argument, the estimate, the limit and how to raise it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .. import conventions
from .._checks import broadcast_vector, positive_scalar, vector, whole_number
from .actuation import Actuation, check_actuation
from .filters import VelocityFilter, check_velocity_filter
from .sensing import Sensing, as_sensing, check_sensing

SOLVER_NAMES = ("RK45", "DOP853", "RK23", "LSODA", "Radau", "BDF")

# Default tolerances of the continuous mode: the errors of interest reach ~1e-4 m inside the boundary layer, so
# rtol 1e-8 / atol 1e-10 keep integration error several orders below every plotted or reported quantity.
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10


@dataclass(frozen=True)
class DivergenceLimits:
    """When a run stops as diverged, or is reported as having lost track.

    Parameters
    ----------
    state, voltage : float
        A state entry or a voltage beyond these (or non-finite) stops the run ("diverged").
    min_step : float
        [s] A continuous-mode step below this stops it (stiff blow-up or singularity).
    steps_per_second : float
        Continuous mode: more than this many accepted steps per simulated second (counted as
        steps > steps_per_second * (t + 1 s)) stops it. The Section IV run takes ~150 per second; a chattering
        exact law (eps = 0) takes ~1e6, and is stopped within seconds of wall time instead of running for hours.
    track : float
        [m or rad] A run that stays finite but whose ``max_i |e_i|`` passes ``max(track, 2 * max_i |e_i(0)|)``
        is reported as "lost_track", with the time it first passed (the factor 2 lets a run that starts far away
        close in without being flagged). So is a run that never passes that bound but ends off the path: its
        final error (``max_i |e_i|`` over the last 10 s, Metrics.final_error) above ``track``; its lost_track_at
        is then the start of that final window. Starting 1e4 rad off and staying there is not tracking.
    """

    state: float = 1e6
    voltage: float = 1e6
    min_step: float = 1e-10
    steps_per_second: float = 5e3
    track: float = 1.0

    def __post_init__(self) -> None:
        for name in ("state", "voltage", "min_step", "steps_per_second", "track"):
            object.__setattr__(self, name, positive_scalar(f"DivergenceLimits.{name}", getattr(self, name)))

    def track_bound(self, e0: np.ndarray) -> float:
        """The lost-track bound for a run whose initial error is ``e0``."""
        return max(self.track, 2.0 * float(np.max(np.abs(e0))))


@dataclass(frozen=True)
class Budget:
    """Resource limits checked before a run starts (raise them with ``budget=Budget(...)``).

    Parameters
    ----------
    plant_steps : float
        Samples x plant_substeps of a sampled run on the compiled path (1e9 is ~5 min there).
    plant_steps_numpy : float
        The same on the NumPy reference path (~0.3 ms a sample: 2e7 is ~1-2 h).
    solver_steps : float
        Continuous mode, compiled path: the most accepted steps the run may take before
        DivergenceLimits.steps_per_second stops it, steps_per_second x (t_final + 1 s). The solver's real work
        is not known before it runs, so this worst case is what is bounded (~2 us a step: 2e8 is ~7 min; with
        the default 5,000 steps per second it admits t_final up to 4e4 s).
    solver_steps_numpy : float
        The same on the NumPy path (SciPy's solvers, ~1 ms a step: 4e6 is ~1-2 h; t_final up to ~800 s at the
        default rate).
    engine_steps : float
        Steps of a plant's own physics engine (MuJoCo's mj_step, ~50 us each), its settling before t = 0
        included (``plant.engine_steps(t_final)``): 5e6 is ~5-10 min.
    output_rows : float
        Rows recorded per run, and rows kept over a whole batch. A row kept costs ~0.25 kB (a law without states)
        to ~0.4 kB (a law with 10 states and 18 diagnostics); a run holds ~2.4x that at its peak, while its result
        is assembled, and ``to_csv`` adds one block of rows (``result.CSV_BLOCK``). Measured peak RSS
        (``getrusage``, sampled runs): 2e6 rows of a law without states 1.4 GB, 0.9e6 rows of one with 10 states
        1.0 GB; so 2e6 rows of the latter peak at ~2.1 GB.
    """

    plant_steps: float = 1e9
    plant_steps_numpy: float = 2e7
    solver_steps: float = 2e8
    solver_steps_numpy: float = 4e6
    engine_steps: float = 5e6
    output_rows: float = 2e6

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, positive_scalar(f"Budget.{f.name}", getattr(self, f.name)))

    def refuse(self, what, estimate: float, limit_name: str, hint: str) -> None:
        """ValueError if ``estimate`` exceeds the limit; ``what`` is the request, as text or a function that makes
        it (a batch checks every run: only a refusal pays for the formatting)."""
        limit = getattr(self, limit_name)
        if estimate > limit:
            what = what() if callable(what) else what
            raise ValueError(f"{what}: needs {estimate:.3g}, beyond the budget {limit_name} = {limit:.3g}; {hint}, "
                             f"or raise it with budget=Budget({limit_name}=...) (in a scenario file: [simulation] "
                             f"budget = {{ {limit_name} = ... }})")


@dataclass(frozen=True)
class RunSpec:
    """The validated options of one run (see :func:`omniadapt.simulate` for their meaning)."""

    mode: str
    x0: np.ndarray
    t_final: float
    output_dt: float
    u_max: float | None
    noise: tuple[np.ndarray, np.ndarray] | None
    limits: DivergenceLimits
    budget: Budget
    sample_time: float | None = None
    plant_substeps: int = 1
    method: str | None = None
    rtol: float | None = None
    atol: float | None = None
    velocity_filter: VelocityFilter | None = None
    sensing: Sensing | None = None  # None unless some element is on
    extra: dict = field(default_factory=dict)
    actuation: Actuation | None = None  # None: no actuation element on (the voltage reaches the plant at once)

    @property
    def n_samples(self) -> int:
        """Samples after t = 0 of the sampled mode (sample k at k * sample_time, k = 0..n)."""
        return int(math.floor(self.t_final / self.sample_time + 1e-9))

    @property
    def stride(self) -> int:
        """Samples per output row of the sampled mode."""
        return row_stride(self.output_dt, self.t_final, self.sample_time)

    def grid(self) -> np.ndarray:
        return output_grid(self.t_final, self.output_dt)

    def record(self) -> dict:
        """The options as plain values, as the result records them."""
        out = {"mode": self.mode, "t_final": self.t_final, "output_dt": self.output_dt, "u_max": self.u_max,
               "noise_std": None if self.noise is None else [self.noise[0].tolist(), self.noise[1].tolist()],
               "x0": self.x0.tolist()}
        if self.mode == "continuous":
            out.update(method=self.method, rtol=self.rtol, atol=self.atol)
        else:
            out.update(sample_time=self.sample_time, plant_substeps=self.plant_substeps,
                       velocity_filter=None if self.velocity_filter is None else self.velocity_filter.record())
            if self.sensing is not None:  # only then: a run without it records what it always did
                out["sensing"] = self.sensing.record()
        if self.actuation is not None:
            out["actuation"] = self.actuation.record()
        return {**out, **self.extra}


_DEFAULTS = (DivergenceLimits(), Budget())  # frozen: one instance serves every run that gives none


def output_grid(t_final: float, dt: float) -> np.ndarray:
    """Multiples of ``dt`` up to ``t_final`` (to round-off), and ``t_final`` itself where the last multiple falls
    short of it: a run always records how it ended (an ``output_dt`` beyond ``t_final`` records t = 0 and
    t_final).

    Parameters
    ----------
    t_final : float
        The last time [s].
    dt : float
        The spacing [s], > 0.

    Returns
    -------
    ndarray
        0, dt, 2 dt, ..., and t_final.
    """
    n = int(math.floor(t_final / dt + 1e-9))
    grid = np.arange(n + 1) * dt
    if t_final - grid[-1] > 1e-9 * dt:
        grid = np.append(grid, t_final)
    return grid


def row_stride(output_dt: float, t_final: float, sample_time: float) -> int:
    """Samples per recorded row; an output_dt beyond t_final records the first and the last sample."""
    return max(1, int(round(min(output_dt, t_final) / sample_time)))


def check_run(x0, t_final, *, mode="continuous", sample_time=None, method="RK45", rtol=DEFAULT_RTOL,
              atol=DEFAULT_ATOL, output_dt=0.01, u_max=None, noise_std=None, rng=None, plant_substeps=1,
              limits=None, budget=None, numpy_path=False, velocity_filter=None, sensing=None,
              actuation=None) -> RunSpec:
    """Validate the options of a run (each failure a ValueError naming the argument) and check its budget."""
    if mode not in ("continuous", "sampled"):
        raise ValueError(f"mode = {mode!r}: must be 'continuous' or 'sampled'")
    x0 = vector("x0", x0, 6)
    if not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 = {x0.tolist()}: must be finite")
    t_final = positive_scalar("t_final", t_final)
    output_dt = positive_scalar("output_dt", output_dt)
    if u_max is not None:
        u_max = positive_scalar("u_max", u_max)
    limits = _DEFAULTS[0] if limits is None else limits
    if not isinstance(limits, DivergenceLimits):
        raise ValueError(f"limits = {limits!r}: must be a DivergenceLimits")
    budget = _DEFAULTS[1] if budget is None else budget
    if not isinstance(budget, Budget):
        raise ValueError(f"budget = {budget!r}: must be a Budget")
    noise = _noise(noise_std, rng, mode)
    actuation = check_actuation(actuation, u_max, mode)
    if mode == "continuous":
        if sample_time is not None:
            raise ValueError(f"sample_time = {sample_time!r} has no meaning in mode='continuous'; drop it, or use "
                             "mode='sampled'")
        if plant_substeps != 1:
            raise ValueError(f"plant_substeps = {plant_substeps!r} has no meaning in mode='continuous'")
        if velocity_filter is not None:
            raise ValueError("velocity_filter needs mode='sampled': it filters the measurement once per sample")
        if as_sensing(sensing) is not None:
            raise ValueError("sensing needs mode='sampled': encoders, cameras, IMU, estimators and delays are "
                             "sampled by nature; set mode='sampled' (or drop sensing)")
        if method not in SOLVER_NAMES:
            raise ValueError(f"method = {method!r}: must be one of {', '.join(SOLVER_NAMES)}")
        rtol, atol = positive_scalar("rtol", rtol), positive_scalar("atol", atol)
        rows = t_final / output_dt + 2
        budget.refuse(lambda: f"t_final = {t_final:g} s at output_dt = {output_dt:g} s", rows, "output_rows",
                      "use a larger output_dt or a shorter t_final")
        steps = limits.steps_per_second * (t_final + 1.0)  # the most the run may take before MAX_STEPS stops it
        budget.refuse(lambda: f"t_final = {t_final:g} s in mode='continuous' (up to DivergenceLimits."
                      f"steps_per_second = {limits.steps_per_second:g} solver steps per simulated second)", steps,
                      "solver_steps_numpy" if numpy_path else "solver_steps", "use a shorter t_final, mode="
                      "'sampled', or a lower limits=DivergenceLimits(steps_per_second=...)")
        return RunSpec(mode=mode, x0=x0, t_final=t_final, output_dt=output_dt, u_max=u_max, noise=None,
                       limits=limits, budget=budget, method=method, rtol=rtol, atol=atol)
    sample_time = 1e-3 if sample_time is None else positive_scalar("sample_time", sample_time)
    if sample_time > t_final:
        raise ValueError(f"sample_time = {sample_time!r}: must be <= t_final = {t_final!r}")
    plant_substeps = whole_number("plant_substeps", plant_substeps, 1)
    steps = (t_final / sample_time + 1) * plant_substeps
    name = "plant_steps_numpy" if numpy_path else "plant_steps"
    budget.refuse(lambda: f"t_final = {t_final:g} s at sample_time = {sample_time:g} s x plant_substeps = "
                  f"{plant_substeps}", steps, name, "use a larger sample_time, fewer plant_substeps or a shorter "
                  "t_final")
    rows = t_final / sample_time / row_stride(output_dt, t_final, sample_time) + 3
    budget.refuse(lambda: f"t_final = {t_final:g} s at output_dt = {output_dt:g} s", rows, "output_rows",
                  "use a larger output_dt or a shorter t_final")
    if actuation is not None:
        actuation.check_horizon(sample_time, t_final)
    return RunSpec(mode=mode, x0=x0, t_final=t_final, output_dt=output_dt, u_max=u_max, noise=noise, limits=limits,
                   budget=budget, sample_time=sample_time, plant_substeps=plant_substeps,
                   velocity_filter=check_velocity_filter(velocity_filter, sample_time),
                   sensing=check_sensing(sensing, sample_time, t_final, rng), actuation=actuation)


def check_plant(plant, spec: RunSpec) -> None:
    """What the plant itself adds to a run's cost, before it starts: its own physics engine's steps
    (``plant.engine_steps(t_final)``, e.g. MuJoCo's, its settling before t = 0 included) against
    ``Budget.engine_steps``; and, sampled, its integration steps a sample (``plant.steps_per_sample(T)``: the
    analytic plant's motor currents, whose L/R may be far below a sample) against ``Budget.plant_steps_numpy``
    (a plant with currents runs on the NumPy path)."""
    steps = getattr(plant, "engine_steps", None)
    if steps is not None:
        spec.budget.refuse(lambda: f"t_final = {spec.t_final:g} s on {plant!r}", steps(spec.t_final),
                           "engine_steps", "use a shorter t_final or settle_time, or a larger timestep")
    per_sample = getattr(plant, "steps_per_sample", None)
    if per_sample is not None and spec.mode == "sampled":
        n, T = per_sample(spec.sample_time), spec.sample_time
        if n > spec.plant_substeps:  # more than check_run counted: the motors' electrical time constant
            spec.budget.refuse(
                lambda: f"t_final = {spec.t_final:g} s at sample_time = {T:g} s x {n} RK4 steps a sample (the "
                        "motors' shortest L/R resolved)", (spec.t_final / T + 1) * n, "plant_steps_numpy",
                "use inductance = 0 for motors whose L/R is far below the sample time (their current settles "
                "within L/R, so (18) describes them), or a shorter t_final")


def _noise(noise_std, rng, mode):
    if noise_std is None:
        return None
    if mode != "sampled":
        raise ValueError("noise_std needs mode='sampled': measurement noise is drawn once per sample")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("noise_std needs rng = numpy.random.default_rng(seed), a seeded Generator")
    try:
        s_xi, s_xid = noise_std
    except (TypeError, ValueError):
        raise ValueError(f"noise_std = {noise_std!r}: must be a pair (std_xi, std_xi_dot)") from None
    out = []
    for name, s in (("noise_std[0] (std of xi)", s_xi), ("noise_std[1] (std of xi_dot)", s_xid)):
        arr = broadcast_vector(name, s, 3)
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name} = {arr.tolist()}: must be finite and >= 0")
        out.append(arr)
    return out[0], out[1]


def draw_noise(noise, rng, n: int) -> np.ndarray:
    """(n, 6) measurement noise for the next n samples. Drawn chunk by chunk from one Generator, the stream is
    the same however the run is chunked, so every backend and the batch see the same noise."""
    if noise is None:
        return np.zeros((0, 6))
    return conventions.draw_noise(np.concatenate(noise), rng, n)
