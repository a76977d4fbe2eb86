"""paper_controller()'s choices are what the sensitivity study's rules pick, and SENSITIVITY.md is current."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omniadapt.analysis import sensitivity
from omniadapt.controllers import paper
from omniadapt.controllers.paper import paper_gains


def test_paper_choices_follow_the_study():
    study = sensitivity.run_study()  # ~10 s on the fast path
    assert study["eps"] == paper.CHOSEN_EPS
    assert study["Gamma_a"] == paper.CHOSEN_GAMMA_A
    assert study["Gamma_theta"] == paper.CHOSEN_GAMMA_THETA
    g = paper_gains()
    np.testing.assert_array_equal(np.diag(g.Gamma_a), paper.CHOSEN_GAMMA_A)
    np.testing.assert_array_equal(np.diag(g.Gamma_theta), paper.CHOSEN_GAMMA_THETA)
    assert g.eps == paper.CHOSEN_EPS
    # The rule for eps is not vacuous: thinner layers on the grid chatter when sampled at 1 kHz.
    thinner = [c for c in study["eps_cases"] if 0 < c.settings["eps"] < study["eps"] and c.sample_time == 1e-3]
    cont = {c.settings["eps"]: c for c in study["eps_cases"] if c.mode == "continuous"}
    assert thinner and all(c.total_variation > 1.1 * cont[c.settings["eps"]].total_variation for c in thinner)
    committed = Path(__file__).resolve().parents[1] / "studies" / "SENSITIVITY.md"
    assert f"eps = {study['eps']:g}, Gamma_a = {study['Gamma_a']:g} I" in committed.read_text()
