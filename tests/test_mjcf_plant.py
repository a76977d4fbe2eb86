"""MjcfPlant: a user's MJCF or URDF robot as a plant. The parameters it derives against the values the model files
were built from (tests/omni_models.py), its findings, bad files, closed loops that track, and its agreement with
the analytic model of (17)-(20) built from what it derived."""

from __future__ import annotations

import math
import pickle
from dataclasses import replace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from omni_models import EXAMPLE, FILES, MODELS, OmniModel, mjcf, wheel_spin_inertia  # noqa: E402
from omniadapt import simulate  # noqa: E402
from omniadapt.controllers.pid import InverseKinematicsPID  # noqa: E402
from omniadapt.model import mass_matrix  # noqa: E402
from omniadapt.plants import AnalyticPlant, MjcfPlant  # noqa: E402
from omniadapt.plants.mjcf import Finding, MjcfError  # noqa: E402
from omniadapt.references import Circle  # noqa: E402

SETTLE = 0.05  # [s] enough for these stiff small contacts to reach their static depth (tests stay short)
URDF_OPTIONS = {"timestep": 1e-3}  # MuJoCo's default 2 ms step does not divide the 1 ms sample time (a finding)


def _plant(name: str, **kw) -> MjcfPlant:
    options = {**(URDF_OPTIONS if name.endswith(".urdf") else {}), "settle_time": SETTLE, **kw}
    return MjcfPlant(MODELS / name, **options)


def _from(p: OmniModel, **kw) -> MjcfPlant:
    return MjcfPlant(mujoco.MjSpec.from_string(mjcf(p)), settle_time=SETTLE, **kw)


def _codes(plant) -> list[str]:
    return [f.code for f in plant.findings]


def _expected_a_b(p: OmniModel) -> tuple[float, float]:
    """(18) for each actuator kind: velocity kv (u - omega); motor gear u; general a u - b omega."""
    return {"velocity": (p.kv, p.kv), "motor": (p.gear, 0.0), "general": (p.a, p.b)}[p.actuator]


def test_model_files_are_what_the_generator_writes():
    """tests/models/ and examples/robots/ hold exactly what omni_models.py writes from the values the tests use."""
    from omni_models import urdf

    for name, p in FILES.items():
        assert (MODELS / name).read_text() == (urdf(p) if name.endswith(".urdf") else mjcf(p)), name
    assert (MODELS.parent.parent / "examples" / "robots" / "omni3.xml").read_text() == mjcf(EXAMPLE)


# ------------------------------------------------------------------------------------ derived parameters
SOUND = ["omni3_velocity.xml", "omni3_motor_small.xml", "omni3_general_large.xml", "omni3.urdf"]


@pytest.mark.parametrize("name", [*SOUND, "omni3_locked_rollers.xml", "omni3_stiff_servo.xml"])
def test_derived_parameters_match_the_values_the_file_was_built_from(name):
    """Geometry, mass, centre of mass, yaw inertia and (18) to 1 % (the issue's acceptance); the wheels numbered
    counter-clockwise from the base x-axis whatever the file's order, each hinge's sign against the outward axle.
    r is the mean axle height over the rim's lowest point: 0.01 % below r for barrel rollers, 0.3 % for the URDF's
    spheres (their ripple), hence 1 %."""
    p = FILES[name]
    plant = _plant(name)
    g, ph = plant.robot.geometry, plant.robot.physics
    order = sorted(range(3), key=lambda i: p.alpha[i] % (2 * math.pi))
    assert g.r == pytest.approx(p.r, rel=1e-2)
    assert g.l == pytest.approx(p.l, rel=1e-6)
    np.testing.assert_allclose(np.cos(np.subtract(g.alpha, [p.alpha[i] for i in order])), 1.0, atol=1e-9)
    assert ph.m == pytest.approx(p.m, rel=1e-9)
    assert ph.J == pytest.approx(p.J, rel=1e-2)
    assert ph.d == pytest.approx(p.d, abs=1e-9 * p.l)
    if p.d > 0:
        assert math.cos(ph.phi - p.phi) == pytest.approx(1.0, abs=1e-9)
    a, b = _expected_a_b(p) if not name.endswith(".urdf") else (1.0, 0.0)  # URDF: the motors MjcfPlant adds
    np.testing.assert_allclose(ph.a, a, rtol=1e-12)
    np.testing.assert_allclose(ph.b, b, rtol=1e-12, atol=1e-15)
    assert [w["sign"] for w in plant.wheel_map] == [p.axis_sign[i] for i in order]
    assert [w["joint"] for w in plant.wheel_map] == [f"{p.names[i]}_axle" for i in order]
    assert plant.wheel_inertia == pytest.approx(wheel_spin_inertia(p, name.endswith(".urdf")), rel=1e-6)


@pytest.mark.parametrize("name", ["omni3_motor_small.xml", "omni3_general_large.xml"])
def test_planar_mass_matrix_of_the_model_is_M_of_17(name):
    """MuJoCo's own inertia of the free base in (x, y, yaw) with the wheels locked equals M(theta) of (17) from the
    derived m, J, d, phi (without the wheels' spin inertia I_w, since they are locked): an independent check of J,
    which MjcfPlant sums body by body (here P is the base origin and the base is level, so the free joint's dofs
    0, 1, 5 are x, y, yaw about P)."""
    plant = _plant(name)
    m, d = plant.model, mujoco.MjData(plant.model)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    k = plant.rig.free_dof
    planar = M[np.ix_([k, k + 1, k + 5], [k, k + 1, k + 5])]
    locked = replace(plant.robot, physics=replace(plant.robot.physics, I_w=0.0))  # locked wheels do not spin
    np.testing.assert_allclose(planar, mass_matrix(0.0, locked), rtol=1e-9, atol=1e-12)


def test_wheels_named_set_the_order():
    """wheels=[...] by actuator or joint name sets the paper's wheel numbers (and alpha follows them)."""
    plant = _plant("omni3_velocity.xml", wheels=["right_drive", "front_axle", "left_drive"])
    assert [w["joint"] for w in plant.wheel_map] == ["right_axle", "front_axle", "left_axle"]
    np.testing.assert_allclose(np.cos(np.subtract(plant.robot.geometry.alpha,
                                                  [math.pi / 2 - 2 * math.pi / 3, math.pi / 2,
                                                   math.pi / 2 + 2 * math.pi / 3])), 1.0, atol=1e-9)
    with pytest.raises(MjcfError, match="'rear'"):
        _plant("omni3_velocity.xml", wheels=["rear", "front_axle", "left_drive"])


def test_input_meaning_and_u_max():
    assert "speed set-point [rad/s]" in _plant("omni3_velocity.xml").input_meaning
    assert "wheel torque [N m]" in _plant("omni3_motor_small.xml").input_meaning
    assert "voltage" in _plant("omni3_general_large.xml").input_meaning
    assert _plant("omni3_velocity.xml").u_max == FILES["omni3_velocity.xml"].ctrlrange
    assert _from(replace(OmniModel(), ctrlrange=None)).u_max is None


def test_pickles_for_campaign_workers():
    """A plant from a file pickles as its path (exactly); one from an MjSpec as MuJoCo's XML of it, which MuJoCo
    writes to 6 significant digits."""
    plant = _plant("omni3_velocity.xml")
    back = pickle.loads(pickle.dumps(plant))
    assert back.robot == plant.robot and back.findings == plant.findings
    plant = _from(OmniModel(m=2.0, J=0.05))
    back = pickle.loads(pickle.dumps(plant))
    g, h = back.robot.geometry, plant.robot.geometry
    np.testing.assert_allclose([g.r, g.l, *g.alpha], [h.r, h.l, *h.alpha], rtol=1e-5)
    assert back.robot.physics.m == pytest.approx(plant.robot.physics.m, rel=1e-5)
    assert _codes(back) == _codes(plant)


# ------------------------------------------------------------------------------------ findings
def test_a_sound_model_has_no_errors_or_warnings():
    for name in SOUND:
        plant = _plant(name)
        assert [f for f in plant.findings if f.level != "info"] == [], name


def test_locked_rollers_are_found_with_their_numbers():
    """The floor can turn a roller with mu N rho: 1 x 13.1 N (a third of 4 kg) x 20 mm = 0.26 N m, against joint
    friction 0.5 N m."""
    plant = _plant("omni3_locked_rollers.xml")
    locked = [f for f in plant.findings if f.code == "rollers_locked"]
    assert len(locked) == 3 and all(f.level == "error" for f in locked)
    N = 4.0 * 9.81 / 3
    assert f"{N:.3g} N" in locked[0].message and "0.5 N m" in locked[0].message
    assert "frictionloss <=" in locked[0].message


def test_stiff_servo_findings_and_their_remedies():
    """kv dt / I = 1.5 at the model's 1 ms Euler step: rings; 3 at 2 ms: unstable; implicitfast or the step the
    finding gives: nothing to report."""
    name = "omni3_stiff_servo.xml"
    rings = [f for f in _plant(name).findings if f.code == "servo_rings"]
    assert len(rings) == 3 and "kv dt / I = 1.5" in rings[0].message
    assert "timestep <= 0.000667 s" in rings[0].message and "implicitfast" in rings[0].message
    assert "servo_unstable" in _codes(_plant(name, timestep=2e-3, sample_time=2e-3))
    assert not {"servo_rings", "servo_unstable"} & set(_codes(_plant(name, integrator="implicitfast")))
    assert not {"servo_rings", "servo_unstable"} & set(_codes(_plant(name, timestep=5e-4)))


def _free_wheel_speeds(plant, integrator: int, steps: int = 12) -> np.ndarray:
    """Wheel 1's speed under its servo (set-point 5 rad/s) with the base fixed in the air: the wheel's own inertia
    alone against the servo, as when a wheel lifts or slips."""
    spec = mujoco.MjSpec.from_file(str(MODELS / "omni3_stiff_servo.xml"))
    spec.delete(spec.body("chassis").first_joint())
    spec.body("chassis").pos = [0.0, 0.0, 1.0]
    spec.option.integrator = integrator
    m = spec.compile()
    d = mujoco.MjData(m)
    d.ctrl[m.actuator("front_drive").id] = 5.0
    dof = m.jnt_dofadr[m.joint("front_axle").id]
    out = []
    for _ in range(steps):
        mujoco.mj_step(m, d)
        out.append(d.qvel[dof])
    return np.array(out)


def test_the_servo_finding_predicts_ringing():
    """The finding's number is right: at kv dt / I = 1.5 MuJoCo's Euler step flips the speed error each step
    (error ratio 1 - q = -0.5), and implicitfast does not (a monotone approach)."""
    plant = _plant("omni3_stiff_servo.xml")
    err = _free_wheel_speeds(plant, mujoco.mjtIntegrator.mjINT_EULER) - 5.0
    assert np.all(err[1:] * err[:-1] < 0)  # period 2
    np.testing.assert_allclose(err[1:6] / err[:5], -0.5, atol=0.02)  # 1 - kv dt / I (rollers spin with the hub)
    err = _free_wheel_speeds(plant, mujoco.mjtIntegrator.mjINT_IMPLICITFAST) - 5.0
    assert np.all(err < 0) and np.all(np.diff(err) > 0)


def test_timestep_that_does_not_divide_the_sample_time():
    f = next(f for f in _plant("omni3_velocity.xml", timestep=1.5e-3).findings if f.code == "timestep_sample")
    assert f.level == "error" and "0.0015 s" in f.message and "timestep=0.001" in f.message


def test_centre_of_mass_findings():
    """The contact triangle of wheels at 90, 210, 330 deg has inradius l/2 = 75 mm, its edge towards -y: d = 80 mm
    there is outside, d = 72 mm is 3 mm inside (4 % of the inradius) and leaves wheel 1 (at +y) 1.3 % of the
    weight ((1 - d / (l/2)) / 3)."""
    out = _from(OmniModel(d=0.08, phi=-math.pi / 2))
    assert "com_outside" in _codes(out) and "5.0 mm outside" in next(f.message for f in out.findings
                                                                     if f.code == "com_outside")
    near = _from(OmniModel(d=0.072, phi=-math.pi / 2))
    assert "com_near_edge" in _codes(near)
    low = next(f for f in near.findings if f.code == "low_load")
    assert low.message.startswith("wheel 1") and "(1.3 %)" in low.message


def test_roller_gaps():
    """Four barrel rollers leave the rim polygonal: its lowest point rises by millimetres between rollers."""
    f = next(f for f in _from(OmniModel(rollers=4)).findings if f.code == "roller_gaps")
    assert f.level == "warning" and "as it turns" in f.message
    assert "roller_gaps" not in _codes(_plant("omni3_velocity.xml"))


def test_filtered_actuator_is_reported():
    spec = mujoco.MjSpec.from_string(mjcf(OmniModel()))
    spec.actuators[0].dyntype = mujoco.mjtDyn.mjDYN_FILTER
    spec.actuators[0].dynprm[0] = 0.02
    plant = MjcfPlant(spec, settle_time=SETTLE)
    assert "actuator_unmapped" in _codes(plant)
    assert "only roughly" in plant.input_meaning


def test_floor_added_and_the_robot_stands_on_it():
    plant = _from(OmniModel(floor=False))
    assert "floor_added" in _codes(plant)
    run = plant.start(np.zeros(6))
    run.step(np.zeros(3), 0.05)
    assert run.summary()["failure"] is None and not run.summary()["contact_lost"]
    np.testing.assert_allclose(run.output(), 0.0, atol=1e-4)


def test_axles_beside_P_still_fit_9():
    """Axles turned 10 deg off radial: the contacts' distances along the axles are equal from a shifted P, so (9)
    holds exactly with that P (an info, not a refusal)."""
    p = OmniModel(axle=tuple(a + math.radians(10) for a in OmniModel().alpha))
    plant = _from(p)
    assert "axle_offset" in _codes(plant)
    g = plant.robot.geometry
    assert g.l == pytest.approx(p.l * math.cos(math.radians(10)), rel=1e-9)
    assert np.linalg.norm(plant.P[:2]) < 1e-9  # symmetric: P stays at the centre


def test_finding_levels_are_checked():
    with pytest.raises(ValueError, match="level"):
        Finding("fatal", "x", "y")


# ------------------------------------------------------------------------------------ bad files
def _text(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD = {
    "not_xml.xml": ("this is not a robot", "not an XML file"),
    "not_mjcf.xml": ("<robotics><wheel/></robotics>", "MuJoCo cannot read it"),
    "no_free.xml": (mjcf(OmniModel()).replace("<freejoint/>", ""), "no free body"),
    "no_actuator.xml": (mjcf(OmniModel(actuator="none")), "no actuated wheel"),
    "two_free.xml": (mjcf(OmniModel(extra={"free_bodies": 2})), "2 free bodies"),
    "rank.xml": (mjcf(OmniModel(axle=(0.0, 0.0, math.pi))), "rank 3"),
    "position.xml": (mjcf(OmniModel(actuator="position")), "position servo"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_files_get_one_line(tmp_path, name):
    text, why = BAD[name]
    with pytest.raises(MjcfError) as info:
        MjcfPlant(_text(tmp_path, name, text))
    assert why in str(info.value) and "\n" not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(MjcfError, match="no such file"):
        MjcfPlant(tmp_path / "nope.xml")


# ------------------------------------------------------------------------------------ closed loops
#: Inverse-kinematics PID gains per model: pose gain 6 /s (the error falls e^-3 in 0.5 s), and a wheel-speed loop
#: of ~50 ms: kp = I_wheel / (a 50 ms) with I_wheel = m r^2 / 1.5, the robot's mass seen by one of three wheels,
#: ki = kp / 0.1 s. The velocity servo needs no model: its u is already a speed (kp = 1, ki = 30 take up kv's
#: speed error).
GAINS = {"omni3_velocity.xml": (1.0, 30.0), "omni3_motor_small.xml": (2.7e-3, 0.027),
         "omni3_general_large.xml": (13.0, 130.0), "omni3.urdf": (0.05, 0.5),
         "omni3_locked_rollers.xml": (1.0, 30.0)}


def _track(plant, name: str, T: float = 0.6):
    kp, ki = GAINS[name]
    ref = Circle(radius=0.1, omega=1.0)
    ctrl = InverseKinematicsPID(plant.robot.geometry, K_pose=(6.0, 6.0, 6.0), kp=kp, ki=ki,
                                u_limit=plant.u_max or math.inf)
    x0 = np.array([0.12, 0.0, 0.05, 0.0, 0.0, 0.0])  # 2 cm and 0.05 rad off the reference
    res = simulate(plant, ctrl, ref, x0, T, mode="sampled", sample_time=1e-3, u_max=plant.u_max)
    e = res.x[:, :3] - ref.evaluate(res.t)[0]
    return res, np.linalg.norm(e[:, :2], axis=1), np.abs(e[:, 2])


@pytest.mark.parametrize("name", SOUND)
def test_closed_loop_tracks_on_a_sound_model(name):
    """From 20 mm and 0.05 rad off a 0.1 m circle: below 2 mm and 0.005 rad after 0.6 s (e^-3.6 of the start is
    0.5 mm; the wheel loops' lag and the contact add the rest), never growing past the start."""
    res, pos, yaw = _track(_plant(name), name)
    assert res.status == "ok", res.message
    assert pos[-1] < 2e-3 and yaw[-1] < 5e-3
    assert pos.max() <= 0.0201 and res.stats["plant"]["failure"] is None


def test_closed_loop_with_locked_rollers_does_not_track():
    """The same controller on the same robot with locked rollers: the wheels scrub and the error stays large."""
    name = "omni3_locked_rollers.xml"
    _, pos, yaw = _track(_plant(name), name)
    assert pos[-1] > 5e-3


# ------------------------------------------------------------------------------------ agreement with (17)-(20)
def analytic_twin(plant: MjcfPlant) -> AnalyticPlant:
    """The analytic plant of (17)-(20) that a model file should behave like in the no-slip limit: built from the
    derived ``plant.robot``, the wheels' spin inertia I_w (``plant.wheel_inertia``) included."""
    return AnalyticPlant(plant.robot)  # RK4 at 1 ms: the fastest mode here has a 10 ms time constant


def _open_loop(plant, u_of_t, T: float, x0) -> tuple[np.ndarray, np.ndarray]:
    runs = plant.start(x0), analytic_twin(plant).start(x0)
    X = [[], []]
    for k in range(int(round(T / 1e-3))):
        u = u_of_t(k * 1e-3)
        for i, run in enumerate(runs):
            run.step(u, 1e-3)
            X[i].append(run.output())
    return np.array(X[0]), np.array(X[1])


AGREE = {  # a programme of u within each robot's grip (steps every 0.25 s), for ~1 s
    "omni3_velocity.xml": lambda t: np.array([4.0, -3.0, 2.0]) * (1 if t < 0.5 else -0.5),
    "omni3_motor_small.xml": lambda t: np.array([4e-3, -3e-3, 1e-3]) * (1 if t < 0.5 else -1),
    "omni3_general_large.xml": lambda t: np.array([6.0, -4.0, 2.0]) * (1 if t < 0.5 else -0.5),
}


@pytest.mark.parametrize("name", sorted(AGREE))
def test_open_loop_agrees_with_the_analytic_plant(name):
    """The same inputs for 1 s on the model and on the analytic plant of plant.robot. Measured: the paths agree to
    0.3-1.3 % of the distance travelled, the heading to 0.5-1.4 % of its change, the velocities to 0.7-4.3 % of
    their peak (the worst just after the velocity servo's set-point reverses at 0.5 s). What differs: the wheels'
    and rollers' spin inertia (0.1-0.3 %, see analytic_twin), the wheel's slip in the soft contact while the servo
    pushes hard (a few mm/s), and the ripple of the rim (a few um). Bounds: 3 % for path and heading, 5 % of the
    peak for the velocities."""
    plant = _plant(name)
    x0 = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0])
    Xm, Xa = _open_loop(plant, AGREE[name], 1.0, x0)
    travel = np.max(np.linalg.norm(Xa[:, :2] - x0[:2], axis=1))
    assert travel > 0.02  # the robot went somewhere
    assert np.max(np.linalg.norm(Xm[:, :2] - Xa[:, :2], axis=1)) < 0.03 * travel
    assert np.max(np.abs(Xm[:, 2] - Xa[:, 2])) < 0.03 * max(np.max(np.abs(Xa[:, 2] - x0[2])), 1e-3)
    v_peak = np.max(np.abs(Xa[:, 3:5]))
    assert np.max(np.abs(Xm[:, 3:5] - Xa[:, 3:5])) < 0.05 * v_peak


# ------------------------------------------------------------------------------------ the command and files
def test_inspect_prints_parameters_wheels_and_findings(capsys):
    from omniadapt.cli.main import main

    assert main(["inspect", str(MODELS / "omni3_locked_rollers.xml")]) == 0
    out = capsys.readouterr().out
    assert "r = 0.04 m" in out and "m = 4 kg" in out and "speed set-point" in out
    assert "1: actuator 'front_drive' on joint 'front_axle', axis outward, alpha = 90.00 deg" in out
    assert out.count("error: rollers_locked: wheel") == 3


def test_inspect_json_is_the_report(capsys):
    import json

    from omniadapt.cli.inspect_robot import report
    from omniadapt.cli.main import main

    path = MODELS / "omni3_motor_small.xml"
    assert main(["inspect", str(path), "--json", "--integrator", "implicitfast"]) == 0
    data = json.loads(capsys.readouterr().out)
    plant = MjcfPlant(path, integrator="implicitfast")
    assert data == json.loads(json.dumps(report(plant)))
    assert data["physics"]["m"] == pytest.approx(0.5) and [w["sign"] for w in data["wheels"]] == [1, 1, -1]


@pytest.mark.parametrize("name", sorted(BAD))
def test_inspect_refuses_bad_files_with_one_line(tmp_path, capsys, name):
    from omniadapt.cli.main import main

    text, why = BAD[name]
    assert main(["inspect", str(_text(tmp_path, name, text))]) == 2
    err = capsys.readouterr().err
    assert err.startswith("omniadapt: error: ") and why in err and err.count("\n") == 1


def test_inspect_through_the_installed_command(tmp_path):
    """The real entry point: a bad file gets exit 2 and one line, no traceback."""
    import subprocess
    import sys

    path = _text(tmp_path, "two_free.xml", BAD["two_free.xml"][0])
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "inspect", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


SCENARIO = """[plant]
kind = "mjcf"
file = "{file}"
settle_time = 0.05

[controller]
kind = "pid"
K_pose = 6.0
kp = 1.0
ki = 30.0

[reference]
kind = "circle"
radius = 0.1
omega = 1.0

[simulation]
mode = "sampled"
t_final = {t_final}
x0 = [0.12, 0.0, 0.05, 0.0, 0.0, 0.0]
"""


def _scenario(tmp_path, model_text: str, t_final: float = 0.3, extra: str = "") -> object:
    sub = tmp_path / "robots"
    sub.mkdir(exist_ok=True)
    (sub / "robot.xml").write_text(model_text)
    path = tmp_path / "run.toml"
    path.write_text(extra + SCENARIO.format(file="robots/robot.xml", t_final=t_final))
    return path


def test_scenario_kind_mjcf_loads_the_file_relative_to_it(tmp_path):
    from omniadapt.scenario import load_scenario

    sc = load_scenario(_scenario(tmp_path, mjcf(OmniModel())))
    assert isinstance(sc.plant, MjcfPlant) and sc.robot == sc.plant.robot
    assert sc.controller.geometry == sc.plant.robot.geometry  # the controller is built from the file's robot
    assert sc.options["u_max"] == OmniModel().ctrlrange  # from ctrlrange


def test_scenario_run_through_the_cli(tmp_path, capsys):
    from omniadapt.cli.main import main

    path = _scenario(tmp_path, mjcf(OmniModel()), t_final=0.05)
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "summary.json").exists()
    capsys.readouterr()


@pytest.mark.parametrize("name", ["not_xml.xml", "two_free.xml", "rank.xml", "no_actuator.xml"])
def test_scenario_with_a_bad_model_file_exits_2(tmp_path, capsys, name):
    from omniadapt.cli.main import main

    path = _scenario(tmp_path, BAD[name][0])
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "[plant]" in err and BAD[name][1] in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_scenario_refuses_a_robot_section_with_mjcf(tmp_path):
    from omniadapt.errors import ScenarioError
    from omniadapt.scenario import load_scenario

    with pytest.raises(ScenarioError, match=r"\[robot\].*model file"):
        load_scenario(_scenario(tmp_path, mjcf(OmniModel()), extra='robot = "paper"\n'))


def test_campaign_draws_the_plant_options_of_a_model_file(tmp_path):
    """Two draws of the floor friction on the example robot: each row runs the file's robot with its friction."""
    from omniadapt.campaign import CampaignError, open_store, parse_campaign, run_campaign

    model = tmp_path / "robot.xml"
    model.write_text(mjcf(OmniModel()))
    campaign = {
        "controllers": ["pid"], "runs": 2, "seed": 3, "save_series": "none",
        "plant": {"kind": "mjcf", "file": str(model), "settle_time": 0.05},
        "controller": {"pid": {"K_pose": 6.0, "kp": 1.0, "ki": 30.0}},
        "reference": {"kind": "circle", "radius": 0.1, "omega": 1.0},
        "simulation": {"t_final": 0.1, "mode": "sampled", "x0": [0.12, 0.0, 0.05, 0.0, 0.0, 0.0]},
        "uncertain": {"plant": {"friction": {"dist": "uniform", "low": 0.6, "high": 1.2}}},
    }
    c = parse_campaign(campaign)
    assert c.normalized["robot"]["m"] == pytest.approx(4.0)
    run_campaign(c, tmp_path / "out", progress=False).close()
    with open_store(tmp_path / "out") as store:
        rows = store.runs()
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    with pytest.raises(CampaignError, match="model file's"):
        parse_campaign({**campaign, "uncertain": {"m": {"dist": "uniform", "low": 3.0, "high": 5.0}}})
    with pytest.raises(CampaignError, match="not a number"):
        parse_campaign({**campaign, "uncertain": {"plant": {"integrator": {"dist": "choice", "values": [1, 2]}}}})


def test_a_base_frame_away_from_P_and_turned():
    """A chassis whose own origin is 30 mm and 20 mm from the wheels' centre and whose x-axis is turned 40 deg:
    P is found at that point, alpha and phi are measured from the chassis' x-axis, and the output is P's pose, so
    the open loop still follows the analytic plant (a wrong P or heading would put the paths centimetres apart)."""
    yaw = math.radians(40.0)
    p = OmniModel(d=0.02, phi=0.5, frame=(0.03, -0.02, yaw))
    plant = _from(p)
    np.testing.assert_allclose(plant.P, [0.03, -0.02, 0.0], atol=1e-9)
    order = sorted(range(3), key=lambda i: (p.alpha[i] + yaw) % (2 * math.pi))
    np.testing.assert_allclose(np.cos(np.subtract(plant.robot.geometry.alpha, [p.alpha[i] + yaw for i in order])),
                               1.0, atol=1e-9)
    ph = plant.robot.physics
    assert ph.d == pytest.approx(0.02, rel=1e-6) and math.cos(ph.phi - (0.5 + yaw)) == pytest.approx(1.0, abs=1e-9)
    assert ph.J == pytest.approx(p.J, rel=1e-6)  # (the file holds 10 digits)
    # Placed moving: one step in, P's pose and velocity are the analytic plant's (a P or heading error would show
    # as omega x offset = 0.2 rad/s x 36 mm = 7 mm/s). 1e-3: a step's worth of deceleration differences.
    x0 = np.array([0.1, -0.2, 0.3, 0.05, 0.0, 0.2])
    Xm, Xa = _open_loop(plant, lambda t: np.zeros(3), 1e-3, x0)
    np.testing.assert_allclose(Xm[0], Xa[0], atol=1e-3)
    # From rest under inputs: the paths agree as for the plain model. (A run from a moving start loses more
    # speed in MuJoCo than in (17)-(20): each roller that enters contact is spun up by an impulse; MujocoPlant
    # shows the same, so a test of the frame does not start moving for long.)
    x0 = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0])
    Xm, Xa = _open_loop(plant, AGREE["omni3_velocity.xml"], 0.5, x0)
    travel = np.max(np.linalg.norm(Xa[:, :2] - x0[:2], axis=1))
    assert np.max(np.linalg.norm(Xm[:, :2] - Xa[:, :2], axis=1)) < 0.03 * travel


def test_a_chassis_that_reaches_the_floor():
    """A collision box under the chassis, as low as the wheels' contacts: found (the robot would drag)."""
    spec = mujoco.MjSpec.from_string(mjcf(OmniModel()))
    spec.body("chassis").add_geom(name="skid", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.01],
                                  pos=[0.0, 0.0, -0.035], mass=0.0, contype=2, conaffinity=1)
    f = next(f for f in MjcfPlant(spec, settle_time=SETTLE).findings if f.code == "chassis_on_floor")
    assert f.level == "error" and "skid" in f.message
    assert "chassis_on_floor" not in _codes(_plant("omni3_velocity.xml"))
