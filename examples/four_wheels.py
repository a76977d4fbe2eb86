"""The README's four-wheel figure and table, from the two four-wheel campaigns' stores and series.

    omniadapt campaign run examples/campaigns/four_wheels_omni4.toml --out four-omni4
    omniadapt campaign run examples/campaigns/four_wheels_mecanum4.toml --out four-mecanum4
    python examples/four_wheels.py four-omni4 four-mecanum4         # writes four_wheels.png

Per preset and law: the tracking error of every draw against time, and a table of success, final error (p50,
p95), peak voltage and the share of the motor torques that the wheels spend against each other
(omniadapt.analysis.allocation.internal_force_fraction, mean over the run, median over the draws).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from omniadapt.analysis.allocation import internal_force_fraction
from omniadapt.campaign import open_store
from omniadapt.campaign.build import RunBuilder

LAWS = {"proposed_n": "N-wheel law (proposed_n)", "certainty_equivalence": "certainty equivalence, (H^T)^+",
        "pid": "inverse kinematics + PID"}
TITLES = {"omni4": "four omni wheels in an X (omni4_robot)", "mecanum4": "four mecanum wheels (mecanum4_robot)"}
OUT = Path("four_wheels.png")  # the README's copy is docs/figures/four_wheels.png


def _runs(out: Path):
    """(preset, panel title, rows, series by (draw, controller), robots by draw) of one campaign folder."""
    store = open_store(out)
    campaign = store.campaign
    preset = campaign.normalized["robot"]
    plant = {"mujoco": "MuJoCo", "mjcf": "MJCF"}.get((campaign.normalized.get("plant") or {}).get("kind"), "analytic")
    d_max = campaign.normalized["uncertain"]["d"]["high"]
    title = f"{TITLES.get(preset, preset)}, {plant} plant\n(d up to {d_max:g} m)"
    builder = RunBuilder(campaign)
    rows = list(store.runs())
    robots = {r["draw"]: builder.build(r["params"], r["controller"], r["noise_seed"]).robot for r in rows}
    series = {}
    for r in rows:
        path = out / "series" / f"draw{r['draw']:06d}_{r['controller']}.npz"
        if path.exists():
            series[(r["draw"], r["controller"])] = dict(np.load(path))
    return preset, title, rows, series, robots


def _mm(value) -> str:
    """A final-error percentile of summary.json: "inf" once more runs diverged than the percentile leaves out."""
    return "∞ (diverged)" if value == "inf" else f"{1e3 * float(value):.1f} mm"


def _volts(value) -> str:
    return "–" if value is None else f"{float(value):.0f} V"  # None: no run reached t_final


def main(folders: list[str]) -> None:
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axs = fig.subplots(1, len(folders), sharey=True)
    print("| robot | controller | success | final error p50 | p95 | peak \\|u\\| p50 / max | internal force |")
    print("|---|---|---|---|---|---|---|")
    for ax, folder in zip(np.atleast_1d(axs), folders, strict=True):
        out = Path(folder)
        preset, title, rows, series, robots = _runs(out)
        summary = json.loads((out / "summary.json").read_text())["controllers"]
        for j, (ctrl, label) in enumerate(LAWS.items()):
            internal = []
            for (draw, c), s in sorted(series.items()):
                if c != ctrl:
                    continue
                err = np.max(np.abs(s["e"]), axis=1)
                ax.semilogy(s["t"], err, color=f"C{j}", lw=0.8, alpha=0.7,
                            label=label if not internal else None)
                internal.append(float(np.mean(internal_force_fraction(robots[draw], s["x"], s["u"]))))
            sm = summary[ctrl]
            fe, v = sm["final_error"], sm["max_abs_voltage"]
            print(f"| {preset} | {ctrl} | {sm['ok']}/{sm['runs']} | {_mm(fe['p50'])} | {_mm(fe['p95'])} | "
                  f"{_volts(v['p50'])} / {_volts(v['max'])} | "
                  f"{100 * float(np.median(internal)) if internal else float('nan'):.1f} % |")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3, which="both")
    np.atleast_1d(axs)[0].set_ylabel("max_i |e_i|  [m or rad]")
    np.atleast_1d(axs)[0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Figure-eight under the motor-and-centre-of-mass uncertainty, design_controller's gains: every draw\n"
                 "(a, b 0.4-1.6x per wheel, m +-40 %, the centre of mass d off the centre; 500 Hz; u_max = the motors' "
                 "12 V / 24 V)", fontsize=10)
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["four-omni4", "four-mecanum4"])
