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

A store is opened read-only unless it is to be written (``report``, ``replay`` and the readers never change a
byte of it, and work on a read-only mount), and it is checked before use: an empty, truncated, foreign or
damaged file, or a manifest that does not match its own hash, is a :class:`CampaignError` naming the file, what
is wrong and what to do, and the file is left as it was. A store being written is locked (``flock`` on its
folder, released when the process ends however it ends), so a second ``--resume`` on it is refused.
"""

from __future__ import annotations

import functools
import json
import operator
import os
import re
import sqlite3
import time
from importlib import metadata
from pathlib import Path

from .. import metric_table
from .._files import replace_durably
from .distributions import CampaignError
from .spec import MAX_RUNS, Campaign, canonical_hash, from_normalized, value_picker

try:
    import fcntl
except ImportError:  # not POSIX: no lock (two runs on one store then fail at their first commit, store intact)
    fcntl = None

STORE_NAME = "campaign.sqlite"
NAN = float("nan")
FORMAT = "1"
AXES = metric_table.AXES
LIBRARIES = ("omniadapt", "numpy", "numba", "scipy")
METRIC_UNITS = {**{m.name: m.unit for m in metric_table.METRICS}, "diverged_at": "s"}


@functools.cache  # reading package metadata takes milliseconds, and the versions do not change in a process
def _versions() -> tuple[tuple[str, str], ...]:
    from .. import __version__

    return (("omniadapt", __version__), *((lib, metadata.version(lib)) for lib in LIBRARIES[1:]))


def versions() -> dict[str, str]:
    return dict(_versions())


@functools.cache  # the layout is fixed in a process
def metric_layout() -> tuple[tuple[str, int | None, str], ...]:
    """(Metrics field, axis index or None, column) for every stored metric: the rows of the metric table, a per-axis
    one as three columns ``name_x``, ``name_y``, ``name_theta``."""
    out = []
    for m in metric_table.METRICS:
        out += [(m.name, i, f"{m.name}_{ax}") for i, ax in enumerate(AXES)] if m.per_axis else [(m.name, None, m.name)]
    return tuple(out)


def param_column(name: str) -> str:
    return "p_" + re.sub(r"\W", "_", name)


def _q(col: str) -> str:
    return '"' + col.replace('"', '""') + '"'


SQLITE_MAGIC = b"SQLite format 3\x00"
MANIFEST_KEYS = ("format", "campaign", "hash", "versions", "metric_columns", "param_columns")
FRESH_START = "run the campaign again into a new --out (or restore the file from a copy)"


def _uri(path: Path, mode: str) -> str:
    """The SQLite URI of ``path`` with query ``mode`` (the characters a URI path gives a meaning escaped)."""
    return "file:" + str(path.resolve()).replace("%", "%25").replace("?", "%3f").replace("#", "%23") + "?" + mode


def _connect(path: Path, *, writable: bool) -> sqlite3.Connection:
    """A connection in explicit-transaction mode; read-only unless ``writable`` (then WAL, set by create)."""
    con = sqlite3.connect(_uri(path, "mode=rw" if writable else "mode=ro"), uri=True, isolation_level=None)
    if writable:
        con.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: a committed chunk survives a process kill
    return con


def _connect_readonly(path: Path) -> sqlite3.Connection:
    """Read-only; on a read-only folder, where SQLite cannot make the WAL index (``-shm``) a WAL store needs,
    as an immutable file: nothing can be writing it there."""
    con = _connect(path, writable=False)
    try:
        con.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
        return con
    except sqlite3.OperationalError:  # "unable to open database file", "attempt to write a readonly database"
        con.close()
    return sqlite3.connect(_uri(path, "mode=ro&immutable=1"), uri=True, isolation_level=None)


def _check_file(path: Path) -> None:
    """Refuse what is not a whole SQLite file, from its header alone (SQLite itself would call a truncated file
    "malformed" only when a query reaches the missing pages)."""
    if not path.is_file():
        raise CampaignError(f"{path}: not a file; give the --out folder of a campaign run")
    try:
        with path.open("rb") as fh:
            head = fh.read(100)
    except OSError as exc:
        raise CampaignError(f"{path}: cannot be read ({exc.strerror}); check its permissions") from None
    size = path.stat().st_size
    if size == 0:
        raise CampaignError(f"{path}: an empty file, not a campaign store; remove it, then {FRESH_START}")
    if not head.startswith(SQLITE_MAGIC[:len(head)]) or len(head) < len(SQLITE_MAGIC):
        what = "truncated" if SQLITE_MAGIC.startswith(head) else "not an SQLite database"
        raise CampaignError(f"{path}: not a campaign store ({what}); give the --out folder of a campaign run, or "
                            f"{FRESH_START}")
    if len(head) < 100:
        raise CampaignError(f"{path}: damaged campaign store (truncated to {size} bytes); {FRESH_START}")
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    wal = path.with_name(path.name + "-wal")
    if wal.exists() and wal.stat().st_size:  # a process killed mid-checkpoint: the WAL holds what the file lacks
        return
    if head[24:28] == head[92:96] and page >= 512 and size < page * pages:  # the page count is valid (SQLite's rule)
        raise CampaignError(f"{path}: damaged campaign store (truncated: {size:,} bytes of {page * pages:,}); "
                            f"{FRESH_START}")


def _lock(out_dir: Path) -> int | None:
    """An exclusive lock on the store's folder for the process that writes the store: the descriptor (closing it,
    or the process ending in any way, releases the lock), or a CampaignError if another process holds it."""
    if fcntl is None:
        return None
    fd = os.open(out_dir, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise CampaignError(f"{out_dir / STORE_NAME}: another process is running this campaign (the store is "
                            "locked); wait for it to finish, or stop it, then --resume") from None
    return fd


def _unlock(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)


def _build(tmp: Path, campaign: Campaign, metrics, params: dict[str, str]) -> None:
    """Write an empty store for ``campaign`` to ``tmp``."""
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


class CampaignStore:
    """A campaign's results: open one with :func:`open_store`.

    Parameters
    ----------
    out_dir : str or Path
        The folder that holds the store (campaign.sqlite).
    writable : bool
        Open it to add runs: takes the folder's exclusive lock (a second writer is refused); readers open it
        read-only and never wait.
    _lock_fd : int, optional
        Internal: the lock that ``CampaignStore.create`` already holds.

    Raises
    ------
    CampaignError
        If there is no store there, or it is not one this omniadapt reads.
    """

    def __init__(self, out_dir: str | Path, *, writable: bool = False, _lock_fd: int | None = None):
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / STORE_NAME
        self._con = None
        self._lock_fd = _lock_fd
        try:
            if not self.path.exists():
                raise CampaignError(f"{self.path}: no campaign store here (run `omniadapt campaign run` first)")
            if writable and self._lock_fd is None:
                self._lock_fd = _lock(self.out_dir)  # before anything reads it: a second writer is refused at once
            _check_file(self.path)
            try:
                self._con = _connect(self.path, writable=True) if writable else _connect_readonly(self.path)
            except sqlite3.Error as exc:
                raise CampaignError(f"{self.path}: cannot be opened ({exc}); check the file and its folder") from None
            self._load()
        except BaseException:
            self.close()
            raise
        self._errors_stored: bool | None = None  # see write_chunk

    def _damaged(self, why: str) -> CampaignError:
        return CampaignError(f"{self.path}: damaged campaign store ({why}); {FRESH_START}")

    def _query(self, sql: str, args: tuple = ()) -> list[tuple]:
        """All rows of a query; a file SQLite cannot read is a CampaignError naming it."""
        try:
            return self._con.execute(sql, args).fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._damaged(f"SQLite: {exc}") from None

    def _load(self) -> None:
        """Read the manifest and check it: its own hash, its layout against the tables."""
        try:
            tables = {name for (name,) in self._con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        except sqlite3.DatabaseError as exc:
            raise self._damaged(f"SQLite: {exc}") from None
        if "manifest" not in tables:
            raise CampaignError(f"{self.path}: not a campaign store (an SQLite database without a manifest table); "
                                "give the --out folder of a campaign run, or use another --out")
        rows = self._query("SELECT key, value FROM manifest")
        try:
            manifest = {k: json.loads(v) for k, v in rows}
        except (TypeError, ValueError):
            raise self._damaged("its manifest holds a value that is not JSON") from None
        if manifest.get("format") != FORMAT:
            raise CampaignError(f"{self.path}: store format {manifest.get('format')!r}, this omniadapt reads "
                                f"{FORMAT!r}; read it with the omniadapt that wrote it, or {FRESH_START}")
        missing = [k for k in MANIFEST_KEYS if k not in manifest]
        if missing:
            raise self._damaged(f"its manifest lacks {', '.join(missing)}")
        try:
            same = isinstance(manifest["campaign"], dict) and canonical_hash(manifest["campaign"]) == manifest["hash"]
        except (TypeError, ValueError):  # e.g. a NaN, which the hash's JSON refuses
            same = False
        if not same:
            raise self._damaged("its manifest does not match its own hash: it was edited or damaged")
        try:
            campaign = from_normalized(manifest["campaign"])
            if not (isinstance(campaign.runs, int) and 1 <= campaign.runs <= MAX_RUNS and campaign.controllers
                    and all(isinstance(c, str) for c in campaign.controllers)):
                raise ValueError("runs or controllers out of range")
            metrics = [tuple(m) for m in manifest["metric_columns"]]
            cols = manifest["param_columns"]
            params = {name: cols[name] for name in campaign.parameter_names}  # design order
            columns = {"draw", "controller", "status", "diverged_at", "message", "kernel", "noise_seed",
                       *params.values(), *(c for _, _, c in metrics)}
            if not (isinstance(manifest["versions"], dict) and all(len(m) == 3 for m in metrics)):
                raise ValueError("versions or metric columns malformed")
        except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
            raise self._damaged(f"its manifest does not describe a campaign: {type(exc).__name__}: {exc}") from None
        have = {name for _, name, *_ in self._query("PRAGMA table_info(runs)")}
        lacking = sorted(columns - have)
        if lacking or "chunks" not in tables:
            what = "no runs table" if not have else ("no chunks table" if not lacking else
                                                     f"its runs table lacks {', '.join(lacking[:3])}")
            raise self._damaged(f"{what}, which its manifest promises")
        self.manifest = manifest
        self.campaign: Campaign = campaign
        self._metrics = metrics
        self._params = params

    # ---------------------------------------------------------------------------------------------- create

    @classmethod
    def create(cls, out_dir: str | Path, campaign: Campaign) -> CampaignStore:
        """A new, empty store for ``campaign`` (written to a temporary file and renamed: never half-made)."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / STORE_NAME
        tmp = out_dir / (STORE_NAME + ".tmp")
        metrics = metric_layout()
        params = {p.name: param_column(p.name) for p in campaign.parameters}
        if len(set(params.values())) != len(params):
            raise CampaignError(f"[uncertain]: parameter names {sorted(params)} collide as store columns")
        lock = _lock(out_dir)
        try:
            if path.exists():  # made by another process since the caller looked
                raise CampaignError(f"{path} exists: add --resume to continue that campaign, or choose another --out")
            tmp.unlink(missing_ok=True)
            try:
                _build(tmp, campaign, metrics, params)
                replace_durably(tmp, path)
            except (OSError, sqlite3.Error) as exc:
                tmp.unlink(missing_ok=True)
                why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
                raise CampaignError(f"{path}: cannot be created ({why}); free some space or choose another "
                                    "--out") from None
        except BaseException:
            _unlock(lock)
            raise
        return cls(out_dir, writable=True, _lock_fd=lock)  # it owns the lock from its first line (closes it on failure)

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
        try:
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
                if con.in_transaction:  # SQLite has rolled back itself after some errors (a full disk)
                    con.execute("ROLLBACK")
                raise
        except sqlite3.Error as exc:  # a full disk, a file gone read-only or damaged: every earlier chunk is kept
            raise CampaignError(f"{self.path}: cannot commit a chunk ({exc}); the chunks committed before are "
                                "kept: free some space (or fix the file's folder), then run again with --resume") \
                from None
        self._errors_stored = self._errors_stored or any(r["status"] == "error" for r in result.rows)

    # ------------------------------------------------------------------------------------------------ read

    def done(self) -> set[tuple[int, str]]:
        """The (draw, controller) pairs stored with a result (status other than "error")."""
        return set(self._query("SELECT draw, controller FROM runs WHERE status != 'error'"))

    def count(self) -> dict[str, int]:
        return dict(self._query("SELECT status, COUNT(*) FROM runs GROUP BY status"))

    def runs(self, *, controller: str | None = None, draw: int | None = None) -> list[dict]:
        """One dict per stored row, ordered by (draw, controller in campaign order): keys ``draw``, ``controller``,
        ``status``, ``diverged_at``, ``message``, ``kernel``, ``noise_seed``, every Metrics field by name (tuples
        rebuilt; None where it means nothing, as in Metrics) and ``params`` {name: value}."""
        order = {c: i for i, c in enumerate(self.campaign.controllers)}
        conds = [(c, v) for c, v in (("controller", controller), ("draw", draw)) if v is not None]
        where = ("WHERE " + " AND ".join(f"{c} = ?" for c, _ in conds)) if conds else ""
        try:
            cur = self._con.execute(f"SELECT * FROM runs {where}", tuple(v for _, v in conds))
            names = [d[0] for d in cur.description]
            records = cur.fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._damaged(f"SQLite: {exc}") from None
        out = []
        for rec in records:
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
        """Close the connection and release the write lock (both at most once)."""
        con, self._con = self._con, None
        lock, self._lock_fd = self._lock_fd, None
        try:
            if con is not None:
                con.close()
        finally:
            _unlock(lock)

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
