"""A controller declared outside the package runs on every compiled path: the worked example of
docs/architecture.md.

The law is a sliding-surface PD: u = -(k_d / r) H(theta) S with S = e_dot + lam e of (22), no states. Its class,
its compiled forms (scalar and lane) and its declaration live in this file; nothing of omniadapt is edited.
It runs compiled through simulate (sampled and continuous), ControllerStep, simulate_batch on the SoA kernel
(and on the scalar kernel) and a campaign, each against the class's own NumPy ``evaluate``.

Tolerances: the compiled forms compute sin(theta + alpha_i) by the addition formula, NumPy directly, so one
evaluation agrees to a few ulps (1e-12 relative of the largest term); closed loops of 0.5 s with ~0.5 s time
constants carry that round-off, 1e-9 relative. The SoA kernel's sin/cos are vecmath's polynomials (<= 1 ulp from
libm), the same bar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest
from numba import njit

import omniadapt as oa
from omniadapt import registry
from omniadapt.controllers.base import GEOMETRY_SLOTS, ControllerViews, Signals, geometry_values
from omniadapt.fast import ControllerStep
from omniadapt.fast.soa_layout import RC, RDIAG, RMEAS, RTH, RU, L
from omniadapt.lawspec import LawSpec, Layout
from omniadapt.model import Geometry
from omniadapt.model.kinematics import wheel_matrix


def params() -> Layout:
    return Layout(("lam", 1), ("k_d", 1), *GEOMETRY_SLOTS)


LAYOUT = params()
LAM, KD, R_, L_, CA = (LAYOUT[k] for k in ("lam", "k_d", "r", "l", "cos_alpha"))


def encode(c) -> np.ndarray:
    return LAYOUT.pack(lam=c.lam, k_d=c.k_d, **geometry_values(c.geometry))


@njit(inline="always")
def sliding_pd(C, t, x, xc, ref, u, dxc, diag, w):
    """SlidingPD.evaluate in scalar form."""
    lam, kd, r, l = C[LAM], C[KD], C[R_], C[L_]
    S0 = x[3] - ref[3] + lam * (x[0] - ref[0])  # (22)
    S1 = x[4] - ref[4] + lam * (x[1] - ref[1])
    S2 = x[5] - ref[5] + lam * (x[2] - ref[2])
    s, c = math.sin(x[2]), math.cos(x[2])
    for i in range(3):
        sa = s * C[CA + i] + c * C[CA + 3 + i]  # sin(theta + alpha_i)
        ca = c * C[CA + i] - s * C[CA + 3 + i]
        hs = sa * S0 - ca * S1 - l * S2
        u[i] = -kd * hs / r
        diag[3 + i] = hs
    diag[0], diag[1], diag[2] = S0, S1, S2


@njit(inline="always")
def sliding_pd_lane(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """SlidingPD.evaluate for lane j of an SoA block (the measured state in rows RMEAS, its heading's sin/cos in
    rows RTH, the parameters in rows RC + the layout's offsets)."""
    lam, kd = B[(RC + LAM) * L + j], B[(RC + KD) * L + j]
    r, l = B[(RC + R_) * L + j], B[(RC + L_) * L + j]
    S0 = B[(RMEAS + 3) * L + j] - r3 + lam * (B[RMEAS * L + j] - r0)
    S1 = B[(RMEAS + 4) * L + j] - r4 + lam * (B[(RMEAS + 1) * L + j] - r1)
    S2 = B[(RMEAS + 5) * L + j] - r5 + lam * (B[(RMEAS + 2) * L + j] - r2)
    s, c = B[RTH * L + j], B[(RTH + 1) * L + j]
    for i in range(3):
        sa = s * B[(RC + CA + i) * L + j] + c * B[(RC + CA + 3 + i) * L + j]
        ca = c * B[(RC + CA + i) * L + j] - s * B[(RC + CA + 3 + i) * L + j]
        hs = sa * S0 - ca * S1 - l * S2
        B[(RU + i) * L + j] = -kd * hs / r
        if diag:
            B[(RDIAG + 3 + i) * L + j] = hs
    if diag:
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2


LAW = LawSpec("sliding_pd", __name__, law="sliding_pd", encode="encode", params=params, lane="sliding_pd_lane")


@dataclass(frozen=True)
class SlidingPD(ControllerViews):
    """u = -(k_d / r) H(theta) S, S = e_dot + lam e (22): a PD law on the sliding surface, no states."""

    geometry: Geometry
    lam: float = 2.0
    k_d: float = 0.5
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ("S", "HS")

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def evaluate(self, t, x, xc, ref) -> Signals:
        x = np.asarray(x, dtype=float)
        S = x[3:] - ref[1] + self.lam * (x[:3] - ref[0])
        HS = wheel_matrix(float(x[2]), self.geometry) @ S
        return Signals(u=-self.k_d * HS / self.geometry.r, dxc=np.zeros(0), diag={"S": S, "HS": HS})


@pytest.fixture(scope="module", autouse=True)
def registered():
    """The kind, registered for this file's tests only (other files list the package's kinds)."""
    registry.register_controller("sliding_pd", keys={"lam": "number", "k_d": "number"},
                                 build=lambda cls, params, robot: cls(robot.geometry, **params), kernel=LAW)(SlidingPD)
    yield
    del registry.CONTROLLERS["sliding_pd"]


ROBOT, REF, X0 = oa.paper_robot(), oa.paper_reference(), oa.PAPER_INITIAL_STATE
CTRL = SlidingPD(ROBOT.geometry)


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def test_controller_step_runs_the_declared_law(rng):
    step = ControllerStep(CTRL)
    assert step.law == "sliding_pd" and step.diagnostic_names == ("S", "HS") and step.n_states == 0
    for _ in range(50):
        x, ref = rng.normal(size=6), rng.normal(size=9)
        u, _ = step(0.0, x, np.zeros(0), ref)
        sig = CTRL.evaluate(0.0, x, np.zeros(0), (ref[:3], ref[3:6], ref[6:]))
        close(u, sig.u, 1e-12)
        close(step.diag[:6], np.concatenate([sig.diag["S"], sig.diag["HS"]]), 1e-12)


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_simulate_runs_it_compiled_in_both_modes(mode):
    kw = dict(mode=mode, t_final=0.5)
    fast = oa.simulate(ROBOT, CTRL, REF, X0, backend="numba", **kw)
    ref = oa.simulate(ROBOT, CTRL, REF, X0, backend="numpy", **kw)
    assert fast.backend == "numba" and fast.backend_reason == ""  # compiled, nothing fell back
    assert oa.simulate(ROBOT, CTRL, REF, X0, **kw).backend == "numba"  # "auto" picks the compiled loop
    assert fast.status == ref.status == "ok"
    close(fast.x, ref.x, 1e-9)
    close(fast.u_cmd, ref.u_cmd, 1e-9)
    close(fast.diagnostics["HS"], ref.diagnostics["HS"], 1e-9)


def test_simulate_batch_runs_it_on_the_soa_kernel_and_replays_alone():
    robots = [replace(ROBOT, physics=replace(ROBOT.physics, m=m)) for m in (6.0, 8.0, 10.0)]
    soa = oa.simulate_batch(robots, CTRL, REF, X0, 0.5)
    scalar = oa.simulate_batch(robots, CTRL, REF, X0, 0.5, kernel="scalar")
    assert [r.kernel for r in soa.runs] == ["soa"] * 3 and [r.kernel for r in scalar.runs] == ["scalar"] * 3
    for j, robot in enumerate(robots):
        alone = oa.simulate_batch([robot], CTRL, REF, X0, 0.5, kernel="soa")[0]
        assert alone.metrics == soa[j].metrics  # bit for bit, one lane of a fresh block
        one = oa.simulate(robot, CTRL, REF, X0, 0.5, mode="sampled", backend="numpy").metrics()
        close(soa[j].metrics.rms_error, one.rms_error, 1e-9)
        close(scalar[j].metrics.rms_error, one.rms_error, 1e-9)


def test_a_campaign_runs_it(tmp_path):
    from omniadapt.campaign import open_store, parse_campaign, run_campaign

    campaign = parse_campaign({"controllers": ["sliding_pd", "proposed"], "runs": 4, "seed": 3,
                               "simulation": {"t_final": 0.3, "mode": "sampled"},
                               "uncertain": {"m": {"dist": "uniform", "low": 6.0, "high": 10.0}}})
    run_campaign(campaign, tmp_path / "c").close()
    rows = [r for r in open_store(tmp_path / "c").runs() if r["controller"] == "sliding_pd"]
    assert len(rows) == 4 and all(r["status"] == "ok" and r["kernel"] == "soa" for r in rows)
