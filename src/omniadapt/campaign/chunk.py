"""The work of one chunk: build its runs, group them into simulate_batch calls, turn the results into rows.

Runs share a batch call when the call's options agree (controller kind, sample_time, u_max, noise_std, ...):
one compiled loop serves one kind and one set of options. A batch that raises is split into single runs, so
one bad run becomes one ``"error"`` row and never takes its neighbours with it.
"""

from __future__ import annotations

import operator
import warnings
from collections.abc import Mapping

import numpy as np

from .. import metric_table
from ..controllers.feasibility import DesignWarning
from ..simulation import simulate, simulate_batch
from .build import RunBuilder, RunSpec
from .spec import Campaign

METRIC_NAMES = tuple(m.name for m in metric_table.METRICS)  # the fields of Metrics after status and diverged_at


# A row's keys: the run's, then what its outcome fills in (an outcome is a tuple of values until its row).
OUTCOME_KEYS = ("status", "diverged_at", "message", "kernel", *METRIC_NAMES)
ROW_KEYS = ("draw", "controller", "params", "noise_seed", *OUTCOME_KEYS)
_METRIC_VALUES = operator.attrgetter(*METRIC_NAMES)
_NO_METRICS = (None,) * len(METRIC_NAMES)


def error_outcome(message: str) -> tuple:
    """The outcome of a run without a result: status "error", ``message`` and no metrics."""
    return ("error", None, message, "", *_NO_METRICS)


def _error(exc: BaseException) -> tuple:
    return error_outcome(f"{type(exc).__name__}: {exc}")


def make_row(draw: int, controller: str, params: Mapping[str, float], noise_seed: int, outcome: tuple) -> dict:
    """A run's row (the ChunkResult and store layout): its keys are ROW_KEYS."""
    return dict(zip(ROW_KEYS, (draw, controller, params, noise_seed, *outcome), strict=True))


def simulate_run(spec: RunSpec):
    """The run as one :func:`simulate` call on the compiled backend: the same kernel and the same noise as in its
    batch, so the same bits (this is what ``replay`` runs)."""
    rng = np.random.default_rng(spec.seed) if spec.seed is not None else None
    with warnings.catch_warnings():  # a campaign's runs are draws around one design: its report says how they did
        warnings.simplefilter("ignore", DesignWarning)
        return simulate(spec.plant, spec.controller, spec.reference, spec.x0, spec.t_final, backend=spec.backend,
                        rng=rng, **spec.options)


def run_batch(specs: list[RunSpec], **extra):
    """One simulate_batch call for runs of one group: run j draws its noise from default_rng(seed_j), exactly as
    alone, so neither the group nor the chunk changes its bits."""
    s0 = specs[0]
    kwargs = dict(s0.options, **extra)
    if s0.seed is not None:
        kwargs["seed"] = [s.seed for s in specs]
    return simulate_batch([s.plant for s in specs], [s.controller for s in specs], s0.reference,
                          np.array([s.x0 for s in specs]), s0.t_final, chunk=max(len(specs), 1), **kwargs)


def _batch(specs: list[RunSpec]) -> list[tuple]:
    """The outcome of each run: its values for OUTCOME_KEYS."""
    return [(r.status, r.diverged_at, r.message, r.kernel, *_METRIC_VALUES(r.metrics)) for r in run_batch(specs).runs]


def _run_group(specs: list[RunSpec]) -> list[tuple]:
    try:
        return _batch(specs)
    except Exception as exc:  # isolate the run that fails: every other run of the group still gets its metrics
        if len(specs) == 1:
            return [_error(exc)]
    out = []
    for s in specs:
        try:
            out.extend(_batch([s]))
        except Exception as exc:  # a run's own failure is data (status "error"), never a crash of the chunk
            out.append(_error(exc))
    return out


def series_arrays(result) -> dict[str, np.ndarray]:
    """The time series of a SimResult as named arrays (the layout of the ``series/*.npz`` files)."""
    out = {name: np.asarray(getattr(result, name)) for name in ("t", "x", "xc", "u", "u_cmd", "xi_d", "e")}
    if result.V is not None:
        out["V"] = np.asarray(result.V)
    for key, val in result.diagnostics.items():
        out[f"diag_{key}"] = np.asarray(val)
    out["status"] = np.array(result.status)
    out["message"] = np.array(result.message)
    out["diverged_at"] = np.array(np.nan if result.diverged_at is None else result.diverged_at)
    return out


def compute_chunk(campaign: Campaign, pairs, params: Mapping[int, Mapping[str, float]], series: str):
    """(rows in the order of ``pairs``, series) of one chunk."""
    builder = RunBuilder(campaign)
    keys = [(int(draw), ctrl) for draw, ctrl in pairs]
    seeds = campaign.noise_seeds(sorted({d for d, _ in keys}))  # one per draw, for its controllers
    outcomes: list = [None] * len(keys)
    specs: list = [None] * len(keys)
    groups: dict[tuple, list[int]] = {}
    for i, (draw, ctrl) in enumerate(keys):
        try:
            spec = specs[i] = builder.build(params[draw], ctrl, seeds[draw])
        except Exception as exc:  # a sampled value the robot or controller refuses
            outcomes[i] = _error(exc)
            continue
        groups.setdefault(spec.group, []).append(i)
    for members in groups.values():
        for i, outcome in zip(members, _run_group([specs[i] for i in members]), strict=True):
            outcomes[i] = outcome
    rows = [make_row(draw, ctrl, params[draw], seeds[draw], outcome)  # params: one dict, shared by the draw's rows
            for (draw, ctrl), outcome in zip(keys, outcomes, strict=True)]
    out_series: dict[tuple[int, str], dict[str, np.ndarray]] = {}
    for key, spec, row in zip(keys, specs, rows, strict=True) if series != "none" else ():
        if spec is not None and (series == "all" or row["status"] == "diverged"):
            try:
                out_series[key] = series_arrays(simulate_run(spec))
            except Exception:  # the row already says what happened; a missing series file is not an error
                pass
    return rows, out_series
