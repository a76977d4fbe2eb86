"""The README's four-wheel figure and table, from the four-wheel campaigns' stores.

    omniadapt campaign run examples/campaigns/four_wheels_omni4.toml --out four-omni4
    omniadapt campaign run examples/campaigns/four_wheels_mecanum4.toml --out four-mecanum4
    python examples/four_wheels.py four-omni4 four-mecanum4         # writes four_wheels.png
    python examples/four_wheels.py --analytic-twin examples/campaigns/four_wheels_omni4_mujoco.toml four-omni4-mujoco
                                     # that MuJoCo campaign's draws on the analytic plant, and the comparison

Per preset and law: the tracking error against time (the median over the draws, the 5-95 % band of the draws and
the worst draw), and a table of success, final error (p50, p95), peak voltage and the share of the motor torques
that the wheels spend against each other (omniadapt.analysis.allocation.internal_force_fraction, mean over the
run, median over the draws). A run's series is its stored one where the campaign saved it, else its replay (the
same run again, bit for bit: a few milliseconds on the compiled loops, seconds on the MuJoCo plant).
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from omniadapt.analysis.allocation import internal_force_fraction
from omniadapt.campaign import open_store, replay
from omniadapt.campaign.build import RunBuilder

LAWS = {"proposed_n": "N-wheel law (proposed_n)", "certainty_equivalence": "certainty equivalence, (H^T)^+",
        "pid": "inverse kinematics + PID"}
TITLES = {"omni4": "four omni wheels in an X (omni4_robot)", "mecanum4": "four mecanum wheels (mecanum4_robot)"}
OUT = Path("four_wheels.png")  # the README's copy is docs/figures/four_wheels.png


def _series(out: Path, row: dict) -> dict:
    """t, e, x and u of one run: the stored series, or the run replayed."""
    path = out / "series" / f"draw{row['draw']:06d}_{row['controller']}.npz"
    if path.exists():
        return dict(np.load(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the design checks' warnings, once per draw
        res = replay(out, row["draw"], row["controller"])
    return {"t": res.t, "e": res.e, "x": res.x, "u": res.u}


def _runs(out: Path):
    """(preset, panel title, rows, series by (draw, controller), robots by draw) of one campaign folder."""
    store = open_store(out)
    campaign = store.campaign
    preset = campaign.normalized["robot"]
    plant = {"mujoco": "MuJoCo", "mjcf": "MJCF"}.get((campaign.normalized.get("plant") or {}).get("kind"), "analytic")
    d_max = campaign.normalized["uncertain"]["d"]["high"]
    builder = RunBuilder(campaign)
    rows = [r for r in store.runs() if r["status"] != "error"]
    draws = len({r["draw"] for r in rows})
    title = f"{TITLES.get(preset, preset)}, {plant} plant\n({draws} draws, d up to {d_max:g} m)"
    robots = {r["draw"]: builder.build(r["params"], r["controller"], r["noise_seed"]).robot for r in rows}
    series = {(r["draw"], r["controller"]): _series(out, r) for r in rows}
    return preset, title, rows, series, robots


def _band(ax, curves: list, color: str, label: str) -> None:
    """The median, the 5-95 % band and the worst of max_i |e_i| over the draws, on the common grid of the runs
    that reached t_final (a diverged run's curve ends early: it is the worst drawn alone)."""
    n = max(len(t) for t, _ in curves)
    full = np.array([err for t, err in curves if len(t) == n])
    t = next(t for t, _ in curves if len(t) == n)
    lo, mid, hi = np.percentile(full, [5, 50, 95], axis=0)
    ax.fill_between(t, np.maximum(lo, 1e-7), hi, color=color, alpha=0.2, lw=0)
    ax.semilogy(t, mid, color=color, lw=1.4, label=f"{label}: median, 5-95 %")
    worst_t, worst = max(curves, key=lambda c: (len(c[0]) < n, c[1][-1]))
    ax.semilogy(worst_t, worst, color=color, lw=0.7, ls=":", label="  worst draw")


def _mm(value) -> str:
    """A final-error percentile of summary.json: "inf" once more runs diverged than the percentile leaves out."""
    return "∞ (diverged)" if value == "inf" else f"{1e3 * float(value):.1f} mm"


def _volts(value) -> str:
    return "–" if value is None else f"{float(value):.0f} V"  # None: no run reached t_final


def main(folders: list[str]) -> None:
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    axs = fig.subplots(1, len(folders), sharey=True)
    print("| robot | controller | success | final error p50 | p95 | peak \\|u\\| p50 / max | internal force |")
    print("|---|---|---|---|---|---|---|")
    for ax, folder in zip(np.atleast_1d(axs), folders, strict=True):
        out = Path(folder)
        preset, title, rows, series, robots = _runs(out)
        summary = json.loads((out / "summary.json").read_text())["controllers"]
        for j, (ctrl, label) in enumerate(LAWS.items()):
            runs = [(d, s) for (d, c), s in sorted(series.items()) if c == ctrl]
            if not runs:
                continue
            _band(ax, [(s["t"], np.max(np.abs(s["e"]), axis=1)) for _, s in runs], f"C{j}", label)
            internal = [float(np.mean(internal_force_fraction(robots[d], s["x"], s["u"]))) for d, s in runs]
            sm = summary[ctrl]
            fe, v = sm["final_error"], sm["max_abs_voltage"]
            print(f"| {preset} | {ctrl} | {sm['ok']}/{sm['runs']} | {_mm(fe['p50'])} | {_mm(fe['p95'])} | "
                  f"{_volts(v['p50'])} / {_volts(v['max'])} | "
                  f"{100 * float(np.median(internal)) if internal else float('nan'):.1f} % |")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3, which="both")
    np.atleast_1d(axs)[0].set_ylabel("max_i |e_i|  [m or rad]")
    handles, labels = np.atleast_1d(axs)[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncol=3)  # below the panels: hides no curve
    fig.suptitle("Figure-eight under the motor-and-centre-of-mass uncertainty, design_controller's gains: the draws' "
                 "median, 5-95 % band and worst\n"
                 "(a, b 0.4-1.6x per wheel, m +-40 %, the centre of mass d off the centre; 500 Hz; u_max = the motors' "
                 "12 V / 24 V)", fontsize=10)
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


def analytic_twin(campaign_file: str, folder: str) -> None:
    """Run the MuJoCo campaign ``campaign_file`` (its store in ``folder``) again without its [plant], on the
    analytic plant and the same draws, into ``folder``-analytic, and print the comparison columns of the README's
    MuJoCo table: the analytic success, final-error p50 and p95, and per draw the ratio of the MuJoCo final error to
    the analytic one."""
    import subprocess
    import tomllib

    import tomli_w

    data = tomllib.loads(Path(campaign_file).read_text())
    data.pop("plant")
    data["uncertain"] = {k: v for k, v in data["uncertain"].items() if not k.startswith("plant.")}
    mujoco = {(r["draw"], r["controller"]): r for r in open_store(folder).runs()}
    out = Path(f"{folder}-analytic")
    if not out.exists():
        spec = Path(f"{folder}-analytic.toml")
        spec.write_text(tomli_w.dumps(data))
        subprocess.run([sys.executable, "-m", "omniadapt", "campaign", "run", str(spec), "--out", str(out)],
                       check=True, stdout=subprocess.DEVNULL)
    summary = json.loads((out / "summary.json").read_text())["controllers"]
    analytic = {(r["draw"], r["controller"]): r for r in open_store(out).runs()}
    print("| robot | controller | analytic: success | p50 | p95 | MuJoCo / analytic, per draw: p50 (max) |")
    print("|---|---|---|---|---|---|")
    for ctrl in LAWS:
        ratios = [mujoco[k]["final_error"] / analytic[k]["final_error"] for k in analytic
                  if k[1] == ctrl and k in mujoco and mujoco[k]["final_error"] is not None
                  and analytic[k]["final_error"]]
        sm = summary[ctrl]
        fe = sm["final_error"]
        print(f"| {data['robot']} | {ctrl} | {sm['ok']}/{sm['runs']} | {_mm(fe['p50'])} | {_mm(fe['p95'])} | "
              f"{np.median(ratios):.2g} ({np.max(ratios):.2g}) |")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--analytic-twin"]:
        analytic_twin(*sys.argv[2:4])
    else:
        main(sys.argv[1:] or ["four-omni4", "four-mecanum4"])
