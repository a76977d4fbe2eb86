"""The one table of a run's metrics: name, unit, label, per axis or not, and where each is reported.

Everything that names a metric is derived from :data:`METRICS`: the fields of
:class:`omniadapt.simulation.Metrics` (in this order), the read-out of the compiled accumulator
(``simulation.batch``), the campaign store's columns and units, the campaign's ``summary.json`` and report, and the
``result`` of the command line's ``summary.json``. Adding a metric is one row here, its computation in
``simulation.metrics.metrics_from_arrays`` (the reference), one accumulation line in the compiled loops and its
read-out of their accumulator (``simulation.batch._FROM_ACCUMULATOR``: a row without one is a KeyError).

This module sits below every other one (it imports nothing of omniadapt), so any layer may read it.
"""

from __future__ import annotations

from dataclasses import dataclass

AXES = ("x", "y", "theta")  # a per-axis metric holds one value per component of the error e = [x, y, theta]


@dataclass(frozen=True)
class Metric:
    """One metric of a run.

    Parameters
    ----------
    name : str
        The field of Metrics, the store's column (per axis: ``name_x``, ``name_y``, ``name_theta``), the JSON key.
    unit : str
        Its unit; per axis, one unit per axis, comma-separated ("m, m, rad").
    label : str
        What it is, in a few words (tables, reports).
    doc : str
        The sentence of the Metrics docstring.
    per_axis : bool
        One value per axis of the error, [x, y, theta], instead of one number.
    rows : int
        Recorded rows it needs to mean anything (an integral or a variation needs two); with fewer, it is null.
    summarised : bool
        Whether a campaign's summary and report give its percentiles (per axis: of the largest axis).
    needs : str or None
        The simulation option without which it means nothing (None: always meaningful).
    """

    name: str
    unit: str
    label: str
    doc: str
    per_axis: bool = False
    rows: int = 0
    summarised: bool = False
    needs: str | None = None

    def summary_label(self) -> str:
        """The label of its campaign percentiles (of the largest axis, for a per-axis metric)."""
        return f"{self.label}, max over axes" if self.per_axis else self.label

    def summary_unit(self) -> str:
        """The unit of one number of it: a per-axis metric's largest axis is in any of its axes' units."""
        return " or ".join(dict.fromkeys(self.unit.split(", "))) if self.per_axis else self.unit


METRICS: tuple[Metric, ...] = (
    Metric("rms_error", "m, m, rad", "RMS error", "Root-mean-square error per axis.", per_axis=True, rows=1,
           summarised=True),
    Metric("max_error", "m, m, rad", "largest |e_i|", "Largest ``|e_i|`` per axis.", per_axis=True, rows=1),
    Metric("final_error", "m or rad (max over axes)", "final error",
           "``max_i |e_i|`` over the last ``final_window`` seconds (the whole run if shorter).", rows=1),
    Metric("final_error_axes", "m, m, rad", "final error per axis", "The same per axis.", per_axis=True, rows=1),
    Metric("settling_time", "s", "settling time",
           "The first time after which ``max_i |e_i|`` stays below ``settle_tol`` (None if never).", rows=1),
    Metric("control_energy", "V^2 s", "control energy", "int ||u||^2 dt.", rows=2, summarised=True),
    Metric("max_abs_voltage", "V", "peak |u|",
           "The peak ``|u_i|`` applied, or, for a run stopped by the voltage limit, the ``|u|`` that tripped it.",
           rows=1, summarised=True),
    Metric("total_variation", "V", "total variation of u",
           "sum_k ||u_k+1 - u_k||_1 (chattering). It is taken over the recorded rows, so it depends on the output "
           "grid: a grid coarser than the sample time sees only part of a sample-to-sample chatter.", rows=2,
           summarised=True),
    Metric("lost_track_at", "s", "lost track at",
           "The first time the error passed the lost-track bound (status \"lost_track\"), else None."),
    Metric("tv_per_second", "V/s", "total variation per second",
           "total_variation / (t_last - t_first), the chattering per second of run (None with a single row)."),
    Metric("saturation_fraction", "1", "time in saturation",
           "The fraction of rows at which some ``|u_i|`` is at the limit u_max (None when the run had no u_max).",
           summarised=True, needs="u_max"),
)


def metric(name: str) -> Metric:
    """The row of ``name`` (KeyError naming the known ones if there is none)."""
    for m in METRICS:
        if m.name == name:
            return m
    raise KeyError(f"no metric {name!r}: the metrics are {', '.join(m.name for m in METRICS)}")
