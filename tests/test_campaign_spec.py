"""Campaign files: parsing, every distribution, every design, every error (no simulation runs here)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from omniadapt.campaign import CampaignError, parse_campaign
from omniadapt.campaign.build import RunBuilder
from omniadapt.campaign.distributions import LogUniform, Normal, Uniform
from omniadapt.campaign.spec import noise_seed, noise_seeds
from omniadapt.cli.main import main

BASE = {"controllers": ["proposed", "oracle"], "runs": 8, "seed": 5,
        "simulation": {"t_final": 1.0, "mode": "sampled"}}


def campaign(**changes):
    data = {**BASE, **changes}
    return parse_campaign({k: v for k, v in data.items() if v is not None})


def one(dist: dict, runs: int = 4000, method: str = "random", key: str = "m"):
    """Values of one uncertain parameter over a design."""
    c = campaign(runs=runs, sampling={"method": method}, uncertain={key: dist})
    return c.design()[:, 0]


# ------------------------------------------------------------------------------------------------ distributions

# KS tests at a fixed seed: the statistic must stay below the 0.1 % critical value (deterministic with the seed;
# a wrong transform, e.g. linear for log-uniform, gives a statistic of 0.1-0.5, far above it).
KS_CRIT = 1.95 / math.sqrt(4000)


def test_uniform_matches_its_cdf():
    v = one({"dist": "uniform", "low": 5.0, "high": 11.0})
    assert v.min() >= 5.0 and v.max() <= 11.0
    assert stats.kstest(v, stats.uniform(5.0, 6.0).cdf).statistic < KS_CRIT


def test_loguniform_is_uniform_in_log():
    v = one({"dist": "loguniform", "low": 0.04, "high": 0.16})
    assert v.min() >= 0.04 and v.max() <= 0.16
    assert stats.kstest(np.log(v), stats.uniform(np.log(0.04), np.log(4.0)).cdf).statistic < KS_CRIT


def test_truncated_normal_stays_in_bounds_and_matches_truncnorm():
    v = one({"dist": "normal", "mean": 8.0, "std": 2.0, "low": 6.0, "high": 13.0})
    assert v.min() >= 6.0 and v.max() <= 13.0
    ref = stats.truncnorm((6.0 - 8.0) / 2.0, (13.0 - 8.0) / 2.0, loc=8.0, scale=2.0)
    assert stats.kstest(v, ref.cdf).statistic < KS_CRIT
    # Independent check of the mean: mu + sigma (phi(a) - phi(b)) / (Phi(b) - Phi(a)).
    a, b = -1.0, 2.5
    mean = 8.0 + 2.0 * (stats.norm.pdf(a) - stats.norm.pdf(b)) / (stats.norm.cdf(b) - stats.norm.cdf(a))
    assert abs(v.mean() - mean) < 4 * v.std() / math.sqrt(len(v))


def test_untruncated_normal_and_one_sided_truncation():
    v = one({"dist": "normal", "mean": 0.0, "std": 0.5}, key="phi")
    assert np.all(np.isfinite(v))
    assert stats.kstest(v, stats.norm(0.0, 0.5).cdf).statistic < KS_CRIT
    w = one({"dist": "normal", "mean": 0.1, "std": 0.1, "low": 0.0}, key="d")
    assert w.min() >= 0.0


def test_choice_is_equally_likely():
    v = one({"dist": "choice", "values": [5.0, 8.0, 11.0]}, runs=3000)
    counts = [np.sum(v == x) for x in (5.0, 8.0, 11.0)]
    assert sum(counts) == 3000
    assert stats.chisquare(counts).pvalue > 1e-3


def test_grid_is_the_full_product_in_order():
    c = campaign(sampling={"method": "grid"}, runs=None,
                 uncertain={"m": {"values": [5.0, 8.0]}, "d": {"values": [0.0, 0.1, 0.2]}})
    assert c.runs == 6
    assert c.design().tolist() == [[5.0, 0.0], [5.0, 0.1], [5.0, 0.2], [8.0, 0.0], [8.0, 0.1], [8.0, 0.2]]


def test_lhs_puts_one_point_in_every_stratum():
    v = one({"dist": "uniform", "low": 0.0, "high": 1.0}, runs=50, method="lhs", key="phi")
    assert sorted(np.floor(v * 50).astype(int).tolist()) == list(range(50))


def test_sobol_is_balanced_at_a_power_of_two():
    v = one({"dist": "uniform", "low": 0.0, "high": 1.0}, runs=64, method="sobol", key="phi")
    assert sorted(np.floor(v * 64).astype(int).tolist()) == list(range(64))


def test_design_depends_on_the_seed_alone():
    u = {"m": {"dist": "uniform", "low": 5.0, "high": 11.0}, "d": {"dist": "uniform", "low": 0.0, "high": 0.3}}
    for method in ("random", "sobol", "lhs"):
        a = campaign(uncertain=u, sampling={"method": method}).design()
        b = campaign(uncertain=u, sampling={"method": method}).design()
        c = campaign(uncertain=u, sampling={"method": method}, seed=6).design()
        assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert noise_seed(5, 3) == noise_seed(5, 3) != noise_seed(5, 4)
    assert 0 <= noise_seed(5, 3) < 2 ** 63


@settings(max_examples=60, deadline=None)
@given(seed=st.one_of(st.integers(0, 2 ** 32 + 5), st.integers(0, 2 ** 200)),
       draws=st.lists(st.integers(0, 10 ** 7), min_size=32, max_size=80))  # 32+: the vectorised path
def test_vectorised_noise_seeds_are_seed_sequences(seed, draws):
    # noise_seeds reproduces SeedSequence's hashing in NumPy; noise_seed calls SeedSequence itself
    got = noise_seeds(seed, draws)
    assert got.dtype == np.int64 and got.tolist() == [noise_seed(seed, d) for d in draws]


def test_quantiles_are_scipys_frozen_distributions_bit_for_bit():
    # the design calls SciPy's ppf unfrozen, or writes out its formula: the same bits as the frozen objects
    u = np.concatenate([[0.0, 1.0, 2.0 ** -53, 1.0 - 2.0 ** -53], np.random.default_rng(3).random(500)])
    cases = [(Uniform(5.0, 11.0), stats.uniform(loc=5.0, scale=6.0)),
             (LogUniform(0.04, 0.16), stats.loguniform(0.04, 0.16)),
             (Normal(8.0, 2.0), stats.norm(loc=8.0, scale=2.0)),
             (Normal(8.0, 2.0, 6.0, 13.0), stats.truncnorm(-1.0, 2.5, loc=8.0, scale=2.0))]
    for dist, frozen in cases:
        q = np.clip(u, 2.0 ** -53, 1.0 - 2.0 ** -53) if isinstance(dist, Normal) else u  # finite at 0 and 1
        assert np.array_equal(dist.ppf(u), frozen.ppf(q)), dist


# ----------------------------------------------------------------------------------------------- what it sets


def test_every_parameter_lands_where_it_should():
    c = campaign(
        controllers=["proposed", "certainty_equivalence"],
        simulation={"t_final": 1.0, "mode": "sampled", "noise_std": [0.001, 0.01]},
        uncertain={
            "a": {"dist": "loguniform", "low": [0.04, 0.08, 0.12], "high": [0.16, 0.32, 0.48]},
            "b": {"dist": "uniform", "low": 0.05, "high": 0.3, "shared": True},
            "x0": [{"dist": "uniform", "low": 0.0, "high": 0.5}, 0.25, 0.1, 0.0, 0.1, 0.2],
            "noise_std": [{"dist": "uniform", "low": 0.0, "high": 0.002}, 0.02],
            "sample_time": {"dist": "choice", "values": [0.001, 0.002]},
            "u_max": {"dist": "uniform", "low": 10.0, "high": 24.0},
            "proposed": {"k_s": {"dist": "uniform", "low": 1.0, "high": 4.0}},
        })
    assert c.parameter_names == ("a_1", "a_2", "a_3", "b", "x0_x", "noise_std_xi", "sample_time", "u_max",
                                 "proposed.k_s")
    row = dict(zip(c.parameter_names, c.design()[3], strict=True))
    builder = RunBuilder(c)
    spec = builder.build(row, "proposed", 99)
    p = spec.robot.physics
    assert p.a == (row["a_1"], row["a_2"], row["a_3"]) and 0.12 <= p.a[2] <= 0.48
    assert p.b == (row["b"],) * 3
    assert spec.x0.tolist() == [row["x0_x"], 0.25, 0.1, 0.0, 0.1, 0.2]
    assert spec.options["noise_std"] == (row["noise_std_xi"], 0.02)
    assert spec.options["sample_time"] == row["sample_time"] and spec.options["u_max"] == row["u_max"]
    assert spec.controller.gains.k_s == row["proposed.k_s"]
    assert spec.seed == 99
    other = builder.build(row, "certainty_equivalence", 99)
    assert other.controller.gains.k_s == 2.0  # a gain of the proposed law leaves the others alone
    assert other.group != spec.group


def test_the_builders_caches_never_serve_one_draw_the_objects_of_another():
    """build() caches robots, controllers and simulation options by the sampled values each depends on: a cached
    builder, asked for draws and controllers in any order, gives what a fresh builder (no cache) gives."""
    c = campaign(
        controllers=["proposed", "oracle", "certainty_equivalence"],
        simulation={"t_final": 1.0, "mode": "sampled", "noise_std": [0.001, 0.01]},
        uncertain={"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                   "b": {"dist": "uniform", "low": 0.05, "high": 0.3, "shared": True},
                   "x0": [{"dist": "uniform", "low": 0.0, "high": 0.5}, 0.25, 0.1, 0.0, 0.1, 0.2],
                   "sample_time": {"dist": "choice", "values": [0.001, 0.002]},
                   "proposed": {"k_s": {"dist": "uniform", "low": 1.0, "high": 4.0}},
                   "oracle": {"k_s": {"dist": "uniform", "low": 1.0, "high": 4.0}}})
    rows = [dict(zip(c.parameter_names, r, strict=True)) for r in c.design()[:4]]
    cached = RunBuilder(c)
    order = [(d, ctrl) for ctrl in c.controllers for d in (2, 0, 3, 1)] + [(0, "oracle"), (3, "proposed")]
    for d, ctrl in order:
        got, want = cached.build(rows[d], ctrl, d), RunBuilder(c).build(rows[d], ctrl, d)
        assert got.robot.physics == want.robot.physics
        assert got.x0.tolist() == want.x0.tolist() and got.options == want.options and got.group == want.group
        assert type(got.controller) is type(want.controller)
        if ctrl == "oracle":
            assert got.controller.true_robot.physics == want.robot.physics
            assert got.controller.k_s == rows[d]["oracle.k_s"]
        else:
            assert got.controller.gains == want.controller.gains
    assert cached.build(rows[0], "proposed", 0).controller.gains.k_s == rows[0]["proposed.k_s"]
    reused, one = dict(rows[1]), RunBuilder(c)  # one dict, changed in place between calls with the same seed
    for d in (1, 2):
        reused.update(rows[d])
        got, want = one.build(reused, "proposed", 7), RunBuilder(c).build(rows[d], "proposed", 7)
        assert got.options == want.options and got.x0.tolist() == want.x0.tolist()


def test_controller_overrides_and_oracle_reads_the_true_robot():
    c = campaign(controller={"proposed": {"eps": 0.2}}, uncertain={"m": {"dist": "uniform", "low": 5, "high": 6}})
    row = dict(zip(c.parameter_names, c.design()[0], strict=True))
    b = RunBuilder(c)
    assert b.build(row, "proposed", 0).controller.gains.eps == 0.2
    assert b.build(row, "oracle", 0).controller.true_robot.physics.m == row["m"]


def test_hash_ignores_layout_and_follows_content():
    a = campaign(uncertain={"m": {"dist": "uniform", "low": 5.0, "high": 11.0}})
    b = parse_campaign({"seed": 5, "runs": 8, "uncertain": {"m": {"high": 11.0, "low": 5.0, "dist": "uniform"}},
                        "simulation": {"mode": "sampled", "t_final": 1.0}, "controllers": ["proposed", "oracle"]})
    assert a.hash == b.hash
    assert campaign(runs=9).hash != campaign().hash
    assert campaign(sampling={"method": "random"}).hash == campaign().hash  # the default, filled in


# ------------------------------------------------------------------------------------------------------ errors

U = {"dist": "uniform", "low": 1.0, "high": 2.0}
ERRORS = [
    # (changes to BASE, words the one-line message must contain)
    (dict(colour=1), ["unknown section or key 'colour'", "accepted"]),
    (dict(controllers=None), ["controllers: missing"]),
    (dict(controllers=[]), ["controllers = []", "non-empty"]),
    (dict(controllers=["proposed", "lqr"]), ["'lqr'", "accepted", "oracle"]),
    (dict(controllers=["pid", "pid"]), ["once"]),
    (dict(runs=0), ["runs = 0", ">= 1"]),
    (dict(runs=2.5), ["runs = 2.5", "whole number"]),
    (dict(runs=10 ** 9), ["runs = 1000000000", "10,000,000"]),
    (dict(runs=None), ["runs: missing"]),
    (dict(seed=None), ["seed: missing"]),
    (dict(seed=-1), ["seed = -1"]),
    (dict(save_series="some"), ['save_series = "some"', '"worst"']),
    (dict(sampling={"method": "halton"}), ['method = "halton"', '"sobol"']),
    (dict(sampling={"n": 3}), ["[sampling] unknown key 'n'"]),
    (dict(robot={"m": -1.0, "preset": "paper"}), ["[robot]", "m"]),
    (dict(controller={"pid": {"kp": 1.0}}), ["[controller.pid]", "not in controllers"]),
    (dict(controller={"proposed": {"k_s": -1.0}}), ["[controller.proposed]", "k_s"]),
    (dict(controller={"proposed": {"zeta": 1.0}}), ["[controller.proposed]", "unknown key 'zeta'"]),
    (dict(controller={"proposed": {"kind": "pid"}}), ["[controller.proposed] kind", "table's name"]),
    (dict(reference={"kind": "square"}), ["[reference] kind = 'square'"]),
    (dict(simulation={"seed": 3}), ["[simulation] seed", "top-level seed"]),
    (dict(simulation={"backend": "numpy"}), ["[simulation] backend", "numba"]),
    (dict(simulation={"method": "LSODA"}), ["[simulation] method", "RK45"]),
    (dict(simulation={"t_final": -1.0}), ["[simulation] t_final", "> 0"]),
    (dict(simulation={"mode": "sampled", "sample_time": 0.0}), ["[simulation] sample_time"]),
    (dict(uncertain={"r": U}), ["[uncertain] r", "geometry"]),
    (dict(uncertain={"mass": U}), ["[uncertain] mass", "unknown parameter", "accepted"]),
    (dict(uncertain={"m": 3.0}), ["[uncertain] m = 3.0", "distribution table"]),
    (dict(uncertain={"m": {"dist": "gauss"}}), ['dist = "gauss"', "accepted", '"loguniform"']),
    (dict(uncertain={"m": {"low": 1.0}}), ["[uncertain] m", "needs dist"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": 2.0}}), ["needs high"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": 2.0, "high": 1.0}}), ["low < high"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": 1.0, "high": 2.0, "mean": 1.5}}), ["unknown key 'mean'"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": "1", "high": 2.0}}), ['low = "1"', "finite number"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": 1.0, "high": math.inf}}), ["high = inf", "finite"]),
    (dict(uncertain={"m": {"dist": "loguniform", "low": 0.0, "high": 2.0}}), ["0 < low < high"]),
    (dict(uncertain={"m": {"dist": "normal", "mean": 8.0, "std": 0.0}}), ["std must be > 0"]),
    (dict(uncertain={"m": {"dist": "normal", "mean": 8.0, "std": 1.0}}), ["m must be > 0", "bound it"]),
    (dict(uncertain={"m": {"dist": "normal", "mean": 8.0, "std": 1.0, "low": 50.0}}), ["probability"]),
    (dict(uncertain={"m": {"dist": "choice", "values": []}}), ["values must be a non-empty list"]),
    (dict(uncertain={"m": {"dist": "uniform", "low": -1.0, "high": 2.0}}), ["m must be > 0"]),
    (dict(uncertain={"d": {"dist": "uniform", "low": -0.1, "high": 0.2}}), ["d must be >= 0"]),
    (dict(uncertain={"a": {"dist": "uniform", "low": -0.1, "high": 0.2}}), ["a_1 must be nonzero"]),
    (dict(uncertain={"a": {"dist": "uniform", "low": [0.1, 0.1], "high": 0.3}}), ["low has 2 entries", "3"]),
    (dict(uncertain={"a": [U, U]}), ["give 3 entries"]),
    (dict(uncertain={"a": {**U, "shared": "yes"}}), ["shared must be true or false"]),
    (dict(uncertain={"a": {"dist": "uniform", "low": [0.1, 0.1, 0.1], "high": 0.3, "shared": True}}),
     ["shared = true draws one value", "low must be a number"]),
    (dict(uncertain={"m": {**U, "shared": True}}), ["unknown key 'shared'"]),
    (dict(uncertain={"x0": {**U, "shared": True}}), ["shared is accepted for a and b only"]),
    (dict(uncertain={"x0": [U, 0.3, 0.1, 0.0, 0.1, math.nan]}), ["x0[5]", "finite"]),
    (dict(uncertain={"noise_std": {"dist": "uniform", "low": -1.0, "high": 1.0}}), ["noise_std_xi must be >= 0"]),
    (dict(simulation={"t_final": 1.0}, uncertain={"sample_time": U}), ["sample_time", 'mode = "sampled"']),
    (dict(uncertain={"sample_time": {"dist": "uniform", "low": 0.001, "high": 2.0}}), ["beyond t_final"]),
    (dict(uncertain={"u_max": {"dist": "uniform", "low": 0.0, "high": 2.0}}), ["u_max must be > 0"]),
    (dict(uncertain={"proposed": {"zeta": U}}), ["proposed.zeta", "not a gain", "accepted"]),
    (dict(uncertain={"proposed": 3}), ["[uncertain] proposed", "table of gains"]),
    (dict(uncertain={"pid": {"kp": U}}), ["[uncertain] pid", "not in controllers"]),
    (dict(uncertain={"proposed": {"k_s": {"dist": "uniform", "low": -1.0, "high": 2.0}}}),
     ["proposed.k_s", "cannot be built", "k_s"]),
    (dict(uncertain={"m": {"values": [5.0, 6.0]}}), ["grid axis", "choice"]),
    (dict(sampling={"method": "grid"}, runs=None, uncertain={"m": U}), ['method = "grid"', "values = [...]"]),
    (dict(sampling={"method": "grid"}, runs=3, uncertain={"m": {"values": [5.0, 6.0]}}),
     ["runs = 3", "2 points"]),
]


@pytest.mark.parametrize("changes, words", ERRORS, ids=[str(i) for i in range(len(ERRORS))])
def test_every_bad_campaign_exits_2_with_one_line(changes, words, tmp_path, capsys):
    data = {k: v for k, v in {**BASE, **changes}.items() if v is not None}
    with pytest.raises(CampaignError) as info:
        parse_campaign(data)
    msg = str(info.value)
    for w in words:
        assert w in msg, msg
    path = tmp_path / "c.toml"
    text = tomli_w.dumps(data) if not any(_has_special(v) for v in data.values()) else None
    if text is None:  # TOML writers refuse NaN/inf in some shapes: the API path above covers those
        return
    path.write_text(text)
    assert main(["campaign", "run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("omniadapt: error:"), err
    assert not (tmp_path / "out").exists()


def _has_special(v) -> bool:
    if isinstance(v, float):
        return not math.isfinite(v)
    if isinstance(v, dict):
        return any(_has_special(x) for x in v.values())
    if isinstance(v, list):
        return any(_has_special(x) for x in v)
    return False


def test_file_level_errors(tmp_path, capsys):
    assert main(["campaign", "run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("runs = = 3\n")
    assert main(["campaign", "run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    good = tmp_path / "good.toml"
    good.write_text(tomli_w.dumps(BASE))
    assert main(["campaign", "run", str(good), "--out", str(tmp_path / "o"), "--chunk", "0"]) == 2
    assert "--chunk 0" in capsys.readouterr().err
    assert main(["campaign", "run", str(good), "--out", str(tmp_path / "o"), "--executor", "slurm"]) == 2
    assert "executor = 'slurm'" in capsys.readouterr().err
    assert main(["campaign", "report", str(tmp_path / "nothing")]) == 2
    assert "no campaign store" in capsys.readouterr().err


CAMPAIGN_EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples" / "campaigns").glob("*.toml"))


@pytest.mark.parametrize("path", CAMPAIGN_EXAMPLES, ids=lambda p: p.name)
def test_every_campaign_example_is_valid_and_builds(path):
    """Each file of examples/campaigns/ parses, and its first draw builds for every controller (the parser
    already builds each parameter's range ends): the README's commands start from valid files."""
    from omniadapt.campaign import load_campaign

    campaign = load_campaign(path)
    assert campaign.runs >= 1 and campaign.normalized["description"]
    builder = RunBuilder(campaign)
    first = dict(zip(campaign.parameter_names, campaign.design()[0], strict=True))
    for ctrl in campaign.controllers:
        spec = builder.build(first, ctrl, campaign.noise_seed(0))
        assert spec.t_final > 0.0


def test_campaign_examples_exist():
    assert len(CAMPAIGN_EXAMPLES) >= 3  # the motor/CoM study, the sample-time grid, MuJoCo friction


def test_a_range_that_breaks_the_run_budget_is_refused_before_any_run():
    """sample_time down to 1e-12 s would need 1e12 samples for a 1-s run: refused at parse time, naming the
    parameter and the budget, not stored later as "error" rows under a success headline."""
    data = {"controllers": ["proposed"], "runs": 4, "seed": 1, "simulation": {"t_final": 1.0, "mode": "sampled"},
            "uncertain": {"sample_time": {"dist": "choice", "values": [1e-12, 1e-3]}}}
    with pytest.raises(CampaignError, match=r"sample_time = 1e-12 .*beyond the budget plant_steps"):
        parse_campaign(data)


# A value of any TOML type, including ones no distribution key takes.
_ANY = st.recursive(st.one_of(st.booleans(), st.integers(-10 ** 20, 10 ** 20), st.floats(allow_nan=True),
                              st.text(max_size=8), st.sampled_from(["uniform", "loguniform", "normal", "choice"])),
                    lambda inner: st.one_of(st.lists(inner, max_size=4),
                                            st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                    max_leaves=6)
_TABLE = st.dictionaries(st.sampled_from(["dist", "low", "high", "mean", "std", "values", "shared", "bogus"]), _ANY,
                         max_size=5)


@given(key=st.sampled_from(["m", "d", "phi", "a", "b", "x0", "noise_std", "sample_time", "u_max", "proposed"]),
       table=st.one_of(_TABLE, st.lists(st.one_of(_TABLE, _ANY), max_size=7), _ANY))
def test_every_malformed_distribution_table_is_one_line(key, table):
    """Any [uncertain] entry, well-formed or not: a campaign, or a CampaignError of one line naming the entry
    (never another exception: a list as dist was a TypeError)."""
    if key == "proposed":
        table = {"k_s": table}
    try:
        parse_campaign({"controllers": ["proposed"], "runs": 2, "seed": 1,
                        "simulation": {"t_final": 0.1, "mode": "sampled"}, "uncertain": {key: table}})
    except CampaignError as exc:
        assert "\n" not in str(exc) and "[uncertain]" in str(exc), str(exc)


def test_a_list_as_dist_is_one_line():
    with pytest.raises(CampaignError, match=r'^\[uncertain\] m = \{dist = \["uniform"\], low = 1, high = 2\}: dist = '
                                            r'\["uniform"\] is not known; accepted: "uniform"'):
        parse_campaign({"controllers": ["proposed"], "runs": 2, "seed": 1,
                        "uncertain": {"m": {"dist": ["uniform"], "low": 1, "high": 2}}})


def test_a_campaigns_whole_work_is_bounded_before_it_runs():
    """10,000,000 draws x 5 controllers x 60 s at 1 kHz: refused, naming the bound and how to raise it; the
    [budget] table raises it (and is not part of the hash: it changes no result)."""
    five = ["proposed", "pure_adaptive", "certainty_equivalence", "oracle", "pid"]
    big = {"controllers": five, "runs": 10_000_000, "seed": 1, "simulation": {"t_final": 60.0, "mode": "sampled"}}
    with pytest.raises(CampaignError, match=r"10,000,000 draws x 5 controllers x 6e\+04 plant steps each: needs "
                                            r"3e\+12 plant steps, beyond the campaign budget samples = 1e\+11; .*"
                                            r"raise it with \[budget\] samples = \.\.\. in the campaign file"):
        parse_campaign(big)
    many = {**big, "runs": 1_000_000, "simulation": {"t_final": 0.01, "mode": "sampled"}}  # little work, many rows
    with pytest.raises(CampaignError, match=r"1,000,000 draws x 5 controllers: needs .* bytes, beyond the campaign "
                                            r"budget memory = 2e\+09"):
        parse_campaign(many)
    small = {**big, "runs": 100}
    raised = parse_campaign({**small, "budget": {"samples": 1e12}})
    assert raised.budget.samples == 1e12 and raised.hash == parse_campaign(small).hash
    with pytest.raises(CampaignError, match=r"\[budget\] samples = -1: must be a positive number"):
        parse_campaign({**small, "budget": {"samples": -1}})
    with pytest.raises(CampaignError, match=r"\[budget\] unknown key 'time'; accepted: samples, memory"):
        parse_campaign({**small, "budget": {"time": 1}})
