"""The actuation chain (command delay, PWM levels, dead zone) and motor inductance, against hand computations."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from commands import ENV
from omniadapt import (
    PAPER_INITIAL_STATE,
    Circle,
    Physics,
    SingularityFreeAdaptive,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.campaign import CampaignError, parse_campaign
from omniadapt.plants import AnalyticPlant
from omniadapt.scenario import ScenarioError, parse_scenario
from omniadapt.simulation import Actuation
from omniadapt.simulation.actuation import dead_zone, quantize

T_RUN = 0.3  # [s] 300 samples: long enough for the delay to matter, short enough for the NumPy loop


def _run(t_final=T_RUN, **kw):
    robot = kw.pop("robot", paper_robot())
    return simulate(robot, paper_controller(robot.geometry), paper_reference(), PAPER_INITIAL_STATE, t_final,
                    mode="sampled", sample_time=1e-3, output_dt=1e-3, **kw)


def _inductive(robot, L, R):
    return dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, inductance=(L,) * 3,
                                                                  resistance=(R,) * 3))


def test_every_element_off_is_todays_run_bit_for_bit():
    """Actuation() (all off) and L = 0 take today's path: the same bits, the compiled path still chosen."""
    base = _run(backend="numpy")
    off = _run(backend="numpy", actuation=Actuation())
    zero_l = _run(backend="numpy", robot=_inductive(paper_robot(), 0.0, 2.0))
    for res in (off, zero_l):
        for name in ("x", "xc", "u", "u_cmd"):
            assert np.array_equal(getattr(res, name), getattr(base, name)), name
    assert "actuation" not in off.options  # the recorded options of today
    assert _run(actuation=Actuation()).backend == "numba"


def test_a_delay_of_k_samples_is_the_recorded_command_k_samples_late():
    """Replaying the run's own commands into the plant k samples late (0 V before) gives its states to the bit."""
    k = 7
    res = _run(actuation=Actuation(delay_samples=k), u_max=20.0, backend="numpy")  # replayed on the NumPy plant
    assert res.backend == "numpy"
    late = np.vstack([np.zeros((k, 3)), res.u_cmd[:-k]])
    assert np.array_equal(res.u, np.clip(late, -20.0, 20.0))
    run = AnalyticPlant(paper_robot()).start(PAPER_INITIAL_STATE)
    states = [run.output()]
    for j in range(len(res.t) - 1):
        run.step(np.clip(late[j], -20.0, 20.0), 1e-3)
        states.append(run.output())
    assert np.array_equal(np.array(states), res.x)
    assert not np.array_equal(res.x, _run(backend="numpy", u_max=20.0).x)  # the delay did change the run


def test_the_quantizer_on_a_ramp_gives_the_hand_computed_levels():
    """5 levels over [-1, 1] are -1, -0.5, 0, 0.5, 1; each ramp value goes to the nearest, a tie upwards."""
    ramp = np.array([-1.3, -0.76, -0.74, -0.25, 0.0, 0.24, 0.25, 0.26, 0.9, 1.2])
    want = np.array([-1.0, -1.0, -0.5, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0])
    assert np.array_equal(quantize(ramp, 1.0, 5), want)
    assert np.array_equal(quantize(np.array([-0.1, 0.1, 0.6]), 1.0, 2), [-1.0, 1.0, 1.0])  # 2 levels: bang-bang
    # In the loop: every applied voltage is one of the levels -u_max + j q.
    res = _run(actuation=Actuation(pwm_levels=11), u_max=10.0)
    j = (res.u + 10.0) / 2.0
    assert np.array_equal(j, np.round(j)) and len(np.unique(res.u)) > 3


def test_the_dead_zone_on_a_hand_case():
    u = np.array([-2.0, -0.5, -0.3, -0.1, 0.0, 0.1, 0.3, 0.5, 2.0])
    want = np.array([-1.7, -0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 1.7])
    assert np.allclose(dead_zone(u, 0.3), want, rtol=0, atol=1e-15)  # u - 0.3: one rounding
    # The chain's order: delay, saturation, levels, then the dead zone (1.4 -> 1 -> 1 -> 0.7; 0.6 -> 0.5 -> 0.2).
    chain = Actuation(pwm_levels=5, deadband=0.3).start(2, 1.0)
    assert np.allclose(chain(np.array([1.4, 0.6])), [0.7, 0.2], rtol=0, atol=1e-15)


def _rotating_robot(L: float, R: float, J: float):
    """Centre of mass at P, equal motors: a common voltage only turns the robot (H^T 1 = (0, 0, -3 l))."""
    p = Physics(m=8.0, J=J, d=0.0, phi=0.0, a=(0.2,) * 3, b=(0.1,) * 3, inductance=(L,) * 3, resistance=(R,) * 3)
    return dataclasses.replace(paper_robot(), physics=p)


def _step_response(robot, U: float, t_final: float, substeps: int):
    run = AnalyticPlant(robot, substeps).start(np.zeros(6))
    rows = []
    for _ in range(int(round(t_final / 1e-3))):
        run.step(np.full(3, U), 1e-3)
        rows.append(np.concatenate([run.output(), run.currents()]))
    return np.array(rows)


def test_a_locked_rotor_current_rises_with_the_electrical_time_constant():
    """J so large the robot barely turns (a locked rotor): i(t) = U/R (1 - exp(-t R / L)), first order."""
    L, R, U = 0.01, 2.0, 6.0
    rows = _step_response(_rotating_robot(L, R, J=1e12), U, 0.05, substeps=10)
    t = 1e-3 * np.arange(1, len(rows) + 1)
    want = U / R * (1.0 - np.exp(-t * R / L))
    # RK4 at h = 0.1 ms against tau_e = 5 ms: a global error ~ (h / tau_e)^4 ~ 2e-7 of U/R; the robot's motion
    # (J = 1e12) feeds back ~1e-12 of it.
    assert np.max(np.abs(rows[:, 6:] - want[:, None])) < 1e-6 * U / R
    assert np.allclose(rows[:, :5], 0.0, atol=1e-12)


def test_a_free_robot_step_response_is_the_second_order_closed_form():
    """The turning robot and its currents: J Omega' = -(3 l a R / r) i, L i' = U - R i + (b/a)(l/r) Omega (the
    wheel speed is omega = -l Omega / r), a linear system x' = A x + c solved as x = A^-1 (e^{At} - I) c."""
    L, R, U, J = 0.02, 1.5, 4.0, 0.05
    robot = _rotating_robot(L, R, J)
    g, a, b = robot.geometry, 0.2, 0.1
    A = np.array([[0.0, -3.0 * g.l * a * R / (g.r * J)], [b / a * g.l / g.r / L, -R / L]])
    c = np.array([0.0, U / L])
    rows = _step_response(robot, U, 0.15, substeps=10)
    t = 1e-3 * np.arange(1, len(rows) + 1)
    want = np.array([np.linalg.solve(A, (expm(A * ti) - np.eye(2)) @ c) for ti in t])
    assert np.max(np.abs(np.linalg.eigvals(A).imag)) > 0  # underdamped here: the current overshoots
    scale = np.max(np.abs(want), axis=0)
    # RK4 at h = 0.1 ms against the faster time constant (~13 ms): ~1e-8 of each state's range.
    assert np.max(np.abs(rows[:, 5] - want[:, 0])) < 1e-6 * scale[0]
    assert np.allclose(rows[:, 6:], want[:, 1:2], rtol=0, atol=1e-6 * scale[1])
    assert np.allclose(rows[:, 3:5], 0.0, atol=1e-12)  # it only turns


def test_inductance_in_a_closed_loop_runs_on_the_numpy_plant_and_tends_to_today():
    """The closed loop's departure from (18) is first order in L/R: ten times less inductance, ten times less."""
    base = _run(0.1, backend="numpy")
    err = []
    for L in (4e-4, 4e-5):  # L/R = 200 us and 20 us, below the 1-ms sample: 5 and 50 RK4 steps a sample
        res = _run(0.1, robot=_inductive(paper_robot(), L, 2.0))
        assert res.backend == "numpy" and "inductance" in res.backend_reason and res.ok
        err.append(np.max(np.abs(res.x - base.x)))
    assert 0 < err[1] < err[0] < 1e-3
    assert err[0] / err[1] == pytest.approx(10.0, rel=0.05)  # O(L^2) terms: ~L/R over the run's time scale


class _Constant:
    """An open-loop controller: the same voltage U on every wheel, no states."""

    STATE_NAMES: tuple[str, ...] = ()
    DIAGNOSTICS: tuple[str, ...] = ()

    def __init__(self, U: float, n: int = 3):
        self.u = np.full(n, U)

    def initial_state(self):
        return np.zeros(0)

    def evaluate(self, t, x, xc, ref):
        from omniadapt.controllers.base import Signals

        return Signals(u=self.u.copy(), dxc=np.zeros(0), diag={})


def test_the_continuous_mode_integrates_the_currents_the_second_order_closed_form():
    """The turning robot of the sampled test above in mode="continuous": the solver integrates [xi, xi_dot, i]
    with the controller's states, and Omega(t) is the closed form's. Tolerance: rtol = 1e-10 asked of the
    solver, 1e-7 of Omega's range allowed (the global error of a run is a few hundred times the local bar)."""
    L, R, U, J = 0.02, 1.5, 4.0, 0.05
    robot = _rotating_robot(L, R, J)
    g, a, b = robot.geometry, 0.2, 0.1
    A = np.array([[0.0, -3.0 * g.l * a * R / (g.r * J)], [b / a * g.l / g.r / L, -R / L]])
    c = np.array([0.0, U / L])
    res = simulate(robot, _Constant(U), paper_reference(), np.zeros(6), 0.15, mode="continuous", rtol=1e-10,
                   atol=1e-12, output_dt=1e-3)
    assert res.ok and res.backend == "numpy"
    want = np.array([np.linalg.solve(A, (expm(A * ti) - np.eye(2)) @ c) for ti in res.t])
    assert np.max(np.abs(res.x[:, 5] - want[:, 0])) < 1e-7 * np.max(np.abs(want[:, 0]))
    assert np.allclose(res.x[:, 3:5], 0.0, atol=1e-12)  # it only turns
    lagless = simulate(_rotating_robot(0.0, R, J), _Constant(U), paper_reference(), np.zeros(6), 0.15,
                       mode="continuous", rtol=1e-10, atol=1e-12, output_dt=1e-3)
    assert np.max(np.abs(lagless.x[:, 5] - want[:, 0])) > 1e-2 * np.max(np.abs(want[:, 0]))  # L mattered


@pytest.mark.parametrize("method", ["BDF", "LSODA"])
def test_the_variable_order_solvers_integrate_the_stiff_currents(method):
    """BDF and LSODA start at order 1 with steps of ~1e-11 s on the currents (L/R = 20 us), under
    DivergenceLimits.min_step, and grow them: that ramp is no collapse. They agree with Radau to the tolerances
    asked (rtol 1e-8, atol 1e-10 by default; 1e-8 m leaves room for 0.1 s of global error)."""
    robot = _inductive(paper_robot(), 4e-5, 2.0)

    def run(m):
        return simulate(robot, paper_controller(robot.geometry), paper_reference(), PAPER_INITIAL_STATE, 0.1,
                        mode="continuous", output_dt=1e-3, method=m)

    res, radau = run(method), run("Radau")
    assert res.ok, res.message
    np.testing.assert_allclose(res.x, radau.x, rtol=0, atol=1e-8)


def test_the_continuous_closed_loop_with_inductance_tends_to_todays_run():
    """As in sampled mode: the departure from (18) is first order in L/R, in mode="continuous" too."""
    robot = paper_robot()

    def run(r):
        return simulate(r, paper_controller(robot.geometry), paper_reference(), PAPER_INITIAL_STATE, 0.1,
                        mode="continuous", output_dt=1e-3, method="Radau")  # implicit: the currents are stiff

    base = run(robot)
    err = []
    for L in (4e-4, 4e-5):
        res = run(_inductive(robot, L, 2.0))
        assert res.ok and "inductance" in res.backend_reason
        err.append(np.max(np.abs(res.x - base.x)))
    assert 0 < err[1] < err[0] < 1e-3
    assert err[0] / err[1] == pytest.approx(10.0, rel=0.05)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"delay_samples": -1}, "actuation.delay_samples"), ({"delay_samples": 1.5}, "actuation.delay_samples"),
    ({"pwm_levels": 0}, "actuation.pwm_levels"), ({"pwm_levels": 1}, "actuation.pwm_levels"),
    ({"deadband": -0.1}, "actuation.deadband"), ({"deadband": math.nan}, "actuation.deadband"),
])
def test_bad_actuation_values_name_the_key(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Actuation(**kwargs)


def test_bad_motor_circuits_and_missing_u_max_are_refused():
    p = paper_robot().physics
    with pytest.raises(ValueError, match=r"inductance\[1\]"):
        dataclasses.replace(p, inductance=(0.0, -1e-3, 0.0), resistance=(1.0,) * 3)
    with pytest.raises(ValueError, match="without resistance"):
        dataclasses.replace(p, inductance=(1e-3,) * 3)
    with pytest.raises(ValueError, match="resistance has 2 entries"):
        dataclasses.replace(p, inductance=(1e-3,) * 3, resistance=(1.0, 1.0))
    with pytest.raises(ValueError, match="needs u_max"):
        _run(actuation=Actuation(pwm_levels=9))
    with pytest.raises(ValueError, match="needs mode='sampled'"):
        simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.1,
                 actuation=Actuation(deadband=0.1))
    with pytest.raises(ValueError, match="backend='numba' does not support"):  # the compiled plant has no currents
        _run(backend="numba", robot=_inductive(paper_robot(), 1e-3, 1.0), actuation=Actuation(delay_samples=1))


def test_an_inductance_far_below_the_sample_time_is_refused_before_the_run_starts(tmp_path):
    """L/R = 1e-12 s would take 1e9 RK4 steps a sample on the NumPy plant: the budget refuses it before any
    step (naming the budget and the remedy), in Python and, one line and exit 2, from the CLI."""
    tiny = _inductive(paper_robot(), 1e-12, 1.0)
    with pytest.raises(ValueError, match=r"1000000000 RK4 steps a sample .* plant_steps_numpy .* inductance = 0"):
        _run(1.0, robot=tiny)
    scenario = tmp_path / "tiny.toml"
    scenario.write_text('[robot]\npreset = "paper"\ninductance = 1e-12\nresistance = 1.0\n\n'
                        '[simulation]\nmode = "sampled"\nt_final = 1.0\n', encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", str(scenario), "--out",
                           str(tmp_path / "out")], env=ENV, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "plant_steps_numpy" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_scenario_sections():
    sc = parse_scenario({"robot": {"preset": "paper", "inductance": 1e-3, "resistance": [1.0, 2.0, 3.0]},
                         "simulation": {"mode": "sampled", "u_max": 12.0},
                         "actuation": {"delay_samples": 2, "pwm_levels": 255, "deadband": 0.05}})
    assert sc.options["actuation"] == Actuation(2, 255, 0.05)
    assert sc.robot.physics.electrical_time_constants == (1e-3, 5e-4, 1e-3 / 3.0)
    for data, message in [({"actuation": {"delay": 2}, "simulation": {"mode": "sampled"}}, "unknown key 'delay'"),
                          ({"actuation": {"delay_samples": 2}}, "mode = \"sampled\""),
                          ({"actuation": {"pwm_levels": 3}, "simulation": {"mode": "sampled"}}, "needs u_max"),
                          ({"actuation": {"deadband": "x"}, "simulation": {"mode": "sampled"}}, "must be a number")]:
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(data)


def test_mujoco_motor_current_rises_with_the_electrical_time_constant():
    """On the MuJoCo plant the current is the actuator's activation: from rest, one 1-ms sample of U gives
    U/R (1 - exp(-T R / L)) (the wheels barely turn yet); a timestep beyond the free wheel's I_w / b is refused."""
    pytest.importorskip("mujoco")
    from omniadapt.plants.mujoco import MujocoPlant

    L, R, U = 0.01, 2.0, 3.0
    robot = _inductive(paper_robot(), L, R)
    with pytest.raises(ValueError, match="mechanical time constant"):
        MujocoPlant(robot).start(np.zeros(6))  # 1 ms against I_w / b = 0.38 ms
    run = MujocoPlant(robot, timestep=2.5e-4).start(np.zeros(6))
    run.step(np.full(3, U), 1e-3)
    want = U / R * (1.0 - math.exp(-1e-3 * R / L))
    # Less the back-EMF of the wheels' first turn, k_e omega / R: largest on the paper's nearly unloaded wheel 3,
    # which spins up first (2e-3 of the current, 6e-4 A); the loaded wheels within 1e-4.
    i = run.currents()
    assert np.allclose(i[:2], want, rtol=1e-4, atol=0) and 0 < want - i[2] < 3e-3 * want


def test_check_design_reports_the_electrical_time_constant_against_the_sample_time():
    from omniadapt import check_design

    def finding(L):
        found = check_design(_inductive(paper_robot(), L, 2.0), paper_controller(), sample_time=1e-3, u_max=None)
        return [f for f in found if f.code == "electrical_time_constant"]

    assert [f.level for f in finding(2e-4)] == ["info"]  # L/R = 0.1 ms = 0.1 T
    (slow,) = finding(4e-3)  # L/R = 2 ms = 2 T
    assert slow.level == "warning" and "0.002 s" in str(slow) and "2 T" in str(slow)
    assert not [f for f in check_design(paper_robot(), paper_controller(), sample_time=1e-3, u_max=None)
                if f.code == "electrical_time_constant"]


def _campaign(**extra):
    from omniadapt.campaign.spec import parse_campaign

    data = {"controllers": ["proposed", "pid"], "runs": 4, "seed": 1, "save_series": "none",
            "simulation": {"mode": "sampled", "t_final": 0.2, "u_max": 24.0}}
    for key, value in extra.items():
        data[key] = {**data.get(key, {}), **value}
    return parse_campaign(data)


def test_campaign_draws_the_actuation_chain_and_the_motor_circuit():
    from omniadapt.campaign.build import RunBuilder

    c = _campaign(actuation={"pwm_levels": 255},
                  uncertain={"actuation": {"delay_samples": {"dist": "choice", "values": [0, 3]},
                                           "deadband": {"dist": "uniform", "low": 0.0, "high": 0.5}},
                             "inductance": {"dist": "uniform", "low": 1e-4, "high": 1e-3, "shared": True},
                             "resistance": [1.0, {"dist": "uniform", "low": 1.0, "high": 2.0}, 3.0]})
    assert set(c.parameter_names) == {"actuation.delay_samples", "actuation.deadband", "inductance", "resistance_2"}
    params = {"actuation.delay_samples": 3.0, "actuation.deadband": 0.25, "inductance": 5e-4, "resistance_2": 1.5}
    builder = RunBuilder(c)
    run = builder.build(params, "pid", 0)
    assert run.options["actuation"] == Actuation(delay_samples=3, pwm_levels=255, deadband=0.25)
    assert run.robot.physics.inductance == (5e-4,) * 3 and run.robot.physics.resistance == (1.0, 1.5, 3.0)
    assert run.backend == "auto"  # such runs take the NumPy path; replay writes the same tables
    sc = parse_scenario(builder.scenario(params, "pid", 0))
    assert sc.options["actuation"] == run.options["actuation"] and sc.robot == run.robot


@pytest.mark.parametrize(("extra", "message"), [
    ({"uncertain": {"actuation": {"delay_samples": {"dist": "uniform", "low": 0, "high": 3}}}}, "whole number"),
    ({"uncertain": {"actuation": {"lag": {"dist": "choice", "values": [1]}}}}, "not a key of \\[actuation\\]"),
    ({"actuation": {"delay_samples": 2}, "uncertain": {"actuation": {"delay_samples": {"dist": "choice",
                                                                                      "values": [1]}}}},
     "give it in one place"),
    ({"actuation": {"delay_samples": -2}}, r"^\[actuation\] delay_samples = -2: "),
    ({"uncertain": {"inductance": {"dist": "uniform", "low": -1e-3, "high": 1e-3, "shared": True}}}, ">= 0"),
    ({"uncertain": {"inductance": {"dist": "uniform", "low": 0.0, "high": 1e-3, "shared": True}}},
     "without resistance"),
    ({"simulation": {"mode": "continuous"}, "uncertain": {"actuation": {"delay_samples": {
        "dist": "choice", "values": [1]}}}}, "mode = \"sampled\""),
])
def test_campaign_refuses_bad_actuation_values(extra, message):
    from omniadapt.campaign.distributions import CampaignError

    with pytest.raises((CampaignError, ScenarioError), match=message):
        _campaign(**extra)


def test_the_chain_on_the_mujoco_loop_delays_and_quantizes_what_the_plant_receives():
    """MuJoCo's loop (the controller on its compiled kernel) applies the same chain: u is u_cmd k samples late,
    clipped and on the levels."""
    pytest.importorskip("mujoco")
    from omniadapt.plants.mujoco import MujocoPlant

    k, levels = 4, 33
    res = simulate(MujocoPlant(paper_robot(), settle_time=0.05), paper_controller(), paper_reference(),
                   PAPER_INITIAL_STATE, 0.05, mode="sampled", output_dt=1e-3, u_max=6.0,
                   actuation=Actuation(delay_samples=k, pwm_levels=levels))
    assert "MujocoPlant" in res.backend_reason and "compiled kernel" in res.backend_reason
    late = np.vstack([np.zeros((k, 3)), res.u_cmd[:-k]])
    assert np.array_equal(res.u, quantize(np.clip(late, -6.0, 6.0), 6.0, levels))


@pytest.mark.parametrize("deadband", [2.0, 1.0])
def test_a_dead_zone_as_wide_as_the_supply_is_refused(deadband):
    """deadband >= u_max: every applied voltage would be 0 (the run reported "ok" with a robot that never moved);
    refused in one line naming both values, on simulate and in a scenario."""
    robot = paper_robot()
    controller = SingularityFreeAdaptive(robot.geometry, paper_gains())
    with pytest.raises(ValueError, match=r"actuation.deadband = .* >= u_max = 1 V") as exc:
        simulate(robot, controller, Circle(), np.zeros(6), 0.1, mode="sampled", sample_time=0.01, u_max=1.0,
                 actuation=Actuation(deadband=deadband))
    assert "\n" not in str(exc.value)
    with pytest.raises(ScenarioError, match=r"\[actuation\] deadband = .* >= u_max = 1 V"):
        parse_scenario({"simulation": {"mode": "sampled", "sample_time": 0.01, "u_max": 1.0},
                        "actuation": {"deadband": deadband}})
    Actuation(deadband=0.99).check(1.0)  # a narrower one leaves the drive 0.01 V


def test_a_subnormal_electrical_time_constant_is_refused_by_the_budget():
    """L/R = 5e-324 s on one motor: electrical_substeps raised OverflowError (ceil of inf); now the run's budget
    refuses it in one line, as any L/R far below the sample time."""
    robot = dataclasses.replace(paper_robot(), physics=dataclasses.replace(
        paper_robot().physics, inductance=(5e-324, 0.0, 0.0), resistance=(1.0,) * 3))
    controller = SingularityFreeAdaptive(robot.geometry, paper_gains())
    with pytest.raises(ValueError, match=r"RK4 steps a sample.*plant_steps_numpy") as exc:
        simulate(robot, controller, Circle(), np.zeros(6), 0.01, mode="sampled", sample_time=1e-3)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(("fixed", "uncertain"), [
    ({"delay_samples": 3}, {"latency": {"dist": "uniform", "low": 0.0, "high": 0.04}}),
    ({}, {"latency": {"dist": "uniform", "low": 0.0, "high": 0.04},
          "delay_samples": {"dist": "choice", "values": [0, 2]}}),
])
def test_a_campaigns_command_delay_is_given_in_one_place(fixed, uncertain):
    """actuation.latency and actuation.delay_samples are one quantity (delay_samples = round(latency / T)): both
    given is refused in one line, as for sensing (the drawn latency silently replaced [actuation] delay_samples)."""
    data = {"controllers": ["proposed"], "runs": 2, "seed": 1,
            "simulation": {"t_final": 0.5, "mode": "sampled", "sample_time": 0.01},
            "uncertain": {"actuation": uncertain}}
    if fixed:
        data["actuation"] = fixed
    with pytest.raises(CampaignError, match=r"^\[uncertain\] actuation\.latency: .*delay_samples sets the same "
                                            r"quantity; give it in one place$"):
        parse_campaign(data)
