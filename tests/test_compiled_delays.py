"""The sensing chain's pure delay and the actuation chain (delay, PWM levels, dead zone) on the compiled sampled
loop, against the NumPy reference, for every registered kind with a compiled form, on two robots unlike the
paper's: a 0.67-kg servo robot of another geometry (the README's "your robot") and a 14-kg one.

Tolerances. Against the NumPy path, 1e-8 relative, as tests/test_compiled_paths.py: the compiled law and plant
compute sin(theta + alpha_i) by the addition formula and sum in another order (a few ulps a sample), and a short
sampled run (0.06 s) grows that round-off to about 1e-9 at most; the delays only move which sample's value is
used, and the saturation, PWM and dead zone are exact operations on either path, so they add none (a PWM level
could flip only if the round-off straddled a level's midpoint, which a 1e-14 difference does not on these runs).
The metrics, computed by the same function from those series, carry the same round-off. Status, stop time and
recorded times are equal exactly. Everything the compiled path is compared with itself (a delay read late, the
chunking, the batch) is equal to the bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import registry
from omniadapt.campaign.spec import parse_campaign
from omniadapt.fast import loops
from omniadapt.fast.registry import controller_kernel, reference_kernel
from omniadapt.lawspec import workspace_size
from omniadapt.simulation.actuation import Actuation
from omniadapt.simulation.backends import numba as numba_backend
from omniadapt.simulation.batch import serving_kernel, simulate_batch
from omniadapt.simulation.sensing import Sensing
from omniadapt.simulation.simulate import compiled_serves

CONTROLLERS = [name for name, e in registry.CONTROLLERS.items() if e.kernel is not None]
PAPER = oa.paper_robot()
ROBOTS = {
    "light": oa.Robot(oa.Geometry(r=0.035, l=0.08),
                      oa.Physics(m=0.67, J=0.0027, d=0.0, phi=0.0, a=(5.0,) * 3, b=(5.0,) * 3, I_w=5e-3)),
    "heavy": replace(PAPER, physics=replace(PAPER.physics, m=14.0, J=0.9, d=0.12)),
}
REF, X0 = oa.paper_reference(), oa.PAPER_INITIAL_STATE
U_MAX, T_RUN, TS = 12.0, 0.03, 1e-3
CHAINS = {  # (sensing delay d, actuation); all with u_max
    "sensing d=3": (3, None),
    "actuation k=2": (0, Actuation(delay_samples=2)),
    "d=1, k=4, PWM, deadband": (1, Actuation(delay_samples=4, pwm_levels=255, deadband=0.3)),
    "PWM 31 levels, deadband": (0, Actuation(pwm_levels=31, deadband=0.5)),
}


def example(name):
    return registry.CONTROLLERS[name].cls.example()


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def _run(robot, ctrl, d, act, backend, t_final=T_RUN, output_dt=TS, **kw):
    return oa.simulate(robot, ctrl, REF, X0, t_final, mode="sampled", sample_time=TS, output_dt=output_dt,
                       u_max=U_MAX, sensing=Sensing(delay_samples=d) if d else None, actuation=act,
                       backend=backend, **kw)


@pytest.mark.parametrize("chain", CHAINS)
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_compiled_delays_match_the_numpy_reference(name, robot, chain):
    d, act = CHAINS[chain]
    fast = _run(ROBOTS[robot], example(name), d, act, "numba")
    ref = _run(ROBOTS[robot], example(name), d, act, "numpy")
    assert fast.backend == "numba" and fast.backend_reason == ""
    assert (fast.status, fast.diverged_at) == (ref.status, ref.diverged_at)
    np.testing.assert_array_equal(fast.t, ref.t)
    for field in ("x", "xc", "u_cmd", "u"):
        close(getattr(fast, field), getattr(ref, field), 1e-8)
    mf, mr = fast.metrics().as_dict(), ref.metrics().as_dict()
    assert mf.keys() == mr.keys()
    for key, value in mr.items():
        if isinstance(value, (str, type(None))):
            assert mf[key] == value, key
        else:
            close(mf[key], value, 1e-8)


@pytest.mark.parametrize("name", ["proposed", "pid"])
def test_the_delay_reads_the_noisy_filtered_measurement_as_on_the_numpy_path(name):
    """Noise and the velocity filter act before the delay on both paths (the delay line holds what the filter
    gave); the noise stream is the same on both, so the runs agree to the round-off above."""
    kw = dict(noise_std=(1e-4, 1e-3), velocity_filter={"kind": "alpha_beta", "cutoff": 40.0})
    act = Actuation(delay_samples=2, pwm_levels=255)
    fast = _run(ROBOTS["heavy"], example(name), 3, act, "numba", rng=np.random.default_rng(9), **kw)
    ref = _run(ROBOTS["heavy"], example(name), 3, act, "numpy", rng=np.random.default_rng(9), **kw)
    assert fast.backend == "numba" and (fast.status, fast.diverged_at) == (ref.status, ref.diverged_at)
    for field in ("x", "xc", "u_cmd", "u"):
        close(getattr(fast, field), getattr(ref, field), 1e-8)


def test_the_chains_change_the_compiled_run():
    """Each chain of the table changes the run (the comparisons above are not of one run with itself)."""
    ctrl = example("proposed")
    plain = _run(PAPER, ctrl, 0, None, "numba")
    for d, act in CHAINS.values():
        assert not np.array_equal(_run(PAPER, ctrl, d, act, "numba").x, plain.x)


@pytest.mark.parametrize("d", [1, 4])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_delay_of_d_samples_reads_the_recorded_state_d_samples_late_to_the_bit(name, d):
    """The compiled delayed run's every command is the compiled law evaluated, on its own, at the true state
    the run recorded d samples before (sample 0's before sample d), with the run's xc and reference."""
    ctrl = example(name)
    res = _run(ROBOTS["light"], ctrl, d, None, "numba")
    assert res.backend == "numba"
    kern, rkern = controller_kernel(ctrl)[0], reference_kernel(REF)[0]
    C, R = kern.encode(ctrl), rkern.encode(REF)
    step = loops.step_for(kern.family)
    ref_eval = loops.reference_eval_for(rkern.family)
    nc = res.xc.shape[1]
    io, work = np.zeros(loops.step_buffer_size(nc, 3, kern.any_wheels)), np.zeros(workspace_size(3))
    ref = np.empty(9)
    for k, t in enumerate(res.t):
        ref_eval(rkern.index, R, t, ref)
        io[0], io[1:7], io[7:7 + nc], io[7 + nc:16 + nc] = t, res.x[max(k - d, 0)], res.xc[k], ref
        step(kern.index, C, io, work)
        assert np.array_equal(io[16 + nc:19 + nc], res.u_cmd[k]), k
    assert not np.array_equal(res.u_cmd, _run(ROBOTS["light"], ctrl, 0, None, "numba").u_cmd)


def test_the_plant_receives_the_command_k_samples_late_and_shaped():
    """u (what the plant received) is u_cmd k samples late, 0 V before, clipped, on the PWM levels and through the
    dead zone, computed here from the recorded commands by the chain's own NumPy functions."""
    from omniadapt.simulation.actuation import dead_zone, quantize

    k, act = 4, Actuation(delay_samples=4, pwm_levels=255, deadband=0.3)
    res = _run(ROBOTS["heavy"], example("proposed"), 0, act, "numba")
    late = np.vstack([np.zeros((k, 3)), res.u_cmd[:-k]])
    assert np.array_equal(res.u, dead_zone(quantize(np.clip(late, -U_MAX, U_MAX), U_MAX, 255), 0.3))


@pytest.mark.parametrize("chunk", [7, 13])
def test_a_chunked_run_equals_the_one_chunk_run_bit_for_bit(monkeypatch, chunk):
    """The delay lines are carried between compiled calls: chunks of 7 or 13 samples (boundaries inside the
    delays' windows) give the one-chunk run's bits, noise and velocity filter included."""
    kw = dict(noise_std=(1e-4, 1e-3), velocity_filter={"kind": "alpha_beta", "cutoff": 40.0})
    act = Actuation(delay_samples=5, pwm_levels=511, deadband=0.1)
    one = _run(PAPER, example("proposed"), 3, act, "numba", rng=np.random.default_rng(4), **kw)
    monkeypatch.setattr(numba_backend, "CHUNK", chunk)
    chunked = _run(PAPER, example("proposed"), 3, act, "numba", rng=np.random.default_rng(4), **kw)
    for field in ("t", "x", "xc", "u_cmd", "u"):
        assert np.array_equal(getattr(chunked, field), getattr(one, field)), field
    assert chunked.metrics() == one.metrics()
    batch = simulate_batch([PAPER], example("proposed"), REF, X0, T_RUN, sample_time=TS, output_dt=TS, u_max=U_MAX,
                           sensing=Sensing(delay_samples=3), actuation=act, seed=[4], keep_results=True, **kw)
    for field in ("t", "x", "xc", "u_cmd", "u"):  # the scalar batch kernel, chunked too, is simulate's run
        assert np.array_equal(getattr(batch[0].result, field), getattr(one, field)), field


def test_batches_with_chains_run_on_the_scalar_kernel_and_say_why():
    ctrl, act = example("proposed"), Actuation(delay_samples=2)
    kw = dict(sample_time=TS, u_max=U_MAX, sensing=Sensing(delay_samples=3), actuation=act)
    batch = simulate_batch(list(ROBOTS.values()), ctrl, REF, X0, T_RUN, **kw)
    assert batch.options["kernel"] == "scalar" and [r.kernel for r in batch.runs] == ["scalar", "scalar"]
    assert "SoA kernel has no sensing delay or actuation chain" in batch.options["kernel_reason"]
    assert "sensing.delay_samples = 3" in batch.options["kernel_reason"]
    for run, robot in zip(batch.runs, ROBOTS.values(), strict=True):  # the streaming metrics of simulate's run
        alone = _run(robot, ctrl, 3, act, "numba", output_dt=0.01)
        assert run.status == alone.status
        close(run.metrics.rms_error, alone.metrics().rms_error, 1e-12)
    with pytest.raises(ValueError, match="SoA kernel has no sensing delay or actuation chain"):
        simulate_batch([PAPER], ctrl, REF, X0, T_RUN, kernel="soa", **kw)
    assert simulate_batch([PAPER], ctrl, REF, X0, T_RUN, sample_time=TS).options["kernel_reason"] == ""


def test_other_sensing_elements_stay_on_the_numpy_path_and_say_so():
    from omniadapt.simulation.simulate import sensing_refusal

    enc = Sensing(delay_samples=2, encoder_cpr=1024)
    assert sensing_refusal(Sensing(delay_samples=2)) == "" and sensing_refusal(None) == ""
    assert "encoder_cpr = 1024" in sensing_refusal(enc)
    res = oa.simulate(PAPER, example("proposed"), REF, X0, T_RUN, mode="sampled", sensing=enc)
    assert res.backend == "numpy" and "encoder_cpr = 1024" in res.backend_reason
    with pytest.raises(ValueError, match="backend='numba' does not support this: the sensing chain with encoder"):
        oa.simulate(PAPER, example("proposed"), REF, X0, T_RUN, mode="sampled", sensing=enc, backend="numba")
    g = PAPER.geometry
    assert compiled_serves(g, analytic=True, wheel_inertia=False, motor_circuit=False, chains=False)
    assert not compiled_serves(g, analytic=True, wheel_inertia=False, motor_circuit=False, chains=True)


@pytest.mark.parametrize(("tables", "chains", "kernel"), [
    ({}, "", "soa"),
    ({"uncertain": {"sensing": {"latency": {"dist": "uniform", "low": 0.0, "high": 0.02}}}}, "compiled", "scalar"),
    ({"actuation": {"pwm_levels": 255}}, "compiled", "scalar"),
    ({"uncertain": {"actuation": {"latency": {"dist": "uniform", "low": 0.0, "high": 0.02}}}}, "compiled", "scalar"),
    ({"sensing": {"encoder_cpr": 512}}, "numpy", "simulate"),
])
def test_a_campaign_with_delays_is_served_by_the_scalar_kernel(tables, chains, kernel):
    from omniadapt.campaign.build import campaign_chains

    base = {"controllers": ["proposed"], "runs": 4, "seed": 1,
            "simulation": {"mode": "sampled", "t_final": 1.0, "u_max": 12.0}}
    uncertain = {"m": {"dist": "uniform", "low": 8.0, "high": 12.0}, **tables.pop("uncertain", {})}
    campaign = parse_campaign({**base, "uncertain": uncertain, **tables})
    assert campaign_chains(campaign) == chains
    kernels = [registry.CONTROLLERS["proposed"].kernel]
    assert serving_kernel(kernels, "sampled", analytic=True, chains=chains) == kernel


def test_a_campaign_draws_the_command_delay_in_seconds_as_whole_samples():
    """actuation.latency (what a boundary search bisects) becomes delay_samples = round(latency / sample_time),
    and its runs go on the compiled loop."""
    from omniadapt.campaign.build import RunBuilder

    c = parse_campaign({"controllers": ["proposed"], "runs": 2, "seed": 1,
                        "simulation": {"mode": "sampled", "t_final": 1.0, "sample_time": 0.002},
                        "uncertain": {"actuation": {"latency": {"dist": "uniform", "low": 0.0, "high": 0.02}}}})
    builder = RunBuilder(c)
    assert builder.backend == "numba"
    for latency, samples in ((0.006, 3), (0.0069, 3), (0.0071, 4), (0.0, 0)):
        run = builder.build({"actuation.latency": latency}, "proposed", 0)
        got = run.options.get("actuation")
        assert (got.delay_samples if got is not None else 0) == samples, latency
