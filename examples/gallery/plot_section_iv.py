"""
Section IV: the proposed law against the pure adaptive law
==========================================================

The paper's robot on its circle, continuous mode. The proposed singularity-free law (26)-(30) tracks; the pure
adaptive law of Fig. 5 meets its singularity, (HS)_i a_hat_i = 0, within milliseconds, and the simulator stops it
with status ``diverged`` and the time. The horizon is 8 s here (the paper's is 60 s: ``omniadapt reproduce``).
"""

import matplotlib.pyplot as plt
import numpy as np

import omniadapt as oa

robot, ref = oa.paper_robot(), oa.paper_reference()
geometry = robot.geometry
controllers = {
    "proposed (26)-(30)": oa.paper_controller(),
    "pure adaptive (Fig. 5)": oa.PureAdaptiveLinearizing(geometry, oa.paper_gains()),
}
fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for label, ctrl in controllers.items():
    res = oa.simulate(robot, ctrl, ref, oa.PAPER_INITIAL_STATE, 8.0, backend="numpy")
    err = np.max(np.abs(res.e), axis=1)
    when = "" if res.diverged_at is None else f", diverged at {res.diverged_at:.4f} s"
    ax.semilogy(res.t, err, label=f"{label}: {res.status}{when}")
    print(f"{label}: {res.status}{when}")
ax.set_xlabel("t [s]")
ax.set_ylabel("max |e_i| [m, rad]")
ax.set_title("Section IV, first 8 s: tracking error")
ax.legend(loc="upper right")
plt.show()
