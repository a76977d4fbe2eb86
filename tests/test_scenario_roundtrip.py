"""Scenario round trip: every accepted key of every section, set to a non-default value, reaches the object that
is built (the robot, the controller's gains, the reference, the options the run records), and every unknown key
in every section is a ScenarioError naming it (never a KeyError traceback).

The key lists are written out here. test_accepted_keys_are_all_covered compares them with what the parser
accepts, so a key added to the parser without a round trip here fails.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omniadapt import scenario
from omniadapt.references import REFERENCE_KINDS
from omniadapt.scenario import ScenarioError, load_scenario, parse_scenario

ROBOT = {"preset": "paper", "r": 0.07, "l": 0.25, "alpha": [0.1, 2.2, -2.0], "m": 9.0, "J": 12.0, "d": 0.2,
         "phi": 1.0, "a": [0.15, 0.25, 0.35], "b": [0.3, 0.2, 0.1], "I_w": 0.002,
         "inductance": [1e-3, 2e-3, 3e-3], "resistance": [1.0, 2.0, 4.0]}
# A wheel layout replaces r, l and alpha (the two cannot be given together): its round trip is separate.
ROBOT_WHEELS = {"wheels": [{"x": 0.3, "y": 0.0, "drive_angle": -1.5, "radius": 0.07, "roller_angle": 1.2},
                           {"x": -0.15, "y": 0.26, "drive_angle": 0.5, "radius": 0.08},
                           {"x": -0.15, "y": -0.26, "drive_angle": 2.6, "radius": 0.06, "roller_angle": 0.7}]}

LAM = [[3.0, 0.5, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 1.5]]
GAINS = {"Lam": LAM, "k_s": 3.5, "delta": 0.2, "lam0": 0.03, "eps": 0.02, "Gamma_a": [0.5, 0.6, 0.7],
         "Gamma_theta": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7], "theta_hat0": [1.0, 2.0, 0.1, -0.1, 0.2, 0.3, 0.4],
         "a_hat0": [0.2, 0.25, 0.3]}
# The robust adaptation options: theta_hat0, a_hat0 of GAINS lie inside these boxes.
ROBUST = {"deadzone": True, "theta_bounds": [-5.0, [10.0, 20.0, 3.0, 3.0, 1.0, 1.0, 1.0]],
          "a_bounds": [0.1, [0.5, 0.6, 0.7]], "sigma": 0.02}
CONTROLLERS = {
    "proposed": {**GAINS, **ROBUST, "preset": "paper"},
    "pure_adaptive": {**GAINS, **ROBUST},
    "certainty_equivalence": {**GAINS, "a_min": 0.05, **ROBUST},
    "proposed_n": {**GAINS, "a_min": 0.05, **ROBUST},
    "oracle": {"Lam": LAM, "k_s": 3.5},
    "pid": {"K_pose": [1.5, 2.5, 3.0], "kp": 5.0, "ki": 15.0, "kd": 0.2, "tau_d": 0.02, "u_limit": 12.0,
            "k_aw": 0.5},
}
REFERENCES = {
    "circle": {"radius": 0.7, "omega": 0.4, "center": [1.0, -1.0], "phase": 0.3, "heading": 0.5},
    "rotating_circle": {"radius": 0.7, "omega": 0.4, "center": [1.0, -1.0], "phase": 0.3, "heading": 0.5,
                        "heading_rate": -0.1},
    "figure_eight": {"amplitude": 0.9, "omega": 0.35, "center": [0.2, 0.3], "heading": -0.4},
    "quintic": {"start": [0.1, 0.2, 0.3], "goal": [1.0, -1.0, 2.0], "duration": 7.0, "t0": 1.5},
    "spline": {"times": [0.5, 2.0, 4.0], "waypoints": [[0.0, 0.0, 0.0], [1.0, 0.5, 0.2], [2.0, 0.0, -0.3]]},
}
X0 = [0.1, -0.2, 0.3, 0.05, -0.05, 0.1]
SIM_CONTINUOUS = {"t_final": 0.3, "x0": X0, "mode": "continuous", "method": "RK23", "rtol": 1e-6, "atol": 1e-9,
                  "output_dt": 0.05, "u_max": 10.0, "backend": "numpy"}
SIM_SAMPLED = {"t_final": 0.3, "x0": X0, "mode": "sampled", "sample_time": 2e-3, "output_dt": 0.01, "u_max": 5.0,
               "noise_std": [[1e-3, 2e-3, 3e-3], [1e-2, 2e-2, 3e-2]], "seed": 5, "plant_substeps": 3,
               "velocity_filter": {"kind": "alpha_beta", "cutoff": 7.0}, "backend": "numba", "lost_track": 0.25,
               "budget": {"output_rows": 1e5, "plant_steps": 1e8}}
SIMULATION_KEYS = set(SIM_CONTINUOUS) | set(SIM_SAMPLED)


def _accepted_controller_keys() -> dict[str, set[str]]:
    """What the parser accepts per controller kind: the registry's entries, else scenario's table."""
    try:
        from omniadapt.registry import CONTROLLERS as entries
    except ImportError:
        return {kind: set(keys) for kind, keys in scenario.CONTROLLER_KEYS.items()}
    return {kind: set(entry.keys) for kind, entry in entries.items()}


def test_accepted_keys_are_all_covered():
    assert set(ROBOT) | set(ROBOT_WHEELS) == set(scenario.ROBOT_KEYS)
    assert {k for w in ROBOT_WHEELS["wheels"] for k in w} == set(scenario.WHEEL_KEYS)
    assert {kind: set(spec) for kind, spec in CONTROLLERS.items()} == _accepted_controller_keys()
    assert set(REFERENCES) == set(REFERENCE_KINDS)
    for kind, spec in REFERENCES.items():
        assert set(spec) == {f.name for f in dataclasses.fields(REFERENCE_KINDS[kind]) if f.init}, kind
    assert SIMULATION_KEYS == set(scenario.SIMULATION_KEYS)


def _scenario(**sections):
    data = {"robot": "paper", "controller": {"kind": "proposed"}, "reference": {"kind": "circle"},
            "simulation": {"t_final": 0.1}}
    data.update(sections)
    return parse_scenario(data)


def test_wheel_keys_reach_the_robot():
    """Each wheel's x, y, drive_angle, radius and roller_angle reach its Wheel (roller_angle pi/2 if absent)."""
    robot = _scenario(robot={"preset": "paper", **ROBOT_WHEELS}).robot
    wheels = robot.geometry.layout
    for w, spec in zip(wheels, ROBOT_WHEELS["wheels"], strict=True):
        assert dataclasses.asdict(w) == {"roller_angle": math.pi / 2, **spec}
    assert robot.physics == scenario.paper_robot().physics


def test_robot_keys_reach_the_robot():
    robot = _scenario(robot=ROBOT).robot
    g, p = robot.geometry, robot.physics
    assert (g.r, g.l, g.alpha) == (0.07, 0.25, (0.1, 2.2, -2.0))
    assert (p.m, p.J, p.d, p.phi, p.a, p.b, p.I_w) == (9.0, 12.0, 0.2, 1.0, (0.15, 0.25, 0.35), (0.3, 0.2, 0.1),
                                                       0.002)
    assert (p.inductance, p.resistance) == ((1e-3, 2e-3, 3e-3), (1.0, 2.0, 4.0))
    # Without the preset every value must be given, and each is used as given.
    full = _scenario(robot={k: v for k, v in ROBOT.items() if k != "preset"}).robot
    assert full == robot
    # A partial table on the preset changes only what it names.
    only_d = _scenario(robot={"preset": "paper", "d": 0.3}).robot
    paper = _scenario().robot
    assert only_d.physics == dataclasses.replace(paper.physics, d=0.3) and only_d.geometry == paper.geometry


@pytest.mark.parametrize("kind", ["proposed", "pure_adaptive", "certainty_equivalence"])
def test_adaptive_gain_keys_reach_the_gains(kind):
    sc = _scenario(robot=ROBOT, controller={"kind": kind, **CONTROLLERS[kind]})
    ctrl, g = sc.controller, sc.controller.gains
    assert type(ctrl).__name__ == {"proposed": "SingularityFreeAdaptive", "pure_adaptive": "PureAdaptiveLinearizing",
                                   "certainty_equivalence": "CertaintyEquivalenceAdaptive"}[kind]
    assert ctrl.geometry == sc.robot.geometry  # built on the scenario's own geometry
    np.testing.assert_array_equal(g.Lam, LAM)
    assert (g.k_s, g.delta, g.lam0, g.eps) == (3.5, 0.2, 0.03, 0.02)
    np.testing.assert_array_equal(g.Gamma_a, np.diag(GAINS["Gamma_a"]))
    np.testing.assert_array_equal(g.Gamma_theta, np.diag(GAINS["Gamma_theta"]))
    np.testing.assert_array_equal(g.theta_hat0, GAINS["theta_hat0"])
    np.testing.assert_array_equal(g.a_hat0, GAINS["a_hat0"])
    np.testing.assert_array_equal(ctrl.initial_state(), GAINS["theta_hat0"] + GAINS["a_hat0"])
    assert ctrl.deadzone is True and ctrl.sigma == 0.02
    assert ctrl.theta_bounds == ((-5.0,) * 7, (10.0, 20.0, 3.0, 3.0, 1.0, 1.0, 1.0))
    assert ctrl.a_bounds == ((0.1,) * 3, (0.5, 0.6, 0.7))
    from omniadapt.controllers.adaptive import adaptive_layout
    from omniadapt.fast.registry import controller_params

    C, lay = controller_params(ctrl)[1], adaptive_layout()  # the options reach the compiled kernel too
    assert (C[lay["deadzone"]], C[lay["sigma"]], C[lay["theta_bounds"] + 8], C[lay["a_bounds"] + 5]) == \
        (1.0, 0.02, 20.0, 0.7)
    if kind == "certainty_equivalence":
        assert ctrl.a_min == 0.05  # not dropped (the default is 0.01)
        assert C[lay["a_min"]] == 0.05


def test_n_wheel_law_keys_reach_the_law():
    ctrl = _scenario(robot=ROBOT, controller={"kind": "proposed_n", **CONTROLLERS["proposed_n"]}).controller
    g = ctrl.gains
    assert type(ctrl).__name__ == "SingularityFreeN" and ctrl.a_min == 0.05  # not dropped (the default is 0.01)
    np.testing.assert_array_equal(g.Lam, LAM)
    assert (g.k_s, g.delta, g.lam0, g.eps) == (3.5, 0.2, 0.03, 0.02)
    np.testing.assert_array_equal(g.Gamma_a, np.diag(GAINS["Gamma_a"]))
    np.testing.assert_array_equal(g.Gamma_theta, np.diag(GAINS["Gamma_theta"]))
    np.testing.assert_array_equal(ctrl.initial_state(), GAINS["theta_hat0"] + GAINS["a_hat0"])
    assert ctrl.deadzone is True and ctrl.sigma == 0.02
    assert ctrl.theta_bounds == ((-5.0,) * 7, (10.0, 20.0, 3.0, 3.0, 1.0, 1.0, 1.0))
    assert ctrl.a_bounds == ((0.1,) * 3, (0.5, 0.6, 0.7))


def test_the_robust_preset_key():
    from omniadapt import robust_controller

    sc = _scenario(controller={"kind": "proposed", "preset": "robust", "eps": 0.1, "sigma": 0.05})
    assert sc.controller == robust_controller(eps=0.1, sigma=0.05)
    assert _scenario(controller={"kind": "proposed", "preset": "paper"}).controller == _scenario().controller
    with pytest.raises(ScenarioError, match=r"\[controller\] preset = 'fast': accepted: paper, robust"):
        _scenario(controller={"kind": "proposed", "preset": "fast"})


def test_oracle_and_pid_keys_reach_the_controller():
    oracle = _scenario(robot=ROBOT, controller={"kind": "oracle", **CONTROLLERS["oracle"]})
    np.testing.assert_array_equal(oracle.controller.Lam, LAM)
    assert oracle.controller.k_s == 3.5 and oracle.controller.true_robot == oracle.robot
    pid = _scenario(robot=ROBOT, controller={"kind": "pid", **CONTROLLERS["pid"]}).controller
    assert pid.K_pose == (1.5, 2.5, 3.0)
    assert (pid.kp, pid.ki, pid.kd, pid.tau_d, pid.u_limit, pid.k_aw) == (5.0, 15.0, 0.2, 0.02, 12.0, 0.5)
    assert pid.geometry.r == 0.07


@pytest.mark.parametrize("kind", list(REFERENCES))
def test_reference_keys_reach_the_reference(kind):
    ref = _scenario(reference={"kind": kind, **REFERENCES[kind]}).reference
    assert type(ref) is REFERENCE_KINDS[kind]
    for key, value in REFERENCES[kind].items():
        got = getattr(ref, key)
        want = tuple(tuple(v) if isinstance(v, list) else v for v in value) if isinstance(value, list) else value
        assert got == want, key


def test_simulation_keys_reach_the_run_continuous():
    import omniadapt

    sc = _scenario(robot={**ROBOT, "inductance": 0.0}, simulation=SIM_CONTINUOUS)  # currents: sampled mode only
    assert sc.t_final == 0.3 and sc.x0.tolist() == X0
    res = omniadapt.simulate(**sc.simulate_args())
    o = res.options
    assert (o["mode"], o["method"], o["rtol"], o["atol"], o["output_dt"], o["u_max"]) == (
        "continuous", "RK23", 1e-6, 1e-9, 0.05, 10.0)
    assert getattr(res, "backend", o.get("backend")) == "numpy"
    assert res.t[-1] == pytest.approx(0.3) and len(res.t) == 7  # t_final and output_dt
    np.testing.assert_array_equal(res.x[0], X0)
    assert res.robot == sc.robot and res.robot.geometry.r == 0.07


def test_simulation_keys_reach_the_run_sampled():
    import omniadapt

    # I_w on ROBOT's unbalanced wheels, and inductance, run on the NumPy reference only: the keys go to the
    # compiled loop without.
    sc = _scenario(robot={**ROBOT, "I_w": 0.0, "inductance": 0.0}, simulation=SIM_SAMPLED)
    res = omniadapt.simulate(**sc.simulate_args())
    o = res.options
    assert (o["mode"], o["sample_time"], o["output_dt"], o["u_max"], o["plant_substeps"]) == (
        "sampled", 2e-3, 0.01, 5.0, 3)
    assert o["noise_std"] == SIM_SAMPLED["noise_std"]
    assert o["velocity_filter"] == SIM_SAMPLED["velocity_filter"]
    assert sc.simulate_args()["limits"].track == 0.25  # lost_track: the bound simulate reports lost track by
    assert getattr(res, "backend", o.get("backend")) == "numba"
    # The seed: the same run with rng = default_rng(5) given directly is the same, bit for bit.
    args = {**sc.simulate_args(), "rng": np.random.default_rng(5)}
    np.testing.assert_array_equal(omniadapt.simulate(**args).u_cmd, res.u_cmd)
    args["rng"] = np.random.default_rng(6)
    assert not np.array_equal(omniadapt.simulate(**args).u_cmd, res.u_cmd)
    np.testing.assert_allclose(np.diff(res.t), 0.01, rtol=1e-9)
    np.testing.assert_array_equal(res.x[0], X0)
    assert np.max(np.abs(res.u)) <= 5.0


def test_a_scenario_file_round_trips(tmp_path):
    text = ('[robot]\npreset = "paper"\nd = 0.3\n[controller]\nkind = "certainty_equivalence"\na_min = 0.05\n'
            '[reference]\nkind = "rotating_circle"\nheading_rate = -0.1\n[simulation]\nt_final = 2.5\n'
            'mode = "sampled"\nsample_time = 0.004\n')
    (tmp_path / "s.toml").write_text(text)
    sc = load_scenario(tmp_path / "s.toml")
    assert sc.robot.physics.d == 0.3 and sc.controller.a_min == 0.05 and sc.reference.heading_rate == -0.1
    assert sc.t_final == 2.5 and sc.options["sample_time"] == 0.004 and sc.options["mode"] == "sampled"
    assert sc.source["controller"]["a_min"] == 0.05


def test_plant_keys_reach_the_plant():
    """Every [plant] option of kind = "mujoco" reaches MujocoPlant (none left at its default), on the robot of
    [robot]; no [plant], or kind = "analytic", drives the robot itself."""
    pytest.importorskip("mujoco")
    from omniadapt.plants.spec import PLANT_KEYS

    values = {"rollers": 12, "friction": 0.7, "timestep": 5e-4, "wheel_mass": 0.08, "com_height": 0.02,
              "contact_timeconst": 2e-3, "noslip_iterations": 6, "settle_time": 0.1, "armature": 3e-3,
              "torque_limit": 5.0}
    assert set(values) == set(PLANT_KEYS["mujoco"])  # a new option needs a line here
    sc = _scenario(robot={"preset": "paper", "m": 9.0, "d": 0.05}, plant={"kind": "mujoco", **values})
    for key, value in values.items():
        assert getattr(sc.plant, key) == value, key
    assert sc.plant.robot == sc.robot and sc.robot.physics.m == 9.0 and sc.simulate_args()["plant"] is sc.plant
    assert _scenario(robot=ROBOT).simulate_args()["plant"] == _scenario(robot=ROBOT, plant={"kind": "analytic"}).robot


# ------------------------------------------------------------------------------------------- unknown keys

UNKNOWN = [("robot", {**ROBOT, "mass": 1.0}, "mass")]
UNKNOWN += [(f"controller-{kind}", {"kind": kind, **spec, "gamma": 1.0}, "gamma") for kind, spec in CONTROLLERS.items()]
UNKNOWN += [("controller-proposed-a_min", {"kind": "proposed", "a_min": 0.05}, "a_min")]  # CE only
UNKNOWN += [("controller-pure_adaptive-preset", {"kind": "pure_adaptive", "preset": "robust"}, "preset")]
UNKNOWN += [(f"reference-{kind}", {"kind": kind, **spec, "speed": 1.0}, "speed") for kind, spec in REFERENCES.items()]
UNKNOWN += [("simulation", {"t_finale": 1.0}, "t_finale"), ("simulation", {"sampletime": 1e-3}, "sampletime"),
            ("simulation", {**SIM_SAMPLED, "seeed": 1}, "seeed")]


@pytest.mark.parametrize(("where", "table", "key"), UNKNOWN, ids=[f"{u[0]}-{u[2]}" for u in UNKNOWN])
def test_unknown_keys_are_scenario_errors(where, table, key):
    section = where.split("-")[0]
    with pytest.raises(ScenarioError) as info:  # a KeyError (or anything else) fails this
        _scenario(**{section: table})
    msg = str(info.value)
    assert f"[{section}]" in msg and repr(key) in msg and "\n" not in msg


def test_unknown_section_and_top_level_key():
    for data in ({"simulate": {"t_final": 1.0}}, {"robot": "paper", "seed": 3}):
        with pytest.raises(ScenarioError, match="unknown section or key"):
            parse_scenario(data)


@pytest.mark.parametrize("key", sorted(SIMULATION_KEYS))
def test_wrong_types_in_simulation_are_scenario_errors(key):
    """Every [simulation] key type-checked with a ScenarioError (an unlisted key in the type table would be a
    KeyError)."""
    bad = {"x0": "origin", "noise_std": "loud", "seed": 1.5, "plant_substeps": 2.5}.get(key, [math.pi] if key in (
        "mode", "method", "backend") else "fast")
    with pytest.raises(ScenarioError, match=rf"\[simulation\] {key}"):
        _scenario(simulation={key: bad})


def test_lost_track_is_the_bound_a_run_is_judged_by():
    """[simulation] lost_track sets DivergenceLimits.track: a run that starts on the path at rest (e(0) = 0, so
    the bound is lost_track itself) is ok by default and lost track under a tight bound, with the time."""
    import omniadapt

    start = _scenario().reference(0.0)[0]
    base = {"t_final": 1.0, "x0": [*map(float, start), 0.0, 0.0, 0.0], "mode": "sampled"}
    ok = omniadapt.simulate(**_scenario(simulation=base).simulate_args())
    tight = omniadapt.simulate(**_scenario(simulation={**base, "lost_track": 1e-4}).simulate_args())
    assert ok.status == "ok" and ok.lost_track_at is None
    assert tight.status == "lost_track" and 0.0 < tight.lost_track_at < 1.0
    np.testing.assert_array_equal(tight.x, ok.x)  # the bound judges the run; it does not change it
