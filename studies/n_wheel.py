"""The N-wheel law against the paper's on Section IV (N = 3), side by side: prints the table of docs/n-wheel.md.

Both laws get the same gains (paper_gains(): Section IV's, with the choices of studies/SENSITIVITY.md), in
continuous mode for 60 s (the paper's setting, as ``omniadapt reproduce``) and sampled at 1 kHz for 20 s; lam0
as printed (0.1, which breaks (25), ERRATA 8) and at the bound of (25) (0.0422). The paper law runs compiled,
the N-wheel law on the NumPy reference path (a few minutes).
"""

from __future__ import annotations

import numpy as np

import omniadapt as oa
from omniadapt.model import lambda0

ROWS = (("paper (27)-(30)", oa.SingularityFreeAdaptive), ("N-wheel, N = 3", oa.SingularityFreeN))


def _run(cls, lam0: float, mode: str):
    robot = oa.paper_robot()
    ctrl = cls(robot.geometry, oa.paper_gains(lam0=lam0))
    kw = {"mode": "sampled", "sample_time": 1e-3} if mode == "sampled" else {}
    t_final = 20.0 if mode == "sampled" else 60.0
    res = oa.simulate(robot, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, t_final, backend="auto",
                      output_dt=0.01, **kw)
    m = res.metrics()
    ur = res.diagnostics["u_r"]
    share = float(np.sum(ur**2) / np.sum(res.u_cmd**2))  # the robust term's part of the effort
    return m, share, res


def main() -> None:
    bound = lambda0(oa.paper_robot())
    print("| law | lam0 | mode | status | final error | RMS error x, y, theta | max abs u | settling | "
          "int u^2 dt | TV per s | u_r's share of int u^2 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for mode in ("continuous", "sampled"):
        for lam0 in (0.1, bound):
            for name, cls in ROWS:
                m, share, _ = _run(cls, lam0, mode)
                rms = ", ".join(f"{v:.2e}" for v in m.rms_error)
                final = "–" if m.final_error is None else f"{m.final_error:.2e}"
                settle = "–" if m.settling_time is None else f"{m.settling_time:.1f} s"
                print(f"| {name} | {lam0:.4g} | {mode}, {60 if mode == 'continuous' else 20} s | {m.status} | "
                      f"{final} | {rms} | {m.max_abs_voltage:.1f} V | {settle} | {m.control_energy:.0f} | "
                      f"{m.tv_per_second:.0f} | {share:.2f} |", flush=True)


if __name__ == "__main__":
    main()
