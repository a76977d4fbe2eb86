"""
Many uncertain robots
=====================

Six draws of the Section IV robot with mass, centre of mass and motor constants perturbed, each under the
proposed law, in continuous mode. Every draw is a frozen :class:`omniadapt.Robot` built with
``dataclasses.replace``; the controller knows none of it. Campaigns (``omniadapt campaign run``) do this for
thousands of draws with a store and a report; the horizon here is 5 s (the campaigns' is 60 s).
"""

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

import omniadapt as oa

rng = np.random.default_rng(3)
nominal = oa.paper_robot()
ctrl, ref = oa.paper_controller(), oa.paper_reference()
fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for i in range(6):
    scale = rng.uniform(0.6, 1.4, size=3)
    physics = replace(nominal.physics, m=float(rng.uniform(5.0, 11.0)), d=float(rng.uniform(0.0, 0.3)),
                      a=tuple(float(a) for a in np.multiply(nominal.physics.a, scale)))
    res = oa.simulate(replace(nominal, physics=physics), ctrl, ref, oa.PAPER_INITIAL_STATE, 5.0,
                      backend="numpy")
    label = f"m = {physics.m:.1f} kg, d = {physics.d:.2f} m"
    ax.semilogy(res.t, np.linalg.norm(res.e[:, :2], axis=1), lw=1, label=label)
ax.set_xlabel("t [s]")
ax.set_ylabel("position error |e_xy| [m]")
ax.set_title("Proposed law on six uncertain robots (continuous mode)")
ax.legend(fontsize=7, ncol=2, loc="upper right")
plt.show()
