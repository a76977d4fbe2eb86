"""The sensitivity study behind the choices paper_controller() makes where the paper is silent (ERRATA 10).

Every case is Section IV (paper robot, circle, initial state, 60 s) with one setting changed. The selection
rules are code, applied to the computed tables, so the chosen values follow from the study:

1. eps (Remark 2 boundary layer): the thinnest layer on the grid whose run sampled at the default 1 kHz does not
   chatter, i.e. whose total variation of u stays within 10 % of the continuous run's. A thinner layer buys
   accuracy only in continuous time; sampled, it chatters.
2. Gamma_theta, Gamma_a: with that eps, the smallest final error (continuous and 1 kHz sampled alike) among
   the settings whose peak voltage stays within a 24 V motor supply.

The initial estimates are not tuned: theta_hat(0) = 0 (no knowledge of the inertia or friction) and
a_hat(0) = 0.15 for every wheel (one nominal motor constant, the mean of the true ones, as a data sheet would
give). Their table shows how much they matter.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .._format import fmt
from ..controllers.paper import paper_controller
from ..model import paper_robot
from ..references import PAPER_INITIAL_STATE, paper_reference
from ..simulation import simulate

HORIZON = 60.0
DEFAULT_SAMPLE_TIME = 1e-3
VOLTAGE_BUDGET = 24.0
CHATTER_TOLERANCE = 1.10

EPS_GRID = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
SAMPLE_TIMES = (1e-3, 2e-3, 5e-3, 1e-2)
GAMMA_A_GRID = (0.01, 0.1, 1.0)
GAMMA_THETA_GRID = (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
A_HAT0_GRID = (0.05, 0.15, 0.3)
THETA_HAT0_SCALES = (0.0, 0.5, 1.0)  # fraction of the true theta: only to show the sensitivity
# The middle of the gain grids, used while eps is chosen.
PROBE_GAINS = dict(Gamma_a=0.1, Gamma_theta=1.0)


@dataclass(frozen=True)
class Case:
    """One run of the study and its outcome."""

    settings: dict
    mode: str
    sample_time: float | None
    status: str
    final_error: float
    rms_error: float
    max_abs_voltage: float
    total_variation: float
    control_energy: float


def run_case(mode: str = "continuous", sample_time: float | None = None, **settings) -> Case:
    """Section IV with the given paper_controller() overrides (Gamma_a / Gamma_theta as scalars)."""
    robot = paper_robot()
    kw = dict(settings)
    for name, n in (("Gamma_a", 3), ("Gamma_theta", 7), ("a_hat0", 3)):
        if name in kw:
            kw[name] = np.full(n, float(kw[name]))
    ctrl = paper_controller(robot.geometry, **kw)
    timing = {"sample_time": sample_time or DEFAULT_SAMPLE_TIME} if mode == "sampled" else {}
    res = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, HORIZON, mode=mode, **timing)
    m = res.metrics()
    return Case(settings=settings, mode=mode, sample_time=sample_time if mode == "sampled" else None,
                status=res.status, final_error=m.final_error,
                rms_error=float(np.sqrt(np.mean(np.sum(res.e ** 2, axis=1)))),
                max_abs_voltage=m.max_abs_voltage, total_variation=m.total_variation,
                control_energy=m.control_energy)


def eps_table() -> list[Case]:
    """eps x {continuous, each sample time} at the probe gains."""
    cases = []
    for eps in EPS_GRID:
        if eps > 0.0:  # the exact law (eps = 0) chatters without bound in continuous time: not integrable
            cases.append(run_case("continuous", eps=eps, **PROBE_GAINS))
        for Ts in SAMPLE_TIMES:
            cases.append(run_case("sampled", Ts, eps=eps, **PROBE_GAINS))
    return cases


def choose_eps(cases: list[Case]) -> float:
    """Rule 1: the thinnest eps whose 1 kHz run keeps the continuous run's total variation (within 10 %)."""
    for eps in sorted(EPS_GRID):
        cont = [c for c in cases if c.settings["eps"] == eps and c.mode == "continuous"]
        samp = [c for c in cases if c.settings["eps"] == eps and c.sample_time == DEFAULT_SAMPLE_TIME]
        if cont and samp and samp[0].status == "ok" and \
                samp[0].total_variation <= CHATTER_TOLERANCE * cont[0].total_variation:
            return eps
    raise RuntimeError("no boundary layer on the grid avoids chattering at the default sample time")


def gamma_table(eps: float) -> list[Case]:
    cases = []
    for ga, gt in itertools.product(GAMMA_A_GRID, GAMMA_THETA_GRID):
        for mode in ("continuous", "sampled"):
            cases.append(run_case(mode, DEFAULT_SAMPLE_TIME if mode == "sampled" else None, eps=eps,
                                  Gamma_a=ga, Gamma_theta=gt))
    return cases


def choose_gammas(cases: list[Case]) -> tuple[float, float]:
    """Rule 2: smallest worst-of-both-modes final error with the peak voltage within the budget."""
    best, best_err = None, np.inf
    for ga, gt in itertools.product(GAMMA_A_GRID, GAMMA_THETA_GRID):
        pair = [c for c in cases if c.settings["Gamma_a"] == ga and c.settings["Gamma_theta"] == gt]
        if not all(c.status == "ok" and c.max_abs_voltage <= VOLTAGE_BUDGET for c in pair):
            continue
        err = max(c.final_error for c in pair)
        if err < best_err:
            best, best_err = (ga, gt), err
    if best is None:
        raise RuntimeError("no gain pair keeps the peak voltage within the budget")
    return best


def initial_estimate_table(eps: float, Gamma_a: float, Gamma_theta: float) -> list[Case]:
    from ..model import parameter_vector

    theta = parameter_vector(paper_robot())
    cases = []
    for a0, scale in itertools.product(A_HAT0_GRID, THETA_HAT0_SCALES):
        case = run_case("continuous", eps=eps, Gamma_a=Gamma_a, Gamma_theta=Gamma_theta, a_hat0=a0,
                        theta_hat0=scale * theta)
        settings = dict(case.settings, theta_hat0=f"{scale:g} x true")
        cases.append(Case(**{**case.__dict__, "settings": settings}))
    return cases


def run_study() -> dict:
    """All three tables and the values the rules choose."""
    eps_cases = eps_table()
    eps = choose_eps(eps_cases)
    gamma_cases = gamma_table(eps)
    ga, gt = choose_gammas(gamma_cases)
    init_cases = initial_estimate_table(eps, ga, gt)
    return {"eps": eps, "Gamma_a": ga, "Gamma_theta": gt, "eps_cases": eps_cases, "gamma_cases": gamma_cases,
            "initial_cases": init_cases}


def report(study: dict) -> str:
    """SENSITIVITY.md: the rules, the chosen values and the three tables."""
    cols = ("status", "final_error", "rms_error", "max_abs_voltage", "total_variation", "control_energy")
    head = "| " + " | ".join(cols) + " |"

    def table(cases, keys):
        lines = ["| " + " | ".join(keys) + " | mode | T [s] " + head, "|" + "---|" * (len(keys) + 2 + len(cols))]
        for c in cases:
            vals = [fmt(c.settings.get(k)) for k in keys] + [c.mode, fmt(c.sample_time)]
            vals += [fmt(getattr(c, k)) for k in cols]
            lines.append("| " + " | ".join(vals) + " |")
        return "\n".join(lines)

    doc = (__doc__ or "").strip()
    return "\n\n".join([
        "# Sensitivity study behind `paper_controller()`",
        "Generated by `python studies/sensitivity.py`; do not edit by hand. Section IV scenario, 60 s, "
        "errors in m and rad (final error: max |e_i| over the last 10 s), voltages in V.",
        "```text\n" + doc + "\n```",
        f"**Chosen:** eps = {study['eps']:g}, Gamma_a = {study['Gamma_a']:g} I, "
        f"Gamma_theta = {study['Gamma_theta']:g} I.",
        "## 1. Boundary layer eps x sample time (Gamma_a = 0.1 I, Gamma_theta = I)",
        table(study["eps_cases"], ["eps"]),
        f"## 2. Adaptation gains (eps = {study['eps']:g})",
        table(study["gamma_cases"], ["Gamma_a", "Gamma_theta"]),
        "## 3. Initial estimates (not tuned; shown for their influence)",
        table(study["initial_cases"], ["a_hat0", "theta_hat0"]),
    ]) + "\n"
