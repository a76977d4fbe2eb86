"""The README's four-omni MuJoCo table: each law on MujocoPlant(omni4_robot()), the first 4 s of the figure-eight at
500 Hz; slip per wheel (MujocoPlant.summary) and the torques' share in the null space of H^T.

    python examples/four_wheels_mujoco.py              # Section IV's gains, no supply limit
    python examples/four_wheels_mujoco.py --designed   # design_controller's gains, u_max = 12 V (the motors')
"""

import sys

import numpy as np

import omniadapt as oa
from omniadapt.analysis.allocation import internal_force_fraction
from omniadapt.model import lambda0
from omniadapt.plants import MujocoPlant

robot = oa.omni4_robot()
reference = oa.FigureEight(amplitude=0.8, omega=0.3)
if "--designed" in sys.argv[1:]:
    u_max = 12.0
    laws = {kind: oa.design_controller(robot, sample_time=0.002, u_max=u_max, kind=kind, reference=reference)
            for kind in ("proposed_n", "certainty_equivalence", "pid")}
else:
    u_max = None
    gains = oa.paper_gains(n_wheels=4, lam0=0.4 * lambda0(robot), a_hat0=list(robot.physics.a))
    laws = {"proposed_n": oa.SingularityFreeN(robot.geometry, gains),
            "certainty_equivalence": oa.CertaintyEquivalenceAdaptive(robot.geometry, gains),
            "pid": oa.InverseKinematicsPID(robot.geometry)}
for name, law in laws.items():
    res = oa.simulate(MujocoPlant(robot), law, reference, np.zeros(6), 4.0, mode="sampled", sample_time=0.002,
                      u_max=u_max)
    st = res.stats["plant"]
    frac = internal_force_fraction(robot, res.x, res.u)
    print(name, res.status, round(res.metrics().final_error, 4), [round(v, 4) for v in st["slip_rms"]],
          [round(v, 3) for v in st["slip_max"]], round(float(np.mean(frac)), 3), flush=True)
