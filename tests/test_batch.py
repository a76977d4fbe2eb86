"""simulate_batch: each run equals the same run through simulate; seeds, statuses and bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    PureAdaptiveLinearizing,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
    simulate_batch,
)


def robots(n, seed=0):
    rng, base = np.random.default_rng(seed), paper_robot()
    return [replace(base, physics=replace(base.physics, m=base.physics.m * rng.uniform(0.7, 1.3),
                                          d=rng.uniform(0.0, 0.3), phi=rng.uniform(-3, 3))) for _ in range(n)]


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_each_run_equals_simulate(mode):
    rs = robots(5)
    ctrls = [paper_controller(eps=e) for e in (0.05, 0.1, 0.05, 0.2, 0.05)]
    x0s = np.tile(PAPER_INITIAL_STATE, (5, 1)) + np.linspace(0, 0.1, 5)[:, None]
    batch = simulate_batch(rs, ctrls, paper_reference(), x0s, 3.0, mode=mode, keep_results=True, chunk=2)
    assert len(batch) == 5
    for j in range(5):
        single = simulate(rs[j], ctrls[j], paper_reference(), x0s[j], 3.0, mode=mode)
        res = batch[j].result
        # The same compiled loop on the same inputs: identical to the last bit.
        np.testing.assert_array_equal(res.x, single.x)
        np.testing.assert_array_equal(res.u, single.u)
        assert batch[j].metrics == single.metrics()
    assert batch.metric("final_error").shape == (5,)


@pytest.mark.parametrize("u_max", [None, 2.0])
def test_metrics_computed_in_the_kernel_match(u_max):
    """Without kept results the sampled batch computes metrics inside the parallel loop; they equal
    compute_metrics on the full result up to summation order (1e-12 relative)."""
    rs = robots(3, seed=1)
    kw = dict(u_max=u_max, t_final=12.0)
    a = simulate_batch(rs, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, **kw)
    b = simulate_batch(rs, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, keep_results=True, **kw)
    for ra, rb in zip(a.runs, b.runs, strict=True):
        assert ra.result is None and ra.status == rb.status
        da, db = ra.metrics.as_dict(), rb.metrics.as_dict()
        assert da.keys() == db.keys()
        for key in da:
            if isinstance(db[key], (float, tuple)):
                np.testing.assert_allclose(da[key], db[key], rtol=1e-12, err_msg=key)
            else:
                assert da[key] == db[key], key
        assert rb.metrics.settling_time is not None  # the settling branch is exercised


def test_noise_seeds_per_run():
    kw = dict(noise_std=(1e-3, 1e-2), seed=42, keep_results=True, n_runs=3)
    a = simulate_batch(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0, **kw)
    b = simulate_batch(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0, **kw)
    np.testing.assert_array_equal(a[1].result.x, b[1].result.x)  # reproducible
    assert np.max(np.abs(a[0].result.x - a[1].result.x)) > 1e-6  # independent streams per run
    seq = np.random.SeedSequence(42).spawn(3)[2]
    single = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0,
                      mode="sampled", noise_std=(1e-3, 1e-2), rng=np.random.default_rng(seq))
    np.testing.assert_array_equal(a[2].result.x, single.x)


def test_diverging_runs_are_reported():
    robot = paper_robot()
    batch = simulate_batch(robot, PureAdaptiveLinearizing(robot.geometry, paper_gains()), paper_reference(),
                           PAPER_INITIAL_STATE, 2.0, mode="continuous", n_runs=2)
    assert batch.statuses == ["diverged", "diverged"]
    assert all(0 < r.diverged_at < 2.0 for r in batch.runs)


def test_bad_input():
    robot = paper_robot()
    with pytest.raises(ValueError, match="disagree on the number of runs"):
        simulate_batch(robots(2), [paper_controller()] * 3, paper_reference(), PAPER_INITIAL_STATE, 1.0)
    with pytest.raises(ValueError, match="give n_runs"):
        simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0)
    with pytest.raises(ValueError, match="needs seed"):
        simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0, n_runs=2,
                       noise_std=(0.1, 0.1))
    with pytest.raises(ValueError, match="at least one"):
        simulate_batch([], paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0)
    with pytest.raises(ValueError, match="chunk = -1"):
        simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0, n_runs=2, chunk=-1)


def test_batches_the_compiled_loop_cannot_run_go_one_by_one():
    """Mixed kinds and a user's reference function run through simulate, one run after another, and say so."""
    robot = paper_robot()
    mixed = [paper_controller(), PureAdaptiveLinearizing(robot.geometry, paper_gains())]
    batch = simulate_batch(robot, mixed, paper_reference(), PAPER_INITIAL_STATE, 1.0, mode="continuous")
    assert [r.kernel for r in batch.runs] == ["simulate", "simulate"]
    assert batch.statuses == ["ok", "diverged"]
    assert batch[0].metrics == simulate(robot, mixed[0], paper_reference(), PAPER_INITIAL_STATE, 1.0).metrics()
    def own_reference(t):
        return paper_reference()(t)

    own = simulate_batch(robot, paper_controller(), own_reference, PAPER_INITIAL_STATE, 1.0, n_runs=2)
    assert [r.kernel for r in own.runs] == ["simulate", "simulate"]
    single = simulate(robot, paper_controller(), own_reference, PAPER_INITIAL_STATE, 1.0, mode="sampled")
    assert single.backend == "numpy" and own[0].metrics == single.metrics()
