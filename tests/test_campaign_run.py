"""Campaigns that run: chunk-independence, replay bit for bit, resume, the executor seam, exports, the report."""

from __future__ import annotations

import base64
import io
import json
import math
import pickle
import re
import shutil
import sqlite3
import subprocess

import numpy as np
import pytest
from scipy import stats

from omniadapt.campaign import (
    CampaignError,
    ChunkJob,
    LocalExecutor,
    error_result,
    open_store,
    parse_campaign,
    replay,
    run_campaign,
    run_chunk,
    write_report,
)
from omniadapt.campaign.build import RunBuilder
from omniadapt.campaign.chunk import run_batch, simulate_run
from omniadapt.campaign.stats import percentiles, prcc, spearman, wilson
from omniadapt.cli.main import main
from omniadapt.scenario import load_scenario
from omniadapt.simulation import simulate

# Certainty equivalence diverges within ~0.3 s when sampled at 20 ms (studies: sample-time grid), so half of
# these draws diverge early; the noise exercises the per-run seeds.
NOISY = {
    "controllers": ["proposed", "certainty_equivalence"],
    "runs": 8, "seed": 11, "save_series": "worst",
    "simulation": {"t_final": 0.6, "mode": "sampled", "noise_std": [0.001, 0.01]},
    "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                  "a": {"dist": "loguniform", "low": 0.06, "high": 0.3, "shared": True},
                  "sample_time": {"dist": "choice", "values": [0.001, 0.02]}},
}
# No noise: every group runs through simulate_batch itself.
QUIET = {
    "controllers": ["proposed", "oracle", "pid"],
    "runs": 5, "seed": 4, "save_series": "none",
    "simulation": {"t_final": 0.5, "mode": "sampled", "u_max": 12.0},
    "sampling": {"method": "lhs"},
    "uncertain": {"d": {"dist": "uniform", "low": 0.0, "high": 0.3},
                  "phi": {"dist": "uniform", "low": -3.14, "high": 3.14}},
}


def same(a, b) -> bool:
    """Exact equality of stored rows, NaN equal to NaN."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("campaigns")
    noisy = parse_campaign(NOISY)
    out = {"noisy7": run_campaign(noisy, root / "noisy7", chunk=7),
           "noisy64": run_campaign(noisy, root / "noisy64", chunk=64),
           "quiet": run_campaign(parse_campaign(QUIET), root / "quiet", chunk=4)}
    for s in out.values():
        s.close()
    return {k: s.out_dir for k, s in out.items()}


def test_chunk_size_does_not_change_a_single_bit(stores):
    a, b = open_store(stores["noisy7"]).runs(), open_store(stores["noisy64"]).runs()
    assert len(a) == 16 and [(r["draw"], r["controller"]) for r in a] == [(r["draw"], r["controller"]) for r in b]
    assert same(a, b)
    statuses = {r["status"] for r in a}
    assert statuses == {"ok", "diverged"}  # both outcomes present, so the comparison covers both
    assert len({r["noise_seed"] for r in a}) == 8  # one seed per draw, shared by the controllers
    files = sorted(p.name for p in (stores["noisy7"] / "series").iterdir())
    assert files == sorted(p.name for p in (stores["noisy64"] / "series").iterdir())
    for name in files:
        x, y = np.load(stores["noisy7"] / "series" / name), np.load(stores["noisy64"] / "series" / name)
        assert x.files == y.files
        for k in x.files:
            assert np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind == "f"), (name, k)


def test_every_row_replays_bit_for_bit(stores):
    for key in ("noisy7", "quiet"):
        for row in open_store(stores[key]).runs():
            res = replay(stores[key], row["draw"], row["controller"])
            info = res.options["campaign"]
            assert info["metrics_match"], (key, row["draw"], row["controller"], info["differ"])
            assert res.status == row["status"] and res.diverged_at == row["diverged_at"]
            m = res.metrics()  # what a user reads off the replayed result: the stored bits, field by field
            for name in ("final_error", "control_energy", "total_variation", "max_abs_voltage", "settling_time"):
                assert getattr(m, name) == row[name] or (row[name] is None and getattr(m, name) is None), name


def test_simulate_and_the_batch_share_one_loop_bit_for_bit(stores):
    """What replay relies on: simulate on the compiled backend and simulate_batch step the same compiled loop,
    so a run alone (with its own noise seed) and the same run inside a batch of others give the same bits."""
    store = open_store(stores["noisy7"])
    builder = RunBuilder(store.campaign)
    rows = [r for r in store.runs() if r["controller"] == "proposed"]
    specs = [builder.build(r["params"], "proposed", r["noise_seed"]) for r in rows]
    group = [s for s in specs if s.group == specs[0].group]
    assert len(group) >= 2
    batch = run_batch(group, keep_results=True)
    for s, run in zip(group, batch.runs, strict=True):
        alone = simulate_run(s)
        assert run.kernel == "scalar" and run.result.status == alone.status
        for name in ("t", "x", "xc", "u_cmd"):
            assert np.array_equal(getattr(run.result, name), getattr(alone, name)), name


def test_stored_metrics_agree_with_the_numpy_metrics_to_round_off(stores):
    """The batch accumulates metrics in sample order, compute_metrics (the readable reference) pairwise: they
    agree to ~1e-15 relative on the same rows (1e-12 leaves room for sums over ~600 samples)."""
    for row in open_store(stores["quiet"]).runs()[:6]:
        res = replay(stores["quiet"], row["draw"], row["controller"])
        ref = res.metrics()
        for name in ("final_error", "control_energy", "total_variation", "max_abs_voltage"):
            assert math.isclose(getattr(ref, name), row[name], rel_tol=1e-12), name
        assert np.allclose(ref.rms_error, row["rms_error"], rtol=1e-12, atol=0)


def test_replay_cli_writes_a_scenario_that_runs_the_same_bits(stores, tmp_path, capsys):
    store = stores["noisy7"]
    row = next(r for r in open_store(store).runs() if r["status"] == "diverged")
    out = tmp_path / "replayed"
    code = main(["campaign", "replay", str(store), "--draw", str(row["draw"]), "--controller", row["controller"],
                 "--out", str(out)])
    assert code == 3  # a divergence, as `omniadapt simulate` reports it
    assert "reproduced exactly" in capsys.readouterr().out
    for name in ("scenario.toml", "run.csv", "errors.png", "voltages.pdf", "path.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["replay"]["metrics_match"] is True
    sc = load_scenario(out / "scenario.toml")
    alone, replayed = simulate(**sc.simulate_args()), replay(store, row["draw"], row["controller"])
    for name in ("t", "x", "xc", "u_cmd"):  # the scenario file runs the very same bits
        assert np.array_equal(getattr(alone, name), getattr(replayed, name)), name
    assert main(["campaign", "replay", str(store), "--draw", str(row["draw"]), "--controller", row["controller"],
                 "--out", str(out)]) == 2  # an earlier replay is kept unless --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(["campaign", "replay", str(store), "--draw", "99", "--controller", row["controller"],
                 "--out", str(out)]) == 2
    assert "draw 99" in capsys.readouterr().err
    assert main(["campaign", "replay", str(store), "--draw", "0", "--controller", "pid", "--out", str(out)]) == 2


def test_resume_retries_errors_and_refuses_to_mix(stores, tmp_path):
    src = stores["quiet"]
    work = tmp_path / "q"
    shutil.copytree(src, work)
    before = open_store(src).runs()
    con = sqlite3.connect(work / "campaign.sqlite")
    con.execute("UPDATE runs SET status = 'error', final_error = NULL WHERE draw = 2 AND controller = 'oracle'")
    con.commit()
    con.close()
    campaign = parse_campaign(QUIET)
    with pytest.raises(CampaignError, match="exists: add --resume"):
        run_campaign(campaign, work)
    assert open_store(work).count()["error"] == 1  # refused without touching the store
    run_campaign(campaign, work, resume=True, chunk=2).close()
    assert same(open_store(work).runs(), before)
    with pytest.raises(CampaignError, match="differs in: runs"):
        run_campaign(parse_campaign({**QUIET, "runs": 6}), work, resume=True)


def test_cli_refuses_an_existing_store_and_a_different_campaign(stores, tmp_path, capsys):
    import tomli_w

    work = tmp_path / "q"
    shutil.copytree(stores["quiet"], work)
    digest = (work / "campaign.sqlite").read_bytes()
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(QUIET))
    assert main(["campaign", "run", str(path), "--out", str(work)]) == 2
    assert "--resume" in capsys.readouterr().err
    path.write_text(tomli_w.dumps({**QUIET, "seed": 5}))
    assert main(["campaign", "run", str(path), "--out", str(work), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "different campaign" in err and "seed" in err and err.count("\n") == 1
    assert (work / "campaign.sqlite").read_bytes() == digest


def test_run_chunk_contract(stores):
    """The executor seam: picklable jobs and results, rows in the order of the pairs, a failing run is an error
    row (the others still run), the same rows from the function and from LocalExecutor."""
    campaign = parse_campaign(QUIET)
    design = campaign.design()
    params = {d: dict(zip(campaign.parameter_names, design[d], strict=True)) for d in (0, 1)}
    bad = {0: {**params[0], "d": -1.0}, 1: params[1]}  # a value the robot refuses
    pairs = ((1, "pid"), (0, "proposed"), (1, "proposed"))
    job = ChunkJob(campaign=campaign, chunk_id=3, pairs=pairs, params=bad, series="all")
    job = pickle.loads(pickle.dumps(job))
    res = pickle.loads(pickle.dumps(run_chunk(job)))
    assert res.chunk_id == 3 and [(r["draw"], r["controller"]) for r in res.rows] == list(pairs)
    err = res.rows[1]
    assert err["status"] == "error" and "d" in err["message"] and err["final_error"] is None
    assert [r["status"] for r in (res.rows[0], res.rows[2])] == ["ok", "ok"]
    assert set(res.series) == {(1, "pid"), (1, "proposed")} and "t" in res.series[(1, "pid")]
    failed = error_result(job, "KilledWorker: chunk 3 killed 3 workers")
    assert [(r["draw"], r["controller"], r["status"]) for r in failed.rows] == [(d, c, "error") for d, c in pairs]
    assert failed.rows[0]["noise_seed"] == res.rows[0]["noise_seed"] and failed.rows[0]["final_error"] is None
    again = next(LocalExecutor().map([job]))
    assert same([{k: v for k, v in r.items()} for r in again.rows], [dict(r) for r in res.rows])
    stored = {(r["draw"], r["controller"]): r for r in open_store(stores["quiet"]).runs()}
    for r in (res.rows[0], res.rows[2]):  # the same bits as in the campaign's own chunks
        assert same({k: r[k] for k in stored[(1, "pid")] if k != "params"},
                    {k: v for k, v in stored[(r["draw"], r["controller"])].items() if k != "params"})


def test_missing_and_nan_metrics_are_stored_as_null_and_read_as_none(tmp_path):
    """The store binds a missing value as NaN (which SQLite stores as NULL): every None and NaN of a row, scalar
    or per axis, reads back as None, and every other value as the same float."""
    from omniadapt.campaign import ChunkResult
    from omniadapt.campaign.store import CampaignStore

    campaign = parse_campaign(QUIET)
    design = campaign.design()
    params = campaign.draw_params([0], design)
    res = run_chunk(ChunkJob(campaign=campaign, chunk_id=0, pairs=((0, "pid"), (0, "oracle")), params=params,
                             series="none"))
    holes = {"diverged_at": None, "rms_error": None, "final_error": math.nan, "settling_time": None,
             "max_error": (math.nan, 0.5, math.nan), "control_energy": math.nan}
    rows = (dict(res.rows[0], **holes), res.rows[1])
    store = CampaignStore.create(tmp_path / "c", campaign)
    store.write_chunk(ChunkResult(chunk_id=0, rows=rows))
    back = {r["controller"]: r for r in store.runs()}
    got = back["pid"]
    assert got["diverged_at"] is None and got["rms_error"] is None and got["final_error"] is None
    assert got["settling_time"] is None and got["control_energy"] is None and got["max_error"] == (None, 0.5, None)
    for name, value in rows[0].items():
        if name not in holes and name != "params":
            assert same(got[name], value), name
    assert same({k: v for k, v in back["oracle"].items() if k != "params"},
                {k: v for k, v in rows[1].items() if k != "params"})
    store.close()


def test_dataframe_and_xarray(stores):
    store = open_store(stores["quiet"])
    df = store.to_dataframe()
    assert df.shape[0] == 15 and {"d", "phi", "final_error", "rms_error_theta", "kernel"} <= set(df.columns)
    rows = store.runs()
    assert df["final_error"].tolist() == [r["final_error"] for r in rows]
    ds = store.to_xarray()
    assert dict(ds.sizes) == {"draw": 5, "controller": 3, "axis": 3}
    assert ds["d"].dims == ("draw",) and ds["final_error"].attrs["units"].startswith("m or rad")
    r = rows[4]
    assert ds["final_error"].sel(draw=r["draw"], controller=r["controller"]).item() == r["final_error"]
    assert ds["rms_error"].sel(draw=r["draw"], controller=r["controller"], axis="theta").item() == r["rms_error"][2]


# ----------------------------------------------------------------------------------------------------- report


def test_statistics_against_independent_references():
    for k, n in ((0, 10), (3, 10), (10, 10), (47, 120)):
        ref = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert np.allclose(wilson(k, n), (ref.low, ref.high), rtol=1e-9, atol=1e-12)
    v = [3.0, 1.0, math.inf, 2.0]
    assert percentiles(v) == {"p50": 2.0, "p95": math.inf, "p99": math.inf, "max": math.inf}
    rng = np.random.default_rng(1)
    X = rng.random((200, 3))
    y = np.exp(5 * X[:, 0]) + 0.01 * X[:, 1]  # monotone in x0, a trace of x1, nothing of x2
    r = prcc(X, y)
    assert r[0] > 0.99 and abs(r[2]) < 0.2
    assert np.allclose(prcc(X, np.log(y)), r)  # rank-based: invariant to a monotone transform of y
    assert spearman(X[:, 0], y) > 0.99 and math.isnan(spearman(np.ones(5), np.arange(5.0)))


@pytest.fixture(scope="module")
def report(stores):
    write_report(stores["noisy7"], pdf=True)
    return stores["noisy7"]


def test_report_numbers_follow_from_the_rows(report):
    s = json.loads((report / "summary.json").read_text())
    rows = open_store(report).runs()
    for ctrl, e in s["controllers"].items():
        sub = [r for r in rows if r["controller"] == ctrl]
        k = sum(r["status"] == "ok" for r in sub)
        assert e["ok"] == k and e["diverged"] == sum(r["status"] == "diverged" for r in sub) and e["error"] == 0
        assert np.allclose(e["success_ci95"], wilson(k, len(sub)))
        fe = sorted(math.inf if r["status"] == "diverged" else r["final_error"] for r in sub)
        p50 = fe[math.ceil(0.5 * len(fe)) - 1]
        assert e["final_error"]["p50"] == ("inf" if math.isinf(p50) else p50)
        worst = s["worst"][ctrl]
        assert len(worst) == min(10, len(sub))
        if any(r["status"] == "diverged" for r in sub):
            assert worst[0]["status"] == "diverged"  # a divergence is the worst outcome
        assert all(f"--draw {w['draw']} --controller {ctrl}" in w["replay"] for w in worst)
    assert set(s["most_influential"]) <= {"m", "a", "sample_time"} and len(s["most_influential"]) == 2
    assert s["progress"]["complete"] and s["manifest"]["hash"] == open_store(report).manifest["hash"]


def test_report_html_is_self_contained(report):
    from matplotlib.image import imread

    text = (report / "report.html").read_text()
    assert "<script" not in text and not re.search(r"(src|href)=['\"]https?:", text)
    images = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert len(images) == 5
    for data in images:
        assert imread(io.BytesIO(base64.b64decode(data)), format="png").shape[0] > 100
    for name in ("final_error_cdf", "final_error_vs_parameters", "success_vs_parameters", "failure_map",
                 "sensitivity"):
        assert (report / "figures" / f"{name}.pdf").stat().st_size > 1000
    assert "Manifest" in text and "omniadapt campaign replay" in text


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")
def test_report_opens_in_headless_chromium_without_console_errors(report, tmp_path):
    proc = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path}",
         "--enable-logging=stderr", "--v=0", "--dump-dom", (report / "report.html").as_uri()],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Manifest" in proc.stdout and proc.stdout.count("data:image/png;base64,") == 5
    console = [line for line in proc.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line
               or "Failed to load" in line or "ERR_" in line]
    assert not console, console


def test_the_first_chunk_is_sized_for_the_kernel_that_runs_it():
    """About SAMPLES_PER_CHUNK scalar-kernel samples of work: SOA_SPEEDUP times more runs when every controller
    runs on the SoA kernel, whole blocks per controller either way; later chunks follow the measured cost."""
    from omniadapt.campaign.runner import SAMPLES_PER_CHUNK, SOA_SPEEDUP, _block, default_chunk, next_chunk

    def chunk(controllers, **sim):
        return default_chunk(parse_campaign({"controllers": controllers, "runs": 8, "seed": 1,
                                             "simulation": {"t_final": 20.0, "mode": "sampled", **sim}}))

    unit = 2 * _block()
    scalar = SAMPLES_PER_CHUNK / 20_000  # runs of 20 000 samples (20 s at 1 kHz)
    assert chunk(["proposed", "pid"]) == max(unit, scalar - scalar % unit)  # PID runs on the scalar kernel
    soa = SOA_SPEEDUP * scalar
    assert chunk(["proposed", "oracle"]) == soa - soa % unit > chunk(["proposed", "pid"])
    assert chunk(["proposed", "oracle"], sample_time=2e-3) >= chunk(["proposed", "oracle"])  # half the samples
    assert next_chunk(576, 0.5, 2) == 1152 - 1152 % unit  # twice the runs for a 1-s chunk


def test_a_campaigns_runs_emit_no_design_warning(stores):
    """simulate warns about a design (DesignWarning) at its start; a campaign's runs are draws around one design,
    and its report says how they did: none of them warns (a draw at a 50-ms sample time would: discrete_margin)."""
    import warnings

    from omniadapt import DesignWarning, check_design

    store = open_store(stores["noisy7"])
    builder = RunBuilder(store.campaign)
    def warns(spec):  # what simulate would say of it: a warning or error besides lambda0's (never warned)
        found = check_design(spec.plant, spec.controller, sample_time=spec.options["sample_time"],
                             u_max=spec.options.get("u_max"))
        return any(f.level != "info" and f.code != "lambda0_bound" for f in found)

    row = next(r for r in store.runs() if r["controller"] == "proposed")
    spec = builder.build({**row["params"], "sample_time": 0.05}, "proposed", row["noise_seed"])
    assert warns(spec)  # 50 ms: the sampled loop's margin is gone
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        simulate_run(spec)
        simulate_run(spec)
    assert not [w for w in caught if issubclass(w.category, DesignWarning)]
    with pytest.warns(DesignWarning):  # the same run through simulate does warn: the test above can fail
        simulate(spec.plant, spec.controller, spec.reference, spec.x0, spec.t_final, backend=spec.backend,
                 rng=np.random.default_rng(spec.seed), **spec.options)
