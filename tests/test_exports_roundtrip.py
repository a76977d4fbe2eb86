"""run.csv read back by column name equals the SimResult it was written from, column by column (the layout is
spelled out in exports.py, not taken from SimResult.columns()). summary.json against Metrics is checked where
the CLI writes it (test_cli.py, every example)."""

from __future__ import annotations

import numpy as np
import pytest

from exports import assert_csv_matches, read_csv
from omniadapt import (
    PAPER_INITIAL_STATE,
    ComputedTorqueOracle,
    FigureEight,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)


def _runs():
    robot = paper_robot()
    return {
        # Sampled, noisy and saturated: u differs from u_cmd and the diagnostics are the measured state's.
        "proposed-sampled-noisy": lambda: simulate(
            robot, paper_controller(), FigureEight(amplitude=0.8, omega=0.3, heading=0.3), PAPER_INITIAL_STATE, 1.0,
            mode="sampled", u_max=1.5, noise_std=(1e-3, 1e-2), rng=np.random.default_rng(3), output_dt=0.005),
        "pid-continuous": lambda: simulate(robot, InverseKinematicsPID(robot.geometry), paper_reference(),
                                           PAPER_INITIAL_STATE, 1.0),
        "oracle-continuous": lambda: simulate(robot, ComputedTorqueOracle(robot, Lam=np.full(3, 2.0), k_s=2.0),
                                              paper_reference(), PAPER_INITIAL_STATE, 0.5),
        # Diverged part-way (Fig. 5): what was kept is written, every row finite.
        "pure-diverged": lambda: simulate(robot, PureAdaptiveLinearizing(robot.geometry, paper_gains()),
                                          paper_reference(), PAPER_INITIAL_STATE, 1.0),
    }


RUNS = _runs()


@pytest.mark.parametrize("name", list(RUNS))
def test_csv_round_trip_by_column_name(tmp_path, name):
    res = RUNS[name]()
    if name == "proposed-sampled-noisy":  # saturation is exercised: u and u_cmd differ
        assert np.mean(res.u != res.u_cmd) > 0.1
    assert res.ok or name == "pure-diverged"
    path = res.to_csv(tmp_path / "run.csv")
    assert_csv_matches(path, res)
    header, cols = read_csv(path)
    assert all(np.all(np.isfinite(c)) for c in cols.values())
    if res.theta_hat is not None:  # the estimates by their names
        np.testing.assert_allclose(np.column_stack([cols[f"theta_hat_{i}"] for i in range(1, 8)]), res.theta_hat,
                                   rtol=1e-9, atol=1e-300)
        np.testing.assert_allclose(np.column_stack([cols[f"a_hat_{i}"] for i in range(1, 4)]), res.a_hat,
                                   rtol=1e-9, atol=1e-300)


def test_csv_columns_are_not_interchangeable(tmp_path):
    """The round trip above has teeth: in a real run the columns it tells apart differ (x_d from e_x, u from
    u_cmd, one diagnostic from another), so a swap of any two of them changes the file."""
    res = RUNS["proposed-sampled-noisy"]()
    from exports import expected_columns

    cols = expected_columns(res, states=False)
    names = list(cols)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not np.allclose(cols[a], cols[b], rtol=1e-6, atol=1e-12), (a, b)
