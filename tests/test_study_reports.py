"""The reports of searches over campaigns (a boundary search, a tune): one writer, from the result file alone.

The results below are what `campaign boundary` and `omniadapt tune` wrote for small searches
(tests/test_campaign_sobol's BOUNDARY, tests/test_tune's TINY), so these tests run no campaign.
"""

from __future__ import annotations

import base64
import json
import re

from matplotlib.figure import Figure

from omniadapt.campaign import write_boundary_report
from omniadapt.campaign.report import PAGE_END, page_head, write_study_report
from omniadapt.campaign.tune import write_tune_report

BOUNDARY = {
    "settings": {"campaign": "10ffc013", "parameter": "sample_time", "target": 0.9, "range": [0.002, 0.2],
                 "across": None, "levels": [None], "steps": 2, "max_draws": 48, "runs_per_probe": 12, "unit": "s",
                 "across_unit": None, "controllers": ["proposed"]},
    "runs": 120,
    "controllers": {"proposed": [{
        "level": None, "status": "crossed", "boundary": 0.022963072429937656,
        "interval": [0.02, 0.06324555320336758], "open": [False, False], "success_side": "low",
        "points": [{"x": 0.002, "ok": 48, "n": 48, "rate": 1.0, "ci95": [0.9258998703338824, 0.9999999999999999]},
                   {"x": 0.02, "ok": 48, "n": 48, "rate": 1.0, "ci95": [0.9258998703338824, 0.9999999999999999]},
                   {"x": 0.06324555320336758, "ok": 2, "n": 12, "rate": 0.16666666666666666,
                    "ci95": [0.04696514218385378, 0.4480308622529734]},
                   {"x": 0.2, "ok": 0, "n": 12, "rate": 0.0, "ci95": [2.7755575615628914e-17, 0.24249400665524085]}]}]},
}


def _trial(index, lam, k_s, objective, peak):
    return {"index": index, "gains": {"Lam": lam, "k_s": k_s}, "objective": objective, "success": 1.0, "peak": peak,
            "effort": peak, "feasible": True, "score": objective, "runs": 4}


TUNE = {
    "settings": {"controller": "proposed", "trials": 4, "runs": 4, "seed": 5, "objective": "rms_error_x",
                 "quantile": 0.95, "min_success": 0.5, "max_peak_voltage": None, "peak_quantile": 1.0,
                 "gains": [{"name": "Lam", "low": 0.5, "high": 8.0, "log": True},
                           {"name": "k_s", "low": 0.2, "high": 10.0, "log": True}]},
    "trials": [_trial(0, 2.0, 2.0, 0.1632, 21.34), _trial(1, 0.6666, 2.756, 0.2469, 1.797),
               _trial(2, 3.736, 1.102, 0.1294, 91.27), _trial(3, 3.452, 0.3109, 0.1388, 77.11)],
    "shipped": 0, "rules": None, "pareto": [1, 0, 3, 2], "best": 2,
    "controller": {"kind": "proposed", "Lam": 3.736, "k_s": 1.102},
}


def _embedded(page: str) -> list[bytes]:
    return [base64.b64decode(data) for data in re.findall(r"src='data:image/png;base64,([^']+)'", page)]


def test_the_study_writer_reads_the_result_saves_the_figure_and_wraps_the_page(tmp_path):
    (tmp_path / "study.json").write_text(json.dumps({"value": 3}))
    seen = {}

    def draw(result):
        fig = Figure(figsize=(2, 1))
        fig.subplots().plot([0, result["value"]])
        return fig

    def page(result, pngs):
        seen.update(result=result, pngs=pngs)
        return "A <study> & its title", f"<p>value {result['value']}</p>"

    path = write_study_report(tmp_path, "study.json", "curve", draw, page)
    assert path == tmp_path / "report.html"
    png = (tmp_path / "figures" / "curve.png").read_bytes()
    assert png.startswith(b"\x89PNG") and seen == {"result": {"value": 3}, "pngs": {"curve": png}}
    assert path.read_text() == page_head("A <study> & its title") + "<p>value 3</p>" + PAGE_END
    assert "<title>A &lt;study&gt; &amp; its title</title>" in path.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures", "report.html", "study.json"]  # no .tmp left


def test_the_boundary_and_tune_reports_come_from_their_result_files(tmp_path):
    for name, result, write, figure, title, rows in (
            ("boundary.json", BOUNDARY, write_boundary_report, "boundary",
             "Boundary search: sample_time at success rate 0.9", 1 + 1 + 1 + 4),  # two headers, a search, 4 probes
            ("tune.json", TUNE, write_tune_report, "tune", "Gain search: proposed, 4 trials of 4 draws", 1 + 4)):
        out = tmp_path / figure
        out.mkdir()
        (out / name).write_text(json.dumps(result))
        page = write(out).read_text()
        assert page.startswith(page_head(title)) and page.endswith(PAGE_END)
        assert _embedded(page) == [(out / "figures" / f"{figure}.png").read_bytes()]
        assert page.count("<tr>") == rows
