"""Real subprocesses stopped mid-campaign: Ctrl-C (SIGINT), then the printed resume command killed by SIGKILL.

Either way the store must end with every (draw, controller) exactly once and the same rows, series and report as
an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from commands import default_signals
from omniadapt.campaign import open_store, parse_campaign, run_campaign, write_report

# 30 draws x 2 controllers in chunks of 2: 30 transactions of a few ms each, so a kill lands between commits.
CAMPAIGN = {
    "controllers": ["proposed", "oracle"], "runs": 30, "seed": 9, "save_series": "worst",
    "simulation": {"t_final": 4.0, "mode": "sampled", "noise_std": [0.001, 0.01]},
    "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                  "d": {"dist": "uniform", "low": 0.0, "high": 0.3}},
}
TOTAL = 60
SRC = str(Path(__file__).resolve().parents[1] / "src")


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "omniadapt", *args], cwd=cwd, env=_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=default_signals)


def _stored(out: Path) -> int:
    path = out / "campaign.sqlite"
    if not path.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1.0)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:  # the store is being created
        return 0


def _wait_for(proc: subprocess.Popen, out: Path, rows: int, timeout: float = 120.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        n = _stored(out)
        if n >= rows or proc.poll() is not None:
            return n
        time.sleep(0.001)
    raise AssertionError(f"no {rows} rows within {timeout} s")


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("interrupt")
    (root / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    ref = root / "ref"
    run_campaign(parse_campaign(CAMPAIGN), ref, chunk=5).close()
    write_report(ref)
    return root, ref


def _assert_same_as_reference(out: Path, ref: Path) -> None:
    rows, want = open_store(out).runs(), open_store(ref).runs()
    assert len(rows) == TOTAL and len({(r["draw"], r["controller"]) for r in rows}) == TOTAL  # each pair once
    assert json.dumps(rows, sort_keys=True) == json.dumps(want, sort_keys=True)
    assert sorted(p.name for p in (out / "series").iterdir()) == sorted(p.name for p in (ref / "series").iterdir())
    for name in ("summary.json", "report.html"):  # the replay commands name the folder: compare without it
        assert (out / name).read_text().replace(str(out), "DIR") == (ref / name).read_text().replace(str(ref), "DIR")
    assert not list(out.glob("*.tmp")) and not list((out / "series").glob("*.tmp"))


def test_ctrl_c_then_sigkill_at_a_random_commit_then_resume(setup):
    """One campaign, three processes: Ctrl-C (exit 130, whole chunks, the exact resume command); that command,
    killed with SIGKILL at a random commit; the command again, to completion. Nothing lost, nothing twice, the
    same store and report as without interruptions."""
    root, ref = setup
    out = root / "interrupted"
    proc = _start(["campaign", "run", "c.toml", "--out", str(out), "--chunk", "2"], root)
    _wait_for(proc, out, 2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    first = _stored(out)
    assert 2 <= first < TOTAL and first % 2 == 0, first  # whole chunks only
    assert "Traceback" not in err
    line = next(ln for ln in err.splitlines() if ln.startswith("resume with: "))
    cmd = line[len("resume with: "):]
    assert cmd == f"omniadapt campaign run c.toml --out {shlex.quote(str(out))} --resume --chunk 2"
    args = shlex.split(cmd)[1:]

    seed = int.from_bytes(os.urandom(4), "little")  # printed on failure: the kill point is random
    target = int(np.random.default_rng(seed).integers(first + 2, TOTAL - 8)) // 2 * 2
    proc = _start(args, root)
    seen = _wait_for(proc, out, target)
    proc.kill()
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, (seed, proc.stderr.read())
    left = _stored(out)
    assert target <= seen <= left < TOTAL and left % 2 == 0, (seed, seen, left)

    done = subprocess.run([sys.executable, "-m", "omniadapt", *args], cwd=root, env=_env(), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    _assert_same_as_reference(out, ref)
