"""Combinations the sensing, actuation and N-wheel pieces meet in: bad values they share, and the options one
scenario table gives for every wheel of a general layout."""

import tracemalloc

import numpy as np
import pytest

from omniadapt.scenario import parse_robot
from omniadapt.simulation.actuation import Actuation
from omniadapt.simulation.sensing import Sensing
from omniadapt.simulation.spec import check_run

X0 = np.zeros(6)
# Three omni wheels at 120 degrees, given wheel by wheel (a general layout: no alpha in the table).
WHEELS = [{"x": 0.2 * np.cos(t), "y": 0.2 * np.sin(t), "drive_angle": t + np.pi / 2, "radius": 0.05}
          for t in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
PHYSICS = {"m": 10.0, "J": 0.1, "d": 0.0, "phi": 0.0, "a": [0.15] * 3, "b": [0.3] * 3}


def test_one_inductance_for_every_wheel_of_a_wheels_list():
    """inductance = <number> means that number on every motor, also when the layout is a wheels list (no alpha):
    the motors then have a circuit, not silently none."""
    robot = parse_robot({"wheels": WHEELS, "inductance": 1e-3, "resistance": 2.0, **PHYSICS})
    assert robot.physics.inductance == (1e-3,) * 3 and robot.physics.resistance == (2.0,) * 3
    assert robot.physics.has_inductance
    # A preset's wheel count does not leak into a wheels list that replaces its layout.
    robot = parse_robot({"preset": "omni4", "wheels": WHEELS, "inductance": 1e-3, "resistance": 2.0, **PHYSICS})
    assert robot.n_wheels == 3 and robot.physics.inductance == (1e-3,) * 3


def test_a_command_delay_longer_than_the_run_is_refused_before_it_starts():
    act = Actuation(delay_samples=10 ** 9)
    with pytest.raises(ValueError, match=r"actuation.delay_samples = 1000000000: .*past t_final"):
        check_run(X0, 1.0, mode="sampled", sample_time=1e-3, actuation=act)
    # The last delay that still delivers a command passes.
    assert check_run(X0, 1.0, mode="sampled", sample_time=1e-3, actuation=Actuation(delay_samples=999)).actuation


def test_the_delay_line_holds_only_the_commands_sent():
    """Starting a chain costs no memory for the delay (a long delay used to fill its line with zeros up front),
    and the line delivers u_{j-k}, 0 V before."""
    tracemalloc.start()
    run = Actuation(delay_samples=10 ** 5).start(4, None)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 100_000
    run = Actuation(delay_samples=2).start(3, None)
    out = [run(np.full(3, float(j + 1))) for j in range(5)]
    np.testing.assert_array_equal(np.array(out)[:, 0], [0.0, 0.0, 1.0, 2.0, 3.0])


@pytest.mark.parametrize("key", ["process_std", "imu_std", "pose_std"])
def test_a_huge_std_is_refused_with_its_name(key):
    extra = {"pose_rate": 50.0} if key == "pose_std" else {}
    with pytest.raises(ValueError, match=rf"sensing.{key} = 1e\+300: must be <= 1e\+06"):
        Sensing(estimator="kalman", **extra, **{key: 1e300})



def test_the_simulate_help_names_every_section_preset_and_controller_kind(capsys):
    """The help is where a new user looks first: each scenario section, robot preset, [robot] key, controller
    kind and [actuation] key a scenario file accepts is named there."""
    from omniadapt.cli.main import main
    from omniadapt.registry import CONTROLLERS
    from omniadapt.scenario import ACTUATION_KEYS, ROBOT_KEYS, ROBOT_PRESETS, SECTIONS

    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for word in ([f"[{s}]" for s in SECTIONS] + [f"'{p}'" for p in ROBOT_PRESETS] + list(CONTROLLERS)
                 + list(ROBOT_KEYS) + list(ACTUATION_KEYS)):
        assert word in text, word


def test_design_controller_on_four_wheels_points_to_what_exists():
    """On four wheels the paper's law is refused with the name of the law that takes them, which has a design."""
    import omniadapt as oa

    with pytest.raises(ValueError, match=r"nominal has 4: use kind = 'proposed_n'"):
        oa.design_controller(oa.omni4_robot(), sample_time=2e-3, u_max=24.0)
    law = oa.design_controller(oa.omni4_robot(), sample_time=2e-3, u_max=24.0, kind="proposed_n")
    assert isinstance(law, oa.SingularityFreeN) and len(law.gains.a_hat0) == 4


def test_sensing_and_actuation_together_in_one_scenario_on_four_wheels():
    """Both chains in one scenario file: the run records both, the controller's command reaches the plant two
    samples late on the PWM levels, and the same file (same seed) gives the same run."""
    import omniadapt as oa
    from omniadapt.scenario import parse_scenario

    u_max, levels = 12.0, 25
    data = {"robot": "omni4", "controller": {"kind": "proposed_n"},
            "simulation": {"t_final": 0.05, "mode": "sampled", "sample_time": 0.001, "output_dt": 0.001,
                           "seed": 3, "u_max": u_max},
            "sensing": {"encoder_cpr": 1024, "imu_std": 0.01, "estimator": "kalman", "delay_samples": 1},
            "actuation": {"delay_samples": 2, "pwm_levels": levels}}
    runs = [oa.simulate(**parse_scenario(data).simulate_args()) for _ in range(2)]
    res = runs[0]
    assert res.ok and res.u.shape == res.u_cmd.shape == (51, 4)
    assert res.options["sensing"]["delay_samples"] == 1 and res.options["actuation"]["delay_samples"] == 2
    assert "sensing chain with encoder_cpr = 1024" in res.backend_reason  # the actuation chain would run compiled
    np.testing.assert_array_equal(res.u[:2], 0.0)  # no command has arrived yet
    q = 2 * u_max / (levels - 1)
    expected = -u_max + q * np.floor((np.clip(res.u_cmd[:-2], -u_max, u_max) + u_max) / q + 0.5)
    np.testing.assert_allclose(res.u[2:], expected, atol=1e-12)
    np.testing.assert_array_equal(runs[1].u, res.u)
    np.testing.assert_array_equal(runs[1].x, res.x)
