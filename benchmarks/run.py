"""Benchmarks of omniadapt: one command, one process, medians over repeats, written to benchmarks/RESULTS.md.

    python benchmarks/run.py            # full (about 5 minutes: the NumPy reference paths are slow)
    python benchmarks/run.py --quick    # fewer repeats, reference paths on a 6 s horizon instead of 60 s
    python benchmarks/run.py --soa-only # only the batch kernels side by side and the SoA stage profile (prints)

Speed is measured here, never in tests. The machine is shared and noisy: every number is a median over
repeats, and each ratio compares two measurements taken in this same process.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import omniadapt
from omniadapt import PAPER_INITIAL_STATE, paper_reference, paper_robot, simulate, simulate_batch
from omniadapt.cli.reproduce import section4_controllers
from omniadapt.fast import ControllerStep, loops
from omniadapt.model import forward_dynamics
from omniadapt.plants import AnalyticPlant
from omniadapt.simulation.backends.numba import plan

HERE = Path(__file__).resolve().parent
HORIZON = 60.0


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def python_control_runs(robot, ctrl, horizon):
    """The same closed loop through python-control: continuous nlsys, and a discrete-time nlsys at 1 kHz whose
    update is the sampled mode's rule (ZOH, RK4 plant step, forward-Euler controller states)."""
    import control as ct

    ref = paper_reference()
    nz = 6 + ctrl.n_states
    z0 = np.concatenate([PAPER_INITIAL_STATE, ctrl.initial_state()])
    grid = np.arange(int(round(horizon / 0.01)) + 1) * 0.01

    def rhs(t, z, u, params):
        x, xc = z[:6], z[6:]
        r = ref(t)
        sig = ctrl.evaluate(t, x, xc, r)
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], sig.u, robot), sig.dxc])

    cont = ct.nlsys(rhs, None, inputs=0, states=nz, outputs=nz, name="closed_loop")

    def continuous():
        ct.input_output_response(cont, grid, 0.0, z0, solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10))

    Ts = 1e-3

    def step(t, z, u, params):
        x, xc = z[:6], z[6:]
        r = ref(t)
        v = ctrl.output(t, x, xc, r)
        f = lambda y: np.concatenate([y[3:], forward_dynamics(y[:3], y[3:], v, robot)])
        k1 = f(x)
        k2 = f(x + 0.5 * Ts * k1)
        k3 = f(x + 0.5 * Ts * k2)
        k4 = f(x + Ts * k3)
        return np.concatenate([x + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4), xc + Ts * ctrl.state_derivative(t, x, xc, r)])

    disc = ct.nlsys(step, None, inputs=0, states=nz, outputs=nz, dt=Ts, name="sampled_loop")
    tgrid = np.arange(int(round(horizon / Ts)) + 1) * Ts

    def sampled():
        ct.input_output_response(disc, tgrid, 0.0, z0)

    return continuous, sampled


def solve_ivp_runs(robot, ctrl, horizon):
    """Plain solve_ivp on the same closed loop: NumPy right-hand side (RK45), and the compiled right-hand side
    of the fast path called from solve_ivp (RK45 and LSODA)."""
    ref = paper_reference()
    z0 = np.concatenate([PAPER_INITIAL_STATE, ctrl.initial_state()])
    grid = np.arange(int(round(horizon / 0.01)) + 1) * 0.01

    def rhs(t, z):
        x, xc = z[:6], z[6:]
        r = ref(t)
        sig = ctrl.evaluate(t, x, xc, r)
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], sig.u, robot), sig.dxc])

    fp, _ = plan(AnalyticPlant(robot), ctrl, ref, "continuous")
    closed_rhs = _closed_rhs_for(fp)
    bufs = [np.empty(9), np.empty(3), np.empty(3), np.empty(10), np.zeros(18), np.zeros(64)]

    def rhs_compiled(t, z):
        out = np.empty_like(z)
        closed_rhs(fp.ckind, fp.C, fp.rkind, fp.R, t, z, len(z) - 6, -1.0, 1e6, 1e6, out, *bufs)
        return out

    def numpy_rk45():
        solve_ivp(rhs, (0, horizon), z0, method="RK45", rtol=1e-8, atol=1e-10, t_eval=grid)

    def compiled(method):
        return lambda: solve_ivp(rhs_compiled, (0, horizon), z0, method=method, rtol=1e-8, atol=1e-10, t_eval=grid)

    return numpy_rk45, compiled("RK45"), compiled("LSODA")


def mujoco_section4(reps: int) -> dict | None:
    """The 60-s Section IV run (proposed law, sampled at 1 kHz) on MujocoPlant: median wall and CPU seconds over
    ``reps`` runs, MuJoCo's share (its steps alone), and the same run through the NumPy reference loop (one run).
    None without the mujoco package."""
    try:
        from omniadapt.plants.mujoco import MujocoPlant
    except ImportError:
        return None
    robot = paper_robot()
    plant, ctrl, ref = MujocoPlant(robot), section4_controllers(robot)["proposed"], paper_reference()

    def run(backend="auto"):
        return simulate(plant, ctrl, ref, PAPER_INITIAL_STATE, HORIZON, mode="sampled", backend=backend)

    walls, cpus = [], []
    res = run()  # warm-up: compiles the controller kernel if the cache is cold
    for _ in range(reps):
        w, c = time.perf_counter(), time.process_time()
        res = run()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    import mujoco

    data = plant.start(PAPER_INITIAL_STATE).data
    c = time.process_time()
    mujoco.mj_step(plant.model, data, nstep=int(HORIZON / plant.timestep))
    physics = time.process_time() - c
    c = time.process_time()
    run("numpy")
    numpy_cpu = time.process_time() - c
    return {"wall": statistics.median(walls), "cpu": statistics.median(cpus), "physics_cpu": physics,
            "numpy_cpu": numpy_cpu, "final_error": res.metrics().final_error, "backend": res.backend}


def mujoco_rows(m: dict | None) -> list[str]:
    """The MuJoCo section of RESULTS.md."""
    if m is None:
        return ["## Section IV on MujocoPlant", "", "Not measured: the mujoco package is not installed.", ""]
    return [
        "## Section IV on MujocoPlant (60 s, proposed law sampled at 1 kHz, 20 rollers per wheel, mu = 1)", "",
        "| path | wall [s] | CPU [s] |", "|---|---|---|",
        f"| simulate, controller on its compiled kernel, plant stepped from Python (median) | {m['wall']:.2f} | "
        f"{m['cpu']:.2f} |",
        f"| of which MuJoCo's 60,000 steps alone | - | {m['physics_cpu']:.2f} |",
        f"| simulate(backend='numpy'), the NumPy reference loop (one run) | - | {m['numpy_cpu']:.2f} |", "",
        f"Final error {m['final_error']:.2g} (the analytic plant's, same mode: see the Section IV table). Wall time "
        "on a shared machine exceeds CPU time when other jobs run.", ""]


C_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "oa_controller.h"

/* argv: rows file (float64 rows x[6], ref[9]), rows, passes, repeats. Prints ns per oa_output + oa_update,
 * one line per repeat: each pass replays the recorded run from oa_init, as the controller ran it. The clock is
 * this process's CPU time: on a shared machine, wall time would count the other processes' turns too. */
int main(int argc, char **argv)
{
    static double rows[20000][15];
    oa_params p;
    oa_state s;
    double u[3];
    volatile double sink = 0.0;
    long n, passes, k, pass;
    int reps, r;
    FILE *f;
    if (argc != 5) return 2;
    n = atol(argv[2]);
    passes = atol(argv[3]);
    reps = atoi(argv[4]);
    if (n < 1 || n > 20000 || !(f = fopen(argv[1], "rb"))) return 2;
    if (fread(rows, sizeof(double) * 15, (size_t)n, f) != (size_t)n) return 2;
    fclose(f);
    oa_default_params(&p);
    for (r = 0; r < reps; ++r) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
        for (pass = 0; pass < passes; ++pass) {
            oa_init(&p, &s);
            for (k = 0; k < n; ++k) {
                oa_output(&p, &s, k * 1e-3, rows[k], rows[k] + 6, u);
                sink += u[0];
                oa_update(&p, &s, k * 1e-3, rows[k], rows[k] + 6, 1e-3);
            }
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
        printf("%.3f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)(n * passes));
    }
    return sink == sink ? 0 : 1;
}
"""


def c_controller_step(ctrl, reps: int) -> tuple[float, str] | None:
    """Median ns per oa_output + oa_update of the exported C, in a compiled harness (tight loop, no Python)
    replaying the first second of the sampled Section IV run; None (and why) when there is no C compiler."""
    from omniadapt.export import export_c
    from omniadapt.export.build import compile_c, find_compiler

    cc = find_compiler()
    if cc is None:
        return None
    res = simulate(paper_robot(), ctrl, paper_reference(), PAPER_INITIAL_STATE, 1.0, mode="sampled", output_dt=1e-3)
    rows = np.hstack([res.x, res.xi_d, res.xi_d_dot, res.xi_d_ddot])[:1000]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        export_c(ctrl, d)
        (d / "harness.c").write_text(C_HARNESS)
        np.ascontiguousarray(rows, dtype=np.float64).tofile(d / "rows.bin")
        exe = compile_c([d / "harness.c", d / "oa_controller.c"], d / "harness", flags=("-O2",))
        out = subprocess.run([str(exe), str(d / "rows.bin"), str(len(rows)), "1000", str(reps)], check=True,
                             capture_output=True, text=True).stdout
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return statistics.median(float(v) for v in out.split()), f"{version}, -O2, separate compilation units"


def controller_step_section(ctrl, ref, reps: int) -> tuple[list[str], float]:
    """The controller-step table (ControllerStep from Python, the NumPy reference, the exported C in a compiled
    loop) and the ControllerStep.run() time [s] for the targets."""
    step = ControllerStep(ctrl)
    step.xc[:] = step.initial_state
    step.x[:] = PAPER_INITIAL_STATE
    step.ref[:] = np.concatenate(ref(0.0))
    run = step.run
    n_calls = 200_000

    def calls():
        for _ in range(n_calls):
            run()

    t_step = median_time(calls, reps) / n_calls
    xs, xcs, r9 = PAPER_INITIAL_STATE.copy(), step.initial_state.copy(), np.concatenate(ref(0.0))

    def calls_copy():
        for _ in range(n_calls // 4):
            step(0.0, xs, xcs, r9)

    t_step_copy = median_time(calls_copy, reps) / (n_calls // 4)
    x_ref = ref(0.0)

    def numpy_calls():
        for _ in range(2000):
            ctrl.evaluate(0.0, xs, xcs, x_ref)

    t_numpy = median_time(numpy_calls, reps) / 2000
    c_step = c_controller_step(ctrl, reps)
    c_robust = c_controller_step(omniadapt.robust_controller(), reps) if c_step is not None else None
    lines = ["## Controller step (proposed law: u and the update laws)", "",
             "| call | time [us] |", "|---|---|",
             f"| `ControllerStep.run()` on its buffer, from Python (u and dxc in one call) | {t_step * 1e6:.2f} |",
             f"| `ControllerStep(t, x, xc, ref)` (copies in and out) | {t_step_copy * 1e6:.2f} |",
             f"| NumPy reference `evaluate` (u, dxc and diagnostics at once) | {t_numpy * 1e6:.1f} |"]
    if c_step is None:
        lines.append("| exported C `oa_output` + `oa_update` | not measured: no C compiler |")
    else:
        ns, how = c_step
        lines.append(f"| exported C `oa_output` + `oa_update`, compiled loop ({how}; process CPU time) | "
                     f"{ns / 1e3:.3f} |")
        lines.append(f"| the same for `robust_controller()` (boxes, leakage: the robust options' rates and clip) | "
                     f"{c_robust[0] / 1e3:.3f} |")
    lines += ["", "The C row replays the first second of the sampled Section IV run (1,000 recorded measurements, "
              "from `oa_init`) 1,000 times per repeat, with no Python in the loop; `oa_output` and `oa_update` "
              "each evaluate the law, so the pair does the work of two `ControllerStep.run()` calls.", ""]
    return lines, t_step


def _batch_robots(n_runs: int, seed: int = 0) -> list:
    robot = paper_robot()
    rng = np.random.default_rng(seed)
    return [replace(robot, physics=replace(robot.physics, m=robot.physics.m * rng.uniform(0.7, 1.3),
                                           d=rng.uniform(0.0, 0.3))) for _ in range(n_runs)]


def batch_kernels(n_runs: int, reps: int, kernels=("scalar", "soa", "soa_fast")) -> dict[str, float]:
    """runs/s of 100-s runs at 1 kHz (proposed law, random true robots) per batch kernel: each repeat runs every
    kernel once, in turn, so that the machine's load falls on all of them alike; medians over the repeats."""
    robots, ctrl = _batch_robots(n_runs), section4_controllers(paper_robot())["proposed"]
    run = lambda kern, m=n_runs: simulate_batch(robots[:m], ctrl, paper_reference(), PAPER_INITIAL_STATE, 100.0,
                                                kernel=kern)
    for kern in kernels:  # compile (or load the cache) outside the timing
        simulate_batch(robots[:2], ctrl, paper_reference(), PAPER_INITIAL_STATE, 0.1, kernel=kern)
    times: dict[str, list[float]] = {kern: [] for kern in kernels}
    for _ in range(reps):
        for kern in kernels:
            times[kern].append(once(lambda k=kern: run(k)))
    return {kern: n_runs / statistics.median(t) for kern, t in times.items()}


def _closed_rhs_for(fp):
    """The continuous loop's right-hand side for fp's families, callable from Python (for solve_ivp)."""
    from numba import njit

    cf, rf = fp.law.family, fp.ref.family
    P = fp.P

    @njit(error_model="numpy")
    def closed_rhs(ckind, C, rkind, R, t, z, nc, u_max, lim_state, lim_volt, out, ref, u, us, dxc, diag, w):
        return loops._closed_rhs(cf, rf, P, ckind, C, rkind, R, t, z, nc, u.shape[0], u_max, lim_state, lim_volt,
                                 out, ref, u, us, dxc, diag, w)

    return closed_rhs


def soa_stage_profile(fast: bool, reps: int = 7, n_calls: int = 20_000) -> list[tuple[str, float]]:
    """CPU time per run and sample of each stage of the SoA kernel (one build, proposed law), from one block of
    L lanes called n_calls times in a compiled loop; the minimum over reps (the machine is shared)."""
    from numba import njit

    from omniadapt.controllers import adaptive_kernels as ak
    from omniadapt.fast import dispatch, soa
    from omniadapt.fast.encode import robot_params
    from omniadapt.fast.registry import controller_kernel, reference_kernel
    from omniadapt.fast.soa_layout import RMEAS, ROK, RX, RXC, L

    mod = soa.step_module(fast)
    flags = dict(error_model="numpy", fastmath=mod.FASTMATH)
    ctrl = section4_controllers(paper_robot())["proposed"]
    kern = controller_kernel(ctrl)[0]
    P = np.array([robot_params(r) for r in _batch_robots(L)])
    C = np.tile(kern.encode(ctrl), (L, 1))
    X = np.tile(PAPER_INITIAL_STATE, (L, 1)) + 0.05 * np.random.default_rng(1).normal(size=(L, 6))
    Bs = soa.blocks(1)  # 64-byte aligned, as the kernel's
    soa.pack(Bs, P, soa.plant_derived(P), C, soa.derived(kern, C), X, np.tile(ctrl.initial_state(), (L, 1)),
             np.ones(L), np.arange(L).reshape(1, L))
    B0 = Bs[0]
    B0[RMEAS * L:(RMEAS + 6) * L] = B0[RX * L:(RX + 6) * L]
    r = np.concatenate(paper_reference()(0.3))
    name = dispatch.family([kern.spec])
    sf_L, rk4_L, rows_L, commit_L = mod.controller_stage(name, False), mod.rk4_L, mod.rows_L, mod.commit_L
    tracking, gamma_theta, lane_sf, heading_trig = (ak.tracking_lane, ak._gamma_theta, ak.singularity_free_lane,
                                                    mod._heading_trig)

    @njit(**flags)
    def p_tracking(B, n, r):
        acc = 0.0
        for _ in range(n):
            heading_trig(B, L, RMEAS + 2)  # sin, cos of the measured heading, which _tracking reads
            for j in range(L):
                out = tracking(B, j, ak.CLAM, RXC, ak.CL, ak.CCA, ak.RIR2, ak.RYS, r[0], r[1], r[2], r[3], r[4], r[5],
                               r[6], r[7], r[8])
                B[ROK * L + j] = out[9] + out[12]  # keep the results live
        return acc

    @njit(**flags)
    def p_law(B, n, r):
        for _ in range(n):
            heading_trig(B, L, RMEAS + 2)
            for j in range(L):
                lane_sf(B, j, False, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])

    @njit(**flags)
    def p_update(B, n):
        for _ in range(n):
            gamma_theta(B, L)

    @njit(**flags)
    def p_controller_stage(B, n, noise, ridx, r):
        k = 0
        for _ in range(n):
            k += sf_L(B, noise, ridx, 0, False, 0, 0.0, 0.0, 1.0, True, False, False, 1e6, 1e6, r[0], r[1], r[2],
                      r[3], r[4], r[5], r[6], r[7], r[8])
        return k

    @njit(**flags)
    def p_plant(B, n):
        for _ in range(n):
            rk4_L(B, True, -1.0, 1e-3, True)

    NAME = name

    @njit(**flags)
    def p_rows_commit(B, n):
        k = 0
        for i in range(n):
            if i % 10 == 0:  # a recorded row every 10th sample, as at output_dt = 0.01 s
                rows_L(B, 0.5, False, True, False, -1.0, 0.01, 90.0, 0.1, 0.2, 0.3)
            k += commit_L(NAME, B, 0.0, 1e-3, 1e6)
        return k

    ref_tab = np.empty((100_001, 9))
    circle = reference_kernel(paper_reference())[0]
    R = np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    noise, ridx = np.zeros((1, 0, 6)), np.arange(L)
    cases = [("tracking and regressor Y theta_hat, Y^T S: (21)-(24)", lambda B: p_tracking(B, n_calls, r)),
             ("... with the control law (27)-(29) and a_hat_dot (30)", lambda B: p_law(B, n_calls, r)),
             ("update law theta_hat_dot = Gamma_theta Y^T S (30)", lambda B: p_update(B, n_calls)),
             ("controller stage: measurement, the two above, divergence test", lambda B: p_controller_stage(
                 B, n_calls, noise, ridx, r)),
             ("plant: one RK4 step, four right-hand sides of (20)", lambda B: p_plant(B, n_calls)),
             ("metrics row (every 10th sample), Euler step of xc, state checks, commit",
              lambda B: p_rows_commit(B, n_calls))]
    out = []
    for label, fn in cases:
        B = B0.copy()
        fn(B)  # compile
        best = min(_cpu(lambda fn=fn: fn(B0.copy())) for _ in range(reps))
        out.append((label, best / n_calls / L))
    soa.reference_table(circle, R, 1e-3, 0, 100_001, ref_tab)
    best = min(_cpu(lambda: soa.reference_table(circle, R, 1e-3, 0, 100_001, ref_tab)) for _ in range(reps))
    out.append(("reference, tabulated once per batch (per run of a 256-run batch)", best / 100_001 / 256))
    return out


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def soa_section(quick: bool) -> tuple[list[str], dict[str, float]]:
    """The batch kernels side by side in this process, the same in a fresh process with AVX-512 off (what the
    SoA stages' 512-bit vectors are worth), and the SoA stage profile."""
    reps = 3 if quick else 5
    n_runs = 64 if quick else 256
    load0 = os.getloadavg()
    rates = batch_kernels(n_runs, reps)
    load1 = os.getloadavg()
    narrow = _narrow_vector_rates(max(32, n_runs // 4), reps)
    prof = {fast: soa_stage_profile(fast) for fast in (False, True)}
    import numba

    lines = ["## Batch kernels side by side: 100-s runs at 1 kHz, proposed law, random true robots", "",
             f"{n_runs} runs, {numba.config.NUMBA_NUM_THREADS} threads, metrics only (output every 0.01 s); "
             f"medians of {reps} repeats, the kernels taking turns within each repeat. Load average "
             f"{load0[0]:.1f} before, {load1[0]:.1f} after (the machine is shared: ratios are the robust numbers).",
             "", "| kernel | runs/s | / scalar |", "|---|---|---|"]
    names = {"scalar": "scalar (one run per thread, libm)",
             "soa": "SoA, 16 lanes, IEEE (the default; bit-identical to its scalar twin)",
             "soa_fast": "SoA, 16 lanes, fastmath"}
    if narrow is not None:
        names["soa"] += ", 512-bit vectors"
        names["soa_fast"] += ", 512-bit vectors"
    for kern, rate in rates.items():
        lines.append(f"| {names[kern]} | {rate:.0f} | {rate / rates['scalar']:.2f}x |")
    if narrow is not None:
        for kern in ("soa", "soa_fast"):
            lines.append(f"| {names[kern].replace('512', '256')} (AVX-512 off: NUMBA_CPU_FEATURES=host,-avx512f; fresh "
                         f"process, {max(32, n_runs // 4)} runs) | {narrow[kern]:.0f} | "
                         f"{narrow[kern] / narrow['scalar']:.2f}x |")
    lines += ["", "SoA stage profile (proposed law; CPU time per run and sample, minimum of 7 repeats):", "",
              "| stage | IEEE [ns] | fastmath [ns] |", "|---|---|---|"]
    lines += [f"| {label} | {t * 1e9:.1f} | {tf * 1e9:.1f} |"
              for (label, t), (_, tf) in zip(prof[False], prof[True], strict=True)]
    keep = ("controller stage", "plant", "metrics", "reference")
    tot = {f: sum(t for label, t in prof[f] if label.startswith(keep)) for f in (False, True)}
    lines += [f"| per run and sample (controller stage + plant + metrics/commit + reference) | "
              f"{tot[False] * 1e9:.1f} | {tot[True] * 1e9:.1f} |", ""]
    return lines, {**rates, **({"soa_256": narrow["soa"], "soa_fast_256": narrow["soa_fast"]} if narrow else {})}


def _narrow_vector_rates(n_runs: int, reps: int) -> dict[str, float] | None:
    """batch_kernels in a fresh process without AVX-512 (ymm registers at most): NUMBA_CPU_FEATURES is read once
    per process, and the cache keys on it, so this needs its own process (and compiles there)."""
    from omniadapt.fast.soa import narrow_vector_features

    feats = narrow_vector_features()
    if feats is None:
        return None
    code = (f"import sys, json; sys.path.insert(0, {str(HERE)!r}); import run; "
            f"print(json.dumps(run.batch_kernels({n_runs}, {reps}, ('scalar', 'soa', 'soa_fast'))))")
    env = dict(os.environ, NUMBA_CPU_FEATURES=feats)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    import json

    return json.loads(out.stdout.strip().splitlines()[-1])


def fresh_process_seconds(code: str, env=None) -> float:
    """Wall time of a fresh interpreter running ``code`` (import + work), as a subprocess."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=env, capture_output=True)
    return time.perf_counter() - t0


CAMPAIGN_T_FINAL = 20.0  # s, at 1 kHz: the campaign-overhead rows' runs


def campaign_overhead(reps: int, n_draws: int = 128, t_final: float = CAMPAIGN_T_FINAL) -> dict:
    """The same runs through ``run_campaign`` (sampling, chunks, SQLite commits, progress bookkeeping; no report,
    no series) and through one ``simulate_batch`` call per controller with the robots and controllers built
    beforehand, interleaved ``reps`` times. Returns the median times, ``overhead`` (the median of campaign/batch
    - 1 over adjacent pairs, which a change in the shared machine's load disturbs least) and ``outside`` (the
    campaign's time outside its simulate_batch calls over the time inside them, from the same runs: immune to
    the load, but blind to what smaller batches cost the kernel)."""
    from omniadapt.campaign import chunk as campaign_chunk
    from omniadapt.campaign import parse_campaign, run_campaign
    from omniadapt.campaign.build import RunBuilder

    spec = {"controllers": ["proposed", "oracle"], "runs": n_draws, "seed": 1, "save_series": "none",
            "simulation": {"t_final": t_final, "mode": "sampled", "sample_time": 1e-3},
            "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                          "d": {"dist": "uniform", "low": 0.0, "high": 0.3},
                          "phi": {"dist": "uniform", "low": -3.14, "high": 3.14},
                          "a": {"dist": "loguniform", "low": [0.04, 0.08, 0.12], "high": [0.16, 0.32, 0.48]}}}
    campaign = parse_campaign(spec)
    builder = RunBuilder(campaign)
    design = campaign.design()
    params = campaign.draw_params(range(campaign.runs), design)  # the values the campaign's runs get
    groups = [[builder.build(params[d], ctrl, 0) for d in range(campaign.runs)]
              for ctrl in campaign.controllers]
    inside = [0.0]

    def timed_batch(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return simulate_batch(*args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t0

    def batch():
        for specs in groups:
            simulate_batch([s.robot for s in specs], [s.controller for s in specs], specs[0].reference,
                           np.array([s.x0 for s in specs]), t_final, chunk=len(specs), **specs[0].options)

    scratch = tempfile.TemporaryDirectory()
    outs = iter(range(10**6))

    def through_campaign():  # into a fresh folder; deleting it is not the campaign's work, so it is not timed
        run_campaign(campaign, Path(scratch.name) / f"c{next(outs)}", progress=False).close()

    campaign_chunk.simulate_batch = timed_batch
    try:
        batch()  # warm-up: compilation, caches
        through_campaign()
        t_b, t_c, outside, outside_s = [], [], [], []
        for i in range(reps):  # interleaved, each pair in turn order (ABBA): a drifting load hits both alike
            if i % 2:
                t_b.append(once(batch))
            inside[0] = 0.0
            t_c.append(once(through_campaign))
            outside.append((t_c[-1] - inside[0]) / inside[0])
            outside_s.append(t_c[-1] - inside[0])
            if not i % 2:
                t_b.append(once(batch))
    finally:
        campaign_chunk.simulate_batch = simulate_batch
        scratch.cleanup()
    pairs = [c / b - 1.0 for c, b in zip(t_c, t_b, strict=True)]
    return {"campaign": statistics.median(t_c), "batch": statistics.median(t_b), "runs": campaign.n_runs,
            "overhead": statistics.median(pairs), "overhead_quartiles": _quartiles(pairs), "reps": reps,
            "outside": statistics.median(outside), "outside_quartiles": _quartiles(outside),
            "outside_seconds": statistics.median(outside_s)}


def _quartiles(values: list[float]) -> tuple[float, float]:
    q = statistics.quantiles(values, n=4, method="inclusive")
    return q[0], q[2]


CAMPAIGN_DRAWS = (128, 1024, 4096)  # a small campaign (its fixed costs show), one of the examples' size, a large one


def campaign_reps(reps: int, n_draws: int) -> int:
    """Pairs per size: a pair takes 0.2 s, 1.3 s and 5 s, and the median of a ratio of two wall times needs many
    pairs on a shared machine (7 pairs left it +-4 % from run to run on 2,048 runs)."""
    return 3 * reps if n_draws <= 128 else 3 * reps // 2 if n_draws <= 1024 else max(4, reps - 1)


def campaign_lines(camps: list[dict]) -> list[str]:
    """The campaign-overhead section: every size, and the fixed and per-run parts of the time outside
    simulate_batch fitted to the smallest and the largest (outside = fixed + runs x per-run)."""
    lines = ["## Campaign overhead: the same runs through run_campaign and through simulate_batch", "",
             "| runs (20-s runs at 1 kHz, 2 controllers, random robots) | simulate_batch s | run_campaign s | "
             "overhead: median of adjacent pairs (quartiles) | time outside simulate_batch / inside (quartiles) |",
             "|---|---|---|---|---|"]
    for c in camps:
        (o1, o3), (i1, i3) = c["overhead_quartiles"], c["outside_quartiles"]
        lines.append(f"| {c['runs']:,} | {c['batch']:.2f} | {c['campaign']:.2f} | {c['overhead']:+.1%} "
                     f"({o1:+.1%} to {o3:+.1%}, {c['reps']} pairs) | {c['outside']:.1%} ({i1:.1%} to {i3:.1%}) |")
    (a, b) = camps[0], camps[-1]
    per_run = (b["outside_seconds"] - a["outside_seconds"]) / (b["runs"] - a["runs"])
    fixed = a["outside_seconds"] - a["runs"] * per_run
    lines += ["", "The campaign's time outside simulate_batch, fitted to the smallest and largest sizes: a fixed "
              f"{fixed * 1e3:.0f} ms per campaign (store creation and close, the design) and {per_run * 1e6:.0f} us "
              f"per run (building the run, its row, the commit), against {b['batch'] / b['runs'] * 1e6:.0f} us per "
              "run of simulate_batch. "
              "The overhead column also holds what the campaign's smaller batch calls cost inside simulate_batch.",
              "", "The target row reads the last column: the sampling, storage, metrics and progress the issue names "
              "are the campaign's work outside simulate_batch, timed within each campaign, so the machine's load "
              "shifts both parts alike. The end-to-end ratio of two wall times is shown beside it: in this run its "
              f"quartiles spanned up to {max(q3 - q1 for q1, q3 in (c['overhead_quartiles'] for c in camps)):.0%} "
              "(of simulate_batch's time), on a shared machine."]
    per_second = b["batch"] / b["runs"] / CAMPAIGN_T_FINAL  # simulate_batch's cost per run and simulated second
    shortest = [(c["runs"], (per_run + fixed / c["runs"]) / (0.1 * per_second)) for c in camps]
    lines += ["", "From the fit, the time outside simulate_batch stays under 10 % of it for runs of at least "
              + ", ".join(f"{t:.0f} s ({n:,} runs)" for n, t in shortest) + " at 1 kHz, on this kernel and machine.",
              ""]
    return lines


SCALING_SPEC = {"controllers": ["proposed", "oracle"], "seed": 1, "save_series": "none",
                "simulation": {"mode": "sampled", "sample_time": 1e-3},
                "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                              "d": {"dist": "uniform", "low": 0.0, "high": 0.3},
                              "phi": {"dist": "uniform", "low": -3.14, "high": 3.14},
                              "a": {"dist": "loguniform", "low": [0.04, 0.08, 0.12], "high": [0.16, 0.32, 0.48]}}}


def _local_cluster(workers: int):
    """A LocalCluster as DaskExecutor(workers=N) makes it (one thread per process, NUMBA_NUM_THREADS=1)."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    from omniadapt.campaign.dask_executor import LOCAL_CONFIG, LocalWorker

    with dask.config.set(LOCAL_CONFIG):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               env={"NUMBA_NUM_THREADS": "1"}, dashboard_address="127.0.0.1:0",
                               silence_logs=logging.ERROR)
    client = Client(cluster, set_as_default=False)
    client.register_plugin(LocalWorker())
    return cluster, client


def _echo_task(job):
    """An empty task with a real chunk's payload and result size: what is left of a task is its overhead."""
    from omniadapt.campaign.executors import error_result

    return error_result(job, "")


DASK_DRAWS = (384, 1536)  # a campaign of under a second of work (fixed costs show) and one four times longer


def dask_scaling(reps: int, sizes=DASK_DRAWS, t_final: float = 20.0) -> dict:
    """Runs/s of one campaign per size in ``sizes`` (draws) through the local executor and through LocalClusters
    of 1 and 2 workers, in this process; the per-run cost, the per-task overhead and the start-up; medians of
    ``reps`` (interleaved, so that the shared machine's load drifts over all three alike). The top-level keys
    are the largest size's; ``sizes`` holds every size's."""
    import logging
    import sqlite3

    from omniadapt.campaign import ChunkJob, parse_campaign, run_campaign
    from omniadapt.campaign.dask_executor import DaskExecutor

    campaigns = {n: parse_campaign({**SCALING_SPEC, "runs": n, "simulation": {**SCALING_SPEC["simulation"],
                                                                              "t_final": t_final}})
                 for n in sizes}
    logging.getLogger("distributed").setLevel(logging.ERROR)  # the in-process schedulers' INFO lines
    load = [os.getloadavg()[0]]
    t0 = time.perf_counter()
    DaskExecutor(workers=2).close()
    startup = time.perf_counter() - t0
    clusters = {w: _local_cluster(w) for w in (1, 2)}
    names = ("local", "dask-1", "dask-2")
    times = {n: {name: [] for name in names} for n in sizes}
    task_seconds: dict = {n: {} for n in sizes}
    tasks: dict = {n: {} for n in sizes}
    scratch = tempfile.TemporaryDirectory()
    outs = iter(range(10**6))
    try:
        for rep in range(reps + 1):  # the first round warms every cache and is not counted
            for n in sizes:
                for name in names:
                    out = Path(scratch.name) / f"c{next(outs)}"
                    kw = {} if name == "local" else {"executor": "dask",
                                                      "scheduler": clusters[int(name[-1])][0].scheduler_address}
                    t = time.perf_counter()
                    run_campaign(campaigns[n], out, progress=False, **kw).close()
                    dt = time.perf_counter() - t
                    con = sqlite3.connect(out / "campaign.sqlite")
                    busy, n_tasks = con.execute("SELECT SUM(seconds), COUNT(*) FROM chunks").fetchone()
                    con.close()
                    if rep:
                        times[n][name].append(dt)
                        task_seconds[n][name], tasks[n][name] = busy, n_tasks
                    load.append(os.getloadavg()[0])
        # per-task overhead: empty tasks carrying a real chunk's payload, through the executor's own loop
        campaign = campaigns[sizes[0]]
        design = campaign.design()
        pairs = [(d, c) for d in range(campaign.runs) for c in campaign.controllers]
        size = 64
        jobs = [ChunkJob(campaign=campaign, chunk_id=i, pairs=tuple(pairs[lo:lo + size]),
                         params={d: dict(zip(campaign.parameter_names, design[d], strict=True))
                                 for d in {p[0] for p in pairs[lo:lo + size]}})
                for i, lo in enumerate(range(0, len(pairs), size))]
        jobs = (jobs * (1 + 200 // len(jobs)))[:200]
        echo = {}
        for w in (1, 2):
            ex = DaskExecutor(scheduler=clusters[w][0].scheduler_address, task=_echo_task)
            ex._warmed = True  # nothing to warm: the echo task runs no simulation
            list(ex.map(jobs[:20]))
            t, cpu = time.perf_counter(), time.process_time()
            n_echo = sum(1 for _ in ex.map(jobs))
            echo[w] = ((time.perf_counter() - t) / n_echo, (time.process_time() - cpu) / n_echo)
            ex.close()
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
        scratch.cleanup()
    by_size = []
    for n in sizes:
        med = {k: statistics.median(v) for k, v in times[n].items()}
        runs = campaigns[n].n_runs
        by_size.append({"runs": runs, "seconds": med, "times": times[n], "rate": {k: runs / v for k, v in med.items()},
                        "tasks": tasks[n], "per_run_1thread": task_seconds[n]["dask-1"] / runs})
    big = by_size[-1]
    return {**big, "t_final": t_final, "sizes": by_size, "echo": echo, "echo_tasks": len(jobs),
            "startup": startup, "load": load}


def writer_rows_per_second(n_rows: int = 40_000) -> dict[int, float]:
    """Rows/s the single writer sustains: unpickle a ChunkResult (as the client receives it) and commit it with
    CampaignStore.write_chunk, for chunks of 10, 100 and 1,000 runs; real rows (one chunk's metrics, relabelled)."""
    import pickle

    from omniadapt.campaign import CampaignStore, ChunkJob, ChunkResult, parse_campaign, run_chunk

    campaign = parse_campaign({**SCALING_SPEC, "runs": n_rows, "simulation": {**SCALING_SPEC["simulation"],
                                                                              "t_final": 0.5}})
    design = campaign.design()
    names = campaign.parameter_names
    sample = run_chunk(ChunkJob(campaign=campaign, chunk_id=0, pairs=tuple((d, "proposed") for d in range(10)),
                                params={d: dict(zip(names, design[d], strict=True)) for d in range(10)})).rows
    out = {}
    for size in (10, 100, 1000):
        blobs = []
        for lo in range(0, n_rows, size):
            rows = tuple({**sample[i % len(sample)], "draw": lo + i} for i in range(min(size, n_rows - lo)))
            blobs.append(pickle.dumps(ChunkResult(chunk_id=0, rows=rows, seconds=1.0, worker="bench:0")))
        with tempfile.TemporaryDirectory() as d:
            store = CampaignStore.create(Path(d) / "w", campaign)
            t = time.perf_counter()
            for blob in blobs:
                store.write_chunk(pickle.loads(blob), "bench")
            out[size] = n_rows / (time.perf_counter() - t)
            store.close()
    return out


def dask_lines(sc: dict, writer: dict[int, float]) -> list[str]:
    """The Dask section of RESULTS.md: measured rates and the throughput model at 10, 100 and 1,000 workers."""
    from omniadapt.campaign.dask_executor import CLIENT_TASK_SECONDS, TASK_SECONDS, chunk_for

    c = sc["per_run_1thread"]
    o = sc["echo"][1][0]  # round trip of an empty task with one worker: an upper bound of a worker's idle per task
    o_client = sc["echo"][2][1]  # CPU of this process per task: client loop + the LocalCluster's scheduler
    w = writer[100]
    k = max(2, int(TASK_SECONDS / c) // 2 * 2)  # runs per task at the target task length
    lines = ["## Dask executor: LocalCluster against the local executor", "",
             f"Two campaigns, {' and '.join(str(z['runs']) for z in sc['sizes'])} runs ({sc['t_final']:g}-s runs at "
             "1 kHz, 2 controllers, 4 uncertain parameters), through each executor; medians of "
             f"{len(next(iter(sc['times'].values())))} interleaved repeats after a warm-up round. The clusters were "
             "started beforehand (start-up is its own row); each campaign run connects, checks the workers, compiles "
             "on one worker per host and sizes the tasks from the first block to finish (the first tasks are one "
             "block of 16 draws per worker). Load average (1 min) during the "
             f"benchmark: {min(sc['load']):.1f} to {max(sc['load']):.1f} on {os.cpu_count()} cores (a shared "
             "machine: other sessions were running).", "",
             "| runs | executor | seconds | runs/s | vs local | chunks committed |", "|---|---|---|---|---|---|"]
    for z in sc["sizes"]:
        for name in ("local", "dask-1", "dask-2"):
            lines.append(f"| {z['runs']:,} | {name} | {z['seconds'][name]:.2f} | {z['rate'][name]:.0f} | "
                         f"{z['rate'][name] / z['rate']['local']:.0%} | {z['tasks'][name]} |")
    lines += ["",
              "| quantity | measured |", "|---|---|",
              f"| per-run cost c on one worker thread (sum of the dask-1 task times / runs) | {c * 1e3:.2f} ms |",
              f"| per-task overhead o: wall time per empty task on 1 worker ({sc['echo_tasks']} tasks with a real "
              f"64-run payload and result; on 2 workers {sc['echo'][2][0] * 1e3:.1f} ms: the client is the serial "
              f"part) | {o * 1e3:.1f} ms |",
              f"| client + scheduler CPU per task (this process: as_completed loop, (de)serialisation, the "
              f"LocalCluster's scheduler) | {o_client * 1e3:.1f} ms |",
              f"| `DaskExecutor(workers=2)` start-up and close (LocalCluster of 2 processes) | {sc['startup']:.1f} s |",
              *(f"| single SQLite writer, {n}-run chunks (unpickle + one transaction each) | {v:,.0f} rows/s |"
                for n, v in writer.items()),
              ""]
    def rate(n: int, cost: float) -> tuple[float, float, int]:
        """(runs/s of n workers, the client's ceiling, runs per task) with the executor's own chunk rule."""
        kn = chunk_for(cost, 2, 10**12, n)
        return n * kn / (kn * cost + o), 1.0 / (o_client / kn + 1.0 / w), kn

    def saturation(cost: float) -> int:
        """The fewest workers at which the client's ceiling binds."""
        lo, hi = 1, 1
        while rate(hi, cost)[0] < rate(hi, cost)[1] and hi < 10**7:
            lo, hi = hi, hi * 2
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if rate(mid, cost)[0] < rate(mid, cost)[1] else (lo, mid)
        return hi

    per_worker = k / (k * c + o)
    lines += [f"Throughput model, for this campaign's per-run cost c: a task carries k runs, about {TASK_SECONDS:g} s "
              f"of work (k = {k} here), and longer on a big cluster (the executor's rule: at least 2 x threads x "
              f"{CLIENT_TASK_SECONDS * 1e3:g} ms); a worker thread completes one every k c + o, {per_worker:.0f} "
              "runs/s. N workers give N k / (k c + o) runs/s until the one client saturates at "
              f"1 / (o_client / k + 1 / writer) runs/s; the SQLite writer alone ({w:,.0f} rows/s) would allow "
              f"{w:,.0f}.", "",
              "| workers | runs per task | expected runs/s | client ceiling | what bounds it |",
              "|---|---|---|---|---|"]
    for n in (10, 100, 1000):
        x, cap, kn = rate(n, c)
        lines.append(f"| {n:,} | {kn} | {min(x, cap):,.0f} | {cap:,.0f} | "
                     f"{'the workers' if x < cap else 'the single client (receiving + SQLite writer)'} |")
    lines += ["", "Where the single client becomes the bottleneck, for runs of other lengths at 1 kHz (per-run cost "
              "scaled with the number of samples from the measured c):", "",
              "| simulated s per run | per-run cost | runs/s per worker | workers at which the client saturates | "
              "runs/s there |", "|---|---|---|---|---|"]
    for t in (1.0, sc["t_final"], 100.0):
        ct = c * t / sc["t_final"]
        n_star = saturation(ct)
        lines.append(f"| {t:g} | {ct * 1e3:.2f} ms | {rate(1, ct)[0]:.0f} | {n_star:,} | "
                     f"{rate(n_star, ct)[1]:,.0f} |")
    lines += ["", "What the design does beyond that point: docs/scale-out.md (batched commits of the results that "
              "arrived together; one store per shard of draws, merged at the end).", ""]
    return lines


FOUR_WHEEL_T = 12.0  # the four-wheel campaigns' horizon [s], sampled at 500 Hz
STEP_CALLS = 20_000  # ControllerStep.run() calls per repeat
ZERO_REF = (np.zeros(3), np.zeros(3), np.zeros(3))


def four_wheel_section(reps: int, quick: bool) -> list[str]:
    """The N-wheel laws on mecanum4 (the four-wheel campaigns' run: a figure-eight, 500 Hz, the designed gains):
    simulate on the compiled loops against the NumPy reference, ControllerStep against evaluate, and the MuJoCo
    plant's loop with the controller compiled against the NumPy controller."""
    from omniadapt import FigureEight, design_controller, mecanum4_robot
    from omniadapt.plants import MujocoPlant

    robot, ref = mecanum4_robot(), FigureEight(amplitude=0.8, omega=0.3)
    kw = dict(mode="sampled", sample_time=0.002, u_max=24.0)
    slow_t = 2.0 if quick else FOUR_WHEEL_T
    rows = ["## Four wheels: the N-wheel laws on mecanum4", "",
            f"A {FOUR_WHEEL_T:g}-s figure-eight at 500 Hz on `mecanum4_robot()`, design_controller's gains (the "
            "four-wheel campaigns' run). The compiled loops run the any-wheel forms of controllers/n_wheel_kernels.py "
            "on the plant in rows form; the SoA kernel holds three wheels, so a batch runs on the scalar kernel."
            + ("" if slow_t == FOUR_WHEEL_T else f" The NumPy rows are measured on {slow_t:g} s and scaled."), "",
            "| controller | compiled [ms] | NumPy reference [ms] | reference / compiled | ControllerStep.run() [us] | "
            "evaluate [us] |", "|---|---|---|---|---|---|"]
    laws = {}
    for kind in ("proposed_n", "certainty_equivalence", "pid"):
        law = laws[kind] = design_controller(robot, sample_time=0.002, u_max=24.0, kind=kind, reference=ref)
        fast = median_time(lambda c=law: simulate(robot, c, ref, PAPER_INITIAL_STATE, FOUR_WHEEL_T, **kw), reps)
        slow = once(lambda c=law: simulate(robot, c, ref, PAPER_INITIAL_STATE, slow_t, backend="numpy", **kw))
        slow *= FOUR_WHEEL_T / slow_t
        step = ControllerStep(law)
        step.xc[:] = step.initial_state
        step.x[:] = PAPER_INITIAL_STATE
        t_step = median_time(lambda st=step: [st.run() for _ in range(STEP_CALLS)], reps) / STEP_CALLS
        t_eval = median_time(lambda c=law: [c.evaluate(0.0, PAPER_INITIAL_STATE, c.initial_state(), ZERO_REF)
                                            for _ in range(200)], reps) / 200
        rows.append(f"| {kind} | {fast * 1e3:.1f} | {slow * 1e3:.0f} (one run) | {slow / fast:.0f}x | "
                    f"{t_step * 1e6:.2f} | {t_eval * 1e6:.0f} |")
    rows.append("")
    law = laws["proposed_n"]
    mj_t = 2.0 if quick else 4.0
    plant = MujocoPlant(robot)
    compiled = _cpu(lambda: simulate(plant, law, ref, PAPER_INITIAL_STATE, mj_t, **kw))
    reference = _cpu(lambda: simulate(plant, law, ref, PAPER_INITIAL_STATE, mj_t, backend="numpy", **kw))
    rows += [f"On `MujocoPlant(mecanum4_robot())` ({mj_t:g} s, proposed_n, CPU time, one run each): the controller "
             f"on ControllerStep {compiled:.2f} s, on the NumPy reference {reference:.2f} s "
             f"({reference / compiled:.1f}x); MuJoCo's stepping is the rest.", ""]
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, short horizon for the slow paths")
    ap.add_argument("--out", default=str(HERE / "RESULTS.md"))
    ap.add_argument("--mujoco-only", action="store_true",
                    help="time only the Section IV run on MujocoPlant and print its rows (writes nothing)")
    ap.add_argument("--soa-only", action="store_true",
                    help="only the batch kernels side by side and the SoA stage profile; print, write nothing")
    ap.add_argument("--only-c-step", action="store_true",
                    help="only measure the exported C controller beside ControllerStep; print, write nothing")
    ap.add_argument("--only-campaign", action="store_true",
                    help="only measure the campaign overhead against simulate_batch; print, write nothing")
    ap.add_argument("--only-four-wheels", action="store_true",
                    help="only the four-wheel section (the N-wheel laws on mecanum4); print, write nothing")
    ap.add_argument("--only-dask", action="store_true",
                    help="only measure the Dask executor against the local one, and the writer; print, write nothing")
    args = ap.parse_args()
    if args.mujoco_only:
        print("\n".join(mujoco_rows(mujoco_section4(3 if args.quick else 5))))
        return
    if args.soa_only:
        print("\n".join(soa_section(args.quick)[0]))
        return
    reps = 3 if args.quick else 7
    if args.only_dask:
        import json

        sc, wr = dask_scaling(reps), writer_rows_per_second()
        print("\n".join(dask_lines(sc, wr)))
        print("raw:", json.dumps({"scaling": sc, "writer": wr}))
        return
    if args.only_four_wheels:
        print("\n".join(four_wheel_section(reps, args.quick)))
        return
    if args.only_campaign:
        print("\n".join(campaign_lines([campaign_overhead(campaign_reps(reps, n), n) for n in CAMPAIGN_DRAWS])))
        return
    if args.only_c_step:
        step_lines, _ = controller_step_section(section4_controllers(paper_robot())["proposed"], paper_reference(),
                                                reps)
        print("\n".join(step_lines))
        return
    slow_horizon = 6.0 if args.quick else HORIZON
    robot = paper_robot()
    ctrls = section4_controllers(robot)
    ref = paper_reference()
    lines = []
    add = lines.append
    add("# Benchmarks")
    add("")
    cmd = "python benchmarks/run.py" + (" --quick" if args.quick else "")
    add(f"Generated by `{cmd}` on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, omniadapt {omniadapt.__version__}, "
        f"{time.strftime('%Y-%m-%d')}. Medians of {reps} repeats after a warm-up (compilation excluded), except "
        "where a row says one run. Ratios are against python-control on the same closed loop, measured in this "
        "same process.")
    add("")

    # 1. Section IV for every controller, both modes, fast path and NumPy reference path
    print("Section IV, fast path ...", flush=True)
    fast = {}
    for name, ctrl in ctrls.items():
        for mode in ("sampled", "continuous"):
            fast[name, mode] = median_time(
                lambda c=ctrl, m=mode: simulate(robot, c, ref, PAPER_INITIAL_STATE, HORIZON, mode=m), reps)
    print("Section IV, NumPy reference path (slow) ...", flush=True)
    slow = {}
    for name, ctrl in ctrls.items():
        for mode in ("sampled", "continuous"):
            slow[name, mode] = once(lambda c=ctrl, m=mode: simulate(robot, c, ref, PAPER_INITIAL_STATE, slow_horizon,
                                                                    mode=m, backend="numpy"))
    print("python-control and solve_ivp on the proposed closed loop ...", flush=True)
    pc_cont, pc_samp = python_control_runs(robot, ctrls["proposed"], slow_horizon)
    t_pc_cont, t_pc_samp = once(pc_cont), once(pc_samp)
    np_rk45, c_rk45, c_lsoda = solve_ivp_runs(robot, ctrls["proposed"], slow_horizon)
    t_np_rk45 = once(np_rk45)
    t_c_rk45 = median_time(c_rk45, max(1, reps // 2))
    t_c_lsoda = median_time(c_lsoda, max(1, reps // 2))
    scale = HORIZON / slow_horizon  # slow paths on a shorter horizon are scaled up linearly (stated in the table)

    add(f"## Section IV, {HORIZON:g} s of simulated time")
    add("")
    n_rhs = simulate(robot, ctrls["proposed"], ref, PAPER_INITIAL_STATE, HORIZON).stats["rhs_evaluations"]
    add("The sampled mode runs the controller at 1 kHz with an RK4 plant step; the continuous mode integrates with "
        f"Dormand-Prince 5(4), rtol 1e-8, atol 1e-10 ({n_rhs} right-hand sides for the proposed law, whose "
        "boundary layer makes the loop stiff).")
    add("")
    add("| controller | mode | fast path [ms] | NumPy reference [ms] | reference / fast |")
    add("|---|---|---|---|---|")
    for (name, mode), t in fast.items():
        s = slow[name, mode] * scale
        add(f"| {name} | {mode} | {t * 1e3:.1f} | {s * 1e3:.0f} (one run) | {s / t:.0f}x |")
    add("")
    note = "" if slow_horizon == HORIZON else f" (measured on {slow_horizon:g} s, scaled x{scale:g})"
    add(f"## The proposed closed loop through other tools{note}")
    add("")
    add("| path | time [ms] | python-control / this |")
    add("|---|---|---|")
    rows = [
        ("omniadapt fast path, sampled 1 kHz", fast["proposed", "sampled"], t_pc_samp * scale),
        ("python-control discrete nlsys at 1 kHz (same update rule), one run", t_pc_samp * scale, t_pc_samp * scale),
        ("omniadapt fast path, continuous", fast["proposed", "continuous"], t_pc_cont * scale),
        ("python-control nlsys + input_output_response (RK45, same tolerances), one run", t_pc_cont * scale,
         t_pc_cont * scale),
        ("solve_ivp RK45, NumPy right-hand side, one run", t_np_rk45 * scale, t_pc_cont * scale),
        ("solve_ivp RK45, compiled right-hand side", t_c_rk45 * scale, t_pc_cont * scale),
        ("solve_ivp LSODA, compiled right-hand side", t_c_lsoda * scale, t_pc_cont * scale),
    ]
    for label, t, base in rows:
        add(f"| {label} | {t * 1e3:.1f} | {base / t:.0f}x |")
    add("")
    samp_ratio = t_pc_samp * scale / fast["proposed", "sampled"]
    cont_ratio = t_pc_cont * scale / fast["proposed", "continuous"]

    # 2. batch rate
    print("batch ...", flush=True)
    rng = np.random.default_rng(0)
    n_runs = 64 if args.quick else 256
    robots = [replace(robot, physics=replace(robot.physics, m=robot.physics.m * rng.uniform(0.7, 1.3),
                                             d=rng.uniform(0.0, 0.3))) for _ in range(n_runs)]
    batch_t = {}
    for dt in (0.01, 1.0):
        batch_t[dt] = median_time(lambda d=dt: simulate_batch(robots, ctrls["proposed"], ref, PAPER_INITIAL_STATE,
                                                              100.0, output_dt=d), max(1, reps // 2))
    import numba

    numba.set_num_threads(1)
    batch_1 = median_time(lambda: simulate_batch(robots[: n_runs // 4], ctrls["proposed"], ref, PAPER_INITIAL_STATE,
                                                 100.0), max(1, reps // 2)) * 4
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    add("## Batch: 100-s runs at 1 kHz (sampled), proposed law, random true robots")
    add("")
    add("simulate_batch's default kernel (kernel='auto': the SoA kernel for these runs).")
    add("")
    add("| configuration | runs/s |")
    add("|---|---|")
    add(f"| {numba.config.NUMBA_NUM_THREADS} threads, output every 0.01 s (metrics from 10,001 rows) | "
        f"{n_runs / batch_t[0.01]:.1f} |")
    add(f"| {numba.config.NUMBA_NUM_THREADS} threads, output every 1 s | {n_runs / batch_t[1.0]:.1f} |")
    add(f"| 1 thread, output every 0.01 s | {n_runs / batch_1:.1f} |")
    add("")
    print("batch kernels side by side ...", flush=True)
    soa_lines, soa_rates = soa_section(args.quick)
    lines += soa_lines
    print("campaign overhead ...", flush=True)
    camps = [campaign_overhead(campaign_reps(reps, n), n) for n in CAMPAIGN_DRAWS]
    lines += campaign_lines(camps)
    print("Dask executor ...", flush=True)
    dask_sc = dask_scaling(max(3, reps // 2))
    lines += dask_lines(dask_sc, writer_rows_per_second())

    # 3. controller step
    print("controller step ...", flush=True)
    step_lines, t_step = controller_step_section(ctrls["proposed"], ref, reps)
    lines += step_lines

    print("four wheels ...", flush=True)
    lines += four_wheel_section(reps, args.quick)

    # 4. start-up and end to end
    print("start-up and reproduce ...", flush=True)
    # The names are looked up before t1: `import omniadapt` is lazy, and the import of what they need is not the
    # first call's work.
    code = ("import time; t0 = time.perf_counter(); import omniadapt as o; o.simulate, o.paper_robot, "
            "o.paper_controller, o.paper_reference, o.PAPER_INITIAL_STATE; t1 = time.perf_counter(); "
            "o.simulate(o.paper_robot(), o.paper_controller(), o.paper_reference(), o.PAPER_INITIAL_STATE, 0.1, "
            "mode='sampled'); o.simulate(o.paper_robot(), o.paper_controller(), o.paper_reference(), "
            "o.PAPER_INITIAL_STATE, 0.1); print(time.perf_counter() - t1)")
    warm = [float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
                  .stdout.strip()) for _ in range(3)]
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                                    env=env).stdout.strip())
    with tempfile.TemporaryDirectory() as out:
        exe = [sys.executable, "-m", "omniadapt", "reproduce", "--out", out, "--overwrite"]
        subprocess.run(exe, check=True, capture_output=True)
        e2e = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run(exe, check=True, capture_output=True)
            e2e.append(time.perf_counter() - t0)
    add("## Start-up")
    add("")
    add("| what | seconds |")
    add("|---|---|")
    add(f"| first sampled + continuous call in a fresh process, warm Numba cache (median of 3) | "
        f"{statistics.median(warm):.2f} |")
    add(f"| the same with an empty cache (compiles everything it calls) | {cold:.1f} |")
    add(f"| `omniadapt reproduce` end to end, fresh process (median of 3) | {statistics.median(e2e):.1f} |")
    add("")

    # 5. the contact-rich plant
    print("Section IV on MujocoPlant ...", flush=True)
    mj = mujoco_section4(max(1, reps // 2))
    lines.extend(mujoco_rows(mj))

    # 6. targets
    batch_rate = n_runs / batch_t[0.01]
    add("## Targets")
    add("")
    add("| target | measured | met |")
    add("|---|---|---|")
    targets = [
        ("Section IV sampled 1 kHz <= 40 ms", f"{fast['proposed', 'sampled'] * 1e3:.1f} ms",
         fast["proposed", "sampled"] <= 0.040),
        (">= 50x python-control (sampled)", f"{samp_ratio:.0f}x", samp_ratio >= 50),
        (">= 20x python-control (continuous)", f"{cont_ratio:.0f}x", cont_ratio >= 20),
        (">= 60 runs/s batch (100 s at 1 kHz)", f"{batch_rate:.1f} runs/s", batch_rate >= 60),
        (">= 450 runs/s SoA kernel, 2 threads (moonshot 650)", f"{soa_rates['soa']:.0f} runs/s (fastmath "
         f"{soa_rates['soa_fast']:.0f})", soa_rates["soa"] >= 450),
        (">= 5x the scalar kernel, same process", f"{soa_rates['soa'] / soa_rates['scalar']:.2f}x (fastmath "
         f"{soa_rates['soa_fast'] / soa_rates['scalar']:.2f}x)", soa_rates["soa"] >= 5 * soa_rates["scalar"]),
        (">= 250 runs/s bit-exact SoA build (the default)", f"{soa_rates['soa']:.0f} runs/s", soa_rates["soa"] >= 250),
        ("controller step <= 1 us", f"{t_step * 1e6:.2f} us", t_step <= 1e-6),
        *((f"campaign overhead < 10 % of simulate_batch, {c['runs']:,} runs (time outside it / inside)",
           f"{c['outside']:.1%} (end to end {c['overhead']:+.1%})", c["outside"] < 0.10) for c in camps),
        *((f"Dask LocalCluster of 2 workers >= 85 % of the local executor's runs/s, {z['runs']:,} runs",
           f"{z['rate']['dask-2'] / z['rate']['local']:.0%}", z["rate"]["dask-2"] >= 0.85 * z["rate"]["local"])
          for z in dask_sc["sizes"]),
        ("first call, warm cache <= 1 s", f"{statistics.median(warm):.2f} s", statistics.median(warm) <= 1.0),
        ("reproduce end to end <= 10 s", f"{statistics.median(e2e):.1f} s", statistics.median(e2e) <= 10.0),
    ]
    if mj is not None:
        # CPU time, like the C harness: on the shared machine wall time counts the other processes' turns too.
        targets.append(("Section IV on MujocoPlant (60 s) <= 10 s of CPU",
                        f"{mj['cpu']:.1f} s (wall {mj['wall']:.1f} s)", mj["cpu"] <= 10.0))
    for label, value, ok in targets:
        add(f"| {label} | {value} | {'yes' if ok else '**no**'} |")
    add("")
    add("The SoA kernel steps 16 runs in lock-step (omniadapt.fast.soa); its lane loops ask LLVM for 512-bit "
        "vectors per function (omniadapt.fast.wide). The SoA rows are 256 runs of 100 s at 1 kHz on 2 threads "
        "(section 'Batch kernels side by side'; the '>= 60 runs/s batch' row above is simulate_batch's default, "
        "the SoA kernel here, in the 'Batch' section's configuration). The machine is shared: the ratios, "
        "measured in one process with the kernels taking turns, are the robust numbers.")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if not args.quick:
        _quote_in_readme(lines)


def _quote_in_readme(lines: list[str]) -> None:
    """Copy the Targets table, then the batch kernels' side-by-side table, into the README between its BENCHMARK
    markers, so the two never disagree."""
    readme = HERE.parent / "README.md"
    text = readme.read_text()
    start, end = "<!-- BENCHMARK -->", "<!-- /BENCHMARK -->"
    if start not in text or end not in text:
        return
    i = lines.index("## Targets")
    j = next(n for n, line in enumerate(lines) if line.startswith("## Batch kernels side by side"))
    k = lines.index("", j + 4)  # heading, blank, its paragraph, blank, the table up to the next blank line
    kernels = [lines[j].removeprefix("## ") + ".", "", *lines[j + 2:k]]
    table = "\n".join(lines[i + 2:] + ["", *kernels])
    head, rest = text.split(start, 1)
    readme.write_text(head + start + "\n" + table.strip() + "\n" + end + rest.split(end, 1)[1])


if __name__ == "__main__":
    main()
