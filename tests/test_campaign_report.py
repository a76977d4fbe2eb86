"""The campaign report on stores built row by row (no simulation): every mix of outcomes, hostile metric values
and parameter ranges gets a complete report, and every number the HTML prints is the one summary.json holds."""

from __future__ import annotations

import json
import math
import re
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from omniadapt.campaign import ChunkResult, open_store, parse_campaign, write_report
from omniadapt.campaign.chunk import METRIC_NAMES, OUTCOME_KEYS, make_row
from omniadapt.campaign.store import CampaignStore, metric_layout
from omniadapt.campaign.summary import STATUSES

PER_AXIS = {f for f, axis, _ in metric_layout() if axis is not None}
BASE = {"seed": 3, "simulation": {"t_final": 0.5, "mode": "sampled", "sample_time": 0.001}}


def outcome(status: str, value: float | None = 1e-3, **metrics) -> tuple:
    """A row's outcome (OUTCOME_KEYS) with every metric ``value`` (a per-axis one on each axis), except ``metrics``."""
    m = {k: (None if value is None else (value,) * 3 if k in PER_AXIS else value) for k in METRIC_NAMES}
    if status == "error":
        m = dict.fromkeys(METRIC_NAMES)
    elif status == "diverged":
        m["final_error"] = None
    m.update(metrics)
    row = {"status": status, "diverged_at": 0.1 if status == "diverged" else None, "message": f"{status} (test)",
           "kernel": "" if status == "error" else "soa", **m}
    return tuple(row[k] for k in OUTCOME_KEYS)


def build_store(out: Path, spec: dict, outcome_of) -> Path:
    """A store for the campaign ``spec`` whose row (draw, controller) has the outcome ``outcome_of(draw, controller,
    params)``, written as the runner writes a chunk."""
    campaign = parse_campaign({**BASE, **spec})
    params = campaign.draw_params(range(campaign.runs), campaign.design())
    rows = tuple(make_row(d, c, params[d], campaign.noise_seed(d), outcome_of(d, c, params[d]))
                 for d in range(campaign.runs) for c in campaign.controllers)
    store = CampaignStore.create(out, campaign)
    store.write_chunk(ChunkResult(chunk_id=0, rows=rows))
    store.close()
    return out


def strict_json(path: Path) -> dict:
    def refuse(token):
        raise AssertionError(f"{path}: {token} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def check_complete(out: Path, pdf: bool = False) -> dict:
    """The report in ``out`` is whole: summary.json (strict JSON), report.html embedding every figure it lists,
    and each figure as a readable PNG (and a PDF if ``pdf``, else none)."""
    from matplotlib.image import imread

    summary = strict_json(out / "summary.json")
    text = (out / "report.html").read_text()
    assert text.rstrip().endswith("</html>")
    assert len(re.findall(r"data:image/png;base64,", text)) == len(summary["figures"]) >= 1
    for png in summary["figures"]:
        assert imread(out / png).shape[0] > 100
        pdf_file = (out / png).with_suffix(".pdf")
        assert pdf_file.read_bytes().startswith(b"%PDF") if pdf else not pdf_file.exists()
    return summary


# ------------------------------------------------------------------------------------------------------- fuzz

SAFE = st.floats(1e-6, 1.0)
HOSTILE = st.one_of(SAFE, st.sampled_from([0.0, math.inf, math.nan, 1e-300, 1e300]), st.none())
# Distributions each parameter accepts, from the ordinary to the widest the parser allows.
DISTRIBUTIONS = {
    "m": [{"dist": "uniform", "low": 7.0, "high": 9.0}, {"dist": "loguniform", "low": 1e-300, "high": 1e300},
          {"dist": "normal", "mean": 8.0, "std": 1.0, "low": 5.0}, {"dist": "choice", "values": [5.0, 8.0, 11.0]}],
    "phi": [{"dist": "uniform", "low": -1e307, "high": 1e307}, {"dist": "uniform", "low": -3.14, "high": 3.14},
            {"dist": "choice", "values": [0.0]}],
    "d": [{"dist": "uniform", "low": 0.0, "high": 0.3}, {"dist": "choice", "values": [0.0, 0.15]}],
    "sample_time": [{"dist": "choice", "values": [0.001, 0.02]}, {"dist": "loguniform", "low": 1e-4, "high": 0.01}],
}
GRIDS = {"m": [[7.0], [1e-300, 1.0, 1e300]], "phi": [[-1e308, 0.0, 1e308], [0.5]], "d": [[0.0, 0.3]]}


@st.composite
def campaigns(draw) -> dict:
    ctrls = draw(st.lists(st.sampled_from(["proposed", "pure_adaptive", "oracle", "pid"]), min_size=1, max_size=3,
                          unique=True))
    if draw(st.booleans()):
        names = draw(st.lists(st.sampled_from(sorted(GRIDS)), min_size=1, max_size=2, unique=True))
        return {"controllers": ctrls, "sampling": {"method": "grid"},
                "uncertain": {n: {"values": draw(st.sampled_from(GRIDS[n]))} for n in names}}
    names = draw(st.lists(st.sampled_from(sorted(DISTRIBUTIONS)), min_size=1, max_size=3, unique=True))
    return {"controllers": ctrls, "runs": draw(st.integers(1, 6)),
            "sampling": {"method": draw(st.sampled_from(["random", "sobol", "lhs"]))},
            "uncertain": {n: draw(st.sampled_from(DISTRIBUTIONS[n])) for n in names}}


@st.composite
def outcomes(draw) -> dict:
    status = draw(st.sampled_from(STATUSES))
    metrics = {k: draw(st.one_of(st.none(), st.tuples(HOSTILE, HOSTILE, HOSTILE)) if k in PER_AXIS else HOSTILE)
               for k in METRIC_NAMES}
    return outcome(status, **metrics) if status != "error" else outcome(status)


@settings(max_examples=6, deadline=None, suppress_health_check=list(HealthCheck))
@given(spec=campaigns(), data=st.data())
def test_fuzz_every_store_gets_a_complete_report(spec, data):
    # One status for all of a controller's runs as often as a mix: a controller that always diverges was a crash.
    same = data.draw(st.booleans())
    fixed: dict = {}

    def outcome_of(draw, ctrl, params):
        if same:
            fixed.setdefault(ctrl, data.draw(outcomes()))
            return fixed[ctrl]
        return data.draw(outcomes())

    with tempfile.TemporaryDirectory() as tmp:
        out = build_store(Path(tmp) / "c", spec, outcome_of)
        write_report(out)
        summary = check_complete(out)
        check_html_agrees_with_summary(out, summary)


class Tables(HTMLParser):
    """Every <table> of a page as a list of rows of cell texts (the header row first), and the text of each
    <details> element."""

    def __init__(self, text: str):
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self.details: list[str] = []
        self._cell: list[str] | None = None
        self._in_details = 0
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "details":
            self._in_details += 1
            self.details.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "details":
            self._in_details -= 1

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._in_details:
            self.details[-1] += data


def agrees(text: str, value, decimals: int | None = None) -> bool:
    """Whether a printed number is the summary.json value: "–" for null, ∞ for "inf", else the value rounded to
    three significant digits (or to ``decimals``) as printed."""
    if value is None:
        return text == "–"
    if isinstance(value, str):
        return text == {"inf": "∞", "-inf": "−∞"}[value]
    printed = float(text.replace("−", "-"))
    if decimals is not None:
        return abs(printed - value) <= 0.5 * 10.0 ** -decimals + 1e-12
    if value == 0:
        return printed == 0
    return abs(printed - value) <= 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - 2) * (1 + 1e-9)


def fraction(text: str) -> tuple[int, int] | None:
    return None if text == "–" else tuple(int(v) for v in text.split("/"))


def check_html_agrees_with_summary(out: Path, summary: dict) -> None:
    """Every number of the report's tables against summary.json: the outcomes (counts, success and its interval,
    p50/p95/p99/max of the final error), the effort metrics, the sensitivity, the worst runs and the grid cells,
    each found by its header and row, not by its position in the page."""
    page = Tables((out / "report.html").read_text())
    by_head = {}
    for t in page.tables:
        by_head.setdefault(tuple(t[0][:3]), []).append(t)
    ctrls = summary["controllers"]
    (outcomes,) = by_head[("controller", "runs", "ok")]
    head = outcomes[0]
    assert head[-4:] == ["final error p50", "p95", "p99", "max"]
    assert [r[0] for r in outcomes[1:]] == list(ctrls)
    for row in outcomes[1:]:
        e = ctrls[row[0]]
        cell = dict(zip(head, row, strict=True))
        assert int(cell["runs"]) == e["runs"]
        for status in STATUSES:
            assert int(cell[status.replace("_", " ")]) == e[status]
        rate, lo, hi = re.fullmatch(r"(\S+) \[(\S+), (\S+)\]", cell["success (95 % CI)"]).groups()
        assert agrees(rate, e["success_rate"]) and agrees(lo, e["success_ci95"][0]) and agrees(hi, e["success_ci95"][1])
        for col, q in zip(head[-4:], ("p50", "p95", "p99", "max"), strict=True):
            assert agrees(cell[col], e["final_error"][q]), (row[0], q, cell[col], e["final_error"][q])
    (effort,) = by_head[("controller", "metric", "unit")]
    label_key = {label: key for key, label in summary["effort_metrics"].items()}
    ctrl = None
    assert len(effort) - 1 == len(ctrls) * len(label_key)
    for row in effort[1:]:
        ctrl = row[0] or ctrl
        for text, q in zip(row[3:], ("p50", "p95", "p99", "max"), strict=True):
            assert agrees(text, ctrls[ctrl][label_key[row[1]]][q]), (ctrl, row[1], q, text)
    if summary["campaign"]["parameters"]:
        (sens,) = by_head[tuple(["parameter", *[f"{next(iter(ctrls))} {k}" for k in ("Spearman", "PRCC")]])]
        for row in sens[1:]:
            cell = dict(zip(sens[0], row, strict=True))
            for c in ctrls:
                for key, col in (("spearman", "Spearman"), ("prcc", "PRCC")):
                    assert agrees(cell[f"{c} {col}"], summary["sensitivity"][c][row[0]][key], decimals=2)
    worst = by_head.get(("draw", "status", "final error"), [])
    assert len(worst) == len(summary["worst"])
    names = [p["name"] for p in summary["campaign"]["parameters"]]
    for table, runs in zip(worst, summary["worst"].values(), strict=True):
        assert len(table) - 1 == len(runs)
        for row, w in zip(table[1:], runs, strict=True):
            assert int(row[0]) == w["draw"] and row[1] == w["status"]
            assert agrees(row[2], w["final_error"]) and agrees(row[3], w["diverged_at"])
            assert all(agrees(t, w["params"][n]) for t, n in zip(row[4:-1], names, strict=True))
    grid = summary["grid"]
    if grid is None:
        return
    tables = [t for t in page.tables if t[0][-1].endswith("final error p95")]
    if grid["cells"] is None:
        assert not tables
        return
    (table,) = tables
    assert len(table) - 1 == len(grid["cells"]) == grid["n_cells"]
    for row, c in zip(table[1:], grid["cells"], strict=True):
        assert all(agrees(t, c["values"][n]) for t, n in zip(row, grid["parameters"], strict=False))
        cells = row[len(grid["parameters"]):]
        for i, ctrl in enumerate(ctrls):
            e = c["controllers"][ctrl]
            n_result = e["runs"] - e["error"]
            assert fraction(cells[2 * i]) == ((e["ok"], n_result) if n_result else None)
            assert agrees(cells[2 * i + 1], e["final_error_p95"])


# ------------------------------------------------------------------------------------------- the named cases

MIXED = {"controllers": ["proposed", "pure_adaptive", "oracle"], "runs": 12,
         "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                       "sample_time": {"dist": "choice", "values": [0.001, 0.005, 0.02]}}}


def mixed_outcome(draw, ctrl, params):
    """proposed: ok, its error growing with m; pure_adaptive: diverged at 20 ms, lost track at 5 ms; oracle:
    always diverges."""
    if ctrl == "oracle":
        return outcome("diverged")
    if ctrl == "pure_adaptive" and params["sample_time"] > 0.01:
        return outcome("diverged")
    status = "lost_track" if ctrl == "pure_adaptive" and params["sample_time"] == 0.005 else "ok"
    return outcome(status, 1e-4 * params["m"] * (1 + draw / 100))


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> Path:
    """The MIXED store with its report (PNG only)."""
    out = build_store(tmp_path_factory.mktemp("report") / "c", MIXED, mixed_outcome)
    write_report(out)
    return out


def test_a_controller_that_always_diverges_gets_a_report(tmp_path, capsys):
    """The campaign of the hostile pass, run for real: pure_adaptive diverges on both draws (continuous, 0.2 s).
    `campaign run` exited 2 with a Matplotlib message and `campaign report` died with a traceback."""
    from omniadapt.cli.main import main

    (tmp_path / "c.toml").write_text(
        'controllers = ["proposed", "pure_adaptive"]\nruns = 2\nseed = 1\nrobot = "paper"\n'
        '[simulation]\nt_final = 0.2\nmode = "continuous"\n'
        '[uncertain]\nm = {dist = "uniform", low = 7.0, high = 9.0}\n')
    assert main(["campaign", "run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "c")]) == 0
    summary = check_complete(tmp_path / "c")
    assert summary["controllers"]["pure_adaptive"]["diverged"] == 2
    assert summary["controllers"]["pure_adaptive"]["final_error"]["p50"] == "inf"
    check_html_agrees_with_summary(tmp_path / "c", summary)
    assert main(["campaign", "report", str(tmp_path / "c"), "--pdf"]) == 0
    check_complete(tmp_path / "c", pdf=True)
    assert "Traceback" not in capsys.readouterr().err


def test_a_log_uniform_from_1e_minus_300_to_1e300_gets_a_report(tmp_path):
    """A valid m = {dist = "loguniform", low = 1e-300, high = 1e300}: every run diverges (as they did), or
    some reach t_final with errors over hundreds of decades; both crashed the report."""
    spec = {"controllers": ["proposed", "pure_adaptive"], "runs": 6,
            "uncertain": {"m": {"dist": "loguniform", "low": 1e-300, "high": 1e300}}}
    for name, outcome_of in (("all", lambda d, c, p: outcome("diverged")),
                             ("some", lambda d, c, p: outcome("ok", min(p["m"], 1e300)) if d % 2 else
                              outcome("diverged"))):
        out = build_store(tmp_path / name, spec, outcome_of)
        write_report(out)
        check_html_agrees_with_summary(out, check_complete(out))


def test_html_numbers_are_those_of_summary_json(mixed):
    out = mixed
    summary = check_complete(out)
    check_html_agrees_with_summary(out, summary)
    # and the summary is the rows': an independent count of the percentiles the table prints
    fe = sorted(1e-4 * r["params"]["m"] * (1 + r["draw"] / 100) for r in open_store(out).runs()
                if r["controller"] == "proposed")
    p95 = fe[math.ceil(0.95 * len(fe)) - 1]
    assert summary["controllers"]["proposed"]["final_error"]["p95"] == p95
    assert summary["controllers"]["oracle"]["final_error"]["p99"] == "inf"


def test_every_run_ok_shows_the_final_error_against_each_parameter(tmp_path):
    """Success against a parameter is a flat line when every run succeeded: the report shows the final error
    against each parameter instead, and says why the success panels are absent."""
    from omniadapt.campaign import figures

    spec = {"controllers": ["proposed", "oracle"], "runs": 10,
            "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0}}}
    out = build_store(tmp_path / "c", spec, lambda d, c, p: outcome("ok", 1e-4 * p["m"] ** 2))
    write_report(out)
    summary = check_complete(out)
    assert summary["figures"] == ["figures/final_error_cdf.png", "figures/final_error_vs_parameters.png",
                                  "figures/failure_map.png", "figures/sensitivity.png"]
    assert "the success rate is 1 against every parameter" in (out / "report.html").read_text()
    store = open_store(out)
    fig = figures.final_error_vs_parameters(store.campaign, store.runs())
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and "final error" in ax.get_ylabel()
    # the median line of each controller rises with m, as the rows do (1e-4 m^2)
    medians = [line.get_ydata() for line in ax.get_lines() if line.get_linestyle() == "-"]
    assert len(medians) == 2 and all(np.all(np.diff(y) > 0) for y in medians)

def test_some_run_failed_shows_the_success_against_each_parameter(mixed):
    from omniadapt.campaign import figures

    store = open_store(mixed)
    assert figures.success_vs_parameters(store.campaign, store.runs()) is not None
    assert "figures/success_vs_parameters.png" in strict_json(mixed / "summary.json")["figures"]


def test_the_cdf_legend_is_outside_the_axes(mixed):
    """A controller whose runs mostly diverge has a curve flat at a low fraction across the whole axis, where an
    in-axes legend sat: the legend is drawn outside the axes and names every controller with its count."""
    from omniadapt.campaign import figures

    store = open_store(mixed)
    fig = figures.final_error_cdf(store.campaign, store.runs())
    fig.draw_without_rendering()
    (ax,) = fig.axes
    (legend,) = fig.legends
    assert ax.get_legend() is None
    box, frame = legend.get_window_extent(), ax.get_window_extent()
    assert not box.overlaps(frame)
    slow = sum(r["params"]["sample_time"] > 0.01 for r in store.runs(controller="oracle"))
    assert [t.get_text() for t in legend.get_texts()] == ["proposed (0 of 12 diverged)",
                                                          f"pure_adaptive ({slow} of 12 diverged)",
                                                          "oracle (12 of 12 diverged)"]


def test_a_choice_is_drawn_on_a_categorical_axis(mixed):
    """sample_time = choice of 1, 5, 20 ms: three evenly spaced slots labelled by the values, one bin each."""
    from omniadapt.campaign import figures

    store = open_store(mixed)
    campaign, rows = store.campaign, store.runs()
    for fig in (figures.final_error_vs_parameters(campaign, rows), figures.success_vs_parameters(campaign, rows)):
        ax = fig.axes[1]  # the panels follow the parameters: m, sample_time
        assert ax.get_xlabel() == "sample_time [s]"
        assert list(ax.get_xticks()) == [0, 1, 2]
        assert [t.get_text() for t in ax.get_xticklabels()] == ["0.001", "0.005", "0.02"]
        xs = {float(x) for line in ax.get_lines() for x in line.get_xdata()}
        assert xs == {0.0, 1.0, 2.0}
    fig = figures.failure_map(campaign, rows, ["sample_time", "m"])
    x = fig.axes[0].collections[0].get_offsets()[:, 0]
    assert np.all(np.abs(x - np.round(x)) <= 0.25)  # spread within each value's slot, never into the next


def test_a_grid_gets_a_table_of_its_cells(tmp_path):
    """Per cell (design order) and controller: counts, success rate, p95 of the final error, in summary.json
    and in the HTML, computed here from the rows independently."""
    spec = {"controllers": ["proposed", "pure_adaptive"], "sampling": {"method": "grid"},
            "uncertain": {"sample_time": {"values": [0.001, 0.01, 0.02]}, "proposed": {"eps": {"values": [0.0, 0.1]}}}}

    def outcome_of(draw, ctrl, p):
        if p["sample_time"] == 0.02 and (ctrl == "pure_adaptive" or p["proposed.eps"] == 0.0):
            return outcome("diverged")
        return outcome("lost_track" if p["sample_time"] == 0.01 and ctrl == "pure_adaptive" else "ok",
                       p["sample_time"] * (1 + p["proposed.eps"]))

    out = build_store(tmp_path / "g", spec, outcome_of)
    write_report(out)
    summary = check_complete(out)
    grid = summary["grid"]
    assert grid["parameters"] == ["sample_time", "proposed.eps"] and grid["n_cells"] == 6
    cells = [(T, eps) for T in (0.001, 0.01, 0.02) for eps in (0.0, 0.1)]  # the first axis varies slowest
    assert [(c["values"]["sample_time"], c["values"]["proposed.eps"]) for c in grid["cells"]] == cells
    for (T, eps), cell in zip(cells, grid["cells"], strict=True):
        for ctrl in ("proposed", "pure_adaptive"):
            status = outcome_of(0, ctrl, {"sample_time": T, "proposed.eps": eps})[0]
            e = cell["controllers"][ctrl]
            assert (e["runs"], e["ok"], e[status]) == (1, int(status == "ok"), 1)
            assert e["success_rate"] == float(status == "ok")
            assert e["final_error_p95"] == ("inf" if status == "diverged" else T * (1 + eps))
    check_html_agrees_with_summary(out, summary)
    text = (out / "report.html").read_text()
    assert "<h2>Grid cells</h2>" in text and "sample_time [s]" in text
    assert build_summary(tmp_path / "r", MIXED, mixed_outcome)["grid"] is None  # not a grid: no table


def build_summary(out: Path, spec: dict, outcome_of) -> dict:
    from omniadapt.campaign.summary import summarize

    with open_store(build_store(out, spec, outcome_of)) as store:
        return summarize(store)


def test_a_parameter_without_effect_has_a_correlation_of_0(tmp_path):
    """On a full grid a parameter that does not act is orthogonal to the others: its PRCC is an exact 0 that
    round-off printed as -3.8e-17. It reads 0, in summary.json and the HTML, and a real correlation is kept."""
    spec = {"controllers": ["proposed"], "sampling": {"method": "grid"},
            "uncertain": {"m": {"values": [5.0, 6.0, 7.0, 8.0, 9.0]}, "d": {"values": [0.0, 0.1, 0.2]},
                          "phi": {"values": [-1.0, 0.3, 2.0, 2.5]}}}
    summary = build_summary(tmp_path / "g", spec, lambda d, c, p: outcome("ok", p["m"] ** 3 + 0.1 * p["d"]))
    sens = summary["sensitivity"]["proposed"]
    assert sens["phi"] == {"spearman": 0.0, "prcc": 0.0}
    assert sens["m"]["prcc"] > 0.99 and 0 < sens["d"]["prcc"] < 1
    write_report(tmp_path / "g")
    page = Tables((tmp_path / "g" / "report.html").read_text())
    (table,) = [t for t in page.tables if t[0][0] == "parameter"]
    assert table[3] == ["phi", "0.00", "0.00"]


def test_the_manifest_is_collapsed(mixed):
    out = mixed
    page = Tables((out / "report.html").read_text())
    (details,) = page.details
    manifest = json.loads(details[details.index("{"):])
    assert manifest["hash"] == strict_json(out / "summary.json")["manifest"]["hash"]


def test_pdfs_only_on_request_and_none_left_from_an_earlier_report(tmp_path):
    spec = {"controllers": ["proposed"], "runs": 3, "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 9}}}
    out = build_store(tmp_path / "c", spec, lambda d, c, p: outcome("ok" if d else "diverged"))
    write_report(out, pdf=True)
    check_complete(out, pdf=True)
    write_report(out)
    check_complete(out, pdf=False)  # the earlier PDFs are gone: they would show another state of the store


def test_an_axis_left_out_of_a_per_axis_metric_is_skipped(tmp_path):
    """The store holds NULL for an axis that means nothing: the RMS error over axes is over the known ones."""
    spec = {"controllers": ["proposed"], "runs": 3, "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 9}}}
    summary = build_summary(tmp_path / "c", spec, lambda d, c, p: outcome("ok", rms_error=(None, 0.5 + d, None)))
    assert summary["controllers"]["proposed"]["rms_error"] == {"p50": 1.5, "p95": 2.5, "p99": 2.5, "max": 2.5}


def test_a_grid_larger_than_the_table_bound_is_left_to_the_store(tmp_path, monkeypatch):
    from omniadapt.campaign import report, summary

    monkeypatch.setattr(summary, "GRID_CELLS_MAX", 2)
    monkeypatch.setattr(report, "GRID_CELLS_MAX", 2)
    spec = {"controllers": ["proposed"], "sampling": {"method": "grid"}, "uncertain": {"m": {"values": [5.0, 6, 7]}}}
    out = build_store(tmp_path / "g", spec, lambda d, c, p: outcome("ok"))
    write_report(out)
    grid = check_complete(out)["grid"]
    assert grid == {"parameters": ["m"], "n_cells": 3, "cells": None}
    assert "The grid has 3 cells, more than 2: too many to list" in (out / "report.html").read_text()
