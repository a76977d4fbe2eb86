"""
Section IV: the proposed law against the pure adaptive law
==========================================================

The paper's robot on its circle, continuous mode. The pure adaptive law of Fig. 5 meets its singularity,
(HS)_i a_hat_i = 0, within milliseconds: its voltage passes the simulator's limit of 1e6 V and the run stops with
status ``diverged`` and the time (left). The proposed singularity-free law (26)-(30) keeps its voltage bounded
and tracks (right). The horizon is 8 s here; the paper's is 60 s (``omniadapt reproduce``).
"""

import matplotlib.pyplot as plt
import numpy as np

import omniadapt as oa

robot, ref = oa.paper_robot(), oa.paper_reference()
proposed = oa.paper_controller()
pure = oa.PureAdaptiveLinearizing(robot.geometry, oa.paper_gains())
runs = {label: oa.simulate(robot, ctrl, ref, oa.PAPER_INITIAL_STATE, 8.0, output_dt=1e-3, backend="numpy")
        for label, ctrl in {"proposed (26)-(30)": proposed, "pure adaptive (Fig. 5)": pure}.items()}
for label, res in runs.items():
    when = "" if res.diverged_at is None else f" at t = {res.diverged_at:.4f} s"
    print(f"{label}: {res.status}{when}")

fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
for (label, res), colour in zip(runs.items(), ["C0", "C3"], strict=True):
    early = res.t <= 0.02
    left.semilogy(res.t[early] * 1e3, np.max(np.abs(res.u[early]), axis=1), colour, marker=".", label=label)
    if res.diverged_at is not None:  # the voltage that tripped the limit, between two recorded rows
        peak = res.metrics().max_abs_voltage
        left.semilogy(res.diverged_at * 1e3, peak, "x", color=colour, ms=9, label=f"{peak:.2g} V: stopped")
left.axhline(1e6, color="0.4", ls=":", lw=1, label="divergence limit, 1e6 V")
left.set_xlabel("t [ms]")
left.set_ylabel("max |u_i| [V]")
left.set_title("First 20 ms: wheel voltages")
left.legend(fontsize=8, loc="center right")

res = runs["proposed (26)-(30)"]
right.semilogy(res.t, np.max(np.abs(res.e), axis=1), "C0")
right.set_xlabel("t [s]")
right.set_ylabel("max |e_i| [m, rad]")
right.set_title("Proposed law, first 8 s: tracking error")
plt.show()
