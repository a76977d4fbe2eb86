"""ControllerStep cannot be made to read memory it does not own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import omniadapt as oa
from omniadapt.fast import ControllerStep
from omniadapt.fast import step as step_module

SRC = str(Path(oa.__file__).resolve().parents[1])

# The reproducer, then every other way a caller could swap or shrink what the kernel reads.
HOSTILE = """
import numpy as np, omniadapt as oa
from omniadapt.fast import ControllerStep
s = ControllerStep(oa.paper_controller())
s.xc[:] = s.initial_state
attempts = [
    lambda: setattr(s, "io", np.zeros(3)),           # the reproducer: aborted (134) or segfaulted (139)
    lambda: setattr(s, "x", np.zeros(1)),
    lambda: setattr(s, "C", np.zeros(1)),
    lambda: setattr(s, "work", np.zeros(1)),
    lambda: setattr(s, "law", "pid"),
    lambda: delattr(s, "io"),
    lambda: s.io.resize(3, refcheck=False),
    lambda: s.C.__setitem__(0, 1e300),
    lambda: s.work.__setitem__(0, 1.0),
]
for attempt in attempts:
    try:
        attempt()
        print("allowed")
    except (AttributeError, ValueError) as exc:
        print(type(exc).__name__)
view = s.io
view.shape = (1, -1)       # reshaping a view the caller holds changes only that view
s.x.strides = (0,)         # so does a zero stride
s.run()
print("ran", bool(np.all(np.isfinite(s.u))))
"""


def test_hostile_use_never_crashes_the_interpreter():
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-c", HOSTILE], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)  # never 134 (abort) or 139 (segfault)
    lines = proc.stdout.split()
    assert lines[:9] == ["AttributeError"] * 6 + ["ValueError"] * 3, proc.stdout
    assert lines[9:] == ["ran", "True"]


def test_rebinding_a_buffer_says_how_to_write_into_it():
    s = ControllerStep(oa.paper_controller())
    with pytest.raises(AttributeError, match=r"ControllerStep.io cannot be rebound: write into it instead "
                                             r"\(step.io\[:\] = \.\.\.\)"):
        s.io = np.zeros(3)
    with pytest.raises(AttributeError, match="fixed at construction"):
        s.law = "pid"
    with pytest.raises(AttributeError, match="no attribute 'xs' to set"):
        s.xs = np.zeros(6)  # a typo must not silently create an attribute


def test_documented_loop_still_works_and_matches_the_reference():
    """The README loop, augmented assignment included, equals the NumPy controller step for step."""
    ctrl = oa.paper_controller()
    ref = oa.paper_reference()
    step = ControllerStep(ctrl)
    step.xc[:] = step.initial_state
    xc = ctrl.initial_state()
    x = oa.PAPER_INITIAL_STATE.copy()
    T = 1e-3
    io_before, xc_before = step.io, step.xc
    for k in range(5):
        t = k * T
        r = ref(t)
        step.io[0] = t
        step.x[:] = x
        step.ref[:] = np.concatenate(r)
        step.run()
        np.testing.assert_allclose(step.u, ctrl.output(t, x, xc, r), rtol=1e-12, atol=1e-12)
        step.xc += T * step.dxc  # the sampled rule: in place, then the same view assigned back
        xc = xc + T * ctrl.state_derivative(t, x, xc, r)
        np.testing.assert_allclose(step.xc, xc, rtol=1e-12, atol=1e-14)
    assert step.io is io_before and step.xc is xc_before
    assert np.shares_memory(step.xc, step.io)


def test_read_only_copies_and_initial_state():
    s = ControllerStep(oa.paper_controller())
    for arr in (s.C, s.work, s.initial_state):
        assert not arr.flags.writeable
    assert s.diag.shape == (18,) and s.io.shape == (37 + 2 * s.n_states,)


@pytest.mark.parametrize("bad", ["short_C", "n_states"])
def test_layout_mismatch_is_caught_at_construction(monkeypatch, bad):
    """What the kernel will read is checked once: a wrong-sized parameter array or state count is refused."""
    ctrl = oa.paper_controller()
    kind, C = step_module.controller_params(ctrl)
    if bad == "short_C":
        monkeypatch.setattr(step_module, "controller_params", lambda c: (kind, C[:10]))
        with pytest.raises(ValueError, match="do not match the kernel's layout"):
            ControllerStep(ctrl)
    else:
        class Liar:  # claims fewer states than the kernel writes
            n_states = 3

            def __getattr__(self, name):
                return getattr(ctrl, name)

        monkeypatch.setattr(step_module, "controller_params", lambda c: (kind, C))
        with pytest.raises(ValueError, match="n_states 3 do not match"):
            ControllerStep(Liar())


def test_no_attribute_holds_what_the_kernel_reads():
    """object.__setattr__ could rebind the private buffer to a shorter array, which the kernel then read past its
    end without a word. The kernel's arguments are bound once at construction; nothing can rebind them."""
    s = ControllerStep(oa.paper_controller())
    s.xc[:] = s.initial_state
    s.run()
    u = s.u.copy()
    for name in ("_io", "_C", "_work", "_kind", "_kernel"):
        with pytest.raises(AttributeError):
            object.__setattr__(s, name, np.zeros(3))
    s.run()
    np.testing.assert_array_equal(s.u, u)
    assert s.C.shape == (s.C.size,) and s.work.size > 0 and s.law == "singularity_free"


@pytest.mark.parametrize(("args", "match"), [
    ((None, np.zeros(6), "xc", np.zeros(9)), r"t = None must be a real number"),  # was NaN
    ((1j, np.zeros(6), "xc", np.zeros(9)), r"t = 1j must be a real number"),
    ((0.0, np.zeros(6) + 1e-3j, "xc", np.zeros(9)), r"x must be real numbers of shape \(6,\), got complex128"),
    ((0.0, np.zeros(6), "xc", np.zeros(9, complex)), r"ref9 must be real numbers .* got complex128"),  # truncated
    ((0.0, 0.0, "xc", np.zeros(9)), r"x must be real numbers of shape \(6,\), got float64 of shape \(\)"),
    ((0.0, np.zeros(6), None, np.zeros(9)), r"xc must be real numbers of shape \(10,\), got object"),
])
def test_call_refuses_what_is_not_a_real_input(args, match):
    s = ControllerStep(oa.paper_controller())
    t, x, xc, ref = args
    with pytest.raises(ValueError, match=match):
        s(t, x, s.initial_state if isinstance(xc, str) else xc, ref)
    u, _ = s(np.float64(0.0), np.zeros(6), s.initial_state, np.arange(9))  # NumPy and integer inputs are real
    assert np.all(np.isfinite(u))
