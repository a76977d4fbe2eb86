"""The compiled paths on N wheels and general layouts: the plant in rows form, and the any-wheel laws on every
compiled path (simulate in both modes, the scalar batch kernel, ControllerStep, campaigns) against the NumPy
reference.

Tolerances: one evaluation of the compiled plant or law computes the rows of H(theta) as H(0) turned by one sin and
one cos of theta, NumPy by a matrix product, so they agree to a few ulps of the largest term (1e-12 relative).
Closed loops of a second carry that round-off through time constants of ~0.1-1 s: 1e-9 relative to the signal's
size.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import registry
from omniadapt.fast import ControllerStep, kernels
from omniadapt.fast.encode import compiled_plant_refusal, robot_params
from omniadapt.model import forward_dynamics
from omniadapt.simulation.actuation import Actuation
from omniadapt.simulation.batch import simulate_batch
from wheel_layouts import N_WHEEL_ROBOTS, five_wheel_robot

ROBOTS = {**N_WHEEL_ROBOTS, "five": lambda: five_wheel_robot(I_w=0.0), "paper": oa.paper_robot}


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_the_plant_in_rows_form_is_the_model_of_17_to_round_off(name):
    """plant_rhs_rows against model.forward_dynamics at 300 random states and voltages: the xi_ddot rows to 1e-12
    of their size, and the first three rows are xi_dot exactly."""
    robot = ROBOTS[name]()
    P = robot_params(robot, rows=True)
    n = robot.n_wheels
    rng = np.random.default_rng(7)
    out = np.empty(6)
    for _ in range(300):
        x = np.concatenate([rng.normal(0.0, 2.0, 2), rng.uniform(-7.0, 7.0, 1), rng.normal(0.0, 1.5, 3)])
        u = rng.uniform(-12.0, 12.0, n)
        kernels.plant_rhs_rows(P, x, u, out)
        want = forward_dynamics(x[:3], x[3:], u, robot)
        assert np.array_equal(out[:3], x[3:])
        assert np.allclose(out[3:], want, rtol=0.0, atol=1e-12 * max(1.0, np.max(np.abs(want))))


def test_the_rows_form_refuses_only_what_its_plant_cannot_hold():
    """Wheel inertia on an unbalanced layout (H^T H turns with theta) and motor inductance are refused, in one
    sentence; a layout, N wheels and wheel inertia on balanced wheels are not."""
    assert compiled_plant_refusal(oa.mecanum4_robot(), rows=True) == ""
    assert compiled_plant_refusal(oa.omni4_robot(), rows=True) == ""
    assert "unbalanced" in compiled_plant_refusal(five_wheel_robot(I_w=1e-3), rows=True)
    assert "four" not in compiled_plant_refusal(oa.omni4_robot(), rows=False)  # the form (9) holds 3 wheels only
    assert "4 wheels" in compiled_plant_refusal(oa.omni4_robot(), rows=False)


# ---------------------------------------------------------------------------------------------------------------
# The any-wheel laws on every compiled path

ANY_WHEEL_KINDS = [name for name, e in registry.CONTROLLERS.items() if any(s.any_wheels for s in e.specs)]
LAW_ROBOTS = {"omni4": oa.omni4_robot, "mecanum4": oa.mecanum4_robot, "five": lambda: five_wheel_robot(I_w=0.0),
              "paper": oa.paper_robot}
REF = oa.FigureEight(amplitude=0.5, omega=0.3)
X0 = np.array([0.05, -0.04, 0.1, 0.0, 0.0, 0.0])
T_S = 1e-3


def law_for(kind: str, robot, **options):
    """A controller of ``kind`` for ``robot``: the design rules' gains (docs/design.md), the oracle with the robot
    itself; ``options`` replace fields (the robust options)."""
    if kind == "oracle":
        return oa.ComputedTorqueOracle(true_robot=robot, Lam=np.array([3.0, 3.0, 2.0]), k_s=2.0)
    law = oa.design_controller(robot, sample_time=T_S, u_max=12.0, kind=kind, reference=REF)
    return replace(law, **options) if options else law


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def test_the_n_wheel_laws_have_compiled_forms():
    assert set(ANY_WHEEL_KINDS) >= {"proposed_n", "certainty_equivalence", "pid", "oracle"}


@pytest.mark.parametrize("robot_name", sorted(LAW_ROBOTS))
@pytest.mark.parametrize("kind", ANY_WHEEL_KINDS)
def test_simulate_sampled_compiled_matches_numpy(kind, robot_name):
    """One second of the figure-eight, sampled at 500 Hz, with saturation: every state, voltage and diagnostic."""
    robot = LAW_ROBOTS[robot_name]()
    law = law_for(kind, robot)
    kw = dict(mode="sampled", sample_time=T_S, output_dt=T_S, u_max=12.0, plant_substeps=2)
    fast = oa.simulate(robot, law, REF, X0, 1.0, backend="numba", **kw)
    slow = oa.simulate(robot, law, REF, X0, 1.0, backend="numpy", **kw)
    assert fast.backend == "numba", fast.backend_reason
    assert fast.status == slow.status == "ok" and fast.u.shape == (len(fast.t), robot.n_wheels)
    close(fast.x, slow.x, 1e-9)
    close(fast.xc, slow.xc, 1e-9)
    close(fast.u, slow.u, 1e-9)
    assert fast.diagnostics.keys() == slow.diagnostics.keys()
    for name in fast.diagnostics:
        assert fast.diagnostics[name].shape == slow.diagnostics[name].shape, name
        close(fast.diagnostics[name], slow.diagnostics[name], 1e-9)


@pytest.mark.parametrize("kind", ANY_WHEEL_KINDS)
def test_simulate_continuous_compiled_matches_numpy(kind):
    """Dormand-Prince 5(4) on both paths (the compiled loop is scipy's RK45 step for step), 0.3 s on mecanum4."""
    robot = oa.mecanum4_robot()
    law = law_for(kind, robot)
    kw = dict(mode="continuous", output_dt=0.01, rtol=1e-8, atol=1e-10)
    fast = oa.simulate(robot, law, REF, X0, 0.3, backend="numba", **kw)
    slow = oa.simulate(robot, law, REF, X0, 0.3, backend="numpy", **kw)
    assert fast.backend == "numba", fast.backend_reason
    assert fast.status == slow.status == "ok"
    close(fast.x, slow.x, 1e-6)
    close(fast.u, slow.u, 1e-6)


ROBUST = {"deadzone": dict(deadzone=True), "boxes": dict(theta_bounds=(-50.0, 50.0), a_bounds=(0.05, 3.0)),
          "leakage": dict(sigma=0.2), "all": dict(deadzone=True, theta_bounds=(-50.0, 50.0), a_bounds=(0.05, 3.0),
                                                  sigma=0.2)}


@pytest.mark.parametrize("option", sorted(ROBUST))
@pytest.mark.parametrize("kind", ["proposed_n", "certainty_equivalence"])
def test_robust_options_run_compiled_on_four_wheels(kind, option):
    robot = oa.omni4_robot()
    law = law_for(kind, robot, **ROBUST[option])
    kw = dict(mode="sampled", sample_time=T_S, output_dt=T_S, u_max=12.0)
    fast = oa.simulate(robot, law, REF, X0, 1.0, backend="numba", **kw)
    slow = oa.simulate(robot, law, REF, X0, 1.0, backend="numpy", **kw)
    assert fast.backend == "numba", fast.backend_reason
    close(fast.x, slow.x, 1e-9)
    close(fast.xc, slow.xc, 1e-9)


@pytest.mark.parametrize("kind", ANY_WHEEL_KINDS)
def test_controller_step_runs_the_n_wheel_laws(kind, rng):
    robot = oa.mecanum4_robot()
    law = law_for(kind, robot)
    step = ControllerStep(law)
    n = robot.n_wheels
    assert step.u.shape == (n,) and step.diagnostic_names == type(law).DIAGNOSTICS
    for _ in range(50):
        x = rng.normal(size=6)
        xc = law.initial_state() + 0.05 * rng.normal(size=law.n_states) * (law.initial_state() != 0)
        ref9 = rng.normal(size=9)
        u, dxc = step(float(rng.uniform(0, 10)), x, xc, ref9)
        sig = law.evaluate(0.0, x, xc, (ref9[:3], ref9[3:6], ref9[6:]))
        close(u, sig.u, 1e-10)
        close(dxc, sig.dxc, 1e-10)
        diag = np.concatenate([sig.diag[k] for k in step.diagnostic_names])
        close(step.diag[:diag.size], diag, 1e-10)


@pytest.mark.parametrize("kind", ANY_WHEEL_KINDS)
def test_the_scalar_batch_kernel_runs_them_and_replays_alone(kind):
    """Four runs from different starts: each run's metrics are those of its run alone through the same kernel,
    and of simulate's compiled run to round-off; the SoA kernel, which holds three wheels, says why it did not."""
    robot = oa.omni4_robot()
    law = law_for(kind, robot)
    x0s = [X0 * s for s in (1.0, 0.5, -1.0, 2.0)]
    kw = dict(mode="sampled", sample_time=T_S, u_max=12.0)
    batch = simulate_batch([robot] * 4, [law] * 4, REF, x0s, 0.6, **kw)
    assert batch.options["kernel"] == "scalar" and "three wheels" in batch.options["kernel_reason"]
    alone = simulate_batch([robot], [law], REF, [x0s[2]], 0.6, kernel="scalar", **kw)
    assert alone.runs[0].metrics == batch.runs[2].metrics
    res = oa.simulate(robot, law, REF, x0s[2], 0.6, backend="numba", **kw)
    m, ref_m = batch.runs[2].metrics, res.metrics()
    assert m.status == ref_m.status
    close(m.rms_error, ref_m.rms_error, 1e-9)
    close(m.control_energy, ref_m.control_energy, 1e-9)


def test_the_actuation_chain_and_a_delay_run_compiled_on_four_wheels():
    robot = oa.mecanum4_robot()
    law = law_for("proposed_n", robot)
    kw = dict(mode="sampled", sample_time=T_S, output_dt=T_S, u_max=12.0, sensing={"delay_samples": 2},
              actuation=Actuation(delay_samples=1, pwm_levels=255, deadband=0.2))
    fast = oa.simulate(robot, law, REF, X0, 0.5, backend="numba", **kw)
    slow = oa.simulate(robot, law, REF, X0, 0.5, backend="numpy", **kw)
    assert fast.backend == "numba", fast.backend_reason
    close(fast.x, slow.x, 1e-9)
    close(fast.u, slow.u, 1e-9)


def test_a_four_wheel_campaign_runs_compiled_and_replays(tmp_path):
    """The README's mecanum campaign, shortened: every kind runs on the compiled loops, and a replay gives the
    stored metrics bit for bit."""
    import tomllib
    from pathlib import Path

    import tomli_w

    from omniadapt.campaign import open_store, replay
    from omniadapt.cli.main import main

    spec = tomllib.loads((Path(__file__).parents[1] / "examples/campaigns/four_wheels_mecanum4.toml").read_text())
    spec.update(runs=2, save_series="none")
    spec["simulation"]["t_final"] = 0.4
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(spec))
    out = tmp_path / "out"
    assert main(["campaign", "run", str(path), "--out", str(out)]) == 0
    rows = list(open_store(out).runs())
    assert len(rows) == 2 * len(spec["controllers"])
    for row in rows:
        res = replay(out, row["draw"], row["controller"])
        assert res.backend == "numba", res.backend_reason
        assert res.metrics().final_error == row["final_error"]


# ---------------------------------------------------------------------------------------------------------------
# A declaration whose diagnostics do not fit the loops' diag (lawspec.diagnostic_capacity(N))

def _wide_params(n_wheels: int = 3):
    from omniadapt.lawspec import Layout
    return Layout(("k_d", 1), ("r", 1), ("H0", 3 * n_wheels))


def _wide_encode(c) -> np.ndarray:
    return _wide_params(c.geometry.n_wheels).pack(k_d=c.k_d, r=c.geometry.r, H0=c.geometry.body_rows())


def _wide_law(C, t, x, xc, ref, u, dxc, diag, w):  # never compiled: its declaration is refused first
    raise NotImplementedError


def _wide_kind(any_wheels: bool):
    """A law u = -(k_d / r) H xi_dot with nine diagnostics: per wheel in an any-wheel declaration (9 N entries, more
    than the 6 + 6 N of diag), 3-vectors in a three-wheel one (27 entries, more than 24)."""
    from dataclasses import dataclass
    from typing import ClassVar

    from omniadapt.controllers.base import ControllerViews, Signals
    from omniadapt.lawspec import LawSpec
    from omniadapt.model import Geometry
    from omniadapt.model.kinematics import wheel_matrix

    names = tuple(f"d{k}" for k in range(9))
    spec = LawSpec(f"wide_{'n' if any_wheels else '3'}", __name__, law="_wide_law", encode="_wide_encode",
                   params=_wide_params, any_wheels=any_wheels, wheel_diagnostics=names if any_wheels else ())

    @dataclass(frozen=True)
    class Wide(ControllerViews):
        geometry: Geometry
        k_d: float = 0.5
        STATE_NAMES: ClassVar[tuple[str, ...]] = ()
        DIAGNOSTICS: ClassVar[tuple[str, ...]] = names

        def initial_state(self) -> np.ndarray:
            return np.zeros(0)

        def evaluate(self, t, x, xc, ref):
            v = wheel_matrix(float(np.asarray(x)[2]), self.geometry) @ np.asarray(x, float)[3:]
            return Signals(u=-self.k_d * v / self.geometry.r, dxc=np.zeros(0),
                           diag={k: v if any_wheels else np.asarray(x, float)[3:] for k in names})

    return spec, Wide


@pytest.fixture
def wide_kinds():
    """The two kinds, registered for one test only."""
    kinds = {}
    for any_wheels in (True, False):
        spec, cls = _wide_kind(any_wheels)
        registry.register_controller(spec.name, keys={"k_d": "number"},
                                     build=lambda cls, params, robot: cls(robot.geometry, **params), kernel=spec)(cls)
        kinds[any_wheels] = cls
    yield kinds
    for name in ("wide_n", "wide_3"):
        del registry.CONTROLLERS[name]


@pytest.mark.parametrize("any_wheels, robot", [(True, oa.omni4_robot), (False, oa.paper_robot)])
def test_a_law_whose_diagnostics_do_not_fit_the_loops_is_refused_before_it_runs(wide_kinds, any_wheels, robot):
    """The compiled loops give a law a diag of lawspec.diagnostic_capacity(N) entries: a declaration that writes
    more has no compiled kernel (else it writes past the array: heap corruption, the process aborts), so simulate
    and simulate_batch run it on the NumPy path and say why, backend='numba' and ControllerStep refuse it; the NumPy
    run is the class's own evaluate."""
    from omniadapt.fast.registry import controller_kernel

    robot = robot()
    law = wide_kinds[any_wheels](robot.geometry)
    kern, why = controller_kernel(law)
    assert kern is None and "diagnostic_capacity" in why, why
    res = oa.simulate(robot, law, REF, X0, 0.05, mode="sampled", sample_time=T_S, output_dt=T_S)
    assert res.backend == "numpy" and "diagnostic_capacity" in res.backend_reason
    assert res.u.shape == (len(res.t), robot.n_wheels) and res.diagnostics["d0"].shape[0] == len(res.t)
    slow = oa.simulate(robot, law, REF, X0, 0.05, mode="sampled", sample_time=T_S, output_dt=T_S, backend="numpy")
    assert np.array_equal(res.x, slow.x) and np.array_equal(res.u, slow.u)
    batch = simulate_batch([robot] * 2, [law] * 2, REF, X0, 0.05, mode="sampled", sample_time=T_S)
    assert [r.kernel for r in batch.runs] == ["simulate"] * 2
    with pytest.raises(ValueError, match="diagnostic_capacity"):
        oa.simulate(robot, law, REF, X0, 0.05, mode="sampled", backend="numba")
    with pytest.raises(ValueError, match="diagnostic_capacity"):
        ControllerStep(law)
