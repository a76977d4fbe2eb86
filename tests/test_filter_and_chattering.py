"""Measurement filtering in sampled mode (simulation/filters.py) and the chattering metrics (tv_per_second,
saturation_fraction): the filters' own properties, both backends, the streaming accumulator, files and CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate, simulate_batch
from omniadapt.fast import loops
from omniadapt.scenario import ScenarioError, parse_scenario
from omniadapt.simulation.filters import VelocityFilter
from omniadapt.simulation.metrics import metrics_from_arrays

T = 1e-3


def test_lowpass_has_unit_gain_and_its_pole():
    run = VelocityFilter("lowpass", 10.0).start(T)
    p = np.exp(-2 * np.pi * 10.0 * T)
    out = [run.update(np.zeros(3))] + [run.update(np.ones(3)) for _ in range(50)]
    np.testing.assert_allclose(np.array(out)[:, 0], 1 - p ** np.arange(51), rtol=1e-12, atol=1e-15)  # a step


def test_alpha_beta_follows_a_ramp_without_lag_and_the_lowpass_lags():
    ab, lp = VelocityFilter("alpha_beta", 5.0).start(T), VelocityFilter("lowpass", 5.0).start(T)
    ramp = [np.full(3, 2.0 * k * T) for k in range(3000)]
    e_ab = [ab.update(v)[0] - v[0] for v in ramp][-1]
    e_lp = [lp.update(v)[0] - v[0] for v in ramp][-1]
    p = np.exp(-2 * np.pi * 5.0 * T)
    assert abs(e_ab) < 1e-9  # double pole at p: the ramp error has died out after 3 s (p^3000 ~ 1e-41)
    assert e_lp == pytest.approx(-2.0 * T * p / (1 - p), rel=1e-6)  # the first-order lag T p / (1 - p)


@pytest.mark.parametrize("kind", ["lowpass", "alpha_beta"])
def test_filters_reduce_white_noise(kind, rng):
    run = VelocityFilter(kind, 20.0).start(T)
    out = np.array([run.update(v) for v in rng.standard_normal((20000, 3))])[1000:]
    gain = 1 - np.exp(-2 * np.pi * 20.0 * T)
    if kind == "lowpass":  # variance of a first-order filter of unit white noise: gain / (2 - gain)
        assert np.var(out) == pytest.approx(gain / (2 - gain), rel=0.05)  # 19,000 correlated samples: ~3 %
    else:
        assert np.var(out) < 0.5  # a wider band than the lowpass (it tracks ramps), still a filter


@pytest.mark.parametrize("kwargs, message", [
    (dict(velocity_filter={"kind": "median", "cutoff": 5.0}), "kind = 'median': must be one of lowpass, alpha_beta"),
    (dict(velocity_filter={"kind": "lowpass", "cutoff": -1.0}), "cutoff = -1.0: must be > 0"),
    (dict(velocity_filter={"kind": "lowpass", "cutoff": 500.0}), "below the Nyquist frequency"),
    (dict(velocity_filter={"kind": "lowpass"}), "must be {'kind'"),
    (dict(velocity_filter=5.0), "must be a dict"),
    (dict(velocity_filter={"kind": "lowpass", "cutoff": 5.0}, mode="continuous"), "needs mode='sampled'"),
])
def test_bad_filters_name_the_option(kwargs, message):
    kw = {"mode": "sampled", **kwargs}
    with pytest.raises(ValueError, match=message):
        simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.1, **kw)


def test_filter_codes_are_the_loops_codes():
    assert VelocityFilter("lowpass", 1.0).code() == loops.FILTER_LOWPASS
    assert VelocityFilter("alpha_beta", 1.0).code() == loops.FILTER_ALPHA_BETA


@pytest.mark.parametrize("kind", ["lowpass", "alpha_beta"])
def test_both_backends_filter_alike(kind):
    """Noise, saturation and the filter on both backends: the same arithmetic (1e-8, as the other sampled
    runs: round-off growth over 0.5 s), and the filter is recorded in the options."""
    robot, vf = paper_robot(), {"kind": kind, "cutoff": 20.0}
    kw = dict(mode="sampled", u_max=6.0, noise_std=(1e-3, 1e-2), velocity_filter=vf)
    a, b = (simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.5,
                     rng=np.random.default_rng(5), backend=be, **kw) for be in ("numba", "numpy"))
    assert a.backend == "numba" and b.backend == "numpy"
    for name in ("x", "xc", "u_cmd"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-8, atol=1e-8, err_msg=name)
    assert a.options["velocity_filter"] == vf
    plain = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.5,
                     rng=np.random.default_rng(5), **{**kw, "velocity_filter": None})
    assert np.max(np.abs(plain.x - a.x)) > 1e-6  # the filter changed what the controller saw


def test_the_true_state_is_never_filtered():
    """With a very slow filter the controller sees a nearly frozen velocity, yet the recorded velocity is the
    plant's: it is the time derivative of the recorded pose."""
    res = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 2.0, mode="sampled",
                   output_dt=T, velocity_filter={"kind": "lowpass", "cutoff": 0.01})
    pose_rate = np.gradient(res.x[:, :3], res.t, axis=0)
    np.testing.assert_allclose(res.x[1:-1, 3:], pose_rate[1:-1], atol=2e-3)  # central differences, O(T^2 xi''')
    assert np.ptp(res.x[:, 5]) > 0.05  # and it moves: a filtered (frozen) velocity would not


def test_metrics_of_known_signals():
    t = np.arange(5) * 0.5  # 2 s
    u = np.array([[0, 0, 0], [12, 0, 0], [12, -3, 0], [0, 0, 0], [0, 0, 12.0]])
    m = metrics_from_arrays(t, np.zeros((5, 3)), u, "ok", None, u_max=12.0)
    assert m.total_variation == 12 + 3 + 15 + 12 and m.tv_per_second == pytest.approx(42 / 2.0)
    assert m.saturation_fraction == pytest.approx(3 / 5)
    assert metrics_from_arrays(t, np.zeros((5, 3)), u, "ok", None).saturation_fraction is None
    assert metrics_from_arrays(t[:1], np.zeros((1, 3)), u[:1], "ok", None).tv_per_second is None


@pytest.mark.parametrize("output_dt", [0.01, 0.001])
def test_streaming_metrics_match_the_arrays(output_dt):
    """The batch's compiled accumulator against metrics_from_arrays on the same rows (1e-12: summation order),
    with saturation on, and metrics_dt = sample_time against a simulate() recorded at every sample."""
    robot = paper_robot()
    kw = dict(mode="sampled", u_max=3.0, noise_std=(1e-3, 1e-2), velocity_filter={"kind": "alpha_beta",
                                                                                 "cutoff": 5.0})
    single = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 3.0, output_dt=output_dt,
                      rng=np.random.default_rng(11), **kw)
    batch = simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 3.0, n_runs=1,
                           seed=[11], output_dt=0.5 if output_dt == T else output_dt,
                           metrics_dt=output_dt if output_dt == T else None, **kw)
    a, b = single.metrics(), batch[0].metrics
    assert 0.0 < a.saturation_fraction < 1.0
    for key in ("total_variation", "tv_per_second", "saturation_fraction", "control_energy", "max_abs_voltage",
                "final_error"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=1e-12, err_msg=key)


def test_metrics_dt_is_refused_where_it_cannot_apply():
    robot = paper_robot()
    with pytest.raises(ValueError, match="metrics_dt needs mode='sampled'"):
        simulate_batch(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.1, n_runs=1,
                       mode="continuous", metrics_dt=0.01)
    with pytest.raises(ValueError, match="needs the compiled batch loop"):
        simulate_batch(robot, paper_controller(), lambda t: paper_reference()(t), PAPER_INITIAL_STATE, 0.1,
                       n_runs=1, metrics_dt=0.001)


def test_scenario_velocity_filter_and_summary(tmp_path):
    from omniadapt.cli.main import main

    sc = parse_scenario({"simulation": {"mode": "sampled", "velocity_filter": {"kind": "lowpass", "cutoff": 8.0}}})
    assert sc.options["velocity_filter"] == {"kind": "lowpass", "cutoff": 8.0}
    with pytest.raises(ScenarioError, match=r"\[simulation.velocity_filter\] unknown key 'order'"):
        parse_scenario({"simulation": {"velocity_filter": {"kind": "lowpass", "cutoff": 8.0, "order": 2}}})
    with pytest.raises(ScenarioError, match="cutoff = 'x': must be a number"):
        parse_scenario({"simulation": {"velocity_filter": {"kind": "lowpass", "cutoff": "x"}}})
    with pytest.raises(ScenarioError, match="must be a table"):
        parse_scenario({"simulation": {"velocity_filter": "lowpass"}})
    path = tmp_path / "s.toml"
    path.write_text('[controller]\nkind = "proposed"\nsigma = 0.01\n[simulation]\nt_final = 1.0\nmode = "sampled"\n'
                    'u_max = 5.0\nvelocity_filter = { kind = "alpha_beta", cutoff = 5.0 }\n')
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 0
    summary = json.loads(Path(tmp_path / "o" / "summary.json").read_text())
    assert summary["options"]["velocity_filter"] == {"kind": "alpha_beta", "cutoff": 5.0}
    assert summary["result"]["tv_per_second"] > 0 and 0.0 <= summary["result"]["saturation_fraction"] <= 1.0
