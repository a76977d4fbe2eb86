"""One metric table (omniadapt.metric_table.METRICS): every output that names a metric is derived from it, so a
metric added to the table reaches Metrics, the CLI's summary.json, the campaign store, its summary.json and its
report, and none is silently dropped."""

from __future__ import annotations

import dataclasses
import json
import os
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

import omniadapt as oa
from omniadapt import metric_table
from omniadapt.campaign.store import METRIC_UNITS, metric_layout
from omniadapt.cli.output import metrics_row
from omniadapt.simulation import Metrics, batch

SRC = Path(__file__).resolve().parents[1] / "src"


def test_metrics_fields_are_the_table_in_its_order():
    names = [f.name for f in dataclasses.fields(Metrics)]
    assert names == ["status", "diverged_at", *(m.name for m in metric_table.METRICS)]
    assert set(METRIC_UNITS) == {*names[2:], "diverged_at"}
    assert [c for _, _, c in metric_layout()] == [
        c for m in metric_table.METRICS
        for c in ([f"{m.name}_{ax}" for ax in metric_table.AXES] if m.per_axis else [m.name])]


def test_every_metric_of_a_run_is_in_the_cli_summary():
    """The CLI's summary.json "result" (metrics_row) holds every field of Metrics, with its value (a list for a
    per-axis one), for a run with rows and for one without."""
    res = oa.simulate(oa.paper_robot(), oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE, 0.5,
                      mode="sampled", backend="numpy", u_max=12.0)
    row, m = metrics_row(res), res.metrics()
    for f in dataclasses.fields(Metrics):
        value = getattr(m, f.name)
        assert f.name in row, f"metrics_row drops the metric {f.name}"
        if f.name != "status":
            assert row[f.name] == (list(value) if isinstance(value, tuple) else value), f.name


def test_the_accumulator_read_out_covers_the_table():
    """Every metric but lost_track_at (the batch's own) is read out of the compiled accumulator: a row without its
    read-out would be a KeyError, so the table and the read-out agree."""
    assert set(batch._FROM_ACCUMULATOR) == {m.name for m in metric_table.METRICS} - {"lost_track_at"}


# A metric added to the table, as a contributor would: one row, its computation in metrics_from_arrays and its
# read-out of the compiled accumulator (here the peak voltage's slot halved, a stand-in for its own accumulation).
ADD_METRIC = textwrap.dedent("""
    import dataclasses, sys
    import numpy as np
    from omniadapt import metric_table
    metric_table.METRICS = (*metric_table.METRICS, metric_table.Metric(
        "mean_abs_voltage", "V", "mean |u|", "The mean of |u_i| over the rows.", rows=1, summarised=True))
    from omniadapt.fast import loops
    from omniadapt.simulation import batch, metrics
    plain = metrics.metrics_from_arrays
    def with_mean(t, e, u, *args, **kwargs):
        m = plain(t, e, u, *args, **kwargs)
        return dataclasses.replace(m, mean_abs_voltage=float(np.mean(np.abs(u))) if len(t) else None)
    metrics.metrics_from_arrays = with_mean
    batch._FROM_ACCUMULATOR["mean_abs_voltage"] = lambda acc, rows, span, reached, u_max: float(acc[loops.A_MAXU]) / 2
    from omniadapt.cli.main import main
    args = " ".join(sys.argv[1:]).split(" :: ")  # the commands, one after another in this process
    sys.exit(max(main(command.split()) for command in args))
""")

SCENARIO = """robot = "paper"
[controller]
kind = "proposed"
[reference]
kind = "circle"
radius = 0.5
omega = 0.2
[simulation]
t_final = 0.5
mode = "sampled"
sample_time = 0.001
"""

CAMPAIGN = """controllers = ["proposed"]
runs = 4
seed = 1
robot = "paper"
[reference]
kind = "circle"
radius = 0.5
omega = 0.2
[simulation]
t_final = 0.5
mode = "sampled"
sample_time = 0.001
[uncertain]
m = {dist = "uniform", low = 9.0, high = 11.0}
"""


def _cli(tmp_path: Path, *args: str) -> None:
    """The command lines ``args`` (joined by "::") in one process that has added the metric."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", ADD_METRIC, *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]


def test_a_metric_added_to_the_table_reaches_every_output(tmp_path):
    (tmp_path / "run.toml").write_text(SCENARIO)
    (tmp_path / "study.toml").write_text(CAMPAIGN)
    _cli(tmp_path, "simulate", "run.toml", "--out", "run", "::", "campaign", "run", "study.toml", "--out", "study")
    result = json.loads((tmp_path / "run" / "summary.json").read_text())["result"]
    assert result["mean_abs_voltage"] > 0.0  # computed on the run's rows, not a placeholder
    db = sqlite3.connect(tmp_path / "study" / "campaign.sqlite")
    try:
        columns = [row[1] for row in db.execute("PRAGMA table_info(runs)")]
        stored = np.array(db.execute("SELECT mean_abs_voltage, max_abs_voltage FROM runs").fetchall())
    finally:
        db.close()
    assert "mean_abs_voltage" in columns and len(stored) == 4
    np.testing.assert_array_equal(stored[:, 0], stored[:, 1] / 2)  # the read-out's value, stored as it came
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    assert summary["effort_metrics"]["mean_abs_voltage"] == "mean |u|"
    assert summary["controllers"]["proposed"]["mean_abs_voltage"]["p50"] > 0.0
    report = (tmp_path / "study" / "report.html").read_text()
    assert "mean |u|" in report
