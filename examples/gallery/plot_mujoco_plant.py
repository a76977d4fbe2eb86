"""
The same law on a contact-rich plant
====================================

:class:`omniadapt.plants.MujocoPlant` builds the Section IV robot in MuJoCo, with passive rollers and Coulomb
friction. With high friction (mu = 25) the no-slip assumption (4) holds and the closed loop follows the analytic
one; the figure shows both over the first 3 s (the README's comparison runs 60 s).
"""

import matplotlib.pyplot as plt
import numpy as np

import omniadapt as oa
from omniadapt.plants import MujocoPlant

robot, ctrl, ref = oa.paper_robot(), oa.paper_controller(), oa.paper_reference()
runs = {
    "analytic model": oa.simulate(robot, ctrl, ref, oa.PAPER_INITIAL_STATE, 3.0, mode="sampled", backend="numpy"),
    "MuJoCo, mu = 25": oa.simulate(MujocoPlant(robot, friction=25.0), ctrl, ref, oa.PAPER_INITIAL_STATE, 3.0,
                                   mode="sampled", backend="numpy"),
}
fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for (label, res), style in zip(runs.items(), ["-", "--"], strict=True):
    ax.plot(res.t, np.linalg.norm(res.e[:, :2], axis=1), style, label=label)
ax.set_xlabel("t [s]")
ax.set_ylabel("position error |e_xy| [m]")
ax.set_title("Proposed law: analytic plant against MuJoCo (sampled, 1 kHz)")
ax.legend()
plt.show()
