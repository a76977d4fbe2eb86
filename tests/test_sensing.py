"""The sensing chain (omniadapt.simulation.sensing): off is today's run to the bit, each element against a case
computed by hand, the delay against a controller that reads the recorded state late, the encoders against the
wheel angle integrated independently, the Kalman filter's covariance against its empirical error (NEES), and
the validation of every key."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import chi2

from commands import ENV
from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate
from omniadapt.model import wheel_speeds
from omniadapt.plants.analytic import AnalyticPlant
from omniadapt.scenario import ScenarioError, parse_scenario
from omniadapt.simulation import Sensing
from omniadapt.simulation.estimators import BIAS_PRIOR_STD, complementary_gain
from omniadapt.simulation.filters import VelocityFilter

ROBOT = paper_robot()
T = 1e-3


def _run(sensing=None, t_final=0.3, sample_time=T, **kw):
    kw.setdefault("backend", "numpy")
    return simulate(ROBOT, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, t_final, mode="sampled",
                    sample_time=sample_time, output_dt=sample_time, sensing=sensing, **kw)


class _Static:
    """A plant run that holds a given state (what the chain is fed), with wheel angles set by the test."""

    def __init__(self, phi=None):
        self.phi = phi

    def wheel_angles(self):
        return np.array(self.phi, dtype=float)


def _chain(sensing: Sensing, rng=None, noise_var=None, sample_time=T):
    return sensing.start(ROBOT.geometry, sample_time, np.zeros(6) if noise_var is None else noise_var, rng)


# ---------------------------------------------------------------- off is today's run
def test_an_inactive_chain_is_no_chain_bit_for_bit():
    base = _run(None, noise_std=(1e-3, 1e-2), rng=np.random.default_rng(3))
    for off in (Sensing(), {}, {"estimator": "none", "pose_std": 0.0}):
        res = _run(off, noise_std=(1e-3, 1e-2), rng=np.random.default_rng(3))
        assert np.array_equal(res.x, base.x) and np.array_equal(res.u_cmd, base.u_cmd)
        assert "sensing" not in res.options and res.options == base.options


def test_tracking_wheel_angles_leaves_the_analytic_plant_unchanged():
    # The wheel angles ride on the same RK4 stages; the state's arithmetic is not touched.
    plant = AnalyticPlant(ROBOT, 2)
    a, b = plant.start(PAPER_INITIAL_STATE), plant.start(PAPER_INITIAL_STATE)
    b.wheel_angles()
    for k in range(50):
        u = np.array([1.0, -2.0, 0.5]) * math.sin(0.1 * k)
        a.step(u, T)
        b.step(u, T)
        assert np.array_equal(a.output(), b.output())


# ---------------------------------------------------------------- delay
@pytest.mark.parametrize("d", [1, 7])
def test_a_delay_of_d_samples_is_a_controller_reading_the_recorded_state_d_samples_late(d):
    delayed = _run(Sensing(delay_samples=d))
    X = delayed.x  # every sample's true state (output_dt = sample_time)
    inner = paper_controller()

    class Late(type(inner)):  # the same law, reading row k - d of the delayed run's recorded states
        def evaluate(self, t, x, xc, ref):
            k = int(round(t / T))
            return super().evaluate(t, X[max(k - d, 0)], xc, ref)

    late = simulate(ROBOT, Late(inner.geometry, inner.gains), paper_reference(), PAPER_INITIAL_STATE, 0.3,
                    mode="sampled", sample_time=T, output_dt=T, backend="numpy")
    assert np.array_equal(late.x, delayed.x) and np.array_equal(late.u_cmd, delayed.u_cmd)
    assert not np.array_equal(delayed.u_cmd, _run(None).u_cmd)  # the delay does change the run


# ---------------------------------------------------------------- encoders and odometry
def test_encoder_counts_on_a_ramp_are_the_floor_by_hand():
    cpr = 100
    chain = _chain(Sensing(encoder_cpr=cpr))
    count = 2 * math.pi / cpr
    for phi, want in ((0.0, 0), (0.5 * count, 0), (1.001 * count, 1), (2.999 * count, 2), (-0.5 * count, -1),
                      (-0.999 * count, -1), (-1.001 * count, -2)):
        assert chain.encoder_counts(np.full(3, phi))[0] == want  # the first call zeroes at 0


def _steps_integrating_8(run, robot, u, h, fine, phi, w_prev):
    """``fine`` plant steps of h with u held, and phi advanced by omega = H xi_dot / r of (8), the trapezoid rule
    on the plant's own states (model.wheel_speeds: independent of the plant's RK4 stages). Returns (phi, omega)."""
    for _ in range(fine):
        run.step(u, h)
        x = run.output()
        w = wheel_speeds(x[2], x[3:], robot)
        phi = phi + 0.5 * h * (w + w_prev)
        w_prev = w
    return phi, w_prev


def test_encoder_counts_reproduce_the_true_wheel_angle_within_one_count():
    # True angle: (8) integrated by the trapezoid rule from the plant's own states on a fine grid (independent of
    # the plant's RK4 stages; its error, ~T^2 |omega''| t / 12 ~ 1e-8 rad, is far below a count of 1.5e-3 rad).
    cpr, fine = 4096, 10
    plant = AnalyticPlant(ROBOT, 1)
    run = plant.start(np.array([0.1, -0.2, 0.3, 0.2, -0.1, 0.8]))
    chain = _chain(Sensing(encoder_cpr=cpr))
    counts = [chain.encoder_counts(run.wheel_angles())]
    h = T / fine
    phi_true, w_prev = np.zeros(3), wheel_speeds(run.output()[2], run.output()[3:], ROBOT)
    angles = [phi_true.copy()]
    for k in range(1, 301):
        u = np.array([3.0 * math.sin(2e-2 * k), -2.0, 1.5 * math.cos(3e-2 * k)])
        phi_true, w_prev = _steps_integrating_8(run, ROBOT, u, h, fine, phi_true, w_prev)
        counts.append(chain.encoder_counts(run.wheel_angles()))
        angles.append(phi_true.copy())
    read = np.array(counts) * (2 * math.pi / cpr)
    lag = np.array(angles) - read
    assert np.all(lag > -1e-7) and np.all(lag < 2 * math.pi / cpr + 1e-7)
    assert np.ptp(np.array(angles)) > 50 * 2 * math.pi / cpr  # the wheels turned many counts


def test_odometry_of_a_spin_in_place_by_hand():
    # Spinning at w about P: every wheel turns -l w t / r (8). Choose w so that each sample is exactly m counts:
    # then odometry's heading is n T w and its position stays put (to round-off).
    cpr, m = 1000, 3
    g = ROBOT.geometry
    w = -m * (2 * math.pi / cpr) * g.r / (g.l * T)
    chain = _chain(Sensing(encoder_cpr=cpr))
    run = _Static(np.zeros(3))
    x = np.zeros(6)
    for k in range(200):
        run.phi = np.full(3, (-g.l * w / g.r) * k * T + 1e-9)  # + 1e-9: away from a count's edge
        out = chain.read(x, x, run)
    assert out[2] == pytest.approx(199 * T * w, rel=1e-12)
    assert out[5] == pytest.approx(w, rel=1e-12)
    assert np.allclose(out[:2], 0.0, atol=1e-15) and np.allclose(out[3:5], 0.0, atol=1e-12)


# ---------------------------------------------------------------- pose sensor, IMU
def test_camera_frames_rate_and_latency_by_hand():
    # 100 Hz at 1 kHz: frames at samples 0, 10, 20, ...; 25 ms latency = 25 samples. The reading at sample k is
    # the frame captured at 10 floor((k - 25) / 10), and the first measurement before any frame arrives.
    chain = _chain(Sensing(pose_rate=100.0, pose_latency=0.025))
    seen = []
    for k in range(80):
        x = np.array([float(k), 0, 0, 0, 0, 0])
        seen.append(chain.read(x, x, None)[0])
    want = [0.0 if k < 25 else 10.0 * ((k - 25) // 10) for k in range(80)]
    assert seen == want


def test_imu_reads_yaw_rate_plus_bias():
    chain = _chain(Sensing(imu_std=0.0, imu_bias=0.02))
    x = np.array([0, 0, 0, 0.1, 0.2, 0.5])
    assert chain.read(x, x, None)[5] == 0.5 + 0.02


def test_imu_noise_has_its_std():
    chain = _chain(Sensing(imu_std=0.3), rng=np.random.default_rng(0))
    x = np.zeros(6)
    g = np.array([chain.read(x, x, None)[5] for _ in range(4000)])
    assert abs(g.mean()) < 4 * 0.3 / math.sqrt(4000)  # 4 standard errors
    assert g.std() == pytest.approx(0.3, rel=0.05)  # the std's standard error is 1.1 % here


# ---------------------------------------------------------------- estimators
def test_alpha_beta_is_todays_velocity_filter_on_the_readings():
    chain = _chain(Sensing(estimator="alpha_beta", cutoff=15.0))
    ref = VelocityFilter("alpha_beta", 15.0).start(T)
    rng = np.random.default_rng(1)
    for _ in range(100):
        x = rng.standard_normal(6)
        assert np.array_equal(chain.read(x, x, None)[3:], ref.update(x[3:]))


def test_complementary_steady_offset_from_a_gyro_bias_by_hand():
    # A robot at rest, a gyro biased by b, frames every m samples: between frames theta_hat drifts by b m T, each
    # frame removes the fraction g of the error, so just after a frame it settles at (1 - g) b m T / g.
    b, rate, cutoff = 0.05, 50.0, 2.0
    chain = _chain(Sensing(imu_std=0.0, imu_bias=b, pose_rate=rate, estimator="complementary", cutoff=cutoff))
    x = np.zeros(6)
    out = [chain.read(x, x, None)[2] for _ in range(4001)]
    g, m = complementary_gain(cutoff, rate), round(1 / (rate * T))
    assert out[4000] == pytest.approx((1 - g) * b * m * T / g, rel=1e-9)  # sample 4000 carries a frame


def _cv_truth(rng, n, q, x0):
    """States of the Kalman filter's own model: white acceleration of std q held over each sample."""
    X = np.empty((n, 6))
    X[0] = x0
    for k in range(1, n):
        a = q * rng.standard_normal(3)
        X[k, :3] = X[k - 1, :3] + T * X[k - 1, 3:] + 0.5 * T * T * a
        X[k, 3:] = X[k - 1, 3:] + T * a
    return X


def test_kalman_covariance_matches_its_empirical_error_nees():
    # 40 independent runs of the filter's own model (camera at 100 Hz, IMU with a bias drawn from its prior,
    # noisy measured velocity); the final normalised estimation error squared e^T P^-1 e of a consistent filter
    # is chi-square with 7 degrees of freedom, so its mean over the runs lies in the two-sided 99 % band of
    # chi2(7 N) / N. An over- or under-confident P (a wrong Q, R or a missing bias state) leaves the band.
    N, n, q = 40, 200, 2.0
    pose_std, imu_std, vel_std = 2e-3, 0.02, 0.05
    noise_var = np.array([pose_std] * 3 + [vel_std] * 3) ** 2
    rng = np.random.default_rng(27)
    nees = []
    for _ in range(N):
        bias = BIAS_PRIOR_STD * rng.standard_normal()
        sensing = Sensing(pose_rate=100.0, pose_std=pose_std, imu_std=imu_std, imu_bias=bias, estimator="kalman",
                          process_std=q)
        chain = _chain(sensing, rng=np.random.default_rng(rng.integers(2 ** 32)), noise_var=noise_var)
        X = _cv_truth(rng, n, q, rng.standard_normal(6))
        for k in range(n):
            meas = X[k] + np.sqrt(noise_var) * rng.standard_normal(6)
            chain.read(X[k], meas, None)
        kf = chain.kf
        e = kf.s - np.concatenate([X[-1], [bias]])
        nees.append(float(e @ np.linalg.solve(kf.P, e)))
    lo, hi = chi2.ppf([0.005, 0.995], 7 * N) / N
    assert lo < np.mean(nees) < hi, (np.mean(nees), lo, hi)


def test_kalman_estimates_the_gyro_bias():
    sensing = Sensing(pose_rate=50.0, pose_std=1e-3, imu_std=0.01, imu_bias=0.04, estimator="kalman")
    chain = _chain(sensing, rng=np.random.default_rng(5))
    x = np.zeros(6)
    for _ in range(3000):
        chain.read(x, x, None)
    assert chain.kf.s[6] == pytest.approx(0.04, abs=3 * math.sqrt(chain.kf.P[6, 6]))
    assert math.sqrt(chain.kf.P[6, 6]) < 0.01


def test_every_estimator_tracks_in_closed_loop():
    chain = dict(encoder_cpr=2048, pose_rate=50.0, pose_latency=0.02, pose_std=1e-3, imu_std=0.01, imu_bias=0.02)
    for est in ("none", "alpha_beta", "complementary", "kalman"):
        res = _run(Sensing(**chain, estimator=est), t_final=1.0, sample_time=4e-3, rng=np.random.default_rng(1),
                   backend="auto")
        assert res.status == "ok" and res.backend == "numpy" and "sensing chain" in res.backend_reason
        assert res.options["sensing"]["estimator"] == est
        e = np.abs(res.x[:, :2] - res.xi_d[:, :2]).max(axis=1)
        assert e[-1] < 0.8 * e[0]  # closing in on the path


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize(("kwargs", "words"), [
    ({"pose_rate": 10.0, "pose_latency": -0.01}, "sensing.pose_latency"),
    ({"encoder_cpr": 0}, "sensing.encoder_cpr"),
    ({"delay_samples": -1}, "sensing.delay_samples"),
    ({"estimator": "ekf"}, "sensing.estimator"),
    ({"pose_std": 0.1}, "sensing.pose_rate"),
    ({"imu_bias": 0.1}, "sensing.imu_std"),
    ({"pose_rate": 0.5}, "slower than the horizon"),
    ({"pose_rate": 5000.0}, "faster than the sample rate"),
    ({"delay_samples": 400}, "sensing.delay_samples"),
    ({"estimator": "alpha_beta", "cutoff": 600.0}, "Nyquist"),
    ({"pose_rate": 10.0, "pose_std": 0.1}, "rng"),
])
def test_bad_values_raise_a_value_error_naming_the_key(kwargs, words):
    with pytest.raises(ValueError, match=words):
        _run(kwargs)


def test_continuous_mode_and_the_numba_backend_refuse_sensing():
    with pytest.raises(ValueError, match="sampled by nature"):
        simulate(ROBOT, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.3, sensing={"delay_samples": 1})
    with pytest.raises(ValueError, match="sensing chain with encoder_cpr = 512"):  # the pure delay alone runs there
        _run({"delay_samples": 1, "encoder_cpr": 512}, backend="numba")


def test_scenario_sensing_section_and_its_errors():
    base = {"simulation": {"mode": "sampled", "t_final": 1.0, "seed": 1}}
    sc = parse_scenario({**base, "sensing": {"encoder_cpr": 512, "pose_rate": 30, "pose_std": [1e-3, 1e-3, 2e-3],
                                             "estimator": "kalman"}})
    assert sc.options["sensing"] == Sensing(encoder_cpr=512, pose_rate=30.0, pose_std=(1e-3, 1e-3, 2e-3),
                                            estimator="kalman")
    assert "sensing" not in parse_scenario({**base, "sensing": {}}).options
    for table, words in (({"encoder_cpr": 0}, r"^\[sensing\] encoder_cpr"), ({"wheels": 3}, "unknown key"),
                         ({"pose_rate": 0.5}, "slower than the horizon"), ({"encoder_cpr": 1.5}, "whole number")):
        with pytest.raises(ScenarioError, match=words):
            parse_scenario({**base, "sensing": table})
    with pytest.raises(ScenarioError, match="sampled"):
        parse_scenario({"sensing": {"delay_samples": 2}})
    with pytest.raises(ScenarioError, match="seed"):
        parse_scenario({"simulation": {"mode": "sampled"}, "sensing": {"imu_std": 0.1}})


def test_cli_bad_sensing_value_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[simulation]\nmode = "sampled"\nt_final = 1.0\n[sensing]\npose_rate = 10\npose_latency = -1\n')
    out = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", str(path), "--out", str(tmp_path / "o")],
                         env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == ["omniadapt: error: [sensing] pose_latency = -1: must be >= 0"]
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------- campaigns
def test_campaign_sensing_latency_becomes_whole_samples_and_replays_as_a_scenario():
    from omniadapt.campaign import parse_campaign
    from omniadapt.campaign.build import RunBuilder

    data = {"controllers": ["proposed"], "runs": 2, "seed": 1,
            "simulation": {"mode": "sampled", "t_final": 1.0, "sample_time": 0.002},
            "sensing": {"encoder_cpr": 1024},
            "uncertain": {"sensing": {"latency": {"dist": "uniform", "low": 0.0, "high": 0.05}}}}
    campaign = parse_campaign(data)
    builder = RunBuilder(campaign)
    run = builder.build({"sensing.latency": 0.0171}, "proposed", 0)
    assert run.options["sensing"] == Sensing(encoder_cpr=1024, delay_samples=9)
    assert run.backend == "auto"
    scenario = builder.scenario({"sensing.latency": 0.0171}, "proposed", 0)
    assert scenario["sensing"] == {"encoder_cpr": 1024, "delay_samples": 9}
    assert parse_scenario(scenario).options["sensing"] == run.options["sensing"]
    from omniadapt.campaign import CampaignError

    with pytest.raises(CampaignError, match="one place"):
        parse_campaign({**data, "sensing": {"delay_samples": 2}})
    with pytest.raises(CampaignError, match="sensing.wheels"):
        parse_campaign({**data, "uncertain": {"sensing": {"wheels": {"values": [1, 2]}}}})


# ---------------------------------------------------------------- slip on the MuJoCo plant
def _odometry_drift(plant) -> float:
    """Open loop, 1 s of constant voltages: |odometry pose - true pose| at the end (encoders of 4096 counts)."""
    run = plant.start(np.zeros(6))
    chain = _chain(Sensing(encoder_cpr=4096))
    x = run.output()
    chain.read(x, x, run)
    for _ in range(1000):
        run.step(np.array([6.0, -4.0, 3.0]), T)
        x = run.output()
        odo = chain.read(x, x, run)
    return float(np.max(np.abs(odo[:3] - x[:3])))


def test_wheel_slip_on_mujoco_makes_odometry_drift():
    # The encoders count MuJoCo's hinge angles, so a slipping wheel's turns that do not move the robot show as
    # drift; the rigid analytic plant, which cannot slip, keeps odometry within its quantization (a count is
    # 1.5e-3 rad of wheel, ~5e-5 m of travel; 1000 samples accumulate well under a millimetre).
    pytest.importorskip("mujoco")
    from omniadapt.plants import MujocoPlant

    rigid = _odometry_drift(AnalyticPlant(ROBOT))
    slipping = _odometry_drift(MujocoPlant(ROBOT, friction=0.05))
    assert rigid < 1e-3
    assert slipping > 0.1  # 0.05 friction: every wheel slips (slip_rms 0.06-0.5 m/s), the pose is off by decimetres


def test_the_plant_stepped_loop_runs_the_same_chain_as_the_numpy_loop():
    # MuJoCo's loop with the controller compiled runs the chain line for line as the NumPy loop does: the same
    # rows to round-off (the tolerance of tests/test_mujoco_plant.py's comparison of the two loops, 1e-8).
    pytest.importorskip("mujoco")
    from omniadapt.plants import MujocoPlant

    plant = MujocoPlant(ROBOT)
    sensing = Sensing(delay_samples=2, encoder_cpr=2048, pose_rate=100.0, pose_latency=0.01, pose_std=1e-3,
                      imu_std=0.01, estimator="kalman")
    kw = dict(mode="sampled", output_dt=T, sensing=sensing)
    fast = simulate(plant, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.2,
                    rng=np.random.default_rng(4), **kw)
    slow = simulate(plant, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.2,
                    rng=np.random.default_rng(4), backend="numpy", **kw)
    assert "sensing chain" in fast.backend_reason and "compiled kernel" in fast.backend_reason
    for a, b in ((fast.x, slow.x), (fast.xc, slow.xc), (fast.u, slow.u)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8)


@pytest.mark.parametrize("robot", ["paper", "mecanum4", "five"])
def test_the_analytic_plants_wheel_angles_are_8_integrated_on_every_layout(robot):
    """run.wheel_angles() (what the encoders count) against omega = H(theta) xi_dot / r of (8) integrated by the
    trapezoid rule on the plant's own steps, h = T/40 (model.wheel_speeds: its own H). A layout of
    Geometry.from_wheels (mecanum rollers, unequal distances and radii) has no r, l, alpha form: the rows of (9)
    put the angles 0.1-1 rad off there. Tolerance: the trapezoid's error, which falls as h^2 (mecanum4's light,
    fast wheels: 1.3e-6 rad at h = T/10, 8e-8 at T/40, measured); RK4's own is far smaller."""
    from wheel_layouts import N_WHEEL_ROBOTS

    rob = ROBOT if robot == "paper" else N_WHEEL_ROBOTS[robot]()
    n = rob.n_wheels
    run = AnalyticPlant(rob, 1).start(np.array([0.1, -0.2, 0.3, 0.2, -0.1, 0.8]))
    run.wheel_angles()
    fine, steps = 40, 200
    h = T / fine
    phi, w_prev = np.zeros(n), wheel_speeds(0.3, np.array([0.2, -0.1, 0.8]), rob)
    for k in range(steps):
        u = np.array([3.0 * math.sin(2e-2 * k + i) for i in range(n)])
        phi, w_prev = _steps_integrating_8(run, rob, u, h, fine, phi, w_prev)
    assert np.ptp(phi) > 0.05  # the wheels turned
    np.testing.assert_allclose(run.wheel_angles(), phi, rtol=0, atol=2e-7)
