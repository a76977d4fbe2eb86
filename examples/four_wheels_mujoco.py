"""The README's four-omni MuJoCo table: each law on MujocoPlant(omni4_robot()), the first 4 s of the figure-eight at
500 Hz; slip per wheel (MujocoPlant.summary) and the torques' share in the null space of H^T.

    python examples/four_wheels_mujoco.py
"""

import numpy as np

import omniadapt as oa
from omniadapt.analysis.allocation import internal_force_fraction
from omniadapt.model import lambda0
from omniadapt.plants import MujocoPlant

robot = oa.omni4_robot()
gains = oa.paper_gains(n_wheels=4, lam0=0.4 * lambda0(robot), a_hat0=list(robot.physics.a))
laws = {"proposed_n": oa.SingularityFreeN(robot.geometry, gains),
        "certainty_equivalence": oa.CertaintyEquivalenceAdaptive(robot.geometry, gains),
        "pid": oa.InverseKinematicsPID(robot.geometry)}
for name, law in laws.items():
    res = oa.simulate(MujocoPlant(robot), law, oa.FigureEight(amplitude=0.8, omega=0.3), np.zeros(6), 4.0,
                      mode="sampled", sample_time=0.002)
    st = res.stats["plant"]
    frac = internal_force_fraction(robot, res.x, res.u)
    print(name, res.status, round(res.metrics().final_error, 4), [round(v, 4) for v in st["slip_rms"]],
          [round(v, 3) for v in st["slip_max"]], round(float(np.mean(frac)), 3), flush=True)
