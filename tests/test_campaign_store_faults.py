"""Stores that cannot be used: damaged, truncated, foreign, tampered, locked, read-only or on a full disk.

Every one gives one line naming the file (exit status 2 from the command line), never a traceback, and a refused
file is left as it was, byte for byte. The stores here are made without running a simulation (rows of status
"error" from :func:`error_result`), so that the file surface is what is tested, quickly.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from hypothesis import given
from hypothesis import strategies as st

from omniadapt.campaign import CampaignError, ChunkJob, error_result, open_store, parse_campaign, run_campaign
from omniadapt.campaign import report as report_module
from omniadapt.campaign import store as store_module
from omniadapt.campaign.spec import canonical_hash
from omniadapt.campaign.store import STORE_NAME, CampaignStore
from omniadapt.cli.main import main

CAMPAIGN = {
    "controllers": ["proposed", "oracle"], "runs": 6, "seed": 3, "save_series": "none",
    "simulation": {"t_final": 0.05, "mode": "sampled"},
    "uncertain": {"m": {"dist": "uniform", "low": 7.0, "high": 9.0}},
}
SRC = str(Path(__file__).resolve().parents[1] / "src")


def _chunk(campaign, pairs, chunk_id=0):
    job = ChunkJob(campaign=campaign, chunk_id=chunk_id, pairs=tuple(pairs),
                   params=campaign.draw_params(sorted({d for d, _ in pairs}), campaign.design()))
    return error_result(job, "RuntimeError: stands in for a run")


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A valid store holding 4 of its 12 runs (two chunks), and its campaign file."""
    root = tmp_path_factory.mktemp("good")
    campaign = parse_campaign(CAMPAIGN)
    with CampaignStore.create(root / "store", campaign) as store:
        store.write_chunk(_chunk(campaign, [(0, "proposed"), (0, "oracle")]))
        store.write_chunk(_chunk(campaign, [(1, "proposed"), (1, "oracle")], 1))
    (root / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    return root


def _state(path: Path) -> tuple[str, int]:
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


def _cli(args: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(args)
    return code, err.getvalue()


def _assert_refused_everywhere(folder: Path, campaign_file: Path, out: Path) -> None:
    """report, replay and run --resume: exit 2, one line naming the store, the file untouched."""
    path = folder / STORE_NAME
    before = _state(path)
    for args in (["campaign", "report", str(folder)],
                 ["campaign", "replay", str(folder), "--draw", "0", "--controller", "oracle", "--out", str(out)],
                 ["campaign", "run", str(campaign_file), "--out", str(folder), "--resume"]):
        code, err = _cli(args)
        assert code == 2, (args, err)
        assert err.count("\n") == 1 and err.startswith("omniadapt: error: ") and str(path) in err, err
        assert "Traceback" not in err
        assert _state(path) == before, args  # byte for byte, and not even rewritten
    assert not out.exists()  # the replay wrote nothing
    assert not (folder / "report.html").exists()


def _tamper(con: sqlite3.Connection, how: str, rng_value: int) -> None:
    manifest = dict(con.execute("SELECT key, value FROM manifest"))
    campaign = json.loads(manifest["campaign"])
    if how == "runs":  # the hash no longer matches
        campaign["runs"] = [10 ** 12, -1, 0, 1.5, "6"][rng_value % 5]
        con.execute("UPDATE manifest SET value = ? WHERE key = 'campaign'", (json.dumps(campaign),))
    elif how == "runs_rehashed":  # a consistent hash, a campaign no store can hold
        campaign["runs"] = [10 ** 12, -1, 0][rng_value % 3]
        con.execute("UPDATE manifest SET value = ? WHERE key = 'campaign'", (json.dumps(campaign),))
        con.execute("UPDATE manifest SET value = ? WHERE key = 'hash'", (json.dumps(canonical_hash(campaign)),))
    elif how == "hash":
        con.execute("UPDATE manifest SET value = ? WHERE key = 'hash'", (json.dumps("0" * 64),))
    elif how == "not_json":
        key = sorted(manifest)[rng_value % len(manifest)]
        con.execute("UPDATE manifest SET value = ? WHERE key = ?", ("{not json", key))
    elif how == "missing_key":
        key = sorted(k for k in manifest if k not in ("units", "format"))[rng_value % 6]
        con.execute("DELETE FROM manifest WHERE key = ?", (key,))
    elif how == "format":
        con.execute("UPDATE manifest SET value = ? WHERE key = 'format'", (json.dumps(str(rng_value)),))
    elif how == "drop_runs":
        con.execute("DROP TABLE runs")
    elif how == "drop_chunks":
        con.execute("DROP TABLE chunks")
    elif how == "drop_column":
        con.execute("ALTER TABLE runs DROP COLUMN p_m")
    elif how == "rename_column":
        con.execute("ALTER TABLE runs RENAME COLUMN rms_error_x TO something_else")
    con.commit()


DAMAGES = ("truncate", "random_bytes", "sqlite_header_then_noise", "empty", "foreign", "runs", "runs_rehashed",
           "hash", "not_json", "missing_key", "format", "drop_runs", "drop_chunks", "drop_column", "rename_column")


@given(damage=st.sampled_from(DAMAGES), where=st.floats(0.0, 1.0), noise=st.binary(min_size=1, max_size=3000),
       k=st.integers(0, 1000))
def test_a_damaged_store_is_one_line_and_untouched_for_report_replay_and_resume(good, tmp_path_factory, damage,
                                                                                  where, noise, k):
    folder = tmp_path_factory.mktemp("damaged")
    path = folder / STORE_NAME
    original = (good / "store" / STORE_NAME).read_bytes()
    if damage == "truncate":
        path.write_bytes(original[:int(where * (len(original) - 1))])
    elif damage == "random_bytes":
        path.write_bytes(noise)
    elif damage == "sqlite_header_then_noise":
        path.write_bytes(b"SQLite format 3\x00" + noise)
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "foreign":
        con = sqlite3.connect(path)
        con.execute(f"CREATE TABLE t{k % 7} (a, b)")
        if k % 2:
            con.execute("CREATE TABLE manifest (key TEXT, value TEXT)")  # looks like ours, holds nothing
        con.commit()
        con.close()
    else:
        path.write_bytes(original)
        con = sqlite3.connect(path)
        _tamper(con, damage, k)
        con.close()
    _assert_refused_everywhere(folder, good / "c.toml", tmp_path_factory.mktemp("replay") / "r")
    with pytest.raises(CampaignError, match=str(path).replace("\\", "\\\\")):
        open_store(folder)


def test_a_store_on_a_read_only_folder_is_read(good, tmp_path):
    """SQLite needs a writable folder for a WAL store's index (-shm); the reader falls back to an immutable
    read there, and the rows are the same."""
    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / STORE_NAME).write_bytes((good / "store" / STORE_NAME).read_bytes())
    want = open_store(good / "store").runs()
    if os.geteuid() == 0:  # root writes through permission bits: a read-only bind mount instead
        mnt = tmp_path / "mnt"
        mnt.mkdir()
        if subprocess.run(["mount", "--bind", "-o", "ro", str(folder), str(mnt)], capture_output=True).returncode:
            pytest.skip("root, and no read-only bind mount here")
        subprocess.run(["mount", "-o", "remount,bind,ro", str(mnt)], check=True, capture_output=True)
        try:
            with open_store(mnt) as store:
                assert store.runs() == want
        finally:
            subprocess.run(["umount", "-l", str(mnt)], check=True)
    else:
        folder.chmod(0o555)
        try:
            with open_store(folder) as store:
                assert store.runs() == want
        finally:
            folder.chmod(0o755)


def test_a_second_writer_is_refused_and_a_killed_one_leaves_no_lock(good, tmp_path):
    """Another process writing the store (here: holding it open for writing) makes --resume one line; once that
    process is killed with SIGKILL, the lock is gone with it."""
    folder = tmp_path / "store"
    folder.mkdir()
    (folder / STORE_NAME).write_bytes((good / "store" / STORE_NAME).read_bytes())
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys; from omniadapt.campaign.store import CampaignStore; "
         f"s = CampaignStore({str(folder)!r}, writable=True); print('ready', flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert holder.stdout.readline().strip() == "ready"
        before = _state(folder / STORE_NAME)
        code, err = _cli(["campaign", "run", str(good / "c.toml"), "--out", str(folder), "--resume"])
        assert code == 2 and err.count("\n") == 1 and "another process is running this campaign" in err, err
        assert _state(folder / STORE_NAME) == before
        with pytest.raises(CampaignError, match="locked"):
            CampaignStore(folder, writable=True)
        with open_store(folder) as store:  # readers are not locked out
            assert len(store.runs()) == 4
    finally:
        holder.kill()
        holder.wait(timeout=60)
    with CampaignStore(folder, writable=True) as store:
        assert len(store.pending()) == 12  # its "error" rows are pending too


def test_a_full_disk_while_committing_keeps_every_committed_chunk(good, tmp_path):
    campaign = parse_campaign(CAMPAIGN)
    folder = tmp_path / "full"
    with CampaignStore.create(folder, campaign) as store:
        store.write_chunk(_chunk(campaign, [(0, "proposed"), (0, "oracle")]))
        pages = store._con.execute("PRAGMA page_count").fetchone()[0]
        store._con.execute(f"PRAGMA max_page_count = {pages}")  # SQLite's SQLITE_FULL, as on a full disk
        big = error_result(ChunkJob(campaign=campaign, chunk_id=1, pairs=((2, "proposed"),),
                                    params=campaign.draw_params([2], campaign.design())), "x" * 50_000)
        with pytest.raises(CampaignError, match=rf"{STORE_NAME}: cannot commit a chunk .*full.*--resume"):
            store.write_chunk(big)
        assert store.count() == {"error": 2}
    with open_store(folder) as store:
        assert sorted(store.done() | {(r["draw"], r["controller"]) for r in store.runs()}) == [(0, "oracle"),
                                                                                             (0, "proposed")]


def test_a_full_disk_while_creating_leaves_no_temporary_file(tmp_path, monkeypatch):
    real = store_module._build

    def build_then_full(tmp, *args):
        real(tmp, *args)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(store_module, "_build", build_then_full)
    (tmp_path / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    code, err = _cli(["campaign", "run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "out")])
    assert code == 2 and err.count("\n") == 1, err
    assert f"{tmp_path / 'out' / STORE_NAME}: cannot be created (No space left on device)" in err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == []


@pytest.mark.parametrize("writer", ["report", "series"])
def test_a_full_disk_while_writing_a_file_names_it_and_leaves_no_temporary_file(tmp_path, monkeypatch, writer):
    real = Path.write_bytes

    def half_then_full(self, data):
        real(self, data[:len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    def fake_savez(fh, **arrays):
        fh.write(b"PK")
        raise OSError(errno.ENOSPC, "No space left on device")

    if writer == "report":
        monkeypatch.setattr(Path, "write_bytes", half_then_full)
        target = tmp_path / "report.html"
        with pytest.raises(CampaignError, match=r"report.html: cannot be written \(No space left on device\); "
                                                "free some space"):
            report_module._atomic_write(target, "<html>" * 1000)
    else:
        from omniadapt.campaign import runner

        monkeypatch.setattr(runner.np, "savez_compressed", fake_savez)
        target = runner.series_path(tmp_path, 3, "oracle")
        with pytest.raises(CampaignError, match=r"draw000003_oracle.npz: cannot be written \(No space left on "
                                                r"device\).*--resume"):
            runner.write_series(tmp_path, (3, "oracle"), {"t": [0.0]})
    assert not target.exists()
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_full_disk_during_a_run_is_one_line_with_the_committed_chunks_kept(tmp_path, monkeypatch):
    """campaign run itself: the store fills after its first chunk; exit 2, one line, the first chunk kept."""

    class Executor:
        def map(self, jobs):
            for job in jobs:
                yield error_result(job, "y" * 20_000)

        def close(self):
            pass

    real = CampaignStore.create.__func__

    def create_small(cls, out_dir, campaign):
        store = real(cls, out_dir, campaign)
        pages = store._con.execute("PRAGMA page_count").fetchone()[0]
        store._con.execute(f"PRAGMA max_page_count = {pages + 12}")
        return store

    monkeypatch.setattr(CampaignStore, "create", classmethod(create_small))
    with pytest.raises(CampaignError, match="cannot commit a chunk") as info:
        run_campaign(parse_campaign(CAMPAIGN), tmp_path / "out", executor=Executor(), chunk=2, progress=False)
    assert "\n" not in str(info.value)
    with open_store(tmp_path / "out") as store:
        stored = store.count().get("error", 0)
    assert stored > 0 and stored % 2 == 0 and stored < 12  # whole chunks, not all of them
    assert not list((tmp_path / "out").glob("*.tmp"))


def test_an_interrupt_while_a_new_store_opens_releases_its_lock_once(tmp_path, monkeypatch):
    """A Ctrl-C inside the new store's own opening (its __init__ already owns the lock and closes it): create()
    must not close the descriptor a second time (EBADF instead of the KeyboardInterrupt, or another file's fd
    closed); the interrupt comes out as it is."""
    campaign = parse_campaign({"controllers": ["proposed"], "runs": 1, "seed": 1})

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(CampaignStore, "_load", interrupted)
    with pytest.raises(KeyboardInterrupt):
        CampaignStore.create(tmp_path / "s", campaign)
