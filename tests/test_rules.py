"""Documented rules that carry a constant, checked on every path that applies them, against the rule computed
here from the run's own recorded series.

- The lost-track bound (DivergenceLimits.track): a finite run whose max_i |e_i| passes
  max(track, 2 max_i |e_i(0)|) is "lost_track" from the first time it passed. Checked on both sides of the
  max: a run that starts far off and overshoots its initial error (but not twice it) stays ok; a run whose
  error doubles is flagged when it passes twice its initial error, or the floor ``track`` if that is larger.
- The metrics' defaults (README: final error over the last 10 s, settling below 0.01).
- The README's bounds on a request: more than 1e9 plant steps (2e7 on the NumPy path) or 2e6 output rows is
  refused before the run starts, and a request just inside each is accepted; 5,000 solver steps per simulated
  second and a lost-track bound of 1 are the limits' defaults.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import DivergenceLimits
from omniadapt.simulation.metrics import compute_metrics
from omniadapt.simulation.spec import check_run

ROBOT, CTRL, REF = oa.paper_robot(), oa.paper_controller(), oa.paper_reference()
XI0, XI_DOT0, _ = REF(0.0)
# (how simulate or simulate_batch is called): every loop that decides lost_track.
PATHS = {
    "simulate numpy sampled": dict(backend="numpy", mode="sampled"),
    "simulate numba sampled": dict(backend="numba", mode="sampled"),
    "simulate numpy continuous": dict(backend="numpy", mode="continuous"),
    "simulate numba continuous": dict(backend="numba", mode="continuous"),
    "batch soa": dict(batch=True, kernel="soa", mode="sampled"),
    "batch scalar sampled": dict(batch=True, kernel="scalar", mode="sampled"),
    "batch continuous": dict(batch=True, kernel="scalar", mode="continuous"),
}


def _start(offset: float) -> np.ndarray:
    """On the reference but ``offset`` m off in y, moving away from it at 0.5 m/s: the error first grows (to
    1.025x the offset from 0.6 m, 3.3x from 0.01 m; measured), then the law brings it down."""
    return np.r_[XI0 + [0.0, offset, 0.0], XI_DOT0 + [0.0, 0.5, 0.0]]


def _run(path: dict, x0: np.ndarray, track: float, t_final: float = 0.3):
    kw = dict(path)
    limits = DivergenceLimits(track=track)
    if kw.pop("batch", False):
        run = oa.simulate_batch([ROBOT], CTRL, REF, x0, t_final, limits=limits, keep_results=True, **kw)[0]
        return run.status, run.metrics.lost_track_at, run.result
    res = oa.simulate(ROBOT, CTRL, REF, x0, t_final, limits=limits, output_dt=1e-3, **kw)
    return res.status, res.metrics().lost_track_at, res


@pytest.mark.parametrize("path", list(PATHS))
def test_a_run_that_starts_far_off_may_overshoot_its_initial_error(path):
    """0.6 m off, track = 0.1: the bound is 1.2, the error peaks near 0.615 (above e(0), below twice it). The run
    is long enough (14 s) for its final window (the last 10 s) to lie past the transient, within track: a run that
    ends off the path is lost_track too (DivergenceLimits)."""
    status, lost_at, res = _run(PATHS[path], _start(0.6), track=0.1, t_final=14.0)
    assert res.metrics().final_error < 0.1
    err = np.max(np.abs(res.e), axis=1)
    assert err[0] == pytest.approx(0.6, abs=1e-12)
    assert err.max() > 0.6 + 0.01  # the overshoot that a bound of 1x the initial error would flag
    assert err.max() < 1.2
    assert (status, lost_at) == ("ok", None)


@pytest.mark.parametrize("path", list(PATHS))
@pytest.mark.parametrize(("track", "bound"), [(1e-3, 0.02), (0.025, 0.025)], ids=["twice-e0", "track-floor"])
def test_a_run_is_lost_from_the_first_time_its_error_passes_the_bound(path, track, bound):
    """0.01 m off: the error grows past 0.03. The bound is max(track, 2 x 0.01); the run is lost_track from the
    first recorded time its error passes it (on the output grid, where the loops check it)."""
    status, lost_at, res = _run(PATHS[path], _start(0.01), track=track)
    err = np.max(np.abs(res.e), axis=1)
    assert DivergenceLimits(track=track).track_bound(res.e[0]) == pytest.approx(bound, rel=1e-12)
    assert err.max() > 0.03 > bound
    assert status == "lost_track"
    assert lost_at == res.t[int(np.argmax(err > bound))]


def test_metric_defaults_are_the_documented_ones():
    """Final error over the last 10 s and settling below 0.01, without passing either: on e_x = exp(-t) over
    20 s the final error is exp(-10) and the settling time ln(100) (to the 0.01-s grid)."""
    t = np.linspace(0, 20, 2001)
    e = np.column_stack([np.exp(-t), np.zeros_like(t), np.zeros_like(t)])
    m = compute_metrics(SimpleNamespace(t=t, e=e, u=np.zeros((len(t), 3)), status="ok", diverged_at=None))
    assert m.final_error == pytest.approx(np.exp(-10), rel=1e-12)
    assert m.settling_time == pytest.approx(np.log(100), abs=0.01)


X0 = np.zeros(6)
# (the request's options, the budget it meets, its size at t_final = 1): size x t_final is what is counted.
BOUNDS = {
    "plant_steps": (dict(mode="sampled", sample_time=1e-3, output_dt=1e3), 1e9, lambda t: t / 1e-3 + 1),
    "plant_steps_numpy": (dict(mode="sampled", sample_time=1e-3, output_dt=1e3, numpy_path=True), 2e7,
                          lambda t: t / 1e-3 + 1),
    "output_rows": (dict(mode="continuous", output_dt=0.01), 2e6, lambda t: t / 0.01 + 2),
}


@pytest.mark.parametrize("name", list(BOUNDS))
def test_each_budget_refuses_just_above_its_documented_limit(name):
    """check_run is what simulate calls before it starts: a request 0.1 % above the limit is refused with the
    budget named, one 0.1 % below is accepted (and not run here)."""
    options, limit, size = BOUNDS[name]
    t_at_limit = {"output_rows": (limit - 2) * 0.01}.get(name, (limit - 1) * 1e-3)
    assert size(t_at_limit) == pytest.approx(limit)
    check_run(X0, 0.999 * t_at_limit, **options)
    with pytest.raises(ValueError, match=re.escape(f"beyond the budget {name} = {limit:.3g}")):
        check_run(X0, 1.001 * t_at_limit, **options)


def test_divergence_limits_defaults_are_the_documented_ones():
    limits = DivergenceLimits()
    assert limits.steps_per_second == 5e3 and limits.track == 1.0
    assert limits.track_bound(np.array([0.3, -0.1, 0.0])) == 1.0  # Section IV starts 0.3 off: the floor holds
