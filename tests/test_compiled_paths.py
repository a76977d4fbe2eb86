"""Every registered kind with a compiled form, on every compiled path, against its NumPy specification: a new
kind is tested here through its class's ``example()`` without anyone editing a list.

Tolerances. One evaluation: the compiled forms compute sin(theta + alpha_i) by the addition formula and sums in
another order, a few ulps of the largest term, so 1e-10 relative (as tests/test_fast_equivalence.py). Short
closed loops (0.03 s: the pure adaptive law, sampled at 1 kHz, grows round-off ~1e4-fold per 10 ms after that, as
tests/test_fast_equivalence.py notes) carry that round-off: 1e-8 sampled; in continuous mode a
law that switches (a projection, a clip) may take its switch on values that differ by round-off, which parts the
step sequences to the solver's accuracy, so 1e-5 there. The SoA kernel's IEEE build equals its one-lane twin bit
for bit, and a run of a batch replays alone bit for bit (tests/test_soa.py explains why).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import registry
from omniadapt.fast import ControllerStep, loops, soa
from omniadapt.fast.encode import robot_params
from omniadapt.fast.registry import controller_kernel, reference_kernel

CONTROLLERS = [name for name, e in registry.CONTROLLERS.items() if e.specs]
LANE = [name for name in CONTROLLERS if any(s.lane is not None for s in registry.CONTROLLERS[name].specs)]
REFERENCES = [name for name, e in registry.REFERENCES.items() if e.kernel is not None]
ROBOT, REF, X0 = oa.paper_robot(), oa.paper_reference(), oa.PAPER_INITIAL_STATE


def example(name):
    return registry.CONTROLLERS[name].cls.example()


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def test_every_kind_of_the_package_is_covered():
    """The package's kinds all declare a compiled form, and those with a lane form are on the SoA kernel."""
    assert set(CONTROLLERS) >= {"proposed", "pure_adaptive", "certainty_equivalence", "oracle", "pid"}
    assert "pid" not in LANE and set(LANE) >= {"proposed", "oracle"}
    assert set(REFERENCES) >= {"circle", "figure_eight", "quintic", "spline"}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_step_matches_evaluate(name, rng):
    ctrl = example(name)
    step = ControllerStep(ctrl)
    assert step.diagnostic_names == type(ctrl).DIAGNOSTICS and step.n_states == len(type(ctrl).STATE_NAMES)
    for _ in range(50):
        x = rng.normal(size=6)
        xc = ctrl.initial_state() + 0.1 * rng.normal(size=ctrl.n_states)
        ref = rng.normal(size=9)
        u, dxc = step(float(rng.uniform(0, 10)), x, xc, ref)
        sig = ctrl.evaluate(0.0, x, xc, (ref[:3], ref[3:6], ref[6:]))
        close(u, sig.u, 1e-10)
        close(dxc, sig.dxc, 1e-10)
        close(step.diag[:3 * len(sig.diag)], np.concatenate([sig.diag[k] for k in step.diagnostic_names]), 1e-10)


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_simulate_compiled_matches_numpy(name, mode):
    ctrl = example(name)
    kw = dict(mode=mode, t_final=0.03, output_dt=0.001)
    fast = oa.simulate(ROBOT, ctrl, REF, X0, backend="numba", **kw)
    ref = oa.simulate(ROBOT, ctrl, REF, X0, backend="numpy", **kw)
    assert fast.backend == "numba" and fast.status == ref.status
    n = min(len(fast.t), len(ref.t))
    rel = 1e-8 if mode == "sampled" else 1e-5
    close(fast.x[:n], ref.x[:n], rel)
    close(fast.xc[:n], ref.xc[:n], rel)


@pytest.mark.parametrize("name", REFERENCES)
def test_reference_forms_match_evaluate(name):
    reference = registry.REFERENCES[name].cls.example()
    kern, _ = reference_kernel(reference)
    R, evaluate = kern.encode(reference), loops.reference_eval_for(kern.family)
    t = np.linspace(-1.0, 40.0, 301)
    p, v, a = reference.evaluate(t)
    out = np.empty(9)
    for i, ti in enumerate(t):
        evaluate(kern.index, R, ti, out)
        close(out, np.concatenate([p[i], v[i], a[i]]), 1e-10)


def _robots(n):
    rng = np.random.default_rng(2)
    return [replace(ROBOT, physics=replace(ROBOT.physics, m=rng.uniform(6, 10), d=rng.uniform(0, 0.2)))
            for _ in range(n)]


@pytest.mark.parametrize("name", LANE)
def test_soa_ieee_build_equals_its_one_lane_twin(name):
    """soa.run (16 lanes, masks) against soa.run_twin (lane 0, stopping where the run stops), run by run."""
    ctrl = example(name)
    robots = _robots(3)
    kern, rkern = controller_kernel(ctrl)[0], reference_kernel(REF)[0]
    P = np.array([robot_params(r) for r in robots])
    C = np.tile(kern.encode(ctrl), (3, 1))
    XC = np.tile(ctrl.initial_state(), (3, 1))
    x0s = np.tile(X0, (3, 1))
    args = (1e-3, 200, 10, 1, 6.0, 1e6, 500.0, 0.01, 0.1)
    acc, codes, tstop, rows, _ = soa.run(P, kern, C, rkern, rkern.encode(REF), x0s, XC, np.ones(3), *args)
    for j in range(3):
        a1, c1, t1, r1, _ = soa.run_twin(P[j], kern, C[j], rkern, rkern.encode(REF), x0s[j], XC[j], 1.0, *args)
        np.testing.assert_array_equal(acc[j], a1[0])
        assert (codes[j], tstop[j], rows[j]) == (c1[0], t1[0], r1[0])


@pytest.mark.parametrize("name", LANE)
def test_soa_runs_replay_alone_and_match_numpy(name):
    ctrl = example(name)
    robots = _robots(3)
    batch = oa.simulate_batch(robots, ctrl, REF, X0, 0.03, kernel="soa")
    alone = oa.simulate_batch([robots[1]], ctrl, REF, X0, 0.03, kernel="soa")[0]
    assert batch[1].kernel == alone.kernel == "soa" and alone.metrics == batch[1].metrics
    numpy = oa.simulate(robots[1], ctrl, REF, X0, 0.03, mode="sampled", backend="numpy").metrics()
    close(batch[1].metrics.rms_error, numpy.rms_error, 1e-8)


def test_a_family_literal_is_the_same_in_every_process():
    """The family literal is a closure constant of every driver, so Numba's on-disk cache keys them by it: text
    that changed from one process to the next (a repr showing an address) would recompile every driver in each
    new process, with the cache warm."""
    import subprocess
    import sys

    code = ("import omniadapt as oa; from omniadapt.fast.registry import controller_kernel, reference_kernel; "
            "print(controller_kernel(oa.paper_controller())[0].family, "
            "reference_kernel(oa.paper_reference())[0].family)")
    seen = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
            for _ in range(2)}
    assert len(seen) == 1, seen
