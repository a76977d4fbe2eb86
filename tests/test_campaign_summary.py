"""The numbers of a campaign summary and report, derived here from the rows by their documented definitions
(campaign/summary.py's docstring): which statuses enter each denominator and each percentile, and the HTML
report printing exactly what summary.json holds, cell by cell.

The rows are written by hand (every status, distinct values per quantile), not simulated: the rules, not the
simulator, are under test, and each rule can then be made to matter (an error row that would change the rate if
it were counted, a lost-track row whose effort is the largest of all)."""

from __future__ import annotations

import math
from html.parser import HTMLParser

import numpy as np
import pytest

from omniadapt.campaign import parse_campaign
from omniadapt.campaign.report import _html
from omniadapt.campaign.summary import EFFORT, STATUSES, summarize

CAMPAIGN = parse_campaign({
    "controllers": ["proposed", "oracle"], "runs": 120, "seed": 3,
    "simulation": {"t_final": 1.0, "mode": "sampled", "u_max": 30.0},
    "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0}},
})


class RowStore:
    """What summarize reads of a CampaignStore: the campaign, its rows, its manifest and its folder."""

    def __init__(self, rows, out_dir):
        self.campaign, self._rows, self.out_dir = CAMPAIGN, rows, out_dir
        self.manifest = {"hash": "0" * 64, "versions": {"omniadapt": "test"}, "campaign": CAMPAIGN.normalized}

    def runs(self):
        return list(self._rows)


def _row(draw, controller, status, scale):
    """A row whose every metric grows with ``scale``; a diverged row has no final error, an error row nothing."""
    metrics = dict(rms_error=(scale, 0.5 * scale, 0.1 * scale), max_error=(2 * scale,) * 3, final_error=scale,
                   final_error_axes=(scale,) * 3, settling_time=1.0, control_energy=100 * scale,
                   max_abs_voltage=10 * scale, total_variation=1000 * scale, lost_track_at=None,
                   tv_per_second=1000 * scale, saturation_fraction=scale / 1e5)  # scale <= 24,000: below 1
    if status == "lost_track":
        metrics["lost_track_at"] = 0.5
    if status == "diverged":
        metrics.update(final_error=None, final_error_axes=None, settling_time=None)
    if status == "error":
        metrics = dict.fromkeys(metrics)
    return {"draw": draw, "controller": controller, "status": status, "diverged_at": 0.3 if status == "diverged"
            else None, "message": "", "kernel": "soa", "noise_seed": draw, "params": {"m": 5.0 + draw / 8},
            **metrics}


# 120 draws. The proposed law: 80 ok, 20 lost track, 12 diverged, 8 errors; the oracle: 92 ok, 20 lost track,
# 8 errors (no divergence, so that its final-error quantiles are finite and all differ). The lost-track runs have
# the largest effort of the runs that reached t_final (scales x100), so leaving them out moves every effort
# percentile; the error runs would move the rate (80/112 to 80/120) if they were counted. 100 runs reach t_final:
# enough that p99 is not the max.
STATUS_OF = {"proposed": ["ok"] * 80 + ["lost_track"] * 20 + ["diverged"] * 12 + ["error"] * 8,
             "oracle": ["ok"] * 92 + ["lost_track"] * 20 + ["error"] * 8}
COUNTS = {ctrl: {s: sts.count(s) for s in STATUSES} for ctrl, sts in STATUS_OF.items()}


def _rows():
    rows = []
    for c, ctrl in enumerate(CAMPAIGN.controllers):
        for d, status in enumerate(STATUS_OF[ctrl]):
            scale = (d + 1) * (1 + c) * (100.0 if status == "lost_track" else 1.0)
            rows.append(_row(d, ctrl, status, scale))
    return rows


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    return summarize(RowStore(_rows(), tmp_path_factory.mktemp("c")))


def _inverted_cdf(values, q):
    """The smallest value with at least q % of the values at or below it (summary.py's percentile), by hand."""
    v = sorted(values)
    return v[max(math.ceil(q / 100 * len(v)), 1) - 1]


def test_success_rate_is_over_the_runs_with_a_result(summary):
    from scipy import stats

    for ctrl, e in summary["controllers"].items():
        n = COUNTS[ctrl]
        assert {s: e[s] for s in STATUSES} == n and e["runs"] == 120
        with_result = n["ok"] + n["lost_track"] + n["diverged"]  # error runs are counted apart
        assert with_result < 120 and e["success_rate"] == n["ok"] / with_result
        ci = stats.binomtest(n["ok"], with_result).proportion_ci(confidence_level=0.95, method="wilson")
        np.testing.assert_allclose(e["success_ci95"], (ci.low, ci.high), rtol=1e-9)


def test_final_error_counts_a_divergence_as_infinite_and_skips_errors(summary):
    for ctrl, e in summary["controllers"].items():
        fe = [r["final_error"] if r["status"] != "diverged" else math.inf
              for r in _rows() if r["controller"] == ctrl and r["status"] != "error"]
        assert len(fe) == 120 - COUNTS[ctrl]["error"]
        for q in (50, 95, 99):
            assert e["final_error"][f"p{q}"] == _inverted_cdf(fe, q)
        assert e["final_error"]["max"] == max(fe)
    assert summary["controllers"]["proposed"]["final_error"]["p95"] == math.inf  # 12 of 112 diverged


def test_effort_percentiles_cover_ok_and_lost_track_runs(summary):
    """Over the runs that reached t_final (ok and lost_track), not diverged or error runs. The lost-track rows
    hold the largest values, so the upper percentiles come from them: without them each would fall."""
    assert set(summary["effort_metrics"]) == set(EFFORT)  # u_max is set: the saturation fraction too
    for ctrl, e in summary["controllers"].items():
        reached = [r for r in _rows() if r["controller"] == ctrl and r["status"] in ("ok", "lost_track")]
        assert len(reached) == COUNTS[ctrl]["ok"] + COUNTS[ctrl]["lost_track"]
        for key, (_, get) in EFFORT.items():
            values = [get(r) for r in reached]
            for q in (50, 95, 99):
                assert e[key][f"p{q}"] == _inverted_cdf(values, q), (ctrl, key, q)
            assert e[key]["max"] == max(values)
        ok_only = [r["max_abs_voltage"] for r in reached if r["status"] == "ok"]
        assert e["max_abs_voltage"]["p95"] > max(ok_only)  # the lost-track rows are in


class _Tables(HTMLParser):
    """Every <table> of a page as a list of rows of cell texts."""

    def __init__(self):
        super().__init__()
        self.tables, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append(self._cell.strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _number(text: str) -> float:
    return {"∞": math.inf, "−∞": -math.inf, "–": math.nan}.get(text) or float(text)


def _same(cell: str, value) -> bool:
    """The printed cell is the summary's value to the 3 significant digits the report prints."""
    got = _number(cell)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return math.isnan(got)
    if math.isinf(value) or value == 0:
        return got == value
    return abs(got - value) <= 5e-3 * abs(value)


def _tables(tables, first_header: str, second_header: str):
    """The tables whose header row starts with these two headers, each as dicts header -> cell."""
    found = [[dict(zip(t[0], row, strict=True)) for row in t[1:]] for t in tables
             if t and t[0][:2] == [first_header, second_header]]
    assert found, f"no table headed {first_header!r}, {second_header!r}"
    return found


def _table(tables, first_header: str, second_header: str):
    (table,) = _tables(tables, first_header, second_header)
    return table


def test_report_tables_print_what_summary_json_holds(summary):
    tables = _Tables()
    tables.feed(_html(CAMPAIGN, summary, {}))
    outcomes = _table(tables.tables, "controller", "runs")
    assert [r["controller"] for r in outcomes] == list(CAMPAIGN.controllers)
    for row in outcomes:
        e = summary["controllers"][row["controller"]]
        assert int(row["runs"]) == e["runs"]
        for st in STATUSES:
            assert int(row[st.replace("_", " ")]) == e[st], st
        rate, ci = row["success (95 % CI)"].split(" ", 1)
        assert _same(rate, e["success_rate"])
        lo, hi = ci.strip("[]").split(", ")
        assert _same(lo, e["success_ci95"][0]) and _same(hi, e["success_ci95"][1])
        for col, q in (("final error p50", "p50"), ("p95", "p95"), ("p99", "p99"), ("max", "max")):
            assert _same(row[col], e["final_error"][q]), (row["controller"], col)
    oracle = summary["controllers"]["oracle"]["final_error"]
    assert len({oracle[q] for q in ("p50", "p95", "p99", "max")}) == 4  # a swapped column cannot match by chance
    effort = _table(tables.tables, "controller", "metric")
    labels = {label: key for key, label in summary["effort_metrics"].items()}
    assert len(effort) == len(CAMPAIGN.controllers) * len(labels)
    ctrl = None
    for row in effort:
        ctrl = row["controller"] or ctrl  # the controller's name is printed on its first metric only
        values = summary["controllers"][ctrl][labels[row["metric"]]]
        for q in ("p50", "p95", "p99", "max"):
            assert _same(row[q], values[q]), (ctrl, row["metric"], q)
        # The rows are built so that every quantile differs: a swapped column cannot match by chance.
        assert len({values[q] for q in ("p50", "p95", "p99", "max")}) == 4


def test_report_sensitivity_and_worst_runs_print_what_summary_json_holds(summary):
    tables = _Tables()
    tables.feed(_html(CAMPAIGN, summary, {}))
    (sens,) = [t for t in tables.tables if t and t[0][0] == "parameter"]
    header = sens[0]
    assert [row[0] for row in sens[1:]] == list(CAMPAIGN.parameter_names)
    for row in sens[1:]:
        for ctrl in CAMPAIGN.controllers:
            for label, key in (("Spearman", "spearman"), ("PRCC", "prcc")):
                cell = row[header.index(f"{ctrl} {label}")]
                assert _same(cell, summary["sensitivity"][ctrl][row[0]][key]), (ctrl, label)
    worst = _tables(tables.tables, "draw", "status")
    assert len(worst) == len(CAMPAIGN.controllers)
    for ctrl, table in zip(CAMPAIGN.controllers, worst, strict=True):
        expected = summary["worst"][ctrl]
        assert len(table) == len(expected) > 0
        for row, w in zip(table, expected, strict=True):
            assert int(row["draw"]) == w["draw"] and row["status"] == w["status"]
            assert _same(row["final error"], w["final_error"]) and _same(row["diverged at [s]"], w["diverged_at"])
            assert _same(row["m"], w["params"]["m"])
            assert row["replay"] == w["replay"]
    assert summary["worst"]["proposed"][0]["status"] == "diverged"  # the worst outcome comes first


def test_campaign_runs_terminal_table_prints_what_summary_json_holds(summary, capsys):
    """`omniadapt campaign run` ends with a table read from summary.json: its counts, rate, interval, p50, p99."""
    import json

    from omniadapt.campaign.summary import json_safe
    from omniadapt.cli.campaign import _print_summary

    stored = json.loads(json.dumps(json_safe(summary)))  # as the command reads it back from summary.json
    _print_summary(stored)
    lines = capsys.readouterr().out.splitlines()
    header = lines[0].split()  # the quantile columns carry their units: "final p50 [m|rad]", "p99 [m|rad]"
    assert header[:6] == ["controller", "runs", "ok", "lost", "diverged", "error"]
    assert header[-4:] == ["p50", "[m|rad]", "p99", "[m|rad]"]
    for line in lines[2:]:
        name, runs, ok, lost, div, err, rate, lo, hi, p50, p99 = line.replace("[", " ").replace("]", " ") \
            .replace(",", " ").split()
        e = summary["controllers"][name]
        assert [int(runs), int(ok), int(lost), int(div), int(err)] == [e["runs"], e["ok"], e["lost_track"],
                                                                        e["diverged"], e["error"]]
        assert _same(rate, e["success_rate"]) and _same(lo, e["success_ci95"][0]) and _same(hi, e["success_ci95"][1])
        for cell, q in ((p50, "p50"), (p99, "p99")):
            assert _same("∞" if cell == "inf" else cell, e["final_error"][q]), (name, q)
    assert len(lines) == 2 + len(CAMPAIGN.controllers)
