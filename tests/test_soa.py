"""The structure-of-arrays batch kernel (omniadapt.fast.soa): equal to its scalar twin bit for bit (IEEE build),
close to it (fastmath build), close to the scalar kernel and the NumPy reference, with independent lanes, the
metrics of compute_metrics, and runs that replay alone.

Tolerances. The twin runs the same lane functions one lane at a time, so the IEEE build (the default, "soa")
must match it exactly.
The fastmath build fuses multiply-adds and multiplies by reciprocals: every fused or reciprocal operation moves
one rounding (<= 1 ulp), a controller step has a few hundred operations and mild cancellation at random states,
so 1e-12 relative (4500 ulp) of the largest entry of each quantity is a generous bound that still fails on any
real difference. Against libm (scalar kernel, NumPy), sin/cos/expm1 differ by <= 1 ulp per call: the 1e-10 of
tests/test_fast_equivalence applies at random states, and metrics over long runs agree as trajectories do
(round-off growth in a loop with ~0.1 s time constants).
"""

from __future__ import annotations

import os
import re
from dataclasses import replace

import numpy as np
import pytest

import omniadapt as oa
from omniadapt.controllers.adaptive_kernels import RYS
from omniadapt.fast import dispatch, soa, threads
from omniadapt.fast.encode import robot_params
from omniadapt.fast.registry import controller_kernel, reference_kernel
from omniadapt.fast.soa_layout import BLOCK, RDIAG, RDXC, RMEAS, RTH, RTST, RU, RX, RXN, L
from omniadapt.fast.vecmath import sincos_array
from omniadapt.model import Geometry, Physics, Robot, forward_dynamics
from omniadapt.simulation.spec import DivergenceLimits
from omniadapt.simulation.status import Stop

REF = oa.paper_reference()
X0 = oa.PAPER_INITIAL_STATE


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def random_robot(rng):
    return Robot(Geometry(r=rng.uniform(0.05, 0.15), l=rng.uniform(0.15, 0.4), alpha=tuple(rng.uniform(-3, 3, 3))),
                 Physics(m=rng.uniform(4, 12), J=rng.uniform(5, 20), d=rng.uniform(0, 0.3), phi=rng.uniform(-3, 3),
                         a=tuple(rng.uniform(0.05, 0.4, 3)), b=tuple(rng.uniform(0.0, 0.3, 3))))


def spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T / n + np.eye(n)


def random_controller(kind, robot, rng, robust=False):
    """Full (non-diagonal) gain matrices, so that every entry of every product is exercised; with ``robust``,
    every robust adaptation option on (diagonal gains, as the projection needs)."""
    if kind == "oracle":
        return oa.ComputedTorqueOracle(robot, Lam=spd(rng, 3), k_s=rng.uniform(1, 3))
    diag = lambda n, lo, hi: np.diag(rng.uniform(lo, hi, n))
    gains = oa.paper_gains(Lam=spd(rng, 3), k_s=rng.uniform(1, 3), delta=rng.uniform(0.05, 0.2),
                           eps=rng.uniform(0.01, 0.1), Gamma_theta=diag(7, 0.05, 0.2) if robust else 0.1 * spd(rng, 7),
                           Gamma_a=diag(3, 0.5, 2.0), theta_hat0=rng.uniform(-0.5, 0.5, 7),
                           a_hat0=rng.uniform(0.1, 0.3, 3))
    cls = {"proposed": oa.SingularityFreeAdaptive, "pure": oa.PureAdaptiveLinearizing,
           "ce": oa.CertaintyEquivalenceAdaptive}[kind]
    opts = dict(deadzone=True, theta_bounds=(-1.0, 1.0), a_bounds=(0.05, 0.5), sigma=rng.uniform(0.1, 1.0))
    return cls(robot.geometry, gains, **(opts if robust else {}))


def random_block(kind, rng, robust=False):
    """L lanes of random robots, controllers, measured states and controller states, and one reference; with
    ``robust``, every other lane has the robust options on (a block mixes them: each lane keeps its own)."""
    robots = [random_robot(rng) for _ in range(L)]
    ctrls = [random_controller(kind, r, rng, robust and j % 2 == 0) for j, r in enumerate(robots)]
    kern = controller_kernel(ctrls[0])[0]
    P = np.array([robot_params(r) for r in robots])
    C = np.array([kern.encode(c) for c in ctrls])
    x = rng.normal(size=(L, 6))
    # Headings where sin/cos need fdlibm's second and third reduction rounds (within ~2^-16 of k pi/2, k != 0):
    # the kernel's scalar pass for such lanes (soa_step._heading_trig).
    x[[2, 9], 2] = 3 * np.pi / 2 + 1e-9, -7 * np.pi / 2 + 3 * np.spacing(7 * np.pi / 2)
    nc = ctrls[0].n_states
    xc = np.array([c.initial_state() for c in ctrls]).reshape(L, nc) + 0.3 * rng.normal(size=(L, nc))
    if nc:
        xc[:, 7:] = np.abs(xc[:, 7:]) + 0.01
        if kind == "ce":
            xc[::3, 7] = 0.01  # at a_min: the projection decides
        if robust:  # inside the boxes, some in the projection's band near a bound
            xc[:, :7] = rng.uniform(-1.0, 1.0, (L, 7))
            xc[:, 7:] = rng.uniform(0.05, 0.5, (L, 3))
            xc[::4, 0], xc[1::4, 8] = 0.995, 0.052
    Bs = np.zeros((1, BLOCK))
    soa.pack(Bs, P, soa.plant_derived(P), C, soa.derived(kern, C), x, xc, np.ones(L),
             np.arange(L).reshape(1, L))
    B = Bs[0]
    for i in range(6):
        B[(RMEAS + i) * L:(RMEAS + i + 1) * L] = x[:, i]
    ref = rng.normal(size=9)
    return B, robots, ctrls, x, xc, ref


def rows(B, first, n, lane=None):
    """Rows first..first+n-1 of a block: (n, L), or lane ``lane`` of them: (n,)."""
    out = np.array([B[(first + i) * L:(first + i + 1) * L] for i in range(n)]).reshape(n, L)
    return out if lane is None else out[:, lane]


def lane_alone(B, j):
    """A block holding lane j of B in lane 0 (what the twin reads)."""
    B1 = np.zeros(BLOCK)
    B1[0::L] = B[j::L]
    return B1


def controller_step(mod, ctrl, B, ref, lanes, robust=False):
    """Measurement (no noise, no filter), the controller with its diagnostics, the update laws with the robust
    options, the divergence test."""
    stage = mod.controller_stage(dispatch.family([controller_kernel(ctrl)[0].spec]), lanes == "1")
    stage(B, np.zeros((1, 0, 6)), np.zeros(L, np.int64), 0, False, 0, 0.0, 0.0, 1.0, True, True, robust, 1e6, 1e6,
          *ref)


@pytest.mark.parametrize("kind, robust", [("proposed", False), ("pure", False), ("ce", False), ("oracle", False),
                                          ("proposed", True), ("ce", True)])
def test_controller_step_matches_the_numpy_reference(kind, robust, rng):
    """At random states: u, d/dt xc (robust options included, on every other lane) and the diagnostics of the
    default (IEEE) build equal controller.evaluate; for the proposed law it also equals the twin bit for bit,
    and the fastmath build agrees with the twin to 1e-12."""
    exact, fast = soa.step_module(False), soa.step_module(True)
    B, robots, ctrls, x, xc, ref = random_block(kind, rng, robust)
    if robust:
        assert sum(c.modified for c in ctrls) == L // 2
    Be = B.copy()
    controller_step(exact, ctrls[0], Be, ref, "L", robust)
    s, c = np.empty(L), np.empty(L)
    sincos_array(x[:, 2].copy(), s, c)  # the heading's sin/cos are vecmath.sincos's, in every lane
    np.testing.assert_array_equal(rows(Be, RTH, 2), [s, c])
    nc, nd = ctrls[0].n_states, 3 * len(ctrls[0].DIAGNOSTICS)
    for j, ctrl in enumerate(ctrls):
        sig = ctrl.evaluate(0.0, x[j], xc[j], (ref[:3], ref[3:6], ref[6:]))
        close(rows(Be, RU, 3, j), sig.u, 1e-10)
        close(rows(Be, RDXC, nc, j), sig.dxc, 1e-10)
        close(rows(Be, RDIAG, nd, j), np.concatenate([sig.diag[k] for k in ctrl.DIAGNOSTICS]), 1e-10)
    if kind == "proposed":  # the twin (one kind: compile time)
        Bf = B.copy()
        controller_step(fast, ctrls[0], Bf, ref, "L", robust)
        for j in range(L):
            B1 = lane_alone(B, j)
            controller_step(exact, ctrls[0], B1, ref, "1", robust)
            for first, n in ((RU, 3), (RDXC, nc), (RDIAG, nd), (RYS, 7)):
                np.testing.assert_array_equal(rows(Be, first, n, j), rows(B1, first, n, 0))
                close(rows(Bf, first, n, j), rows(B1, first, n, 0), 1e-12)


def test_plant_step_matches_the_numpy_reference_and_the_twin(rng):
    """One sample of the plant: saturation, then one classical RK4 step (four right-hand sides) at random states,
    in both builds, against the twin and against model.forward_dynamics. Lane 3 spins at 2000 rad/s: its later
    stages' heading increments pass vecmath.ADD_RANGE, so it takes the full sincos (the others the angle
    addition). Given the sin/cos of the heading (as the controller leaves them without noise), the step is the
    same, bit for bit."""
    exact, fast = soa.step_module(False), soa.step_module(True)
    B, robots, _, x, _, _ = random_block("proposed", rng)
    x[3, 5] = 2000.0
    u = 5.0 * rng.normal(size=(L, 3))
    for i in range(3):
        B[(RU + i) * L:(RU + i + 1) * L] = u[:, i]
    for i in range(6):
        B[(RX + i) * L:(RX + i + 1) * L] = x[:, i]
    h, u_max = 1e-3, 4.0
    out = {}
    for name, mod in (("exact", exact), ("fast", fast)):
        Bm = B.copy()
        mod.rk4_L(Bm, True, u_max, h, False)
        out[name] = rows(Bm, RXN, 6)
    Bs = B.copy()
    s, c = np.empty(L), np.empty(L)
    sincos_array(x[:, 2].copy(), s, c)
    for row in (RTH, RTST):
        Bs[row * L:(row + 1) * L], Bs[(row + 1) * L:(row + 2) * L] = s, c
    exact.rk4_L(Bs, True, u_max, h, True)
    np.testing.assert_array_equal(rows(Bs, RXN, 6), out["exact"])
    for j, robot in enumerate(robots):
        B1 = lane_alone(B, j)
        exact.rk4_1(B1, True, u_max, h, False)
        twin = rows(B1, RXN, 6, 0)
        np.testing.assert_array_equal(out["exact"][:, j], twin)
        close(out["fast"][:, j] - x[j], twin - x[j], 1e-12)  # the increments: x itself would hide them
        us = np.clip(u[j], -u_max, u_max)
        f = lambda y, us=us, robot=robot: np.concatenate([y[3:], forward_dynamics(y[:3], y[3:], us, robot)])
        k1 = f(x[j])
        k2 = f(x[j] + 0.5 * h * k1)
        k3 = f(x[j] + 0.5 * h * k2)
        k4 = f(x[j] + h * k3)
        close(twin - x[j], h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), 1e-10)


def test_block_buffers_start_on_a_cache_line():
    """soa.blocks: zeroed, C-contiguous (nb, BLOCK) buffers whose data start on a 64-byte boundary, whatever NumPy's
    allocator returns (a large array sits 16 bytes into its pages, a small one anywhere on 16 bytes)."""
    held = []
    for nb in (1, 2, 3, 16, 40):
        for _ in range(3):
            Bs = soa.blocks(nb)
            held.append(Bs)  # keep them alive, so that each allocation lands somewhere else
            assert Bs.shape == (nb, BLOCK) and Bs.flags["C_CONTIGUOUS"] and not Bs.any()
            assert Bs.ctypes.data % 64 == 0


def test_lane_stages_ask_for_512_bit_vectors():
    """Every lane-loop stage carries LLVM's per-function vector-width attribute (omniadapt.fast.wide); on a CPU
    with AVX-512 the plant stage then runs in zmm registers. The fastmath build is checked: it is never cached,
    so its code can be inspected (the IEEE build is the same source). Whether the width changes any bit is
    what the twin and lane-independence tests decide."""
    import llvmlite.binding as ll

    from omniadapt.fast import wide

    fast = soa.step_module(True)
    fast.rk4_L(np.zeros(BLOCK), True, -1.0, 1e-3, False)
    llvm = "".join(fast.rk4_L.inspect_llvm().values())
    assert wide.ATTRIBUTE in llvm
    # wide.inline_into_callers: the stage-angle trig is compiled once and inlined at its three call sites
    assert "alwaysinline" in "".join(fast._stage_trig_L.inspect_llvm().values())
    assert not re.search(r"call [^\n]*_stage_trig_L", llvm)
    if "+avx512f" in ll.get_host_cpu_features().flatten():
        assert "zmm" in "".join(fast.rk4_L.inspect_asm().values())


def batch_inputs(n, seed=0):
    rng, base = np.random.default_rng(seed), oa.paper_robot()
    robots = [replace(base, physics=replace(base.physics, m=base.physics.m * rng.uniform(0.7, 1.3),
                                            d=rng.uniform(0.0, 0.3), phi=rng.uniform(-3, 3))) for _ in range(n)]
    x0s = np.tile(X0, (n, 1)) + 0.05 * rng.normal(size=(n, 6))
    return robots, x0s


@pytest.mark.parametrize("noisy", [True, False])
def test_ieee_build_equals_the_twin_run_by_run(noisy):
    """Whole batches, run by run, with noise (or without: the plant then reuses the controller's sin/cos of the
    heading), saturation and a run stopped by the voltage limit mid-way: the masks, frozen lanes and early exits
    give the twin's bits, series included."""
    robots, x0s = batch_inputs(18)  # two blocks, the second one padded
    x0s[5] = [0.2, 0.3, 0.1, 3.0, -3.0, 2.0]  # flung off: its voltage trips the limit a few samples in
    ctrl = oa.paper_controller()
    ckern, rkern = controller_kernel(ctrl)[0], reference_kernel(REF)[0]
    P = np.array([robot_params(r) for r in robots])
    C = np.tile(ckern.encode(ctrl), (18, 1))
    R, nd = rkern.encode(REF), 3 * len(ckern.diagnostics)
    XC = np.tile(ctrl.initial_state(), (18, 1))
    n, Ts, stride = 1500, 1e-3, 10
    scale = np.concatenate([np.full(3, 1e-3), np.full(3, 1e-2)])
    noise = [np.random.default_rng(j).standard_normal((n + 1, 6)) * scale for j in range(18)]
    args = (Ts, n, stride, 1, 6.0, 1e6, 500.0, 0.01, n * Ts - 10.0)  # the others stay below 100 V
    acc, codes, tstop, nrows, series = soa.run(
        P, ckern, C, rkern, R, x0s, XC, np.ones(18), *args, noise=(scale[:3], scale[3:]) if noisy else None,
        rngs=[np.random.default_rng(j) for j in range(18)] if noisy else None, series=True, nd=nd, fast=False)
    assert codes[5] == Stop.BIG_U and 0.0 < tstop[5] < 1.0 and np.sum(codes == Stop.OK) == 17  # an off-grid stop
    for j in range(18):
        a1, c1, t1, r1, s1 = soa.run_twin(P[j], ckern, C[j], rkern, R, x0s[j], XC[j], 1.0, *args,
                                          noise=noise[j] if noisy else None, series=True, nd=nd)
        np.testing.assert_array_equal(acc[j], a1[0])
        assert (codes[j], tstop[j], nrows[j]) == (c1[0], t1[0], r1[0])
        for s, t in zip(series, s1, strict=True):
            np.testing.assert_array_equal(s[j, :nrows[j]], t[0, :r1[0]])


@pytest.mark.parametrize("kernel", ["soa", "soa_fast"])
def test_lanes_are_independent(kernel):
    """A run gives the same bits in any lane, in any batch, alone, in both builds: same metrics, same series."""
    robots, x0s = batch_inputs(20, seed=3)
    ctrl = oa.paper_controller()
    kw = dict(kernel=kernel, keep_results=True)
    full = oa.simulate_batch(robots, ctrl, REF, x0s, 2.0, **kw)
    perm = [13, 2, 7, 19, 0, 5, 11]
    part = oa.simulate_batch([robots[i] for i in perm], ctrl, REF, x0s[perm], 2.0, **kw)
    alone = oa.simulate_batch([robots[13]], ctrl, REF, x0s[13], 2.0, **kw)
    assert all(r.kernel == kernel for r in full.runs)
    for i, j in enumerate(perm):
        assert part[i].metrics == full[j].metrics
        np.testing.assert_array_equal(part[i].result.x, full[j].result.x)
        np.testing.assert_array_equal(part[i].result.u_cmd, full[j].result.u_cmd)
    assert alone[0].metrics == full[13].metrics
    np.testing.assert_array_equal(alone[0].result.xc, full[13].result.xc)


def test_a_run_replays_alone_with_its_noise_seed():
    """The replay contract: the row's kernel and its own seed (a SeedSequence of the batch's spawn) give the same
    bits; keep_results does not change the metrics."""
    robots, x0s = batch_inputs(20, seed=5)
    seeds = np.random.SeedSequence(7).spawn(20)
    kw = dict(noise_std=(1e-3, 1e-2), u_max=3.0)
    batch = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 3.0, seed=seeds, **kw)
    assert batch.options["kernel"] == "soa"
    for j in (0, 17):
        again = oa.simulate_batch([robots[j]], oa.paper_controller(), REF, x0s[j], 3.0, seed=[seeds[j]],
                                  kernel=batch[j].kernel, **kw)
        assert again[0].metrics == batch[j].metrics
        kept = oa.simulate_batch([robots[j]], oa.paper_controller(), REF, x0s[j], 3.0, seed=[seeds[j]],
                                 kernel=batch[j].kernel, keep_results=True, **kw)
        assert kept[0].metrics == batch[j].metrics and kept[0].result.t[-1] == 3.0


@pytest.mark.parametrize("u_max", [None, 2.5])
def test_kernel_metrics_are_compute_metrics(u_max):
    """The metrics accumulated in the SoA loop equal compute_metrics on the recorded series (the final window,
    settling, the energy trapezoid, total variation, the applied voltage), for runs that settle, lose track and
    diverge, up to summation order (1e-12)."""
    robots, x0s = batch_inputs(3, seed=1)
    ctrls = [oa.paper_controller()] * 3
    cases = [(robots, ctrls, x0s, 15.0, "proposed")]
    pure = oa.PureAdaptiveLinearizing(robots[0].geometry, oa.paper_gains())
    cases.append((robots[:2], [pure, pure], x0s[:2], 15.0, "pure"))
    statuses = set()
    for rs, cs, xs, tf, _ in cases:
        batch = oa.simulate_batch(rs, cs, REF, xs, tf, u_max=u_max, kernel="soa", keep_results=True,
                                  limits=DivergenceLimits(voltage=1e3))
        for run in batch.runs:
            statuses.add(run.status)
            a, b = run.metrics.as_dict(), run.result.metrics().as_dict()
            for key in a:
                if isinstance(b[key], float | tuple):
                    np.testing.assert_allclose(a[key], b[key], rtol=1e-12, err_msg=key)
                else:
                    assert a[key] == b[key], key
            if run.status == "ok":
                assert run.metrics.settling_time is not None  # the settling branch is exercised
    assert {"ok", "diverged"} <= statuses or {"ok", "lost_track"} <= statuses


def test_fastmath_build_agrees_with_the_ieee_build_over_long_runs():
    """60 s of Section IV on random robots: the boundary layer keeps the loop smooth, so the two builds stay
    together (measured: metrics agree to ~1e-9) and agree by metrics far inside 1e-6; settling within a step."""
    robots, x0s = batch_inputs(4, seed=2)
    a = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 60.0, kernel="soa_fast")
    b = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 60.0, kernel="soa")
    c = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 60.0, kernel="scalar")
    for ra, rb, rc in zip(a.runs, b.runs, c.runs, strict=True):
        assert ra.status == rb.status == rc.status == "ok"
        assert (ra.kernel, rb.kernel, rc.kernel) == ("soa_fast", "soa", "scalar")
        for other in (rb, rc):
            da, do = ra.metrics.as_dict(), other.metrics.as_dict()
            for key in ("rms_error", "max_error", "final_error", "control_energy", "max_abs_voltage",
                        "total_variation"):
                np.testing.assert_allclose(da[key], do[key], rtol=1e-6, err_msg=key)
            assert da["settling_time"] == pytest.approx(do["settling_time"], abs=0.011)


REFERENCES = [oa.Circle(radius=0.3, omega=-0.5, center=(1.0, -2.0), phase=0.4, heading=0.2),
              oa.RotatingCircle(heading_rate=0.3), oa.FigureEight(amplitude=0.8, omega=0.3),
              oa.QuinticMove(t0=0.5, duration=6.0), oa.WaypointSpline(times=(0.0, 1.0, 2.5),
                                                                    waypoints=((0, 0, 0), (0.5, 0.2, 0.3),
                                                                               (0.4, 0.6, -0.2)))]


@pytest.mark.parametrize("reference", REFERENCES, ids=lambda r: type(r).__name__)
def test_every_reference_agrees_with_the_scalar_kernel(reference):
    """3 s from 2 cm off the reference's start: the loop stays smooth (measured: metrics agree to ~1e-15), so
    1e-9 leaves room for round-off growth. (An aggressive move that drives the law into chattering, e.g. the
    quintic in 2 s at 600 V, parts the two kernels at round-off like any chattering loop.)"""
    robots, _ = batch_inputs(3, seed=4)
    p, v, _ = reference(0.0)
    x0 = np.concatenate([p + 0.02, v])
    a = oa.simulate_batch(robots, oa.paper_controller(), reference, x0, 3.0)
    b = oa.simulate_batch(robots, oa.paper_controller(), reference, x0, 3.0, kernel="scalar")
    for ra, rb in zip(a.runs, b.runs, strict=True):
        assert ra.kernel == "soa" and ra.status == rb.status == "ok"
        np.testing.assert_allclose(ra.metrics.rms_error, rb.metrics.rms_error, rtol=1e-9)
        np.testing.assert_allclose(ra.metrics.control_energy, rb.metrics.control_energy, rtol=1e-9)


def test_every_controller_kind_agrees_with_the_scalar_kernel():
    """The oracle and the certainty-equivalence law (its a_min projection acting) over 4 s, by metrics; the pure
    adaptive law, violently unstable near its singular set at 1 kHz, over its first 30 ms (as in
    tests/test_fast_equivalence), where round-off has not yet grown."""
    robots, x0s = batch_inputs(3, seed=6)
    g = oa.paper_gains(a_hat0=np.full(3, 0.02))
    ce = oa.CertaintyEquivalenceAdaptive(robots[0].geometry, g, a_min=0.015)
    cases = [([oa.ComputedTorqueOracle(r, Lam=np.full(3, 2.0), k_s=2.0) for r in robots], 4.0),
             ([ce] * 3, 4.0), ([oa.PureAdaptiveLinearizing(robots[0].geometry, oa.paper_gains())] * 3, 0.03)]
    for ctrls, tf in cases:
        a = oa.simulate_batch(robots, ctrls, REF, x0s, tf, output_dt=0.001 if tf < 1 else 0.01)
        b = oa.simulate_batch(robots, ctrls, REF, x0s, tf, output_dt=0.001 if tf < 1 else 0.01, kernel="scalar")
        for ra, rb in zip(a.runs, b.runs, strict=True):
            assert ra.kernel == "soa" and ra.status == rb.status
            np.testing.assert_allclose(ra.metrics.rms_error, rb.metrics.rms_error, rtol=1e-9)
            np.testing.assert_allclose(ra.metrics.total_variation, rb.metrics.total_variation, rtol=1e-8)
    kept = oa.simulate_batch(robots[:1], [ce], REF, x0s[:1], 4.0, kernel="soa", keep_results=True)
    assert np.min(kept[0].result.a_hat) == 0.015  # the projection held a_hat at a_min


@pytest.mark.parametrize("vfilter", [{"kind": "lowpass", "cutoff": 50.0}, {"kind": "alpha_beta", "cutoff": 30.0}])
def test_robust_options_filter_and_metrics_grid_agree_with_the_scalar_kernel(vfilter):
    """The robust preset, a dead-zone law and the paper's law in one batch (mixed options in one block), with
    measurement noise, a velocity filter, saturation and metrics on every sample (metrics_dt): equal to the
    scalar kernel by metrics (1e-9; noise is drawn identically, so the runs stay together) and by status."""
    robots, x0s = batch_inputs(3, seed=8)
    ctrls = [oa.robust_controller(), oa.paper_controller(), oa.SingularityFreeAdaptive(
        robots[2].geometry, oa.paper_gains(), deadzone=True, sigma=0.3)]
    kw = dict(noise_std=(1e-3, 1e-2), seed=[11, 12, 13], u_max=4.0, velocity_filter=vfilter, metrics_dt=1e-3)
    a = oa.simulate_batch(robots, ctrls, REF, x0s, 3.0, **kw)
    b = oa.simulate_batch(robots, ctrls, REF, x0s, 3.0, kernel="scalar", **kw)
    for ra, rb in zip(a.runs, b.runs, strict=True):
        assert ra.kernel == "soa" and ra.status == rb.status
        da, db = ra.metrics.as_dict(), rb.metrics.as_dict()
        for key in ("rms_error", "max_error", "control_energy", "total_variation", "tv_per_second",
                    "saturation_fraction", "final_error"):
            np.testing.assert_allclose(da[key], db[key], rtol=1e-9, err_msg=key)
    assert 0.0 < a[0].metrics.saturation_fraction < 1.0  # saturation was active, and counted


def test_soa_agrees_with_the_numpy_reference():
    robot, ctrl = oa.paper_robot(), oa.paper_controller()
    batch = oa.simulate_batch([robot], ctrl, REF, X0, 1.0, kernel="soa", keep_results=True, u_max=3.0)
    ref = oa.simulate(robot, ctrl, REF, X0, 1.0, mode="sampled", backend="numpy", u_max=3.0)
    res = batch[0].result
    close(res.x, ref.x, 1e-8)  # as tests/test_fast_equivalence's short runs: round-off growth over 1 s
    close(res.xc, ref.xc, 1e-8)
    close(res.u_cmd, ref.u_cmd, 1e-6)


def test_auto_choice_and_bad_kernels():
    robot = oa.paper_robot()
    sf, ctrl_pid = oa.paper_controller(), oa.InverseKinematicsPID(robot.geometry)
    assert oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2)[0].kernel == "soa"
    assert oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2, keep_results=True)[0].kernel == "scalar"
    assert oa.simulate_batch(robot, ctrl_pid, REF, X0, 0.1, n_runs=2)[0].kernel == "scalar"
    big = DivergenceLimits(state=1e7)
    assert oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2, limits=big)[0].kernel == "scalar"
    with pytest.raises(ValueError, match="kernel = 'fast'"):
        oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2, kernel="fast")
    with pytest.raises(ValueError, match="laws with a lane form, and pid declares none"):
        oa.simulate_batch(robot, ctrl_pid, REF, X0, 0.1, n_runs=2, kernel="soa")
    with pytest.raises(ValueError, match="sampled mode only"):
        oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2, mode="continuous", kernel="soa")
    with pytest.raises(ValueError, match="range of the SoA kernel's sin/cos"):
        oa.simulate_batch(robot, sf, REF, X0, 0.1, n_runs=2, limits=big, kernel="soa_fast")


def _batch_in_child(conn, robots, x0s):
    res = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 0.5)
    conn.send([r.metrics for r in res.runs])
    conn.close()


def test_the_kept_threads_serve_later_calls_and_a_forked_child():
    """run() keeps its block threads between calls (starting them was a tenth of a small batch). The same pool
    serves the next call with the same bits; a forked child, which has none of the parent's threads, makes its
    own instead of waiting forever on the parent's."""
    import multiprocessing

    import numba

    if numba.get_num_threads() < 2:
        pytest.skip("one thread: the blocks run in the calling thread")
    robots, x0s = batch_inputs(40, seed=9)  # three blocks: both threads get work
    first = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 0.5)
    pool = threads.thread_pool()
    small = oa.simulate_batch(robots[:16], oa.paper_controller(), REF, x0s[:16], 0.5)  # one block: one thread
    again = oa.simulate_batch(robots, oa.paper_controller(), REF, x0s, 0.5)
    assert threads.thread_pool() is pool and [r.metrics for r in again.runs] == [r.metrics for r in first.runs]
    assert [r.metrics for r in small.runs] == [r.metrics for r in first.runs[:16]]
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_batch_in_child, args=(child, robots, x0s))
    proc.start()
    try:
        assert parent.poll(120), "the forked child's batch never finished (it waited on the parent's threads)"
        assert parent.recv() == [r.metrics for r in first.runs]
    finally:
        proc.join(5)
        if proc.is_alive():
            proc.kill()


def test_callers_in_several_threads_with_other_thread_counts_share_the_kept_threads():
    """Two Python threads run batches at once, with 3 Numba threads: a big batch uses three block threads, a small
    one two. Neither shuts the pool down under the other (each call submits only as many blocks as it uses)."""
    import subprocess
    import sys

    code = """
import threading, numpy as np, omniadapt as oa
ref, ctrl, robot = oa.paper_reference(), oa.paper_controller(), oa.paper_robot()
x0 = np.asarray(oa.PAPER_INITIAL_STATE, float)
def go(n, t_final, out):
    try:
        oa.simulate_batch(robot, ctrl, ref, np.tile(x0, (n, 1)), t_final, n_runs=n, kernel="soa")
        out.append("ok")
    except Exception as exc:
        out.append(repr(exc))
out = []
go(32, 0.1, out)
big = threading.Thread(target=go, args=(256, 20.0, out))
big.start()
for _ in range(5):
    go(32, 0.2, out)
big.join()
print(out)
"""
    env = {**os.environ, "NUMBA_NUM_THREADS": "3"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(["ok"] * 7), done.stdout
