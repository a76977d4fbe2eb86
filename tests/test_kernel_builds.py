"""Which compiled build serves which kernel name: simulate_batch(kernel="soa") runs the IEEE build (no fastmath:
its bits replay in any process), kernel="soa_fast" the fastmath build, and the scalar twin that the IEEE build
is held to bit for bit (tests/test_soa.py) is IEEE too.

The build is identified by what Numba was told to compile, read from each compiled loop that actually ran (its
dispatcher's fastmath option and the module it was compiled from), not by the kernel's label or by comparing
results: fastmath permits other roundings, it does not promise them, so equal or unequal bits identify nothing.
Cached code cannot be inspected (Numba disables LLVM inspection for it), hence the declared options."""

from __future__ import annotations

import numpy as np
import pytest

import omniadapt as oa
from omniadapt.fast import soa
from omniadapt.fast.registry import controller_kernel

FASTMATH = {"contract", "arcp", "nsz", "afn"}  # never nnan/ninf: the divergence test must see NaN
BUILDS = {"soa": (False, "omniadapt.fast.soa_step"), "soa_fast": (FASTMATH, "omniadapt.fast.soa_step_fast")}
CONTROLLERS = {"proposed": oa.paper_controller(),
               "oracle": oa.ComputedTorqueOracle(oa.paper_robot(), Lam=2.0 * np.eye(3), k_s=2.0),
               "ce": oa.CertaintyEquivalenceAdaptive(oa.paper_robot().geometry, oa.paper_gains())}


def _fastmath(dispatcher):
    flags = dispatcher.targetoptions.get("fastmath", False)
    return set(flags) if flags else False


@pytest.mark.parametrize("controller", list(CONTROLLERS))
@pytest.mark.parametrize("kernel", list(BUILDS))
def test_each_kernel_name_runs_its_own_build(monkeypatch, kernel, controller):
    used = []
    real = soa.driver

    def spy(law, fast, lockstep=True):
        drive = real(law, fast, lockstep)
        used.append((law, lockstep, drive))
        return drive

    monkeypatch.setattr(soa, "driver", spy)
    ctrl = CONTROLLERS[controller]
    batch = oa.simulate_batch([oa.paper_robot()] * 2, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 0.05,
                              kernel=kernel)
    assert [run.kernel for run in batch.runs] == [kernel, kernel]
    flags, module = BUILDS[kernel]
    assert used, "simulate_batch ran no SoA loop"
    for law, lockstep, drive in used:
        assert law.name == controller_kernel(ctrl)[0].name and lockstep
        assert _fastmath(drive) == flags
        assert drive.py_func.__module__ == module


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_the_twin_and_the_stages_of_each_build_are_compiled_as_that_build(controller):
    twin = soa.driver(controller_kernel(CONTROLLERS[controller])[0], False, lockstep=False)
    assert _fastmath(twin) is False and twin.py_func.__module__ == "omniadapt.fast.soa_step"
    for fast, (flags, module) in ((False, BUILDS["soa"]), (True, BUILDS["soa_fast"])):
        step = soa.step_module(fast)
        assert step.__name__ == module
        # A stage of the step (the RK4 stage of the plant), compiled into every driver of the build.
        assert _fastmath(step.rk4_L) == flags and _fastmath(step.rk4_1) == flags


def test_both_builds_track_the_same_run():
    """The two builds are of one source: on Section IV they agree (tests/test_soa.py holds them to 1e-6 by
    metrics over 60 s); here the last state of a 1-s run to 1e-9."""
    runs = {k: oa.simulate_batch([oa.paper_robot()], oa.paper_controller(), oa.paper_reference(),
                                 oa.PAPER_INITIAL_STATE, 1.0, kernel=k, keep_results=True)[0] for k in BUILDS}
    np.testing.assert_allclose(runs["soa"].result.x[-1], runs["soa_fast"].result.x[-1], rtol=0, atol=1e-9)
