"""MujocoPlant, the contact-rich plant: its construction against (8)-(18), its agreement with the
analytic model where the model's assumptions hold, and where they stop holding (slip, lift-off)."""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import re

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    paper_controller,
    paper_reference,
    paper_robot,
    simulate,
    simulate_batch,
)
from omniadapt.model import forward_dynamics, mass_matrix, wheel_matrix

mujoco = pytest.importorskip("mujoco")

from omniadapt.plants.mujoco import MujocoPlant, normal_loads  # noqa: E402


@pytest.fixture(scope="module")
def robot():
    return paper_robot()


def _rk4(robot, x, u, h):
    f = lambda y: np.concatenate([y[3:], forward_dynamics(y[:3], y[3:], u, robot)])
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


def _analytic(robot, x0, u_of_t, t_final, h=1e-3):
    """The analytic model of (20) under a voltage programme held over each h (RK4): (t, X, U), every h."""
    n = int(round(t_final / h))
    t = np.arange(n + 1) * h
    X = [x0]
    for k in range(n):
        X.append(_rk4(robot, X[-1], u_of_t(t[k]), h))
    return t, np.array(X), np.array([u_of_t(tk) for tk in t])


def _mujoco(plant, x0, u_of_t, t_final, h=1e-3):
    """The same programme on the MuJoCo plant: (X every h, wheel slip after each step, the run)."""
    n = int(round(t_final / h))
    run = plant.start(x0)
    X, S = [run.output()], []
    for k in range(n):
        run.step(u_of_t(k * h), h)
        X.append(run.output())
        S.append(run.wheel_slip())
    return np.array(X), np.array(S), run


def _required_wheel_forces(robot, X, U):
    """|lambda_i| = |tau_i| / r of (13): the force the floor must supply at each wheel of the analytic model."""
    g, p = robot.geometry, robot.physics
    omega = np.array([wheel_matrix(x[2], robot) @ x[3:] for x in X]) / g.r  # (8)
    return np.abs(np.asarray(p.a) * U - np.asarray(p.b) * omega) / g.r  # (18)


# ---------------------------------------------------------------------------------------------- construction
def test_planar_mass_matrix_is_M_of_17(robot):
    """With the wheels locked, MuJoCo's inertia of the free base in (x, y, yaw) is M(theta) of (17) about P.

    This pins the J convention: (12) writes T = 1/2 (m |v_c|^2 + J theta_dot^2), so J is the yaw inertia about the
    centre of mass and J + m d^2 of (17) the one about P. The plant gives the whole robot (base, wheels and
    rollers) mass m, centre of mass (d, phi) and yaw inertia J about it, whatever the wheel and roller angles
    (a regular ring of rollers has a rotation-invariant inertia). Round-off only: 1e-9 relative."""
    plant = MujocoPlant(robot)
    m = plant.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    for theta in (0.0, 0.7, -2.4):
        d.qpos[:] = m.qpos0
        d.qpos[7:] = rng.uniform(-np.pi, np.pi, m.nq - 7)  # wheel and roller angles
        d.qpos[3:7] = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, M)  # MuJoCo 4: (model, data, dst)
        except TypeError:
            mujoco.mj_fullM(m, M, d.qM)  # MuJoCo 3
        planar = M[np.ix_([0, 1, 5], [0, 1, 5])]
        np.testing.assert_allclose(planar, mass_matrix(theta, robot), rtol=1e-9, atol=1e-9)


def test_motors_realise_18_exactly(robot):
    """Each actuator's joint torque is a_i u_i - b_i omega_i of (18), omega_i the wheel hinge speed."""
    plant = MujocoPlant(robot)
    m = plant.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    dofs = [m.jnt_dofadr[m.joint(f"wheel{i + 1}").id] for i in range(3)]
    for _ in range(5):
        u, omega = rng.uniform(-10, 10, 3), rng.uniform(-20, 20, 3)
        d.ctrl[:] = u
        d.qvel[dofs] = omega
        mujoco.mj_forward(m, d)
        tau = np.asarray(robot.physics.a) * u - np.asarray(robot.physics.b) * omega
        np.testing.assert_allclose(d.qfrc_actuator[dofs], tau, rtol=1e-12, atol=1e-12)


def test_rests_on_the_static_loads(robot):
    """At rest, the floor carries each wheel's static share of m g (0.89 N on wheel 3: the paper's centre of
    mass sits 5 mm inside the support triangle). Measured within 0.01 N; tolerance 0.05 N."""
    run = MujocoPlant(robot).start(np.array([0.2, -0.1, 1.0, 0.0, 0.0, 0.0]))
    for _ in range(50):
        run.step(np.zeros(3), 1e-3)
    np.testing.assert_allclose(run.wheel_loads(), normal_loads(robot), atol=0.05)
    assert run.wheel_contacts().all()
    np.testing.assert_allclose(run.output(), [0.2, -0.1, 1.0, 0, 0, 0], atol=1e-5)


@pytest.mark.parametrize("wheel", [0, 1, 2])
def test_positive_voltage_moves_the_robot_as_H_predicts(robot, wheel):
    """A positive u_i alone, from rest: the robot moves the way the analytic model (H of (9)) says, and wheel i
    turns positively with r omega_i = (H xi_dot)_i. After 0.2 s the displacements agree in direction to
    cos > 0.999 (measured > 0.9999) and in size to 2 % (measured < 0.5 %)."""
    u = np.zeros(3)
    u[wheel] = 1.0
    x0 = np.array([0.1, -0.2, 0.4, 0.0, 0.0, 0.0])
    _, Xa, _ = _analytic(robot, x0, lambda t: u, 0.2)
    Xm, _, run = _mujoco(MujocoPlant(robot, friction=10.0), x0, lambda t: u, 0.2)
    da, dm = Xa[-1, :3] - x0[:3], Xm[-1, :3] - x0[:3]
    assert da @ dm / (np.linalg.norm(da) * np.linalg.norm(dm)) > 0.999
    assert np.linalg.norm(dm - da) < 0.02 * np.linalg.norm(da)
    omega = run.data.qvel[run.model.jnt_dofadr[run.model.joint(f"wheel{wheel + 1}").id]]
    assert omega > 0.0
    H_xi_dot = wheel_matrix(Xm[-1, 2], robot) @ Xm[-1, 3:]
    assert robot.geometry.r * omega == pytest.approx(H_xi_dot[wheel], rel=0.01)


# ---------------------------------------------------------------------------------------------- validation
OPEN_LOOP = {
    "constant": lambda t: np.array([2.0, -1.5, 1.0]),
    "sinusoidal": lambda t: np.array([2.0 * np.sin(2.0 * t), 1.5 * np.cos(3.0 * t), -np.sin(1.3 * t + 0.5)]),
}


@pytest.mark.parametrize("case", sorted(OPEN_LOOP))
def test_open_loop_agrees_with_the_analytic_model_at_high_friction(robot, case):
    """2 s of the same voltages on both plants, with mu three times what the analytic model needs at its worst
    instant (so nothing should slip). The poses agree to a small fraction of the distance travelled.

    Measured: constant 0.18 mm over 0.42 m (0.04 %), sinusoidal 0.22 mm over 0.21 m (0.1 %); headings within
    2e-4 rad. The residual is the physics the model leaves out: contact compliance (the loaded rollers sink
    ~0.08 mm, a 0.1 % shorter rolling radius; wheel 3, nearly unloaded, sinks less), the spin inertia of wheels
    and rollers that (13) neglects (a 0.2 kg wheel makes the constant case 0.22 %), and MuJoCo's first-order step
    (0.07 % at half the timestep). The barrel rollers' 6 um ripple does not show (30 rollers: same numbers).
    Tolerance 0.3 % of the distance and 1e-3 rad: about three times the worst measured case."""
    u_of_t = OPEN_LOOP[case]
    x0 = np.array([0.2, 0.3, 0.1, 0.0, 0.0, 0.0])
    _, Xa, U = _analytic(robot, x0, u_of_t, 2.0)
    need = np.max(_required_wheel_forces(robot, Xa, U) / normal_loads(robot))  # mu the model needs
    Xm, _, run = _mujoco(MujocoPlant(robot, friction=3.0 * need), x0, u_of_t, 2.0)
    travelled = np.sum(np.linalg.norm(np.diff(Xa[:, :2], axis=0), axis=1))
    assert travelled > 0.1
    assert np.max(np.linalg.norm(Xm[:, :2] - Xa[:, :2], axis=1)) < 3e-3 * travelled
    assert np.max(np.abs(Xm[:, 2] - Xa[:, 2])) < 1e-3
    s = run.summary()
    assert not s["contact_lost"] and s["failure"] is None
    # No slip beyond the compliance creep: 1 mm/s at wheel speeds of ~0.3 m/s (measured 1.1e-3 max).
    assert max(s["slip_max"]) < 3e-3


def test_slip_starts_where_the_required_force_exceeds_mu_N(robot):
    """Ramped voltages from rest: the analytic model predicts that wheel 3 (0.89 N of load) is the first whose
    required force |lambda_3| = |tau_3| / r of (13) exceeds mu N_3, and when. As mu drops, MuJoCo's wheel 3 starts
    to slip right after that instant; wheels 1 and 2 (ratio < 0.08) never do; above the largest ratio nothing
    slips. Measured onset: 12-15 ms after the prediction (the slip speed needs that long to pass the 5 mm/s
    detection level; the wheel's own inertia also takes a little of the torque). Tolerance: 30 ms."""
    x0 = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    ramp = lambda t: np.array([4.0, -4.0, 4.0]) * t
    level = 5e-3  # [m/s]: 5x the no-slip floor of compliance creep
    ts, Xa, U = _analytic(robot, x0, ramp, 0.4)
    ratio = _required_wheel_forces(robot, Xa, U) / normal_loads(robot)
    assert np.argmax(ratio[-1]) == 2 and ratio[:, :2].max() < 0.1
    for mu in (1.2 * ratio[:, 2].max(), 2.0, 0.8):
        _, S, _ = _mujoco(MujocoPlant(robot, friction=mu), x0, ramp, 0.4)
        assert S[:, :2].max() < level  # wheels 1 and 2 hold
        if ratio[:, 2].max() <= mu:
            assert S[:, 2].max() < level
            continue
        predicted = ts[np.argmax(ratio[:, 2] > mu)]
        onset = ts[1:][np.argmax(S[:, 2] > level)]
        assert S[:, 2].max() > 10 * level
        assert predicted <= onset <= predicted + 0.03


def test_contact_loss_when_the_centre_of_mass_is_high(robot):
    """With the centre of mass 0.2 m up, accelerating transfers load away from wheel 3 until the quasi-static
    balance needs a negative N_3 (normal_loads): the wheel lifts, the base tilts, and the summary says so.
    With the centre of mass at floor level (the default) the same voltages keep every wheel down."""
    u = lambda t: np.array([2.0, -1.5, 1.0])
    x0 = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    _, _, low = _mujoco(MujocoPlant(robot, friction=50.0), x0, u, 0.2)
    _, _, high = _mujoco(MujocoPlant(robot, friction=50.0, com_height=0.2), x0, u, 0.2)
    assert not low.summary()["contact_lost"]
    s = high.summary()
    assert s["contact_lost"] and s["contact_loss_fraction"][:2] == [0.0, 0.0]
    assert s["contact_loss_fraction"][2] > 0.5 and s["contact_loss_first_t"][2] < 0.1
    assert s["tilt_max_deg"] > 10 * low.summary()["tilt_max_deg"]
    assert s["normal_load_min"][2] == 0.0


def test_section4_closed_loop_tracks_the_circle(robot):
    """Section IV, proposed law sampled at 1 kHz for 60 s, on MuJoCo with rubber-like friction (mu = 1).

    The start is violent: the law asks up to 19 N of wheel 3, which carries 0.89 N, so wheel 3 slips (up to
    ~24 m/s of slip, voltages ~150 V) and spends a large share of the first seconds off the floor. The adaptation
    still brings the robot onto the circle, after ~24 s instead of 3.4 s. Measured: final error (max |e_i| over the
    last 10 s) 2.1e-3 on MuJoCo, 2.7e-3 on the analytic plant in the same mode (friction sweep, 60 s each:
    mu = 0.3 and 0.5 lose track, mu = 2 settles in 8.8 s, mu = 5 in 3.0 s, mu = 25 is the analytic loop).
    Bound 1e-2: tracking within the boundary layer's ultimate bound (eps = 0.05 on S, ERRATA 9) to a factor of
    a few, against an initial error of 0.3. The one 60-s MuJoCo run of the suite: ~6 s of CPU."""
    ctrl, ref = paper_controller(robot.geometry), paper_reference()
    res = simulate(MujocoPlant(robot), ctrl, ref, PAPER_INITIAL_STATE, 60.0, mode="sampled")
    analytic = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 60.0, mode="sampled")
    assert res.status == "ok", res.message
    mj, an = res.metrics().final_error, analytic.metrics().final_error
    print(f"final error: MuJoCo {mj:.4g}, analytic {an:.4g}")
    assert mj < 1e-2 and an < 1e-2
    plant = res.stats["plant"]
    assert plant["failure"] is None
    assert plant["slip_max"][2] > 1.0 and plant["contact_lost"]  # the slip the analytic model cannot have
    assert plant["slip_max_t"][2] < 30.0  # and it is a start-up transient


def test_closed_loop_at_high_friction_follows_the_analytic_closed_loop(robot):
    """With mu = 30 (the start asks 19 N of wheel 3, whose load is 0.89 N: mu >= 21), the first 10 s of
    Section IV on MuJoCo retrace the analytic closed loop: poses within 2.0 mm and 1.0e-3 rad measured (wheel 3
    still slips briefly, 0.4 m/s at t = 0.75 s, when the spin-up of the wheels unloads it to 0.06 N).
    Tolerance 5 mm, 3e-3 rad. (60 s at mu = 25: final error 2.66e-3 on both plants, settling 3.4 s on both.)"""
    ctrl, ref = paper_controller(robot.geometry), paper_reference()
    an = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, 10.0, mode="sampled")
    mj = simulate(MujocoPlant(robot, friction=30.0), ctrl, ref, PAPER_INITIAL_STATE, 10.0, mode="sampled")
    assert mj.status == "ok"
    np.testing.assert_allclose(mj.x[:, :2], an.x[:, :2], rtol=0, atol=5e-3)
    np.testing.assert_allclose(mj.x[:, 2], an.x[:, 2], rtol=0, atol=3e-3)
    assert not mj.stats["plant"]["contact_lost"]


# ---------------------------------------------------------------------------------------------- contract
def test_plant_loop_matches_the_numpy_reference_loop(robot):
    """The compiled-controller plant loop is the NumPy loop with a faster controller: same rows, to round-off
    (1e-12 measured after 0.3 s with noise; MuJoCo's contacts amplify round-off, so 1e-8)."""
    plant, ctrl, ref = MujocoPlant(robot), paper_controller(robot.geometry), paper_reference()
    kw = dict(mode="sampled", noise_std=(1e-3, 1e-2), output_dt=1e-3)
    fast = simulate(plant, ctrl, ref, PAPER_INITIAL_STATE, 0.3, rng=np.random.default_rng(4), **kw)
    slow = simulate(plant, ctrl, ref, PAPER_INITIAL_STATE, 0.3, rng=np.random.default_rng(4), backend="numpy", **kw)
    assert "the controller on its compiled kernel" in fast.backend_reason and slow.backend_reason == ""
    assert fast.backend == slow.backend == "numpy"  # both are the NumPy path's Python loop
    for a, b in ((fast.x, slow.x), (fast.xc, slow.xc), (fast.u, slow.u)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8)
    for key in fast.diagnostics:
        np.testing.assert_allclose(fast.diagnostics[key], slow.diagnostics[key], rtol=0, atol=1e-8)


def test_continuous_mode_is_refused(robot):
    with pytest.raises(ValueError, match="mode='sampled'"):
        simulate(MujocoPlant(robot), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0)


def test_batch_runs_mujoco_plants_one_by_one(robot):
    """simulate_batch accepts MuJoCo plants (one run after another), each run as simulate would do it."""
    plants = [MujocoPlant(robot, friction=mu) for mu in (0.5, 2.0)]
    batch = simulate_batch(plants, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.3,
                           output_dt=0.1, keep_results=True)
    one = simulate(plants[1], paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.3, mode="sampled",
                   output_dt=0.1)
    runs = batch.runs
    assert len(runs) == 2 and all(r.status == "ok" for r in runs)
    np.testing.assert_allclose(runs[1].result.x, one.x, rtol=0, atol=1e-12)
    assert runs[0].result.stats["plant"]["slip_max"][2] > runs[1].result.stats["plant"]["slip_max"][2]


def test_step_and_start_reject_bad_input(robot):
    run = MujocoPlant(robot).start(PAPER_INITIAL_STATE)
    with pytest.raises(ValueError, match="whole multiple of the plant's timestep"):
        run.step(np.zeros(3), 1.5e-3)
    with pytest.raises(ValueError, match="shape"):
        run.step(np.zeros(2), 1e-3)
    with pytest.raises(ValueError, match="x0"):
        MujocoPlant(robot).start(np.zeros(5))
    run.step(np.zeros(3), 3e-3)  # three MuJoCo steps in one call
    assert run.time == pytest.approx(3e-3)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("rollers", 3, "rollers"), ("rollers", 10.5, "rollers"), ("friction", 0.0, "friction"),
    ("timestep", 0.05, "timestep"), ("wheel_mass", 3.0, "wheel_mass"), ("com_height", -0.1, "com_height"),
    ("contact_timeconst", 1e-4, "contact_timeconst"), ("noslip_iterations", -1, "noslip"),
])
def test_bad_options_name_the_field(robot, field, value, match):
    with pytest.raises(ValueError, match=match):
        MujocoPlant(robot, **{field: value})


def test_centre_of_mass_outside_the_support_triangle_is_refused(robot):
    tipping = dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, d=0.2))
    with pytest.raises(ValueError, match="tip over"):
        MujocoPlant(tipping)


@pytest.mark.parametrize(("volts", "match"), [(3e4, "tipped over"), (1e8, "unstable"), (1e12, "beyond")])
def test_physical_failure_is_reported_not_hidden(robot, volts, match, tmp_path, monkeypatch):
    """Absurd voltages tip the robot over (3e4 V: the reaction of the wheels spinning up), make MuJoCo's step
    fail (1e8 V; MuJoCo would silently reset to the initial pose) or exceed what MuJoCo applies (1e12 V; it would
    silently apply 0). The run then outputs NaN, so the loop stops as diverged, and the summary names it."""
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working directory
    run = MujocoPlant(robot).start(PAPER_INITIAL_STATE)
    for _ in range(300):
        run.step(np.array([volts, -volts, volts]), 1e-3)
    assert np.all(np.isnan(run.output()))
    assert match in run.summary()["failure"]


def test_a_run_stopped_by_the_plant_says_what_the_plant_found(robot, tmp_path, monkeypatch):
    """A run whose plant fails (here it tips over under 3e4 V) is diverged, and its message names the plant's own
    finding after the generic one (a campaign's stored message had said only that the state was non-finite)."""
    from omniadapt import InverseKinematicsPID

    monkeypatch.chdir(tmp_path)
    pid = InverseKinematicsPID(robot.geometry, kp=3e4, u_limit=3e4)
    res = simulate(MujocoPlant(robot), pid, paper_reference(), PAPER_INITIAL_STATE, 1.0, mode="sampled",
                   sample_time=1e-3)
    assert res.status == "diverged" and res.message.startswith("state non-finite")
    assert res.message.endswith(res.stats["plant"]["failure"]) and "tipped over" in res.message


def test_plant_pickles_without_its_compiled_model(robot):
    plant = MujocoPlant(robot, friction=0.7)
    _ = plant.model
    clone = pickle.loads(pickle.dumps(plant))
    assert clone == plant and clone.model.nv == plant.model.nv


# ---------------------------------------------------------------------------------------------- files and CLI
def _cli(*args: str, cwd):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "omniadapt", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_plant_section_of_a_scenario(robot):
    from omniadapt.scenario import ScenarioError, parse_scenario

    s = parse_scenario({"plant": {"kind": "mujoco", "friction": 0.6, "rollers": 24}})
    assert isinstance(s.plant, MujocoPlant) and s.plant.friction == 0.6 and s.plant.rollers == 24
    assert s.simulate_args()["plant"] is s.plant
    assert parse_scenario({}).simulate_args()["plant"] == s.robot  # no [plant]: the analytic model
    continuous = parse_scenario({"plant": {"kind": "mujoco"}, "simulation": {"mode": "continuous", "t_final": 1.0}})
    with pytest.raises(ValueError, match="mode='sampled'"):
        simulate(**continuous.simulate_args())
    for bad, message in [
        ({"kind": "bullet"}, "kind = 'bullet': accepted: analytic, mujoco"),
        ({"kind": "mujoco", "mu": 1.0}, "unknown key 'mu' for kind = 'mujoco'"),
        ({"kind": "mujoco", "rollers": 20.5}, "rollers = 20.5: must be a whole number"),
        ({"kind": "mujoco", "friction": "high"}, "friction = 'high': must be a number"),
        ({"kind": "mujoco", "friction": -1.0}, "[plant] friction = -1.0: must be > 0"),
        ({"friction": 1.0}, "accepted: none"),
    ]:
        with pytest.raises(ScenarioError, match=re.escape(message)):
            parse_scenario({"plant": bad})


def test_simulate_a_mujoco_scenario_with_a_rendered_gif(tmp_path):
    """`omniadapt simulate` on a [plant] kind = "mujoco" scenario: files, the plant's diagnostics in
    summary.json, and run.gif rendered by MuJoCo (or one line saying why not, where no OpenGL works)."""
    (tmp_path / "s.toml").write_text('[plant]\nkind = "mujoco"\nfriction = 2.0\n[simulation]\nmode = "sampled"\n'
                                     't_final = 1.0\n')
    proc = _cli("simulate", "s.toml", "--out", "o", "--animate", "--frames", "4", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["plant"]["plant"] == "mujoco" and len(summary["plant"]["slip_rms"]) == 3
    gif = tmp_path / "o" / "run.gif"
    if gif.exists():
        from PIL import Image

        with Image.open(gif) as im:
            assert im.n_frames == 4 and im.size == (480, 360)
            im.seek(3)
            assert np.asarray(im.convert("RGB")).std() > 10  # a picture, not a blank frame
    else:
        assert proc.stderr.count("\n") == 1 and "no run.gif: no OpenGL backend" in proc.stderr


def test_reproduce_on_mujoco_in_continuous_mode_exits_2(tmp_path):
    proc = _cli("reproduce", "--plant", "mujoco", "--mode", "continuous", cwd=tmp_path)
    assert proc.returncode == 2 and "--mode sampled" in proc.stderr and "Traceback" not in proc.stderr


def test_reproduce_on_mujoco_writes_figures_3_to_5_and_the_plant_comparison(tmp_path):
    """The reproduction on the MuJoCo plant (a 1-s horizon here; the CLI runs 60 s)."""
    from omniadapt.cli.reproduce import reproduce_mujoco

    summary = reproduce_mujoco(tmp_path, horizon=1.0)
    for stem in ("fig3", "fig4", "fig5", "path", "plants"):
        for ext in ("png", "pdf"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 1000
    for name in ("mujoco_proposed", "mujoco_pure_adaptive", "analytic_proposed"):
        assert (tmp_path / f"{name}.csv").stat().st_size > 100
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert on_disk["plant"]["kind"] == "mujoco" and on_disk["plant"]["friction"] == 1.0
    assert on_disk["runs"]["mujoco_proposed"]["plant"]["plant"] == "mujoco"
    assert on_disk["runs"]["analytic_proposed"]["plant"] == {}


def test_omniadapt_works_without_mujoco(tmp_path):
    """mujoco is an optional extra: with it unimportable, omniadapt imports and runs, and asking for the MuJoCo
    plant says how to install it (a ScenarioError in a scenario file)."""
    import subprocess
    import sys

    code = """
import sys
sys.modules["mujoco"] = None  # any import of mujoco now raises ImportError
import omniadapt
from omniadapt.plants import MujocoPlant
from omniadapt.scenario import ScenarioError, parse_scenario
assert parse_scenario({}).plant is not None
try:
    MujocoPlant(omniadapt.paper_robot())
except ImportError as exc:
    assert "pip install 'omniadapt[mujoco]'" in str(exc), exc
else:
    raise AssertionError("no ImportError")
try:
    parse_scenario({"plant": {"kind": "mujoco"}})
except ScenarioError as exc:
    assert "omniadapt[mujoco]" in str(exc), exc
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr
