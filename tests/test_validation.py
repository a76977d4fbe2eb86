"""Every validation rule of the robot description rejects a bad value with a message naming it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from omniadapt._checks import spd_matrix
from omniadapt.model import Geometry, Physics, Robot, paper_robot

GOOD_PHYS = dict(m=8.0, J=14.0, d=0.15, phi=0.7, a=(0.1, 0.2, 0.3), b=(0.2, 0.1, 0.15), I_w=0.0)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("r", 0.0, r"r = 0.0: must be > 0"),
        ("r", -1.0, r"r = -1.0: must be > 0"),
        ("l", float("nan"), r"l = nan: must be a finite number"),
        ("l", "abc", r"l = 'abc': must be a finite number"),
        ("alpha", (0.0, 1.0), r"alpha = .*at least 3"),
        ("alpha", (0.0, 0.0, 0.0), r"rank 1, must have rank 3"),
        ("alpha", (0.0, math.pi, 0.0), r"rank 2, must have rank 3"),
        ("alpha", (0.0, float("inf"), 1.0), r"alpha\[1\] = inf: must be a finite number"),
    ],
)
def test_geometry_rules(field, value, message):
    kwargs = dict(r=0.08, l=0.3)
    kwargs[field] = value
    with pytest.raises(ValueError, match=message):
        Geometry(**kwargs)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("m", 0.0, r"m = 0.0: must be > 0"),
        ("J", -2.0, r"J = -2.0: must be > 0"),
        ("d", -0.1, r"d = -0.1: must be >= 0"),
        ("phi", float("inf"), r"phi = inf: must be a finite number"),
        ("a", (0.1, 0.0, 0.3), r"a\[1\] = 0.0: must be nonzero"),
        ("b", (0.1, -0.1, 0.3), r"b\[1\] = -0.1: must be >= 0"),
        ("b", (0.1, 0.2), r"a has 3 entries and b has 2"),
        ("m", None, r"m = None: must be a finite number"),
        ("a", 0.3, r"a = 0.3: must be a sequence"),
        ("I_w", -1e-6, r"I_w = -1e-06: must be >= 0"),
        ("I_w", float("nan"), r"I_w = nan: must be a finite number"),
        ("I_w", "x", r"I_w = 'x': must be a finite number"),
    ],
)
def test_physics_rules(field, value, message):
    kwargs = dict(GOOD_PHYS)
    kwargs[field] = value
    with pytest.raises(ValueError, match=message):
        Physics(**kwargs)


def test_robot_wheel_count_must_match():
    g4 = Geometry(r=0.08, l=0.3, alpha=(0.0, 1.5, 3.0, 4.5))
    with pytest.raises(ValueError, match="physics.a has 3 entries but geometry.alpha has 4 wheels"):
        Robot(g4, Physics(**GOOD_PHYS))
    with pytest.raises(ValueError, match="geometry"):
        Robot("paper", Physics(**GOOD_PHYS))


def test_paper_robot_values_and_immutability():
    robot = paper_robot()
    assert (robot.physics.m, robot.physics.J, robot.geometry.r, robot.geometry.l) == (8.0, 14.0, 0.08, 0.3)
    assert robot.physics.a == (0.1, 0.2, 0.3) and robot.physics.b == (0.2, 0.1, 0.15)
    assert robot.physics.phi == pytest.approx(math.pi / 4)
    with pytest.raises(AttributeError):
        robot.physics.m = 1.0  # type: ignore[misc]


@settings(max_examples=80, deadline=None)
@given(x=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10**400)))
def test_a_gain_given_as_a_number_is_the_same_matrix_as_its_diagonal(x):
    # spd_matrix's shortcut for a number (x I, cached and shared) accepts and refuses what the general path does
    def result(value):
        try:
            return spd_matrix("Lam", value, 3)
        except ValueError as exc:
            return str(exc)

    fast, general = result(x), result(np.array([x, x, x], dtype=object))
    if isinstance(general, str):
        assert isinstance(fast, str)
    else:
        assert np.array_equal(fast, general) and not fast.flags.writeable


_EDGES = (0.0, -0.0, -0.5, 0.5, 1e-300, -1e-300, 1e308, math.nan, math.inf, -math.inf, 1, 0, True, "1.5", None)
_PHYS_VALUES = st.one_of(st.sampled_from(_EDGES), st.floats(allow_nan=True, allow_infinity=True))
_WHEEL = st.one_of(st.sampled_from((0.0, -0.0, math.nan, math.inf)), st.floats(-1.0, 1.0))
_PHYS_TUPLES = st.one_of(st.tuples(_WHEEL, _WHEEL, _WHEEL),
                         st.lists(st.one_of(st.sampled_from(_EDGES), st.floats(-2, 2)), max_size=4).map(tuple),
                         st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3), st.just(0.3), st.just("abc"))


def _outcome(build):
    try:
        p = build()
    except ValueError as exc:
        return "error", str(exc)
    return "ok", [(type(v), v) for v in (p.m, p.J, p.d, p.phi, p.a, p.b, p.I_w)], [type(v) for v in (*p.a, *p.b)]


def _assert_shortcut_is_the_named_checks(kwargs):
    from omniadapt.model import robot as robot_module

    fast = _outcome(lambda: Physics(**kwargs))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(robot_module, "_normal_physics", lambda *args: False)
        slow = _outcome(lambda: Physics(**kwargs))
    assert repr(fast) == repr(slow)  # repr: exact for floats, and nan equals nan


class _UnhashableType(type):
    def __eq__(cls, other):  # defining __eq__ without __hash__ makes the classes of this metaclass unhashable
        return cls is other


class _Odd(metaclass=_UnhashableType):
    """Not a number, and of a type that cannot go into a set: the shortcut must not raise TypeError for it."""


@pytest.mark.parametrize("field", sorted(GOOD_PHYS))
@pytest.mark.parametrize("value", [*_EDGES, (0.1, 0.0, 0.3), (0.1, -0.0, 0.3), (0.1, math.nan, 0.3),
                                   (0.1, -0.1, 0.3), (0.1, 0.2), (1, 2, 3), [0.1, 0.2, 0.3], (),
                                   (0.1, _Odd(), 0.3)])
def test_physics_shortcut_is_the_named_checks_at_each_edge(field, value):
    """Physics skips its named checks for input already in its stored form: the same fields, types and errors as
    with every check run, for each field at each edge value."""
    _assert_shortcut_is_the_named_checks({**GOOD_PHYS, field: value})


@settings(max_examples=300, deadline=None)
@given(m=_PHYS_VALUES, J=_PHYS_VALUES, d=_PHYS_VALUES, phi=_PHYS_VALUES, a=_PHYS_TUPLES, b=_PHYS_TUPLES,
       I_w=_PHYS_VALUES, changed=st.sets(st.sampled_from(sorted(GOOD_PHYS)), min_size=1, max_size=3))
def test_physics_shortcut_is_the_named_checks(m, J, d, phi, a, b, I_w, changed):
    """The same, for GOOD_PHYS with one to three fields changed to drawn values."""
    drawn = dict(m=m, J=J, d=d, phi=phi, a=a, b=b, I_w=I_w)
    _assert_shortcut_is_the_named_checks({k: drawn[k] if k in changed else v for k, v in GOOD_PHYS.items()})
