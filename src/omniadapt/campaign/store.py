"""The campaign store: ``DIR/campaign.sqlite`` (stdlib sqlite3, WAL mode), written by the parent process only.

Tables:

- ``manifest`` (key, value): the campaign's normalized content (JSON) and its SHA-256 hash, the versions of
  omniadapt, numpy, numba and scipy, and the store's column layout. A store refuses to mix configurations: a
  campaign whose hash (or library versions) differ cannot be resumed into it.
- ``runs``: one row per (draw, controller): the sampled parameter values (columns ``p_<name>``), ``status``,
  ``diverged_at``, ``message``, ``kernel``, ``noise_seed`` and every :class:`Metrics` field as columns (a 3-tuple
  as ``<field>_x``, ``<field>_y``, ``<field>_theta``).
- ``chunks``: one row per committed chunk (runs, seconds, worker): bookkeeping, never part of a result.

Each chunk is committed in one transaction, so a crash at any point leaves whole chunks only.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import operator
import re
import sqlite3
import time
import types
import typing
from importlib import metadata
from pathlib import Path

from .._files import replace_durably
from ..simulation.metrics import Metrics
from .distributions import CampaignError
from .spec import Campaign, from_normalized, value_picker

STORE_NAME = "campaign.sqlite"
NAN = float("nan")
FORMAT = "1"
AXES = ("x", "y", "theta")
LIBRARIES = ("omniadapt", "numpy", "numba", "scipy")
# Errors are max_i |e_i| or per axis [x, y, theta]: metres for x, y and radians for theta.
METRIC_UNITS = {"rms_error": "m, m, rad", "max_error": "m, m, rad", "final_error": "m or rad (max over axes)",
                "final_error_axes": "m, m, rad", "settling_time": "s", "control_energy": "V^2 s",
                "max_abs_voltage": "V", "total_variation": "V", "tv_per_second": "V/s", "saturation_fraction": "1",
                "lost_track_at": "s", "diverged_at": "s"}


@functools.cache  # reading package metadata takes milliseconds, and the versions do not change in a process
def _versions() -> tuple[tuple[str, str], ...]:
    from .. import __version__

    return (("omniadapt", __version__), *((lib, metadata.version(lib)) for lib in LIBRARIES[1:]))


def versions() -> dict[str, str]:
    return dict(_versions())


@functools.cache  # typing.get_type_hints takes about 0.5 ms, and the layout is fixed
def metric_layout() -> tuple[tuple[str, int | None, str], ...]:
    """(Metrics field, axis index or None, column) for every stored metric."""
    hints = typing.get_type_hints(Metrics)
    out = []
    for f in dataclasses.fields(Metrics):
        if f.name in ("status", "diverged_at"):
            continue
        hint = hints[f.name]  # tuple[float, float, float], possibly "| None"
        options = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
        if any(typing.get_origin(h) is tuple for h in options):
            out += [(f.name, i, f"{f.name}_{ax}") for i, ax in enumerate(AXES)]
        else:
            out.append((f.name, None, f.name))
    return tuple(out)


def param_column(name: str) -> str:
    return "p_" + re.sub(r"\W", "_", name)


def _q(col: str) -> str:
    return '"' + col.replace('"', '""') + '"'


def _connect(path: Path) -> sqlite3.Connection:
    con = sqlite3.connect(path, isolation_level=None)  # explicit BEGIN/COMMIT: one transaction per chunk
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: a committed chunk survives a process kill
    return con


class CampaignStore:
    """A campaign's results: open one with :func:`open_store`.

    Parameters
    ----------
    out_dir : str or Path
        The folder that holds the store (campaign.sqlite).

    Raises
    ------
    CampaignError
        If there is no store there, or it is not one this omniadapt reads.
    """

    def __init__(self, out_dir: str | Path):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / STORE_NAME
        if not self.path.exists():
            raise CampaignError(f"{self.path}: no campaign store here (run `omniadapt campaign run` first)")
        self._con = _connect(self.path)
        try:
            rows = self._con.execute("SELECT key, value FROM manifest").fetchall()
        except sqlite3.DatabaseError as exc:
            raise CampaignError(f"{self.path}: not a campaign store ({exc})") from None
        self.manifest = {k: json.loads(v) for k, v in rows}
        if self.manifest.get("format") != FORMAT:
            raise CampaignError(f"{self.path}: store format {self.manifest.get('format')!r}, this omniadapt reads "
                                f"{FORMAT!r}")
        self.campaign: Campaign = from_normalized(self.manifest["campaign"])
        self._metrics = [tuple(m) for m in self.manifest["metric_columns"]]
        cols = self.manifest["param_columns"]
        self._params = {name: cols[name] for name in self.campaign.parameter_names}  # design order
        self._errors_stored: bool | None = None  # see write_chunk

    # ---------------------------------------------------------------------------------------------- create

    @classmethod
    def create(cls, out_dir: str | Path, campaign: Campaign) -> CampaignStore:
        """A new, empty store for ``campaign`` (written to a temporary file and renamed: never half-made)."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / STORE_NAME
        tmp = out_dir / (STORE_NAME + ".tmp")
        tmp.unlink(missing_ok=True)
        metrics = metric_layout()
        params = {p.name: param_column(p.name) for p in campaign.parameters}
        if len(set(params.values())) != len(params):
            raise CampaignError(f"[uncertain]: parameter names {sorted(params)} collide as store columns")
        cols = ["draw INTEGER NOT NULL", "controller TEXT NOT NULL", "status TEXT NOT NULL", "diverged_at REAL",
                "message TEXT", "kernel TEXT", "noise_seed INTEGER"]
        cols += [f"{_q(c)} REAL" for c in params.values()]
        cols += [f"{_q(c)} REAL" for _, _, c in metrics]
        # A private file until the rename: no journal and no syncs while it is built (replace_durably syncs it
        # whole), then WAL, which the file keeps. About 15x cheaper than building it in WAL mode.
        con = sqlite3.connect(tmp, isolation_level=None)
        try:
            con.execute("PRAGMA journal_mode=OFF")
            con.execute("PRAGMA synchronous=OFF")
            con.execute("BEGIN")
            con.execute("CREATE TABLE manifest (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            con.execute(f"CREATE TABLE runs ({', '.join(cols)}, PRIMARY KEY (draw, controller)) WITHOUT ROWID")
            con.execute("CREATE TABLE chunks (chunk INTEGER PRIMARY KEY, runs INTEGER, seconds REAL, worker TEXT, "
                        "executor TEXT, committed REAL)")
            manifest = {"format": FORMAT, "campaign": campaign.normalized, "hash": campaign.hash,
                        "versions": versions(), "metric_columns": metrics, "param_columns": params,
                        "units": {p.name: p.unit for p in campaign.parameters}}
            con.executemany("INSERT INTO manifest VALUES (?, ?)",
                            [(k, json.dumps(v, sort_keys=True)) for k, v in manifest.items()])
            con.execute("COMMIT")
            con.execute("PRAGMA journal_mode=WAL")
        finally:
            con.close()
        replace_durably(tmp, path)
        return cls(out_dir)

    def check_matches(self, campaign: Campaign) -> None:
        """Refuse (CampaignError) to resume ``campaign`` into this store unless it is the same configuration."""
        if self.manifest["hash"] != campaign.hash:
            old, new = self.manifest["campaign"], campaign.normalized
            diff = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
            raise CampaignError(f"{self.path} holds a different campaign (hash {self.manifest['hash'][:12]} != "
                                f"{campaign.hash[:12]}; differs in: {', '.join(diff)}); use a new --out, or the "
                                "campaign file it was made from")
        here = versions()
        if self.manifest["versions"] != here:
            diff = [f"{k} {self.manifest['versions'].get(k)} -> {here[k]}" for k in here
                    if self.manifest["versions"].get(k) != here[k]]
            raise CampaignError(f"{self.path} was made with other library versions ({'; '.join(diff)}): its results "
                                "would mix with different bits; use a new --out")

    # ----------------------------------------------------------------------------------------------- write

    def write_chunk(self, result, executor: str = "") -> None:
        """Commit one ChunkResult in one transaction (replacing the "error" rows of its pairs, if retried)."""
        names = ["draw", "controller", "status", "diverged_at", "message", "kernel", "noise_seed",  # as in vals
                 *self._params.values(), *(c for _, _, c in self._metrics)]
        sql = f"INSERT INTO runs ({', '.join(map(_q, names))}) VALUES ({', '.join('?' * len(names))})"
        # Getters run in C; a per-axis metric is one field of the row, spread over its three columns. A missing
        # value is bound as NaN, which SQLite stores as NULL (its rule for a NaN double, so a NaN metric is NULL
        # too), because Python's sqlite3 passes None through its adapter lookup (a third of the insert's time).
        head, tail = operator.itemgetter("draw", "controller", "status"), operator.itemgetter("message", "kernel",
                                                                                            "noise_seed")
        params = value_picker(self._params)
        fields = [(f, a is not None) for f, a, _ in self._metrics if a in (None, 0)]
        metrics, per_axis = operator.itemgetter(*(f for f, _ in fields)), [ax for _, ax in fields]
        nan1, nan3 = (NAN,), (NAN, NAN, NAN)
        values = []
        for row in result.rows:
            t_div = row["diverged_at"]
            vals = [*head(row), NAN if t_div is None else t_div, *tail(row), *params(row["params"])]
            for v, ax in zip(metrics(row), per_axis, strict=True):
                if v is None:
                    vals += nan3 if ax else nan1
                elif ax:
                    vals += v
                else:
                    vals.append(v)
            values.append(vals)
        con = self._con
        if self._errors_stored is None:  # once per store opened: is there an "error" row a retry replaces?
            self._errors_stored = bool(con.execute("SELECT EXISTS (SELECT 1 FROM runs WHERE status = 'error')")
                                       .fetchone()[0])
        con.execute("BEGIN IMMEDIATE")
        try:
            if self._errors_stored:
                con.executemany("DELETE FROM runs WHERE draw = ? AND controller = ? AND status = 'error'",
                                [(r["draw"], r["controller"]) for r in result.rows])
            con.executemany(sql, values)
            next_id = con.execute("SELECT COALESCE(MAX(chunk), -1) + 1 FROM chunks").fetchone()[0]
            con.execute("INSERT INTO chunks VALUES (?, ?, ?, ?, ?, ?)",
                        (next_id, len(values), float(result.seconds), result.worker, executor, time.time()))
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        self._errors_stored = self._errors_stored or any(r["status"] == "error" for r in result.rows)

    # ------------------------------------------------------------------------------------------------ read

    def done(self) -> set[tuple[int, str]]:
        """The (draw, controller) pairs stored with a result (status other than "error")."""
        return {(d, c) for d, c in self._con.execute("SELECT draw, controller FROM runs WHERE status != 'error'")}

    def count(self) -> dict[str, int]:
        return dict(self._con.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall())

    def runs(self, *, controller: str | None = None, draw: int | None = None) -> list[dict]:
        """One dict per stored row, ordered by (draw, controller in campaign order): keys ``draw``, ``controller``,
        ``status``, ``diverged_at``, ``message``, ``kernel``, ``noise_seed``, every Metrics field by name (tuples
        rebuilt; None where it means nothing, as in Metrics) and ``params`` {name: value}."""
        order = {c: i for i, c in enumerate(self.campaign.controllers)}
        conds = [(c, v) for c, v in (("controller", controller), ("draw", draw)) if v is not None]
        where = ("WHERE " + " AND ".join(f"{c} = ?" for c, _ in conds)) if conds else ""
        cur = self._con.execute(f"SELECT * FROM runs {where}", tuple(v for _, v in conds))
        names = [d[0] for d in cur.description]
        out = []
        for rec in cur:
            raw = dict(zip(names, rec, strict=True))
            row = {k: raw[k] for k in ("draw", "controller", "status", "diverged_at", "message", "kernel",
                                       "noise_seed")}
            for field, axis, col in self._metrics:  # NULL is None: a metric that means nothing for this run
                if axis is None:
                    row[field] = raw[col]
                else:
                    row.setdefault(field, [])
                    row[field].append(raw[col])
            for field, axis, _ in self._metrics:
                if axis is not None and isinstance(row[field], list):
                    row[field] = None if all(v is None for v in row[field]) else tuple(row[field])
            row["params"] = {name: raw[col] for name, col in self._params.items()}
            out.append(row)
        out.sort(key=lambda r: (r["draw"], order.get(r["controller"], len(order))))
        return out

    def to_dataframe(self):
        """The runs as a pandas DataFrame, one row per (draw, controller): parameters as columns named after
        them, metrics flattened (``rms_error_x``, ...). Needs pandas (``pip install omniadapt[pandas]``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_dataframe needs pandas: pip install 'omniadapt[pandas]'") from None
        records = []
        for r in self.runs():
            rec = {k: r[k] for k in ("draw", "controller", "status", "diverged_at", "message", "kernel",
                                     "noise_seed")}
            rec.update(r["params"])
            for field, axis, col in self._metrics:
                v = r[field]
                rec[col] = (v if axis is None else v[axis]) if v is not None else None
            records.append(rec)
        cols = ["draw", "controller", "status", "diverged_at", "message", "kernel", "noise_seed",
                *self._params, *(c for _, _, c in self._metrics)]
        df = pd.DataFrame.from_records(records, columns=cols)
        df.attrs["units"] = self.units()
        return df

    def to_xarray(self):
        """The runs as an xarray Dataset with dims ``draw`` x ``controller`` (and ``axis`` for per-axis metrics),
        the sampled parameters as coordinates along ``draw`` and units in each variable's attrs. Needs xarray
        (``pip install omniadapt[xarray]``)."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("to_xarray needs xarray: pip install 'omniadapt[xarray]'") from None
        import numpy as np

        ctrls = list(self.campaign.controllers)
        n = self.campaign.runs
        ci = {c: i for i, c in enumerate(ctrls)}
        shape = (n, len(ctrls))
        status = np.full(shape, "", dtype=object)
        div = np.full(shape, np.nan)
        metrics = {f: np.full(shape if a is None else (*shape, 3), np.nan) for f, a, _ in self._metrics}
        params = {name: np.full(n, np.nan) for name in self._params}
        for r in self.runs():
            d, c = r["draw"], ci[r["controller"]]
            status[d, c] = r["status"]
            div[d, c] = np.nan if r["diverged_at"] is None else r["diverged_at"]
            for name, v in r["params"].items():
                params[name][d] = v
            for field, axis, _ in self._metrics:
                v = r[field]
                if v is None:
                    continue
                if axis is None:
                    metrics[field][d, c] = v
                else:
                    metrics[field][d, c, axis] = v[axis]
        units = self.units()
        data = {"status": (("draw", "controller"), status.astype(str)),
                "diverged_at": (("draw", "controller"), div, {"units": "s"})}
        for field, arr in metrics.items():
            dims = ("draw", "controller") if arr.ndim == 2 else ("draw", "controller", "axis")
            data[field] = (dims, arr, {"units": units.get(field, "")})
        coords = {"draw": np.arange(n), "controller": ctrls, "axis": list(AXES)}
        coords.update({name: ("draw", v, {"units": units.get(name, "")}) for name, v in params.items()})
        return xr.Dataset(data, coords=coords, attrs={"campaign_hash": self.manifest["hash"]})

    def units(self) -> dict[str, str]:
        """Units of every metric and parameter."""
        return {**METRIC_UNITS, **self.manifest.get("units", {})}

    def pending(self) -> list[tuple[int, str]]:
        """The pairs still to run (never stored, or stored as "error"), in (draw, controller) order."""
        done = self.done()
        return [(d, c) for d in range(self.campaign.runs) for c in self.campaign.controllers if (d, c) not in done]

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> CampaignStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_store(out_dir: str | Path) -> CampaignStore:
    """The store of the campaign run into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        The ``out_dir`` the campaign ran into.

    Returns
    -------
    CampaignStore
    """
    return CampaignStore(out_dir)
