"""Shared output helpers of the commands: figures, the metrics row of summary.json, the terminal table."""

from __future__ import annotations

import json
import math
from pathlib import Path

from .._format import fmt

# Metrics that need recorded rows: none without rows (errors, peak voltage), or an interval, i.e. two rows (an
# integral or a variation over time). Where they mean nothing, summary.json says null, never 0.
_NEED_ROWS = {"final_error": 1, "final_error_axes": 1, "max_error": 1, "rms_error": 1, "max_abs_voltage": 1,
              "settling_time": 1, "control_energy": 2, "total_variation": 2}

_AXES = ("final_error_axes", "max_error", "rms_error")  # per-axis fields: a list of three even when empty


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
    """The summary fields of one run (JSON-safe)."""
    m = result.metrics()
    row = {
        "status": result.status,
        "diverged_at": result.diverged_at,
        "message": result.message,
        "lost_track_at": m.lost_track_at,
        "final_error": m.final_error,
        "final_error_axes": None if m.final_error_axes is None else list(m.final_error_axes),
        "max_error": None if m.max_error is None else list(m.max_error),
        "rms_error": None if m.rms_error is None else list(m.rms_error),
        "max_abs_voltage": m.max_abs_voltage,
        "settling_time": m.settling_time,
        "control_energy": m.control_energy,
        "total_variation": m.total_variation,
        "tv_per_second": m.tv_per_second,
        "saturation_fraction": m.saturation_fraction,
    }
    rows = len(result.t)
    for key, need in _NEED_ROWS.items():
        if rows < need:
            row[key] = [None, None, None] if key in _AXES else None
    return {k: _json_safe(v) for k, v in row.items()}


#: The terminal table's columns: metrics_row's key and its unit (errors per axis are x/y/theta in m/m/rad, and
#: final_error, the largest |e_i|, is in m or rad).
TABLE_COLUMNS = (("status", ""), ("diverged_at", "s"), ("final_error", "m|rad"), ("rms_error", "m/m/rad"),
                 ("max_abs_voltage", "V"), ("settling_time", "s"), ("control_energy", "V^2 s"),
                 ("tv_per_second", "V/s"), ("saturation_fraction", "0-1"))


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
