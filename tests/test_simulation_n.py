"""N-wheel laws through the simulator, scenario files and campaign files: u has one entry per wheel everywhere,
and the compiled paths say why they do not run them."""

from __future__ import annotations

import numpy as np

import omniadapt as oa
from omniadapt.scenario import parse_scenario


def test_proposed_n_runs_from_a_scenario_on_the_numpy_path_and_says_why():
    sc = parse_scenario({"controller": {"kind": "proposed_n", "lam0": 0.04, "a_min": 0.02},
                         "simulation": {"t_final": 0.2, "mode": "sampled", "sample_time": 1e-3}})
    assert type(sc.controller) is oa.SingularityFreeN and sc.controller.a_min == 0.02
    res = oa.simulate(sc.robot, sc.controller, sc.reference, sc.x0, sc.t_final, **sc.options)
    assert res.backend == "numpy" and "SingularityFreeN has no compiled kernel" in res.backend_reason
    assert res.u.shape == (len(res.t), 3) and res.diagnostics["share"].shape == (len(res.t), 3)
    cols = res.columns()
    assert {"u1", "u3", "share1", "a_hat_3", "theta_hat_7"} <= set(cols) and "u4" not in cols
    # The recorded shares are the power S^T w split over the wheels.
    np.testing.assert_allclose(res.diagnostics["share"].sum(axis=1),
                               np.einsum("ni,ni->n", res.diagnostics["S"], res.diagnostics["w"]), rtol=1e-12,
                               atol=1e-15)
    assert res.V is not None and res.V[-1] < res.V[0]
