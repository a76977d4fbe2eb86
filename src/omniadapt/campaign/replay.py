"""Replaying one stored run: the same parameters and the same noise seed through the same compiled loop give
the same bits, so the replayed metrics equal the stored ones exactly (checked on every replay).

Two calls, one purpose each: the row again through :func:`simulate_batch` with one run (the code path that
stored it: its metrics accumulate in the compiled loop, in sample order), compared with the store; and the run
through :func:`simulate` on the compiled backend (the same loop, the same noise), whose SimResult -- every
series -- is returned. A test checks that the two trajectories agree bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

from .._checks import describe
from ..simulation.batch import KERNELS
from .build import RunBuilder
from .chunk import METRIC_NAMES, run_batch, simulate_run
from .store import open_store


class ReplayMismatchWarning(UserWarning):
    """A replay whose metrics differ from the stored ones (a different library build or kernel)."""


def _same(a, b) -> bool:
    if isinstance(a, (tuple, list)) or isinstance(b, (tuple, list)):
        return a is not None and b is not None and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if a is None or b is None:
        return a is None and b is None
    return (math.isnan(a) and math.isnan(b)) or a == b


def stored_row(out_dir: str | Path, draw: int, controller: str) -> tuple[dict, object]:
    """(the stored row, the store) of (draw, controller); ValueError naming what exists otherwise."""
    store = open_store(out_dir)
    c = store.campaign
    if controller not in c.controllers:
        raise ValueError(f"controller {controller!r}: the campaign ran {', '.join(c.controllers)}")
    if isinstance(draw, bool) or not isinstance(draw, int) or not 0 <= draw < c.runs:
        raise ValueError(f"draw {describe(draw)}: must be a whole number from 0 to {c.runs - 1}")
    rows = store.runs(controller=controller, draw=draw)
    if not rows:
        raise ValueError(f"draw {draw}, controller {controller!r}: not in the store yet (resume the campaign)")
    return rows[0], store


def scenario_of(out_dir: str | Path, draw: int, controller: str) -> dict:
    """The scenario file (as a dict) that runs (draw, controller) alone with ``omniadapt simulate``."""
    row, store = stored_row(out_dir, draw, controller)
    return RunBuilder(store.campaign).scenario(row["params"], controller, row["noise_seed"])


def _kernel_option(kernel: str) -> dict:
    """Ask simulate_batch for the compiled kernel that stored the row (a row replays bit for bit only on its own
    kernel). A row run one by one through simulate ("simulate": a plant or controller without a batch kernel) gets
    that path again by itself."""
    if kernel in KERNELS and kernel != "auto":
        return {"kernel": kernel}
    return {}


def replay(out_dir: str | Path, draw: int, controller: str):
    """Run (draw, controller) of the campaign in ``out_dir`` again and return its SimResult.

    The run is rebuilt from the store alone (its sampled values and noise seed). ``result.options["campaign"]``
    records the draw, the controller, the stored kernel and whether the stored metrics were reproduced exactly
    (``metrics_match``, and the fields that ``differ``); a mismatch also warns with ``ReplayMismatchWarning``.
    """
    row, store = stored_row(out_dir, draw, controller)
    try:
        spec = RunBuilder(store.campaign).build(row["params"], controller, row["noise_seed"])
        again = run_batch([spec], **_kernel_option(row["kernel"])).runs[0]
        # The series come from simulate (the same compiled loop, the same bits); the metrics are the ones the
        # row's kernel accumulated, which a recomputation from the series matches only to round-off.
        result = dataclasses.replace(simulate_run(spec), loop_metrics=again.metrics)
    finally:
        store.close()
    if row["status"] == "error":
        differ = []
    else:
        differ = [f for f in METRIC_NAMES if not _same(getattr(again.metrics, f), row[f])]
        differ = (["status"] if again.status != row["status"] else []) + differ
    result.options["campaign"] = {"draw": draw, "controller": controller, "kernel": row["kernel"],
                                  "stored_status": row["status"], "metrics_match": not differ, "differ": differ,
                                  "campaign_hash": store.manifest["hash"]}
    if differ:
        warnings.warn(f"replay of draw {draw}, {controller}: {', '.join(differ)} differ from the store "
                      f"(stored by kernel {row['kernel']!r}, library versions {store.manifest['versions']})",
                      ReplayMismatchWarning, stacklevel=2)
    return result
