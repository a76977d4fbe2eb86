"""Shared output helpers of the commands: figures, the metrics row of summary.json, the terminal table."""

from __future__ import annotations

import json
import math
from pathlib import Path

from .. import metric_table
from .._format import fmt


def save_figure(out, fig, stem: str) -> None:
    """Write ``stem``.png and ``stem``.pdf into the OutputFolder ``out``, each atomically."""
    out.write(f"{stem}.png", lambda path: fig.savefig(path, dpi=120, format="png"))
    out.write(f"{stem}.pdf", lambda path: fig.savefig(path, format="pdf"))


def _json_safe(v):
    """A metric that is NaN or infinite (undefined, or beyond a float) becomes null, never a NaN literal."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


def _echo(v):
    """An input echoed into summary.json: a non-finite number as the string TOML spells it ("inf", "nan")."""
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, dict):
        return {str(k): _echo(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_echo(x) for x in v]
    return v


def dump_json(path: Path, data: dict) -> None:
    """Strict JSON (no NaN or Infinity literals, which JSON does not have)."""
    Path(path).write_text(json.dumps(_echo(data), indent=2, default=str, allow_nan=False))


def metrics_row(result) -> dict:
    """The summary fields of one run (JSON-safe): its status, when it diverged, its message, then every metric of
    the metric table. A metric that needs more recorded rows than the run has (none: errors, peak voltage; two: an
    integral or a variation over time) is null, never 0, and a per-axis one then a list of three nulls."""
    m = result.metrics()
    row = {"status": result.status, "diverged_at": result.diverged_at, "message": result.message}
    rows = len(result.t)
    for metric in metric_table.METRICS:
        value = getattr(m, metric.name)
        if rows < metric.rows:
            value = [None] * len(metric_table.AXES) if metric.per_axis else None
        elif metric.per_axis and value is not None:
            value = list(value)
        row[metric.name] = value
    return {k: _json_safe(v) for k, v in row.items()}


def short_unit(unit: str) -> str:
    """A unit of the metric table as a terminal column header writes it: "m, m, rad" -> "m/m/rad", "m or rad (max
    over axes)" -> "m|rad", a fraction "1" -> "0-1"."""
    unit = unit.split(" (")[0].replace(", ", "/").replace(" or ", "|")
    return "0-1" if unit == "1" else unit


#: The terminal table's columns: metrics_row's key and its unit (errors per axis are x/y/theta in m/m/rad, and
#: final_error, the largest |e_i|, is in m or rad).
TABLE_COLUMNS = (("status", ""), ("diverged_at", "s"), *(
    (name, short_unit(metric_table.metric(name).unit))
    for name in ("final_error", "rms_error", "max_abs_voltage", "settling_time", "control_energy", "tv_per_second",
                 "saturation_fraction")))


def header(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def print_rows(rows: list[list[str]]) -> None:
    """Print a table (its first row is the header) with aligned columns and a rule under the header."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for i, row in enumerate(rows):
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
        if i == 0:
            print("  ".join("-" * w for w in widths))


def print_table(rows: dict) -> None:
    """One line per run: ``rows`` maps the controller's kind (or the run's name) to its metrics_row."""
    print_rows([["controller", *(header(c, unit) for c, unit in TABLE_COLUMNS)]]
               + [[name, *(fmt(r[c]) for c, _ in TABLE_COLUMNS)] for name, r in rows.items()])


def plant_line(plant_stats: dict) -> str | None:
    """One line on what a contact plant did that the model cannot (slip, wheels off the floor), or None."""
    if "slip_max" not in plant_stats:
        return None
    slip = ", ".join(f"{v:.3g}" for v in plant_stats["slip_max"])
    lost = plant_stats["contact_loss_fraction"]
    line = (f"MuJoCo plant: slip max per wheel {slip} m/s; wheel off the floor "
            f"{', '.join(f'{100 * v:.1f}' for v in lost)} % of the samples")
    worst = max(range(len(lost)), key=lambda i: lost[i])
    if lost[worst] > 0.1:  # the model's no-slip, on-the-floor assumption (4) plainly fails
        line += (f" (wheel {worst + 1} is off the floor for {100 * lost[worst]:.0f} % of the run: the no-slip "
                 "model of Section II does not describe this run)")
    return line
