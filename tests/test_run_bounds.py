"""Issue 9, simulate side: budgets before work, honest statuses, noise drawn per chunk."""

from __future__ import annotations

import numpy as np
import pytest

import omniadapt as oa
from omniadapt.simulation import Budget, DivergenceLimits
from omniadapt.simulation.spec import draw_noise

R, F, X0 = oa.paper_robot(), oa.paper_reference(), oa.PAPER_INITIAL_STATE


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(mode="sampled", sample_time=1e-12), "sample_time = 1e-12 s .* beyond the budget plant_steps"),
    (dict(mode="sampled", plant_substeps=10**7), "plant_substeps = 10000000: needs 6e\\+11"),
    (dict(t_final=1e9), "t_final = 1e\\+09 s at output_dt = 0.01 s: needs 1e\\+11, beyond the budget output_rows"),
    (dict(output_dt=1e-9), "output_dt = 1e-09 s: needs 6e\\+10"),
    (dict(sample_time=1e-3), "sample_time = 0.001 has no meaning in mode='continuous'"),
])
def test_requests_past_the_budget_are_refused_before_work(kwargs, message):
    args = {"t_final": 60.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        oa.simulate(R, oa.paper_controller(), F, X0, **args)


def test_a_raised_budget_lets_a_refused_request_through():
    with pytest.raises(ValueError, match="plant_steps_numpy"):
        oa.simulate(R, oa.paper_controller(), F, X0, 60.0, mode="sampled", backend="numpy",
                    budget=Budget(plant_steps_numpy=1e4))
    res = oa.simulate(R, oa.paper_controller(), F, X0, 0.5, mode="sampled", budget=Budget(output_rows=100))
    assert res.ok and len(res.t) == 51


def test_the_step_budget_is_a_rate_and_stops_a_chattering_loop():
    """eps = 0 (the exact law) chatters: it is stopped by the steps-per-second budget, with the reason, soon."""
    res = oa.simulate(R, oa.paper_controller(eps=0.0), F, X0, 60.0)
    assert res.status == "diverged" and "solver steps per simulated second" in res.message
    assert res.stats["steps"] <= DivergenceLimits().steps_per_second * (res.diverged_at + 1.0) + 1
    assert res.diverged_at < 5.0
    # A healthy run of the same loop takes ~150 steps per simulated second: far inside the budget.
    ok = oa.simulate(R, oa.paper_controller(), F, X0, 60.0)
    assert ok.ok and ok.stats["steps"] < 0.1 * DivergenceLimits().steps_per_second * 60


def test_a_run_that_loses_track_says_so_with_the_time():
    """The pure adaptive law sampled at 1 kHz stays finite but ends ~2 m off: 'lost_track', not 'ok'."""
    ctrl = oa.PureAdaptiveLinearizing(R.geometry, oa.paper_gains())
    res = oa.simulate(R, ctrl, F, X0, 20.0, mode="sampled")
    assert res.status == "lost_track" and res.diverged_at is None
    first = res.t[np.argmax(np.max(np.abs(res.e), axis=1) > 1.0)]
    assert res.lost_track_at == pytest.approx(first) and f"t = {first:.6g} s" in res.message
    assert res.metrics().lost_track_at == res.lost_track_at
    # Bit for bit with simulate is the scalar kernel's claim (the same compiled loop). The batch's default SoA
    # kernel agrees with it to round-off, which this violently unstable law amplifies ~1e4 per 10 ms: over 20 s
    # its run may end diverged instead (tests/test_soa.py compares the two over the first 30 ms).
    batch = oa.simulate_batch(R, ctrl, F, X0, 20.0, n_runs=1, kernel="scalar")
    assert batch[0].status == "lost_track" and batch[0].metrics.lost_track_at == res.lost_track_at


def test_diverged_metrics_cover_only_the_time_before():
    ctrl = oa.PureAdaptiveLinearizing(R.geometry, oa.paper_gains())
    for backend in ("numba", "numpy"):
        m = oa.simulate(R, ctrl, F, X0, 5.0, backend=backend).metrics()
        assert m.status == "diverged" and m.final_error is None and m.settling_time is None
        assert m.max_abs_voltage > DivergenceLimits().voltage  # the value that tripped the limit
        assert m.max_error[0] == pytest.approx(0.3, abs=1e-3)  # only the first 13 ms: the initial error


def test_a_non_finite_reference_is_blamed_on_the_reference():
    def bad(t):
        return np.array([np.nan, 0.0, 0.0]), np.zeros(3), np.zeros(3)

    for mode in ("continuous", "sampled"):
        res = oa.simulate(R, oa.paper_controller(), bad, X0, 1.0, mode=mode)
        assert res.status == "diverged" and "the reference returned a non-finite value" in res.message


def test_noise_drawn_in_chunks_is_the_stream_drawn_at_once():
    noise = (np.array([1e-3, 2e-3, 3e-3]), np.array([1e-2, 2e-2, 3e-2]))
    whole = draw_noise(noise, np.random.default_rng(3), 25_000)
    rng = np.random.default_rng(3)
    parts = np.concatenate([draw_noise(noise, rng, n) for n in (10_000, 10_000, 5_000)])
    np.testing.assert_array_equal(whole, parts)
    # And the two backends (both chunked) see the same noise over a run longer than one chunk.
    kw = dict(mode="sampled", noise_std=noise, output_dt=0.1)
    a = oa.simulate(R, oa.paper_controller(), F, X0, 12.0, rng=np.random.default_rng(5), **kw)
    b = oa.simulate(R, oa.paper_controller(), F, X0, 12.0, rng=np.random.default_rng(5), backend="numpy", **kw)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-8)


def test_bad_objects_and_batch_arguments_name_what_is_wrong():
    with pytest.raises(ValueError, match="controller = None: must satisfy"):
        oa.simulate(R, None, F, X0, 1.0)
    with pytest.raises(ValueError, match="reference = 42: must be callable"):
        oa.simulate(R, oa.paper_controller(), 42, X0, 1.0)
    with pytest.raises(ValueError, match="at least one"):
        oa.simulate_batch([], oa.paper_controller(), F, X0, 1.0)
    with pytest.raises(ValueError, match="chunk = -1"):
        oa.simulate_batch(R, oa.paper_controller(), F, X0, 1.0, n_runs=2, chunk=-1)
    with pytest.raises(ValueError, match="keep_results for 10000 runs"):
        oa.simulate_batch(R, oa.paper_controller(), F, X0, 2.0, n_runs=10_000, keep_results=True)


def test_V_that_overflows_is_not_written():
    from dataclasses import replace

    huge = replace(R, physics=replace(R.physics, m=1e300))
    res = oa.simulate(huge, oa.paper_controller(), F, X0, 0.05, mode="sampled")
    assert res.V is None and "V" not in res.columns()


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_a_plant_whose_mass_matrix_overflows_stops_as_the_plant(mode, backend):
    """m = 1e300 passes every input check, then M overflows to a singular matrix: both paths stop the run as the
    plant blowing up, with the time. The NumPy path no longer raises numpy's LinAlgError out of simulate (which
    the CLI would report as bad input, losing the run); the compiled continuous loop no longer blames the
    controller for the non-finite voltage that follows the plant's non-finite derivative."""
    from dataclasses import replace

    huge = replace(R, physics=replace(R.physics, m=1e300))
    res = oa.simulate(huge, oa.paper_controller(), F, X0, 0.05, mode=mode, backend=backend)
    assert res.status == "diverged" and "the plant blew up" in res.message and res.diverged_at is not None
    assert 0.0 <= res.diverged_at <= 0.002


# --- Requests bounded up front, and statuses on enough evidence ---------------------------------------------------

def test_a_continuous_run_is_bounded_by_its_worst_case_step_count():
    """The solver's work is unknown before it runs; what is known is the most it may take before
    DivergenceLimits.steps_per_second stops it: steps_per_second x (t_final + 1 s), against Budget.solver_steps."""
    from omniadapt.simulation.spec import check_run

    # check_run is what simulate calls first (the request was accepted, and ran for hours).
    with pytest.raises(ValueError, match=r"t_final = 1e\+08 s in mode='continuous' .*needs 5e\+11, beyond the "
                                         r"budget solver_steps = 2e\+08; .*steps_per_second"):
        check_run(X0, 1e8, output_dt=1e6)
    with pytest.raises(ValueError, match="beyond the budget solver_steps_numpy"):  # SciPy's steps cost ~500x more
        check_run(X0, 1e4, output_dt=10.0, numpy_path=True)
    with pytest.raises(ValueError, match="beyond the budget solver_steps"):
        oa.simulate(R, oa.paper_controller(), F, X0, 1e8, output_dt=1e6)
    # Each way out the message names is a way out: a lower rate, or a raised budget.
    check_run(X0, 1e8, output_dt=1e6, limits=DivergenceLimits(steps_per_second=1.0))
    check_run(X0, 1e8, output_dt=1e6, budget=Budget(solver_steps=1e12))


def test_a_continuous_run_always_records_its_end():
    """An output_dt beyond t_final recorded only t = 0 and reported 'ok' on no evidence: the last row is t_final."""
    res = oa.simulate(R, oa.paper_controller(), F, X0, 0.5, output_dt=1.0)
    np.testing.assert_array_equal(res.t, [0.0, 0.5])
    assert res.ok and res.x[-1, 0] != X0[0]
    # A grid that divides t_final is unchanged (the README's 60 s at 0.01 s: 6,001 rows).
    assert len(oa.simulate(R, oa.paper_controller(), F, X0, 0.05).t) == 6


def test_an_output_dt_beyond_any_run_records_the_first_and_last_sample():
    """output_dt = 1e300 in sampled mode overflowed the stride into a compiled call (a traceback)."""
    res = oa.simulate(R, oa.paper_controller(), F, X0, 0.3, mode="sampled", output_dt=1e300)
    np.testing.assert_allclose(res.t, [0.0, 0.3], rtol=1e-12)
    batch = oa.simulate_batch(R, oa.paper_controller(), F, X0, 0.3, n_runs=1, mode="sampled", metrics_dt=1e300)
    assert batch[0].status == "ok"  # metrics_dt overflowed the same way


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_run_that_ends_off_the_path_has_lost_track(mode):
    """Twice the initial error is an allowance for closing in, not a pass: a run 5 m off that ends 4.7 m off (it
    never passes 2 x 5 m) is lost_track, from the start of its final window, on every path."""
    x0 = X0.copy()
    x0[0] += 5.0
    ctrl = oa.ComputedTorqueOracle(R, Lam=2.0, k_s=2.0)
    for backend in ("numba", "numpy"):
        res = oa.simulate(R, ctrl, F, x0, 0.5, mode=mode, output_dt=1.0, backend=backend)
        assert res.status == "lost_track" and res.lost_track_at == 0.0, (backend, res.message)
        assert "ended off track" in res.message and res.metrics().final_error > DivergenceLimits().track
    kernels = ["scalar", "soa"] if mode == "sampled" else ["auto"]
    for kernel in kernels:
        run = oa.simulate_batch(R, ctrl, F, x0, 0.5, mode=mode, n_runs=1, kernel=kernel)[0]
        assert run.status == "lost_track" and run.metrics.lost_track_at == 0.0 and "ended off track" in run.message


def test_the_issue_run_1e4_rad_off_is_not_ok():
    x0 = X0.copy()
    x0[2] += 1e4
    res = oa.simulate(R, oa.paper_controller(), F, x0, 2.0, mode="sampled")
    assert res.status == "lost_track" and res.lost_track_at == 0.0


def test_physically_meaningless_magnitudes_are_refused_by_their_rule():
    """d = 1e300 made J + m d^2 overflow (an OverflowError traceback after the run); a huge l was blamed on
    alpha (the rank check overflowed)."""
    from dataclasses import replace

    from omniadapt.model import Geometry

    with pytest.raises(ValueError, match=r"d = 1e\+300: J \+ m d\^2 = inf"):
        replace(R.physics, d=1e300)
    Geometry(0.08, 1e308)  # a huge l is l's business, not a rank problem of alpha
    with pytest.raises(ValueError, match="alpha"):
        Geometry(0.08, 0.3, (0.0, 0.0, 0.0))


def test_run_csv_is_written_in_blocks(tmp_path, monkeypatch):
    """The writer held the whole table as text (5.4 GB for 2e6 rows): its peak must not grow with the rows."""
    import tracemalloc

    from omniadapt.simulation import result as result_module

    monkeypatch.setattr(result_module, "CSV_BLOCK", 100, raising=False)
    peaks = []
    for t_final in (0.5, 2.0):  # 501 and 2,001 rows
        res = oa.simulate(R, oa.paper_controller(), F, X0, t_final, mode="sampled", output_dt=1e-3)
        tracemalloc.start()
        res.to_csv(tmp_path / "run.csv")
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.3 * peaks[0], peaks  # 4x the rows: the same blocks (the old writer: ~4x the memory)
    lines = (tmp_path / "run.csv").read_text().splitlines()
    assert len(lines) == 2002 and lines[0].split(",")[:2] == ["t", "x"]
    np.testing.assert_allclose(np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1),
                               np.column_stack(list(res.columns().values())), rtol=1e-9, atol=1e-300)


def test_a_scenario_file_can_raise_the_budget_it_is_refused_by():
    """A refusal says how to raise the bound; from a scenario file that is [simulation] budget = {...}."""
    from omniadapt.errors import ScenarioError
    from omniadapt.scenario import parse_scenario

    sim = {"t_final": 1e8, "output_dt": 1e6}
    raised = parse_scenario({"simulation": {**sim, "budget": {"solver_steps": 1e12}}})
    assert raised.options["budget"] == Budget(solver_steps=1e12)
    with pytest.raises(ValueError, match=r"in a scenario file: \[simulation\] budget = \{ solver_steps = \.\.\. \}"):
        oa.simulate(**parse_scenario({"simulation": sim}).simulate_args())
    with pytest.raises(ScenarioError, match=r"\[simulation.budget\] unknown key 'solver_step'; accepted: "):
        parse_scenario({"simulation": {"budget": {"solver_step": 1.0}}})
    with pytest.raises(ScenarioError, match=r"Budget.output_rows = -1.0: must be > 0"):
        parse_scenario({"simulation": {"budget": {"output_rows": -1}}})
