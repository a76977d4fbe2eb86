"""
A python-control closed loop and its frozen-time poles
======================================================

:func:`omniadapt.interop.control.closed_loop` wraps the robot, the proposed law and the reference as one
python-control system. Linearised on the circle at t = 0 (S = 0) with the estimates at their true values, its
non-zero eigenvalues are the tracking dynamics; the ten at 0 are the estimates, which neither act nor move to
first order at S = 0. A frozen-time Jacobian of a time-varying loop: an indication, not a proof.
"""

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import omniadapt as oa
from omniadapt.interop.control import closed_loop
from omniadapt.model import parameter_vector

robot, ctrl, ref = oa.paper_robot(), oa.paper_controller(), oa.paper_reference()
loop = closed_loop(robot, ctrl, ref)
xi_d, xi_d_dot, _ = ref(0.0)
estimates = np.concatenate([parameter_vector(robot), robot.physics.a])
lin = ct.linearize(loop, np.concatenate([xi_d, xi_d_dot, estimates]), [], t=0.0)
poles = np.linalg.eigvals(lin.A)
print(np.sort_complex(poles[np.abs(poles) > 1e-9]))

fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
ax.axvline(0.0, color="0.6", lw=0.8)
ax.plot(poles.real, poles.imag, "x", ms=8, label=f"{poles.size} eigenvalues ({np.sum(np.abs(poles) < 1e-9)} at 0)")
ax.set_xscale("symlog", linthresh=1.0)
ax.set_xlabel("Re [1/s] (symlog)")
ax.set_ylabel("Im [1/s]")
ax.set_title("Closed loop linearised on the circle at t = 0")
ax.legend()
plt.show()
