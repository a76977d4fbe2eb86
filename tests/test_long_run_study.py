"""robust_controller()'s choices are what the long-horizon study's rules pick (studies/long_run.json, written by
studies/long_run.py, ~3-8 min), the cheap part of the study still computes what was committed, and the issue's
acceptance, strictly: (B) on Section IV and (A) on the 12,000-s reproducer with and without noise."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    paper_controller,
    paper_reference,
    paper_robot,
    robust_controller,
    simulate,
    simulate_batch,
)
from omniadapt.analysis import long_run
from omniadapt.controllers import paper
from omniadapt.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
STUDY = json.loads((ROOT / "studies" / "long_run.json").read_text())


def _preset_spec() -> dict:
    return {"U": paper.ROBUST_THETA_UNCERTAINTY, "A": paper.ROBUST_A_FACTOR, "floor": paper.ROBUST_A_FLOOR,
            "deadzone": paper.ROBUST_DEADZONE, "sigma": paper.ROBUST_SIGMA}


def test_robust_preset_follows_the_committed_study():
    assert STUDY["strict"]
    paper4 = STUDY["paper_section4"]
    U = long_run.choose_theta_box(STUDY["theta_table"], paper4)
    assert U == paper.ROBUST_THETA_UNCERTAINTY
    # Rule 2 from the committed tables: the floors each family would try, and the choice.
    for entry in STUDY["evaluated"]:
        fam = {k: entry["spec"][k] for k in ("U", "A", "deadzone", "sigma")}
        assert entry["tried"] == long_run.family_floors(STUDY["family_table"], fam)[:len(entry["tried"])]
        rows = [r for r in STUDY["rows"] if r["name"] == entry["name"]]
        assert entry["meets_A"] == long_run.meets_long_run(rows)
    best = long_run.choose_preset(STUDY["evaluated"], STUDY["rows"])
    assert best["spec"] == STUDY["preset"] == _preset_spec()
    assert long_run.controller(**best["spec"]) == robust_controller()
    # The floor is the largest on the grid with which the family passes (B) (here (A) held at the first try).
    assert best["tried"] == [paper.ROBUST_A_FLOOR]
    assert paper.ROBUST_A_FLOOR == max(long_run.family_floors(STUDY["family_table"], best["spec"]))
    # The rules are not vacuous: the paper law diverges; the previous preset (floor a_hat0 / 3, sigma 0.01) is ok
    # and in its boxes, but fails (B) and, by +3e-7 of its mean, the strict slope without noise; no dead-zone
    # family passes (B); and without the theta box theta_hat has no box.
    rows = {(r["name"], r["noise"]): r for r in STUDY["rows"]}
    assert rows[("paper", True)]["status"] == rows[("paper", False)]["status"] == "diverged"
    prev = long_run.name(long_run.PREVIOUS_PRESET)
    assert all(rows[(prev, n)]["status"] == "ok" and rows[(prev, n)]["in_bounds"] for n in (True, False))
    assert 0.0 < rows[(prev, False)]["theta_rise"] < 1e-6
    assert not long_run.passes_section4(STUDY["section4"][prev], paper4)
    assert STUDY["section4"][prev]["max_abs_voltage"] > paper4["max_abs_voltage"]
    assert not any(r["passes"] for r in STUDY["family_table"] if r["deadzone"])
    assert any(e["meets_A"] and e["spec"]["U"] is None for e in STUDY["evaluated"])
    md = (ROOT / "studies" / "LONG_RUN.md").read_text()
    assert f"**Chosen, meeting every line of (A) and (B) strictly:** `{long_run.name(_preset_spec())}`" in md


def test_the_section4_tables_still_compute_the_committed_ones():
    """Rule 1 and the preset's family of rule 2 rerun (continuous, 60 s, compiled): the committed study is current.
    Why the floor and the leakage are what they are: with sigma = 0.1 the peak falls with the floor and passes (B)
    from 1e-3 down; with the previous sigma = 0.01 no floor passes; and below 1e-6 the floor no longer changes the
    run (the smooth projection's band, a fraction of the box width, acts before a_hat reaches it)."""
    paper4 = long_run.section4()
    assert paper4["final_error"] == pytest.approx(STUDY["paper_section4"]["final_error"], rel=1e-9)
    assert paper4["max_abs_voltage"] == pytest.approx(STUDY["paper_section4"]["max_abs_voltage"], rel=1e-9)
    table = long_run.theta_table()
    for now, then in zip(table, STUDY["theta_table"], strict=True):
        assert now["max_abs_voltage"] == pytest.approx(then["max_abs_voltage"], rel=1e-9)
    assert long_run.choose_theta_box(table, paper4) == paper.ROBUST_THETA_UNCERTAINTY
    spec = _preset_spec()
    committed = {(r["sigma"], r["floor"]): r for r in STUDY["family_table"]
                 if (r["U"], r["A"], r["deadzone"]) == (spec["U"], spec["A"], spec["deadzone"])}
    for sigma in (paper.ROBUST_SIGMA, 0.01):
        rows = [{**long_run.section4(**{**spec, "sigma": sigma, "floor": f}), "floor": f}
                for f in long_run.A_FLOOR_GRID]
        for r in rows:
            assert r["max_abs_voltage"] == pytest.approx(committed[(sigma, r["floor"])]["max_abs_voltage"], rel=1e-9)
        peaks = [r["max_abs_voltage"] for r in rows]
        assert all(a >= b for a, b in itertools.pairwise(peaks))  # the grid's floors decrease
        passing = [r["floor"] for r in rows if long_run.passes_section4(r, paper4)]
        if sigma == paper.ROBUST_SIGMA:
            assert max(passing) == paper.ROBUST_A_FLOOR
        else:
            assert passing == []
        tiny = [r for r in rows if r["floor"] <= 1e-6]
        assert max(r["max_abs_voltage"] for r in tiny) - min(r["max_abs_voltage"] for r in tiny) < 1e-5
        assert min(r["a_hat_low"] for r in tiny) > 1e-3  # never near the floor: the band holds a_hat_1 up


def test_acceptance_section4():
    """(B), strictly: Section IV, continuous, 60 s: the preset's final error within 2x of the paper law's, and its
    peak voltage no higher (max |u| compared as floats, no tolerance)."""
    a = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 60.0).metrics()
    b = simulate(paper_robot(), robust_controller(), paper_reference(), PAPER_INITIAL_STATE, 60.0).metrics()
    assert a.status == b.status == "ok"
    assert b.final_error <= 2.0 * a.final_error
    assert b.max_abs_voltage <= a.max_abs_voltage


def test_acceptance_long_run_12000_s():
    """(A), strictly: the issue's reproducer (1 kHz, 12,000 s, seed 7) with robust_controller(), with and without
    noise (1e-3, 1e-2): status ok, every recorded theta_hat and a_hat inside its box, and the straight-line fit of
    ||theta_hat|| over the last 6,000 s does not rise. The same numbers as the committed study."""
    ctrl = robust_controller()
    assert ctrl.theta_bounds is not None and ctrl.a_bounds is not None
    committed = {r["noise"]: r for r in STUDY["rows"] if r["name"] == STUDY["preset_name"]}
    for noise in (True, False):
        kw = dict(noise_std=(1e-3, 1e-2), seed=[7]) if noise else {}
        run = simulate_batch(paper_robot(), [ctrl], paper_reference(), PAPER_INITIAL_STATE, 12_000.0,
                             mode="sampled", sample_time=1e-3, output_dt=1.0, keep_results=True, **kw)[0]
        res = run.result
        assert run.status == "ok" and res.t[-1] == 12_000.0
        assert long_run._in_bounds(ctrl, res.theta_hat, res.a_hat) is True
        assert np.min(res.a_hat) > 0.0
        rise = long_run.trend(res.t, np.linalg.norm(res.theta_hat, axis=1), 12_000.0, 6_000.0)
        assert rise <= 0.0
        assert rise == pytest.approx(committed[noise]["theta_rise"], rel=1e-6)


def test_acceptance_long_run_on_a_test_horizon():
    """The issue's reproducer (1 kHz, noise (1e-3, 1e-2), seed 7), shortened to 1,500 s to fit a test (the
    12,000-s version, with and without noise, is in LONG_RUN.md): the preset is ok, every estimate stays in its
    box, and ||theta_hat|| does not trend upwards over the second half, while the paper law's already rises by
    a quarter there."""
    horizon = 1_500.0
    ctrls = [paper_controller(), robust_controller()]
    batch = simulate_batch(paper_robot(), ctrls, paper_reference(), PAPER_INITIAL_STATE, horizon, output_dt=1.0,
                           noise_std=(1e-3, 1e-2), seed=[7, 7], keep_results=True)
    rises = []
    for run in batch.runs:
        res = run.result
        rises.append(long_run.trend(res.t, np.linalg.norm(res.theta_hat, axis=1), horizon, horizon / 2))
    assert batch[1].status == "ok"
    assert long_run._in_bounds(ctrls[1], batch[1].result.theta_hat, batch[1].result.a_hat)
    assert rises[1] <= 0.01  # still settling at 1,500 s; the strict slope <= 0 is the 12,000-s test above
    assert rises[0] > 0.25


def test_acceptance_figure_eight():
    """The noisy saturated figure-eight: with the preset and the velocity filter alone, 5.0x less total variation
    (the 10x target is not reached); with this scenario's own eps and Gamma_theta (rule 4,
    examples/figure_eight_robust.toml) >= 10x less at a final error within 2x of today's."""
    today = simulate(**load_scenario(ROOT / "examples" / "figure_eight_saturated_noisy.toml").simulate_args())
    tuned_sc = load_scenario(ROOT / "examples" / "figure_eight_robust.toml")
    tun = STUDY["tuning"]
    assert tuned_sc.controller == robust_controller(eps=tun["eps"], Gamma_theta=np.full(7, tun["Gamma_theta"]))
    assert tuned_sc.options["velocity_filter"] == STUDY["filter"]["velocity_filter"]
    tuned = simulate(**tuned_sc.simulate_args())
    a, b = today.metrics(), tuned.metrics()
    assert b.total_variation * 10 <= a.total_variation and b.final_error <= 2.0 * a.final_error
    assert b.total_variation == pytest.approx(tun["total_variation"], rel=1e-9)
