"""The compiled backend: the same loops on the Numba kernels of omniadapt.fast, for the registered kinds.

Long runs are many short compiled calls (CHUNK samples, or STEPS_PER_CALL solver steps), so Ctrl-C is honoured
between calls and noise is drawn per chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._interrupt import checkpoint
from ...controllers.base import controller_wheels
from ...fast import loops
from ...fast.encode import compiled_plant_refusal, robot_params
from ...fast.registry import Kernel, controller_kernel, reference_kernel
from ...plants.analytic import AnalyticPlant
from ..raw import RawRun, split_diagnostics
from ..spec import RunSpec, draw_noise
from ..status import Stop

CHUNK = 10_000  # samples per compiled call: ~3 ms each at Section IV's cost
STEPS_PER_CALL = 2_000  # accepted Dormand-Prince steps per compiled call


@dataclass(frozen=True)
class FastPlan:
    """Encoded robot, controller and reference, ready for the loops made for their families, for N wheels."""

    P: np.ndarray
    law: Kernel
    C: np.ndarray
    ref: Kernel
    R: np.ndarray
    n_wheels: int = 3

    @property
    def ckind(self) -> int:
        """The law's position in its family: what the loops' dispatch switches on."""
        return self.law.index

    @property
    def rkind(self) -> int:
        return self.ref.index

    @property
    def diagnostics(self) -> tuple[str, ...]:
        return self.law.diagnostics

    @property
    def loops(self):
        """The compiled loops of this law's and reference's families (fast.loops.loops_for)."""
        return loops.loops_for(self.law.family, self.ref.family)

    @property
    def diagnostic_sizes(self) -> tuple[int, ...]:
        return self.law.diagnostic_sizes(self.n_wheels)

    @property
    def n_diag(self) -> int:
        return sum(self.diagnostic_sizes)

    def diag_dict(self, D: np.ndarray) -> dict[str, np.ndarray]:
        return split_diagnostics(D, self.diagnostics, self.diagnostic_sizes)


def plan(plant, controller, reference, mode: str, method: str | None = "RK45",
         memo: dict | None = None) -> tuple[FastPlan | None, str]:
    """(FastPlan, "") when the compiled loops can run this combination, else (None, why not).

    ``memo`` (a dict the caller keeps while the objects live, e.g. for one batch) reuses the encoding of an
    object met before: a batch's runs often share one controller and always share the reference."""
    if type(plant) is not AnalyticPlant:
        return None, f"plant {type(plant).__name__} has no compiled loop (only the analytic plant has)"
    ckern, why_law = controller_kernel(controller)
    # An any-wheel law's loops step the plant in rows form; without a kernel, the plant's reason comes first only if
    # no compiled plant could take the robot (rows form, the wider one).
    rows = ckern is None or ckern.any_wheels
    why = compiled_plant_refusal(plant.robot, rows)
    if why:
        return None, f"the compiled plant cannot run this robot: {why}"
    if mode == "continuous" and method != "RK45":
        return None, f"method {method!r}: the compiled continuous loop is Dormand-Prince 5(4) (RK45) only"
    if ckern is None:
        return None, why_law
    n = plant.robot.n_wheels
    if controller_wheels(controller) not in (None, n):
        return None, f"the controller drives {controller_wheels(controller)} wheels and the robot has {n}"
    why = ckern.diagnostics_refusal(n)  # a controller without a geometry: checked here on the robot's N
    if why:
        return None, f"controller {type(controller).__name__} has no compiled kernel for this instance: {why}"
    rkern, why = reference_kernel(reference)
    if rkern is None:
        return None, why
    P = _encoded(lambda robot: robot_params(robot, rows), plant.robot, memo, ("rows", rows))
    return FastPlan(P=P, law=ckern, C=_encoded(ckern.encode, controller, memo), ref=rkern,
                    R=_encoded(rkern.encode, reference, memo), n_wheels=n), ""


def u_limit(u_max: float | None) -> float:
    """The compiled loops' saturation argument: u_max, or -1 for none (they saturate only at a limit > 0)."""
    return -1.0 if u_max is None else float(u_max)


def _encoded(encode, obj, memo: dict | None, form: object = None) -> np.ndarray:
    if memo is None:
        return encode(obj)
    key = (id(obj), form)  # the objects outlive the memo (the caller holds them), so an id is not reused meanwhile
    if key not in memo:
        memo[key] = encode(obj)
    return memo[key]


def run_sampled(fp: FastPlan, plant, controller, spec: RunSpec, rng) -> RawRun:
    n, stride, Ts = spec.n_samples, spec.stride, spec.sample_time
    n_rows = n // stride + 3  # strided rows, the last sample, a divergence row
    x, xc = spec.x0.copy(), controller.initial_state().astype(float)
    T, X = np.zeros(n_rows), np.zeros((n_rows, 6))
    XC, U, D = np.zeros((n_rows, len(xc))), np.zeros((n_rows, fp.n_wheels)), np.zeros((n_rows, fp.n_diag))
    u_lim = u_limit(spec.u_max)
    fkind, fcoef = loops.filter_args(spec.velocity_filter, Ts)
    fstate = np.zeros(loops.N_FILTER)
    chains = loops.new_chains(spec.sensing, spec.actuation, n_wheels=fp.n_wheels)
    UA = np.zeros((n_rows if chains.chained else 0, fp.n_wheels))  # the applied voltages, with an actuation chain
    rows, code, t_stop = 0, Stop.OK, None
    for k0 in range(0, n + 1, CHUNK):
        checkpoint()
        k1 = min(n + 1, k0 + CHUNK)
        noise = draw_noise(spec.noise, rng, k1 - k0)
        rows, code, t_stop = fp.loops.sampled_chunk(
            fp.P, fp.ckind, fp.C, fp.rkind, fp.R, x, xc, k0, k1, n, Ts, stride, stride, spec.plant_substeps, u_lim,
            noise, fkind, fcoef, fstate, chains.sline, chains.aline, chains.levels, chains.deadband, chains.chained,
            spec.limits.state, spec.limits.voltage, T, X, XC, U, UA, D, rows, np.zeros(0), 0.0, 0.0, 0.0)
        if code != Stop.OK:
            break
    stop = Stop(code)
    stats = {"plant": {}}
    if stop is Stop.BIG_U:
        stats["peak_voltage"] = float(np.max(np.abs(U[rows - 1])))
    return RawRun(t=T[:rows], x=X[:rows], xc=XC[:rows], stop=stop, t_stop=None if stop is Stop.OK else float(t_stop),
                  u_cmd=U[:rows], diag=fp.diag_dict(D[:rows]), stats=stats,
                  u_applied=UA[:rows] if chains.chained else None)


def run_continuous(fp: FastPlan, plant, controller, spec: RunSpec) -> RawRun:
    grid = spec.grid()
    y = np.concatenate([spec.x0, controller.initial_state()]).astype(float)
    f = np.zeros_like(y)
    carry = np.zeros(loops.N_CARRY)
    n = len(grid) + 1  # room for the last accepted state of a diverged run
    T, Z = np.zeros(n), np.zeros((n, len(y)))
    u_lim = u_limit(spec.u_max)
    lim = spec.limits
    while True:
        checkpoint()
        code, t_stop = fp.loops.continuous_chunk(
            fp.P, fp.ckind, fp.C, fp.rkind, fp.R, y, f, carry, spec.t_final, spec.rtol, spec.atol, grid, u_lim,
            lim.state, lim.voltage, lim.min_step, lim.steps_per_second, STEPS_PER_CALL, T, Z)
        if code != Stop.OK or carry[loops.K_T] >= spec.t_final:
            break
    rows = int(carry[loops.K_ROWS])
    U, D = np.zeros((rows, fp.n_wheels)), np.zeros((rows, fp.n_diag))
    fp.loops.outputs_on_rows(fp.ckind, fp.C, fp.rkind, fp.R, T[:rows], Z[:rows], rows, U, D)
    stop = Stop(code)
    stats = {"rhs_evaluations": int(carry[loops.K_RHS]), "steps": int(carry[loops.K_STEPS])}
    if stop is Stop.BIG_U:  # the voltage that tripped, at a solver trial point
        stats["peak_voltage"] = float(carry[loops.K_PEAK])
    return RawRun(t=T[:rows], x=Z[:rows, :6], xc=Z[:rows, 6:], stop=stop,
                  t_stop=None if stop is Stop.OK else float(t_stop), u_cmd=U, diag=fp.diag_dict(D), stats=stats)
