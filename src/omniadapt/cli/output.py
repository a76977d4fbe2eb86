"""Shared output helpers of the commands: figures, the metrics row of summary.json, the terminal table."""

from __future__ import annotations

from pathlib import Path

from .._format import fmt


def save_figure(fig, stem: Path) -> None:
    """Write ``stem``.png and ``stem``.pdf."""
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))


def _json_safe(v):
    """NaN (an error undefined because a run ended before its first row) becomes null, never a NaN literal."""
    if isinstance(v, float) and v != v:
        return None
    if isinstance(v, list):
        return [_json_safe(x) for x in v]
    return v


def metrics_row(result) -> dict:
    """The summary fields of one run (JSON-safe)."""
    m = result.metrics()
    row = {
        "status": result.status,
        "diverged_at": result.diverged_at,
        "message": result.message,
        "final_error": m.final_error,
        "rms_error": None if m.rms_error is None else list(m.rms_error),
        "max_abs_voltage": m.max_abs_voltage,
        "settling_time": m.settling_time,
        "control_energy": m.control_energy,
        "total_variation": m.total_variation,
        "tv_per_second": m.tv_per_second,
        "saturation_fraction": m.saturation_fraction,
    }
    return {k: _json_safe(v) for k, v in row.items()}


def print_table(rows: dict) -> None:
    cols = ("status", "diverged_at", "final_error", "rms_error", "max_abs_voltage", "settling_time",
            "control_energy", "tv_per_second", "saturation_fraction")
    table = [["controller", *cols]] + [[name, *(fmt(r[c]) for c in cols)] for name, r in rows.items()]
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    for i, row in enumerate(table):
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)))
        if i == 0:
            print("  ".join("-" * w for w in widths))
