"""Defects a hostile review of the N-wheel C export, the analytic plant's general layouts, the compiled delays and
the continuous mode with motor inductance found, each pinned by the command or call that showed it."""

from __future__ import annotations

import subprocess
import sys

from commands import ENV


def test_export_c_refuses_an_estimator_for_four_wheels_in_one_line(tmp_path):
    """--estimator on a four-wheel scenario: one line naming the option and the wheel count, exit 2, no files
    (it was a ValueError traceback, exit 1)."""
    scenario = tmp_path / "omni4.toml"
    scenario.write_text('robot = "omni4"\n\n[controller]\nkind = "proposed_n"\n\n[simulation]\nmode = "sampled"\n'
                        'sample_time = 0.002\n\n[sensing]\nencoder_cpr = 2048\n', encoding="utf-8")
    out = tmp_path / "fw"
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "export-c", "--scenario", str(scenario), "--estimator",
                           "alpha_beta", "--out", str(out)], capture_output=True, text=True, timeout=120, env=ENV)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "--estimator alpha_beta" in lines[0] and "4 wheels" in lines[0]
    assert not out.exists() or not any(out.iterdir())
