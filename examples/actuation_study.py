"""How the proposed law, its robust preset, certainty equivalence and the PID degrade with the actuation chain.

Section IV (the paper's robot and circle), sampled at 1 kHz with u_max = 24 V, on the NumPy path (the only one
with the chain): one element at a time -- a command delay, PWM levels, motor inductance (L/R at R = 2 ohm) --
each controller's status and final error (max |e| over the last 10 s). The README's table is

    python examples/actuation_study.py --t-final 15

(about 8 s of CPU a run, 40 runs; ``--only delay`` one element; the unperturbed run is the delay's 0).
"""

from __future__ import annotations

import argparse
import dataclasses

from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    InverseKinematicsPID,
    paper_controller,
    paper_reference,
    paper_robot,
    robust_controller,
    simulate,
)
from omniadapt.simulation import Actuation

U_MAX = 24.0  # [V] the supply the PWM levels span
RESISTANCE = 2.0  # [ohm] the motors' R: L = tau_e R
ELEMENTS = {
    "delay": [0, 10, 25, 50, 100, 200],  # samples (ms at 1 kHz)
    "pwm": [63, 15],  # levels over [-24, 24] V: steps of 0.77 and 3.4 V
    "inductance": [5e-3, 20e-3],  # tau_e = L / R [s]
}


def controllers(robot):
    proposed = paper_controller(robot.geometry)
    return {"proposed": proposed, "robust": robust_controller(robot.geometry),
            "certainty_equivalence": CertaintyEquivalenceAdaptive(robot.geometry, proposed.gains),
            "pid": InverseKinematicsPID(robot.geometry)}


def one_run(element: str, value, name: str, t_final: float):
    robot, actuation = paper_robot(), None
    if element == "delay":
        actuation = Actuation(delay_samples=value)
    elif element == "pwm":
        actuation = Actuation(pwm_levels=value)
    elif value:
        robot = dataclasses.replace(robot, physics=dataclasses.replace(
            robot.physics, inductance=(value * RESISTANCE,) * 3, resistance=(RESISTANCE,) * 3))
    ctrl = controllers(robot)[name]
    return simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, t_final, mode="sampled",
                    sample_time=1e-3, u_max=U_MAX, actuation=actuation, backend="numpy")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", type=float, default=15.0, help="length of each run [s] (default 15)")
    parser.add_argument("--only", choices=list(ELEMENTS), help="one element only")
    args = parser.parse_args()
    names = list(controllers(paper_robot()))
    print(f"{'element':<11} {'value':>7}  " + "  ".join(f"{n:>21}" for n in names))
    for element, values in ELEMENTS.items():
        if args.only and element != args.only:
            continue
        for value in values:
            cells = []
            for name in names:
                res = one_run(element, value, name, args.t_final)
                final = res.metrics().final_error
                cells.append(f"{res.status:>10} {final:10.3g}" if final is not None else f"{res.status:>21}")
            print(f"{element:<11} {str(value):>7}  " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
