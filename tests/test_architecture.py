"""The architecture's contracts: exact-type dispatch, a user's own controller and plant, one message per stop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import registry
from omniadapt.controllers.adaptive import adaptive_layout
from omniadapt.controllers.base import Signals
from omniadapt.fast import dispatch, kernels
from omniadapt.fast.layout import Layout
from omniadapt.lawspec import LawSpec, ReferenceSpec
from omniadapt.model import forward_dynamics, wheel_matrix
from omniadapt.simulation import Stop


class Shifted(oa.Circle):
    """The issue's reproducer: a subclass that overrides evaluate must not run as a plain circle."""

    def evaluate(self, t):
        p, v, a = super().evaluate(t)
        return p + 0.3, v, a


def test_a_subclassed_reference_runs_as_itself_on_every_backend():
    args = (oa.paper_robot(), oa.paper_controller(), Shifted(radius=0.5, omega=0.2), oa.PAPER_INITIAL_STATE, 4.0)
    auto = oa.simulate(*args, mode="sampled")
    ref = oa.simulate(*args, mode="sampled", backend="numpy")
    assert auto.backend == "numpy" and "subclass of Circle" in auto.backend_reason
    np.testing.assert_array_equal(auto.x, ref.x)
    np.testing.assert_allclose(auto.xi_d[0], Shifted()(0.0)[0])
    # The recorded reference and the tracked one agree: the robot heads for the shifted circle.
    assert np.max(np.abs(auto.e[-50:, :2])) < 0.1  # run as a plain circle, the error would be 0.3
    with pytest.raises(ValueError, match="does not support this: reference Shifted"):
        oa.simulate(*args, mode="sampled", backend="numba")


def test_a_subclassed_controller_runs_on_the_reference_path():
    @dataclass(frozen=True)
    class Tuned(oa.SingularityFreeAdaptive):
        pass

    robot = oa.paper_robot()
    base = oa.paper_controller()
    sub = Tuned(robot.geometry, base.gains)
    a = oa.simulate(robot, sub, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 1.0, mode="sampled")
    b = oa.simulate(robot, base, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 1.0, mode="sampled")
    assert a.backend == "numpy" and "SingularityFreeAdaptive" in a.backend_reason and b.backend == "numba"
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-10)  # same law: the two paths agree to round-off


@dataclass(frozen=True)
class WheelSpeedP:
    """A controller written outside the package: inverse kinematics plus a proportional wheel-speed loop, with
    one integrator state per wheel. It implements only the contract (evaluate, initial_state, names)."""

    geometry: oa.Geometry
    k: float = 3.0
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("i1", "i2", "i3")
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ("omega_error",)

    def initial_state(self):
        return np.zeros(3)

    def evaluate(self, t, x, xc, ref):
        H = wheel_matrix(x[2], self.geometry)
        omega_c = H @ (ref[1] - 2.0 * (x[:3] - ref[0])) / self.geometry.r
        e_w = omega_c - H @ x[3:] / self.geometry.r
        return Signals(u=self.k * e_w + 5.0 * xc, dxc=e_w, diag={"omega_error": e_w})


def test_a_users_controller_runs_in_both_modes_and_in_a_batch():
    robot = oa.paper_robot()
    ctrl = WheelSpeedP(robot.geometry)
    for mode in ("continuous", "sampled"):
        res = oa.simulate(robot, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 8.0, mode=mode, output_dt=0.05)
        assert res.ok and res.backend == "numpy" and res.state_names == ("i1", "i2", "i3")
        assert np.max(np.abs(res.e[-20:])) < 0.05  # a plain P+I wheel loop tracks the slow circle
        assert "i1" in res.columns() and "omega_error1" in res.columns()
    batch = oa.simulate_batch(robot, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 2.0, n_runs=2)
    assert batch.statuses == ["ok", "ok"] and batch[0].kernel == "simulate"


class SlippyPlant:
    """A user's plant: the analytic model, but the wheels deliver only 80 % of their torque (a crude slip)."""

    def __init__(self, robot):
        self.robot = robot

    def start(self, x0):
        plant = self

        class Run:
            x = np.array(x0, dtype=float)
            steps = 0

            def output(self):
                return self.x.copy()

            def step(self, u, dt):
                for _ in range(4):  # explicit Euler substeps: deliberately not the analytic plant's RK4
                    self.x = self.x + dt / 4 * np.concatenate(
                        [self.x[3:], forward_dynamics(self.x[:3], self.x[3:], 0.8 * u, plant.robot)])
                self.steps += 1

            def summary(self):
                return {"steps": self.steps}

        return Run()


def test_a_users_plant_runs_in_sampled_mode_and_is_refused_in_continuous_mode():
    plant = SlippyPlant(oa.paper_robot())
    res = oa.simulate(plant, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE, 10.0,
                      mode="sampled")
    assert res.backend == "numpy" and "plant SlippyPlant" in res.backend_reason
    assert res.stats["plant"] == {"steps": 10_000}  # one step per 1 ms sample
    assert res.ok and np.max(np.abs(res.e[-100:])) < 0.02  # the adaptive law absorbs a 20 % torque loss
    with pytest.raises(ValueError, match="runs only in mode='sampled'"):
        oa.simulate(plant, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE, 1.0)
    batch = oa.simulate_batch([plant, plant], oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE,
                              1.0)
    assert [r.kernel for r in batch.runs] == ["simulate", "simulate"]


def test_the_numpy_path_evaluates_the_controller_once_per_right_hand_side():
    calls = []

    @dataclass(frozen=True)
    class Counting(oa.SingularityFreeAdaptive):
        def evaluate(self, t, x, xc, ref):
            calls.append(t)
            return super().evaluate(t, x, xc, ref)

    robot = oa.paper_robot()
    res = oa.simulate(robot, Counting(robot.geometry, oa.paper_gains()), oa.paper_reference(),
                      oa.PAPER_INITIAL_STATE, 0.5, output_dt=0.1)
    # One evaluation per right-hand side, plus one per output row when the result is assembled.
    assert len(calls) == res.stats["rhs_evaluations"] + len(res.t)


def test_both_backends_word_a_divergence_the_same():
    robot = oa.paper_robot()
    ctrl = oa.PureAdaptiveLinearizing(robot.geometry, oa.paper_gains())
    a, b = (oa.simulate(robot, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 1.0, backend=be)
            for be in ("numba", "numpy"))
    assert a.status == b.status == "diverged"
    assert a.message.split(" (|u|")[0] == b.message.split(" (|u|")[0]
    assert a.message.startswith("voltage beyond 1e+06 V")


def test_stop_codes_are_the_kernels_codes():
    for name in ("OK", "NONFINITE_U", "BIG_U", "BAD_STATE", "SMALL_STEP", "MAX_STEPS"):
        assert getattr(kernels, name) == Stop[name].value


def test_every_registered_kind_has_its_kernel_and_builder():
    """Every kind declares a compiled form; one that runs N wheels declares an any-wheel form (its layout takes N),
    tried after a three-wheel one."""
    for entry in registry.CONTROLLERS.values():
        assert entry.specs, entry.name
        for spec in entry.specs:
            assert isinstance(spec, LawSpec)
            assert isinstance(spec.layout(3), Layout) and (not spec.any_wheels or spec.layout(5).size
                                                           > spec.layout(3).size)
            assert callable(dispatch.compiled(spec, "law")) and callable(dispatch.compiled(spec, "encode"))
        assert [s.any_wheels for s in entry.specs] in ([False], [True], [False, True]), entry.name
    for entry in registry.REFERENCES.values():
        assert isinstance(entry.kernel, ReferenceSpec)
        assert callable(dispatch.compiled(entry.kernel, "evaluate"))
    assert list(registry.CONTROLLERS)[:2] == ["proposed", "pure_adaptive"]


def test_layouts_refuse_a_wrong_slot():
    lay = Layout(("a", 3), ("b", 1))
    assert (lay["a"], lay["b"], lay.size) == (0, 3, 4)
    with pytest.raises(ValueError, match="takes 3 values"):
        lay.pack(a=[1, 2], b=0)
    with pytest.raises(ValueError, match="missing"):
        lay.pack(a=[1, 2, 3])
    # The adaptive layout follows AdaptiveGains' fields: moving one would move every offset.
    lay = adaptive_layout()
    assert lay["k_s"] == lay["Lam"] + 9 and lay["Gamma_theta"] == lay["Gamma_a"] + 9

