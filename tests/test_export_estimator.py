"""The exported state estimator (omniadapt.export.estimator), compiled and called through ctypes: against the
sensing chain's own estimator on the readings it took in a sampled NumPy run, sample by sample; with the exported
law in the loop against that run's voltages; ControllerStep fed by the chain; the option's bad input."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate
from omniadapt.controllers.base import project_state
from omniadapt.export import export_c, generate_c
from omniadapt.export.build import CController, CEstimator, compile_c, compile_shared, find_compiler
from omniadapt.export.estimator import estimator_export
from omniadapt.fast import ControllerStep
from omniadapt.plants import AnalyticPlant
from omniadapt.simulation import Sensing

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang on PATH, or $CC): "
                                                  "the exported C cannot be compiled and checked here")

T = 1e-3
T_FINAL = 0.5  # s: 30 camera frames at 60 Hz, each delivered 15 samples late; the loop converging meanwhile
SEED = 3
ROBOT, REFERENCE = paper_robot(), paper_reference()
# A robot's sensors as examples/sensing.toml has them (encoders, a 60-Hz motion capture with 15 ms latency and
# noise, a biased noisy gyro), without its pure delay: the C estimator is the firmware's, the delay the world's.
SENSORS = dict(encoder_cpr=2048, pose_rate=60.0, pose_latency=0.015, pose_std=(1e-3, 1e-3, 2e-3), imu_std=0.01,
               imu_bias=0.02)
CHAINS = {
    "none": Sensing(**SENSORS, estimator="none"),
    "alpha_beta": Sensing(**SENSORS, estimator="alpha_beta", cutoff=40.0),
    "complementary": Sensing(**SENSORS, estimator="complementary", cutoff=5.0),
    "complementary_no_imu_no_latency": Sensing(encoder_cpr=512, pose_rate=100.0, pose_std=2e-3,
                                               estimator="complementary"),
    "alpha_beta_odometry_only": Sensing(encoder_cpr=1024, estimator="alpha_beta"),
    "kalman": Sensing(**SENSORS, estimator="kalman"),
    "kalman_no_imu_no_latency": Sensing(encoder_cpr=512, pose_rate=100.0, pose_std=2e-3, estimator="kalman",
                                        process_std=5.0),
}


def sampled_run(sensing: Sensing):
    """simulate's sampled NumPy run with the chain: the voltages at every sample."""
    res = simulate(ROBOT, paper_controller(ROBOT.geometry), REFERENCE, PAPER_INITIAL_STATE, T_FINAL, mode="sampled",
                   sample_time=T, output_dt=T, sensing=sensing, rng=np.random.default_rng(SEED))
    assert res.status == "ok" and res.backend == "numpy" and len(res.t) == round(T_FINAL / T) + 1
    return res


def loop(sensing: Sensing, controller_of_estimate):
    """The sampled loop of simulate, written out: the analytic plant, the chain reading it (seeded as simulate
    seeds it: one draw of the run's generator), and ``controller_of_estimate(k, readings, x_hat) -> u``.
    Returns the voltages, the chain's readings and its estimates at every sample."""
    n = round(T_FINAL / T)
    plant = AnalyticPlant(ROBOT).start(PAPER_INITIAL_STATE)
    chain = sensing.start(ROBOT.geometry, T, np.zeros(6), np.random.default_rng(SEED))
    us, readings, estimates = [], [], []
    for k in range(n + 1):
        x = plant.output()
        x_hat = chain.read(x, x, plant)  # no noise_std: the measured state is the true one
        readings.append(chain.readings)
        estimates.append(x_hat)
        us.append(controller_of_estimate(k, chain.readings, x_hat))
        if k < n:
            plant.step(us[-1], T)
    return np.array(us), readings, np.array(estimates)


def references():
    return np.hstack(REFERENCE.evaluate(np.arange(round(T_FINAL / T) + 1) * T))


def step_controller():
    """ControllerStep fed the chain's estimate, the sampled mode's Euler step after it (the proposed law has no
    projection)."""
    ctrl = paper_controller(ROBOT.geometry)
    step, R, xc = ControllerStep(ctrl), references(), [ctrl.initial_state().copy()]

    def control(k, readings, x_hat):
        u, dxc = step(k * T, x_hat, xc[0], R[k])
        xc[0] = xc[0] + T * dxc
        return u

    return control


def numpy_controller():
    """The NumPy reference law fed the chain's estimate, as simulate's sampled NumPy loop runs it: with it, the
    written-out loop is simulate's run to the bit (checked below), so its readings are that run's."""
    ctrl = paper_controller(ROBOT.geometry)
    xc = [ctrl.initial_state()]

    def control(k, readings, x_hat):
        sig = ctrl.evaluate(k * T, x_hat, xc[0], REFERENCE(k * T))
        xc[0] = project_state(ctrl, xc[0] + T * sig.dxc)
        return sig.u

    return control


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Each chain's estimator exported with the proposed law, compiled strictly into one shared library."""
    if CC is None:
        pytest.skip("no C compiler")
    ctrl = paper_controller(ROBOT.geometry)
    out = {}
    for name, sensing in CHAINS.items():
        d = tmp_path_factory.mktemp(name)
        export_c(ctrl, d, estimator=sensing.estimator, sensing=sensing, sample_time=T)
        lib = compile_shared(d)
        ex = estimator_export(sensing.estimator, sensing, T, ctrl.geometry)
        out[name] = (CController(lib, ctrl), CEstimator(lib, ex), d)
    return out


def feed(ce: CEstimator, readings, x0) -> np.ndarray:
    """The C estimator over a recorded stream of readings: its estimate at every sample."""
    ce.init(x0)
    return np.array([ce.update(r.counts, r.frame, r.frame_age, 0.0 if r.gyro is None else r.gyro)
                     for r in readings])


# The C is the chain's arithmetic in its order, with the same libm (cos, sin) and the same parameter doubles
# (shortest round-trip literals), so many samples agree to the bit (for none and alpha_beta, the pose at every
# sample). Where a NumPy product goes through BLAS, its sum may round differently (fused multiply-adds, another
# order), and LAPACK's solve is not the C's elimination step for step: a velocity, formed afresh each sample from
# the counts (exact integers), differs by an ulp or two of its largest term; 1e-15 of the run's largest velocity
# is 4.5 ulps of it. The Kalman filter's velocity passes through some 200 products and a 3 x 3 solve a sample,
# a few ulps each, which its update damps instead of accumulating ((I - K H) F contracts the difference): 1e-14
# (45 ulps). A pose integrates those differences (T dv a sample) and rounds its own sums: 500 samples of
# (1e-19 + 1.1e-16) stay below 1e-13.
ATOL_POSE = 1e-13
RTOL_VEL = {"kalman": 1e-14}  # others: 1e-15


@needs_cc
@pytest.mark.parametrize("name", list(CHAINS))
def test_c_estimator_matches_the_chain_on_its_recorded_readings(built, name):
    _, ce, _ = built[name]
    u, readings, estimates = loop(CHAINS[name], numpy_controller())
    np.testing.assert_array_equal(u, sampled_run(CHAINS[name]).u_cmd)  # the readings of simulate's own run
    c = feed(ce, readings, PAPER_INITIAL_STATE)
    np.testing.assert_allclose(c[:, :3], estimates[:, :3], rtol=0, atol=ATOL_POSE)
    kind = CHAINS[name].estimator
    np.testing.assert_allclose(c[:, 3:], estimates[:, 3:], rtol=0,
                               atol=RTOL_VEL.get(kind, 1e-15) * np.max(np.abs(estimates[:, 3:])))
    if kind != "kalman":
        assert np.mean(np.all(c == estimates, axis=1)) > 0.3  # a third of the samples bit for bit, at least
    # the stream reached what the estimator is for: frames arrived late, and the velocity is not the start's
    ages = {r.frame_age for r in readings}
    if CHAINS[name].pose_rate is not None:
        assert len(ages) == 2 and max(ages) == CHAINS[name].latency_samples(T)
    assert np.ptp(estimates[:, 3]) > 0.0


@needs_cc
@pytest.mark.parametrize("name", list(CHAINS))
def test_c_estimator_and_c_law_reproduce_the_sampled_run(built, name):
    """The C pipeline in the loop (the chain only as the robot's sensors) against simulate, u at every sample."""
    cc, ce, _ = built[name]
    R = references()
    cc.init()
    ce.init(PAPER_INITIAL_STATE)
    seen = []

    def control(k, r, x_hat):
        x = ce.update(r.counts, r.frame, r.frame_age, 0.0 if r.gyro is None else r.gyro)
        seen.append(np.max(np.abs(x - x_hat)))
        u = cc.output(k * T, x, R[k])
        cc.update(k * T, x, R[k], T)
        return u

    u, _, _ = loop(CHAINS[name], control)
    res = sampled_run(CHAINS[name])
    # The C law agrees with the NumPy one to 1e-10 relative at a sample (test_export_c's bar against the
    # reference); here its estimate is the chain's to 1e-13, and 500 samples of a stable loop do not grow it.
    np.testing.assert_allclose(u, res.u_cmd, rtol=0, atol=1e-10 * np.max(np.abs(res.u_cmd)))
    assert max(seen) < 1e-12  # the C estimator saw the chain's readings and agreed with its estimate all along


@pytest.mark.parametrize("sensing", [
    CHAINS["complementary"],
    Sensing(**SENSORS, estimator="kalman", delay_samples=2),  # every estimator, and the world's delay
    Sensing(**SENSORS, estimator="alpha_beta", delay_samples=1),
], ids=["complementary", "kalman_delayed", "alpha_beta_delayed"])
def test_controller_step_fed_by_the_chain_reproduces_the_sampled_run(sensing):
    u, _, _ = loop(sensing, step_controller())
    res = sampled_run(sensing)
    # ControllerStep is the compiled law, the NumPy run the reference law: 1e-10 relative at a sample (the fast
    # path's bar); the same chain with the same seed reads the same plant states, so nothing else differs.
    np.testing.assert_allclose(u, res.u_cmd, rtol=0, atol=1e-10 * np.max(np.abs(res.u_cmd)))


# -- what is exported, and the bad input -----------------------------------------------------------------------

def test_files_and_symbols_only_with_an_estimator():
    ctrl = paper_controller()
    plain = generate_c(ctrl)
    with_est = generate_c(ctrl, "bot", estimator="alpha_beta", sensing=CHAINS["alpha_beta"], sample_time=T)
    assert set(with_est) == {"bot_controller.h", "bot_controller.c", "bot_estimator.h", "bot_estimator.c",
                             "example_main.c", "README.md"}
    assert "oa_estimator" not in "".join(plain.values())  # no estimator asked: today's export
    h = with_est["bot_estimator.h"]
    for symbol in ("bot_estimator_params", "bot_estimator_state", "BOT_ESTIMATOR_DEFAULTS", "BOT_EST_HISTORY 15",
                   "BOT_NO_FRAME", "void bot_estimator_init(", "void bot_estimator_update(", ".count_rad = "):
        assert symbol in h
    assert "oa_" not in h and "OA_" not in h
    assert "## State estimator `bot_estimator` (\"alpha_beta\")" in with_est["README.md"]
    assert with_est["bot_controller.c"] == generate_c(ctrl, "bot")["bot_controller.c"]  # the law is untouched


@needs_cc
def test_estimator_compiles_strictly_alone_and_with_a_prefix(built, tmp_path):
    for _, _, d in built.values():
        compile_c([d / "oa_estimator.c"], tmp_path / "e.o", flags=("-c",), libs=())  # the strict flags
    files = generate_c(paper_controller(), "bot", estimator="complementary", sensing=CHAINS["complementary"],
                       sample_time=T)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    compile_c([tmp_path / "bot_estimator.c"], tmp_path / "b.o", flags=("-c",), libs=())


@needs_cc
def test_the_example_reads_its_state_through_the_estimator_and_runs(tmp_path):
    """With an estimator, example_main.c feeds the estimator stand-in sensors and the controller its estimate,
    at the estimator's sample time; it builds with the strict flags (and a prefix) and runs."""
    files = generate_c(paper_controller(), "bot", estimator="kalman", sensing=CHAINS["kalman"], sample_time=T)
    example = files["example_main.c"]
    assert '#include "bot_estimator.h"' in example and "bot_estimator_update(&ep, &es, counts" in example
    assert f"#define T_SAMPLE {T!r}" in example and "read_state(" not in example
    assert "bot_estimator.c" in example and "bot_estimator.c" in files["README.md"]
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    exe = compile_c([tmp_path / n for n in ("example_main.c", "bot_controller.c", "bot_estimator.c")],
                    tmp_path / "example", flags=("-O2",))
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and f"after {1000 * T:g} s: u = [" in proc.stdout, proc.stdout + proc.stderr
    assert "nan" not in proc.stdout


@pytest.mark.parametrize("kwargs, message", [
    (dict(estimator="ekf", sensing=CHAINS["none"]), "estimator = 'ekf': the C export writes none, alpha_beta, "
                                                    "complementary, kalman"),
    (dict(estimator="none"), "needs the robot's sensors"),
    (dict(estimator="none", sensing=Sensing(pose_rate=30.0)), "needs sensing.encoder_cpr"),
    (dict(estimator="complementary", sensing=Sensing(encoder_cpr=100)), "needs sensing.pose_rate"),
    (dict(estimator="alpha_beta", sensing=dataclasses.replace(CHAINS["none"], cutoff=600.0)), "Nyquist"),
    (dict(estimator="none", sensing=Sensing(encoder_cpr=100), sample_time=0.0), "sample_time = 0.0"),
    (dict(sensing=Sensing(encoder_cpr=100)), "give estimator ="),
])
def test_python_refuses_what_the_sensors_cannot_serve(kwargs, message):
    kwargs.setdefault("sample_time", T)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        generate_c(paper_controller(), **kwargs)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "omniadapt", "export-c", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


SCENARIO = """robot = "paper"
[controller]
kind = "proposed"
[simulation]
t_final = 2.0
mode = "sampled"
sample_time = 0.002
seed = 1
[sensing]
"""


@needs_cc
def test_cli_exports_the_scenarios_estimator(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO + "encoder_cpr = 4096\npose_rate = 50.0\npose_latency = 0.01\n"
                                     "imu_std = 0.01\ncutoff = 8.0\nestimator = \"kalman\"\ndelay_samples = 2\n")
    proc = _cli("--out", "c", "--scenario", "s.toml", "--estimator", "complementary", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    d = tmp_path / "c"
    h = (d / "oa_estimator.h").read_text()
    # the scenario's sample time, encoders and latency (0.01 s = 5 samples of 2 ms); the gain of its cutoff
    assert ".T = 0.002," in h and "OA_EST_HISTORY 5 " in h and "2 pi / 4096 counts" in h
    assert "crossover 8 Hz at 50 frames/s" in h and "--estimator complementary" in h
    compile_shared(d)


BAD_ESTIMATOR = [
    ("encoder_cpr = 100\n", ("--estimator", "ekf"), "--estimator ekf with --scenario s.toml: estimator = 'ekf': "
                                                    "the C export writes"),
    ("pose_rate = 30.0\n", ("--estimator", "none"), "needs sensing.encoder_cpr"),
    ("encoder_cpr = 100\n", ("--estimator", "complementary"), "needs sensing.pose_rate"),
    ("", ("--estimator", "alpha_beta"), "needs the robot's sensors"),
    (None, ("--estimator", "alpha_beta"), "--estimator alpha_beta with --controller proposed: "),
]


def _bad_estimator_args(tmp_path, sensing, args):
    if sensing is None:
        return ("--out", "c", "--controller", "proposed", *args)
    (tmp_path / "s.toml").write_text(SCENARIO + sensing)
    return ("--out", "c", "--scenario", "s.toml", *args)


def test_cli_bad_estimator_exits_2_with_one_line(tmp_path):
    """Through the real entry point: one line on stderr, exit 2, no traceback, no folder."""
    proc = _cli(*_bad_estimator_args(tmp_path, *BAD_ESTIMATOR[2][:2]), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert BAD_ESTIMATOR[2][2] in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("sensing, args, message", BAD_ESTIMATOR)
def test_cli_bad_estimator_in_process(tmp_path, monkeypatch, capsys, sensing, args, message):
    from omniadapt.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["export-c", *_bad_estimator_args(tmp_path, sensing, args)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


@needs_cc
@pytest.mark.parametrize("name", ["complementary", "kalman"])
def test_a_frame_older_than_the_history_is_ignored_and_a_kept_one_is_not(built, name):
    """A frame whose capture is more than OA_EST_HISTORY samples ago has no estimate of its time to compare with:
    the C ignores it (the chain never delivers one); at the oldest kept age it corrects the estimate."""
    _, ce, _ = built[name]
    history = ce.export.history
    x0 = np.array(PAPER_INITIAL_STATE, dtype=float)
    counts = np.array([0, 0, 0])

    def run(frame_age):
        ce.init(x0)
        for k in range(history + 2):
            ce.update(counts + k, None, -1, 0.05)  # turning in place, the frame's capture among the kept samples
        return ce.update(counts + history + 2, x0[:3] + 0.01, frame_age, 0.05)

    too_old, none, kept = run(history + 1), run(-1), run(history)
    np.testing.assert_array_equal(too_old, none)
    assert np.all(kept[:3] != none[:3])
