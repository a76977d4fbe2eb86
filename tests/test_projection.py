"""The sampled mode's clip of the estimates into their boxes (robust options theta_bounds, a_bounds, and the CE
law's floor a_min), from both sides of every bound, on every path that applies it: the NumPy laws'
project_state, the scalar kernel's controller_project, and, in closed loop, the compiled sampled loop of
simulate, of simulate_batch's scalar kernel and of both SoA builds.

An estimate above its box lands on the upper bound and one below on the lower, whatever the other bound is; one
inside is left alone, to the bit. The closed loop uses boxes so tight (theta within +-1e-3, a within
[0.149, 0.151]) that the estimates sit on both sides of the theta box and on the a box within 0.5 s, so a clip
to the wrong side moves the run by the width of the box (2e-3), far beyond round-off."""

from __future__ import annotations

import numpy as np
import pytest

import omniadapt as oa
from omniadapt.fast import loops
from omniadapt.fast.registry import controller_kernel

ROBOT = oa.paper_robot()
G = ROBOT.geometry
LAWS = {"proposed": oa.SingularityFreeAdaptive, "pure": oa.PureAdaptiveLinearizing,
        "ce": oa.CertaintyEquivalenceAdaptive}
TH_LO, TH_HI = np.linspace(-0.3, -0.1, 7), np.linspace(0.1, 0.4, 7)  # a different bound for every estimate
A_LO, A_HI = np.array([0.11, 0.12, 0.13]), np.array([0.2, 0.25, 0.3])


def _controllers():
    """Each law with both boxes, and the CE law with its floor a_min alone and with a floor above its box's."""
    out = {f"{law} boxes": cls(G, oa.paper_gains(), theta_bounds=(TH_LO, TH_HI), a_bounds=(A_LO, A_HI))
           for law, cls in LAWS.items()}
    out["ce floor"] = oa.CertaintyEquivalenceAdaptive(G, oa.paper_gains(), a_min=0.125)
    out["ce floor in box"] = oa.CertaintyEquivalenceAdaptive(G, oa.paper_gains(), a_min=0.125,
                                                              a_bounds=(A_LO, A_HI))
    return out


CONTROLLERS = _controllers()


def _bounds(ctrl):
    """(lower, upper) of the 10 estimates as documented: theta_bounds, then a_bounds with the floor a_min."""
    lo, hi = np.full(10, -np.inf), np.full(10, np.inf)
    if ctrl.theta_bounds is not None:
        lo[:7], hi[:7] = ctrl.theta_bounds
    if ctrl.a_bounds is not None:
        lo[7:], hi[7:] = ctrl.a_bounds
    floor = getattr(ctrl, "a_min", None)
    if floor is not None:
        lo[7:] = np.maximum(lo[7:], floor)
    return lo, hi


def _states(lo, hi):
    """Rows with every estimate below, on, just inside, in the middle of, and above its bounds (where finite)."""
    both = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(both, 0.5 * (np.where(both, lo, 0.0) + np.where(both, hi, 0.0)),
                   np.where(np.isfinite(lo), lo + 1, np.where(np.isfinite(hi), hi - 1, 0.0)))
    span = np.where(both, hi - lo, 1.0)
    rows = [mid]
    for bound, sign in ((lo, -1.0), (hi, 1.0)):
        if np.all(np.isinf(bound)):
            continue
        b = np.where(np.isfinite(bound), bound, mid)
        for offset in (1e-12, 0.01, 1.0, 1e3):
            rows.append(np.where(np.isfinite(bound), b + sign * offset * span, mid))  # outside
        rows.append(b.copy())  # on
        rows.append(np.where(np.isfinite(bound), b - sign * 1e-9 * span, mid))  # just inside
    return np.array(rows)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_bound_clips_from_both_sides_on_every_path(name):
    ctrl = CONTROLLERS[name]
    lo, hi = _bounds(ctrl)
    kern = controller_kernel(ctrl)[0]
    C = kern.encode(ctrl)
    for xc in _states(lo, hi):
        expected = np.minimum(np.maximum(xc, lo), hi)  # the documented clip, by hand
        np.testing.assert_array_equal(ctrl.project_state(xc), expected)
        compiled = xc.copy()
        loops.project_for(kern.family)(kern.index, C, compiled)
        np.testing.assert_array_equal(compiled, expected)
    # Both sides were exercised: some rows were moved up onto lower bounds, some down onto upper bounds.
    rows = _states(lo, hi)
    assert np.any(rows < lo) and (np.all(np.isinf(hi)) or np.any(rows > hi))


TIGHT = dict(theta_bounds=(-1e-3, 1e-3), a_bounds=(0.149, 0.151))
PATHS = {"simulate numba": dict(backend="numba"), "batch scalar": dict(kernel="scalar"),
         "batch soa": dict(kernel="soa"), "batch soa_fast": dict(kernel="soa_fast")}


@pytest.fixture(scope="module")
def references():
    """The NumPy reference path's runs, 0.5 s sampled at 1 kHz, one per law."""
    return {law: oa.simulate(ROBOT, cls(G, oa.paper_gains(), **TIGHT), oa.paper_reference(), oa.PAPER_INITIAL_STATE,
                             0.5, mode="sampled", backend="numpy", output_dt=1e-3) for law, cls in LAWS.items()}


@pytest.mark.parametrize("path", list(PATHS))
@pytest.mark.parametrize("law", list(LAWS))
def test_closed_loop_clips_as_the_reference_on_every_compiled_path(references, law, path):
    """Every compiled path against the NumPy loop: the same clipped estimates. Tolerance 1e-10 of the box
    width's scale: the loops agree to ~1e-17 (measured), the SoA kernel's polynomial sin/cos and the fastmath
    build move a few ulps, and a clip to the wrong side moves an estimate by up to 2e-3."""
    ref = references[law]
    th, a = ref.theta_hat, ref.a_hat
    assert np.any(th == 1e-3) and np.any(th == -1e-3) and np.any(a == 0.149)  # both sides of theta, a's floor
    ctrl = LAWS[law](G, oa.paper_gains(), **TIGHT)
    kw = dict(PATHS[path])
    if "backend" in kw:
        res = oa.simulate(ROBOT, ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 0.5, mode="sampled",
                          output_dt=1e-3, **kw)
    else:
        res = oa.simulate_batch([ROBOT], ctrl, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 0.5, mode="sampled",
                                output_dt=1e-3, keep_results=True, **kw)[0].result
    assert res.status == ref.status == "ok" and res.xc.shape == ref.xc.shape
    np.testing.assert_allclose(res.xc, ref.xc, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-10)
