"""Hostile input: scenario decoding, float fields of the Python API, and a fuzz test of the parser.

Every bad input gets one line naming what is wrong: ``ScenarioError`` from the parser, ``ValueError`` from the
API. Nothing here simulates.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import string
import warnings
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import omniadapt as oa
from omniadapt.controllers import CertaintyEquivalenceAdaptive, ComputedTorqueOracle, InverseKinematicsPID, paper_gains
from omniadapt.model import paper_robot
from omniadapt.plants.spec import PLANT_KEYS
from omniadapt.references import REFERENCE_KINDS, Circle, QuinticMove, WaypointSpline
from omniadapt.scenario import (
    CONTROLLER_KEYS,
    MAX_NESTING,
    MAX_SCENARIO_BYTES,
    ROBOT_KEYS,
    SECTIONS,
    SIMULATION_KEYS,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)

HUGE = 10**400  # the reproducer: a 400-digit integer has no float


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and 0 < len(text) < 400, text
    assert "Traceback" not in text
    return text


# --- Python API: float fields ------------------------------------------------------------------------------------

ROBOT = paper_robot()
API_FIELDS = {
    "m": lambda v: dataclasses.replace(ROBOT.physics, m=v),
    "J": lambda v: dataclasses.replace(ROBOT.physics, J=v),
    "d": lambda v: dataclasses.replace(ROBOT.physics, d=v),
    "phi": lambda v: dataclasses.replace(ROBOT.physics, phi=v),
    "a[1]": lambda v: dataclasses.replace(ROBOT.physics, a=(0.1, v, 0.3)),
    "b[2]": lambda v: dataclasses.replace(ROBOT.physics, b=(0.2, 0.1, v)),
    "r": lambda v: dataclasses.replace(ROBOT.geometry, r=v),
    "l": lambda v: dataclasses.replace(ROBOT.geometry, l=v),
    "alpha[0]": lambda v: dataclasses.replace(ROBOT.geometry, alpha=(v, 2.0, -2.0)),
    "k_s": lambda v: paper_gains(k_s=v),
    "delta": lambda v: paper_gains(delta=v),
    "lam0": lambda v: paper_gains(lam0=v),
    "eps": lambda v: paper_gains(eps=v),
    "Lam": lambda v: paper_gains(Lam=[v, 1.0, 1.0]),
    "Gamma_a": lambda v: paper_gains(Gamma_a=v),
    "Gamma_theta": lambda v: paper_gains(Gamma_theta=[[v] * 7] * 7),
    "theta_hat0": lambda v: paper_gains(theta_hat0=[v, 0, 0, 0, 0, 0, 0]),
    "a_hat0": lambda v: paper_gains(a_hat0=(v, 0.1, 0.1)),
    "a_min": lambda v: CertaintyEquivalenceAdaptive(ROBOT.geometry, paper_gains(), a_min=v),
    "kp": lambda v: InverseKinematicsPID(ROBOT.geometry, kp=v),
    "tau_d": lambda v: InverseKinematicsPID(ROBOT.geometry, tau_d=v),
    "u_limit": lambda v: InverseKinematicsPID(ROBOT.geometry, u_limit=v),
    "K_pose": lambda v: InverseKinematicsPID(ROBOT.geometry, K_pose=(v, 1.0, 1.0)),
    "radius": lambda v: Circle(radius=v),
    "goal[0]": lambda v: QuinticMove(goal=(v, 0.0, 0.0)),
    "times[1]": lambda v: WaypointSpline(times=(0.0, v), waypoints=((0, 0, 0), (1, 1, 1))),
    "t_final": lambda v: oa.simulate(ROBOT, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE, v),
    "x0": lambda v: oa.simulate(ROBOT, oa.paper_controller(), oa.paper_reference(), [v, 0, 0, 0, 0, 0], 1.0),
    "output_dt": lambda v: oa.simulate(ROBOT, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE,
                                       1.0, output_dt=v),
}


# These go through simulation/ (spec.whole_number, float_array).
SIM_SIDE = {
    "noise_std": lambda v: oa.simulate(ROBOT, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE,
                                       1.0, mode="sampled", noise_std=(v, 0.0), rng=np.random.default_rng(0)),
    "plant_substeps": lambda v: oa.simulate(ROBOT, oa.paper_controller(), oa.paper_reference(),
                                            oa.PAPER_INITIAL_STATE, 1.0, mode="sampled", plant_substeps=abs(v)),
    "n_runs": lambda v: oa.simulate_batch(ROBOT, oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE,
                                          1.0, n_runs=abs(v)),
}
API_FIELDS.update(SIM_SIDE)


@pytest.mark.parametrize("value", [HUGE, -HUGE], ids=["+1e400", "-1e400"])
@pytest.mark.parametrize("field", list(API_FIELDS))
def test_api_float_fields_refuse_integers_too_large_for_a_float(field, value):
    with pytest.raises(ValueError) as info:
        API_FIELDS[field](value)
    assert type(info.value) is ValueError  # not OverflowError (not a ValueError) nor a subclass leaking through
    text = _one_line(info.value)
    assert text.startswith(field.split("[")[0]), text  # names the field first
    assert "401 digits" in text and "0000000000" not in text  # the value is described, not spelled out


def test_oracle_gain_too_large_names_the_field():
    with pytest.raises(ValueError, match=r"^k_s = .*too large for a float"):
        ComputedTorqueOracle(true_robot=ROBOT, Lam=2.0, k_s=HUGE)


def test_api_ragged_and_textual_arrays_name_the_field():
    with pytest.raises(ValueError, match=r"^Lam = \[\[1, 2\], \[3\]\]: must be numbers in a regular"):
        paper_gains(Lam=[[1, 2], [3]])
    with pytest.raises(ValueError, match=r"^theta_hat0 = 'abc'"):
        paper_gains(theta_hat0="abc")
    with pytest.raises(ValueError, match=r"^tau_d = 'x': must be a number"):
        InverseKinematicsPID(ROBOT.geometry, tau_d="x")


# --- Scenario files: decoding ------------------------------------------------------------------------------------

def _load_error(tmp_path, content: bytes | str) -> str:
    path = tmp_path / "s.toml"
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return _one_line(info.value)


HOSTILE_FILES = [
    (b'[simulation]\nt_final = 1.0\nname = "caf\xe9"\n', r"not UTF-8 text \(byte 0xe9 on line 3, offset 38\)"),
    (bytes(range(256)) * 4, "not UTF-8 text"),
    ("[simulation]\nt_final = 1.0\n".encode("utf-16"), "is UTF-16 text; save it as UTF-8"),
    ("[simulation]\nt_final = 1.0\n".encode("utf-16-be"), "not UTF-8 text|not valid TOML"),
    (b"a = 1\x00\n", "not valid TOML"),
    ("a = " + "[" * 1000 + "]" * 1000, f"nested 1000 deep; at most {MAX_NESTING}"),
    ("a = " + "{b = " * 1000 + "1" + "}" * 1000, f"nested 1000 deep; at most {MAX_NESTING}"),
    ("[robot]\npreset = 'paper'\nm = " + "9" * 400, r"\[robot\] m = <an integer of 400 digits>: too large"),
    ("[simulation]\nx0 = [" + "9" * 400 + ", 0, 0, 0, 0, 0]", r"\[simulation\] x0 = \[<an integer of 400"),
    ("[simulation]\nt_final = " + "9" * 400, r"\[simulation\] t_final = <an integer.*too large for a float"),
    ("[simulation]\nt_final = " + "9" * 5000, "integer too large for a float"),
    ("[controller]\nk_s = " + "9" * 400, r"\[controller\] k_s = <an integer"),
    ("[simulation]\nmode = 'sampled'\nplant_substeps = " + "9" * 400, r"\[simulation\] plant_substeps = <an integer"),
    ("[controller]\nLam = [[1, 2], [3]]", r"\[controller\] Lam = \[\[1, 2\], \[3\]\]: must be numbers in a regular"),
    ("[simulation]\nseed = -1\nmode = 'sampled'\nnoise_std = [0.01, 0.01]", r"\[simulation\] seed = -1: must be"),
    ("[simulation]\nseed = 1\nmode = 'sampled'\nnoise_std = [[1, 2], [3, 4]]",
     r"\[simulation\] noise_std\[0\] = \[1, 2\]: must be a number or a list of 3 numbers"),
    ("[simulation]\nseed = 1\nmode = 'sampled'\nnoise_std = [0.1, [0.1, 0.1, -1]]",
     r"\[simulation\] noise_std\[1\] = .*finite and >= 0"),
    ("[reference]\nkind = ['circle']", r"\[reference\] kind = \['circle'\]: accepted: circle"),
    ("[controller]\nkind = {a = 1}", r"\[controller\] kind = \{'a': 1\}: accepted: proposed"),
    ("[plant]\nkind = ['mujoco']", r"\[plant\] kind = \['mujoco'\]: accepted: analytic"),
    ("[plant]\nkind = 'mujoco'\nrollers = " + "9" * 400, r"\[plant\] rollers = <an integer of 400 digits>: too large"),
]


@pytest.mark.parametrize(("content", "message"), HOSTILE_FILES,
                         ids=[re.sub(r"\W+", "-", m)[:40].strip("-") for _, m in HOSTILE_FILES])
def test_undecodable_or_hostile_files_give_one_line(tmp_path, content, message):
    text = _load_error(tmp_path, content)
    assert re.search(message, text), text


def test_a_string_holding_brackets_is_not_nesting(tmp_path):
    deep = "[" * 100
    (tmp_path / "s.toml").write_text(f'# {deep}\n[reference]\nkind = "circle" # {deep}\n'
                                     f"[simulation]\nt_final = 2.0\nmethod = '{deep}'\n")
    scenario = load_scenario(tmp_path / "s.toml")
    assert scenario.options["method"] == deep  # parsed (simulate will reject the method, naming it)


def test_huge_and_endless_files_are_read_only_up_to_the_budget(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("# padding\n" * (MAX_SCENARIO_BYTES // 10 + 1))
    assert path.stat().st_size > MAX_SCENARIO_BYTES
    assert "larger than 1 MiB" in _one_line(pytest.raises(ScenarioError, load_scenario, path).value)
    # /dev/zero never ends (reading it whole reached 2.7 GB before the bound), and a FIFO blocks for ever: no
    # file but a regular one is read
    assert "/dev/zero: is a character device, not a regular file" in _one_line(
        pytest.raises(ScenarioError, load_scenario, "/dev/zero").value)


def test_unreadable_paths(tmp_path):
    assert "no such file" in _one_line(pytest.raises(ScenarioError, load_scenario, tmp_path / "nope.toml").value)
    assert "is a folder" in _one_line(pytest.raises(ScenarioError, load_scenario, tmp_path).value)
    assert "cannot read" in _one_line(pytest.raises(ScenarioError, load_scenario, "a\0b.toml").value)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    (tmp_path / "s.toml").write_bytes(b"\xef\xbb\xbf[simulation]\nt_final = 2.0\n")
    assert load_scenario(tmp_path / "s.toml").t_final == 2.0


def test_parse_scenario_refuses_deep_cyclic_and_non_dict_input():
    deep: list = []
    for _ in range(5000):  # deeper than the interpreter's recursion limit: nothing may recurse into it
        deep = [deep]
    for data in ({"simulation": {"x0": deep}}, {"reference": {"kind": "spline", "times": deep}}):
        assert f"more than {MAX_NESTING} deep" in _one_line(pytest.raises(ScenarioError, parse_scenario, data).value)
    cyclic: dict = {"kind": "circle"}
    cyclic["radius"] = cyclic
    assert "deep" in _one_line(pytest.raises(ScenarioError, parse_scenario, {"reference": cyclic}).value)
    for data in ([], "robot = 'paper'", None, 3):
        assert "a scenario is a table" in _one_line(pytest.raises(ScenarioError, parse_scenario, data).value)


def test_legitimate_nesting_is_well_inside_the_limit():
    # the deepest a valid scenario needs: a 7x7 matrix in a section (3 levels below the top)
    data = {"controller": {"kind": "proposed", "Gamma_theta": np.eye(7).tolist()},
            "reference": {"kind": "spline", "times": [0, 1, 2], "waypoints": [[0, 0, 0], [1, 0, 0], [1, 1, 0]]}}
    assert isinstance(parse_scenario(data), Scenario)


# --- Fuzz: anything in, a Scenario or one ScenarioError line out -------------------------------------------------

KINDS = [*CONTROLLER_KEYS, "circle", "rotating_circle", "figure_eight", "quintic", "spline", "paper"]
REF_KEYS = ["kind", "radius", "omega", "center", "phase", "heading", "heading_rate", "amplitude", "start", "goal",
            "duration", "t0", "times", "waypoints"]
ALL_KEYS = sorted({*ROBOT_KEYS, *SIMULATION_KEYS, *REF_KEYS, "kind",
                   *(k for keys in CONTROLLER_KEYS.values() for k in keys)})

big_numbers = st.one_of(
    st.integers(min_value=-(10**500), max_value=10**500),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 2**63, -(2**63) - 1, 1e308, -1e308, 5e-324, 1e-300, 1e300, math.inf, math.nan]),
)
scalars = st.one_of(st.none(), st.booleans(), big_numbers, st.sampled_from(KINDS),
                    st.text(string.printable, max_size=8), st.floats(-10, 10, allow_nan=False))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=8), st.dictionaries(st.sampled_from(ALL_KEYS), inner, max_size=5)), max_leaves=30)
sections = st.fixed_dictionaries({}, optional={
    "robot": st.one_of(st.just("paper"), values,
                       st.dictionaries(st.sampled_from([*ROBOT_KEYS]), values, max_size=6)),
    "controller": st.dictionaries(st.sampled_from(["kind", *ALL_KEYS]), values, max_size=6)
    .map(lambda d: d if "kind" not in d or not isinstance(d["kind"], str) else d),
    "reference": st.dictionaries(st.sampled_from(REF_KEYS), values, max_size=6),
    "simulation": st.dictionaries(st.sampled_from(list(SIMULATION_KEYS)), values, max_size=6),
})
plausible = st.floats(0.01, 10.0)
leaf = st.one_of(  # mostly values a field could take, with hostile ones mixed in at every position
    plausible, st.lists(plausible, min_size=3, max_size=3), st.lists(plausible, min_size=2, max_size=2),
    st.lists(plausible, min_size=6, max_size=6), st.lists(st.lists(plausible, min_size=3, max_size=3), min_size=2,
                                                          max_size=4),
    st.lists(st.one_of(plausible, big_numbers), min_size=3, max_size=3), big_numbers, values,
    st.sampled_from(["RK45", "DOP853", "sampled", "continuous", "numpy", "numba", "auto", 1, 7, 10**7]),
)
REF_FIELDS = {kind: tuple(f.name for f in dataclasses.fields(cls) if f.init) for kind, cls in REFERENCE_KINDS.items()}


@st.composite
def near_valid(draw) -> dict:
    """Sections whose keys are all accepted for the chosen kinds, so the values reach the builders."""
    data: dict = {}
    if draw(st.booleans()):
        keys = draw(st.lists(st.sampled_from(ROBOT_KEYS[1:]), unique=True, max_size=4))
        data["robot"] = {"preset": "paper", **{k: draw(leaf) for k in keys}}
    kind = draw(st.sampled_from(list(CONTROLLER_KEYS)))
    keys = draw(st.lists(st.sampled_from(CONTROLLER_KEYS[kind]), unique=True, max_size=3))
    data["controller"] = {"kind": kind, **{k: draw(leaf) for k in keys}}
    kind = draw(st.sampled_from(list(REF_FIELDS)))
    keys = draw(st.lists(st.sampled_from(REF_FIELDS[kind]), unique=True, max_size=3))
    data["reference"] = {"kind": kind, **{k: draw(leaf) for k in keys}}
    keys = draw(st.lists(st.sampled_from(SIMULATION_KEYS), unique=True, max_size=4))
    data["simulation"] = {k: draw(leaf) for k in keys}
    if draw(st.booleans()):  # the MuJoCo plant's options (built, never simulated, here)
        kind = draw(st.sampled_from(list(PLANT_KEYS)))
        keys = draw(st.lists(st.sampled_from(list(PLANT_KEYS["mujoco"])), unique=True, max_size=3))
        data["plant"] = {"kind": draw(st.one_of(st.just(kind), leaf)), **{k: draw(leaf) for k in keys}}
    return data


hostile = st.one_of(sections, st.dictionaries(st.one_of(st.sampled_from(SECTIONS), st.text(max_size=4)), values,
                                              max_size=4), values)
anything = st.one_of(near_valid(), hostile)

# Each example parses in about a millisecond: the one-second deadline only trips on unbounded work (the issue's
# acceptance: every example finishes in under a second). The parser never simulates.
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_N", 100)), deadline=timedelta(seconds=1),
                suppress_health_check=[HealthCheck.too_slow])  # FUZZ_N=5000 for a long hunt


# A message starts by naming what is wrong: [section] key = value / key has / unknown key / missing ...
NAMES_IT = re.compile(r"^(\[\w+\] )?([\w\[\].]+ (=|has|must|needs)|unknown|missing|must be|a scenario|arrays"
                      r"|more than)")


def _parse_or_scenario_error(data) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # overflow in arithmetic on 1e308 is fine; only the outcome matters
        try:
            result = parse_scenario(data)
        except ScenarioError as exc:
            assert NAMES_IT.match(_one_line(exc)), str(exc)
            return
    assert isinstance(result, Scenario)


@FUZZ
@given(anything)
def test_fuzz_parse_scenario_builds_or_raises_scenario_error(data):
    _parse_or_scenario_error(data)


@FUZZ
@given(st.one_of(
    st.binary(max_size=400),
    st.builds(lambda head, tail: head + tail, st.sampled_from([b"[simulation]\nt_final = ", b"[robot]\nm = ",
                                                               b"[controller]\nLam = [", b"a = [[{", b"\xff\xfe"]),
              st.binary(max_size=200)),
    st.builds(lambda k, n: f"[simulation]\n{k} = {n}\n".encode(), st.sampled_from(list(SIMULATION_KEYS)),
              big_numbers.map(lambda v: repr(v).replace("inf", "inf").replace("nan", "nan"))),
))
def test_fuzz_load_scenario_on_random_bytes(tmp_path_factory, blob):
    path = tmp_path_factory.getbasetemp() / "fuzz.toml"
    path.write_bytes(blob)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = load_scenario(path)
        except ScenarioError as exc:
            _one_line(exc)
            return
    assert isinstance(result, Scenario)


@pytest.mark.parametrize(("key", "value"), [("rollers", 10**7), ("noslip_iterations", 10**400)],
                         ids=["rollers=1e7", "noslip_iterations=400-digits"])
def test_mujoco_plant_sizes_are_bounded_before_the_model_is_built(key, value):
    """rollers = 1e7 builds (in 0.1 s) a plant whose first run would compile a 30-million-body model; a
    400-digit noslip_iterations reaches MuJoCo's C int. Both should be refused up front, naming the option."""
    pytest.importorskip("mujoco")
    from omniadapt.plants.mujoco import MujocoPlant

    with pytest.raises(ValueError, match=key):
        MujocoPlant(ROBOT, **{key: value})


RUN_FUZZ = settings(max_examples=int(os.environ.get("FUZZ_RUN_N", 40)), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@RUN_FUZZ
@given(near_valid())
def test_fuzz_every_scenario_that_parses_runs_or_is_refused_with_a_value_error(data):
    """Parsing is half the contract: a scenario that parses must also run (to a SimResult, whatever its status)
    or be refused by simulate's own checks with a ValueError, which the CLI reports as exit 2. Any other
    exception, or numpy's LinAlgError (a ValueError the CLI would wrongly call bad input), is a bug. Runs are cut
    to 20 ms on the analytic plant to stay cheap."""
    import numpy as np

    from omniadapt import simulate

    data.pop("plant", None)
    sim = data.setdefault("simulation", {})
    sim["t_final"] = 0.02
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            scenario = parse_scenario(data)
        except ScenarioError:
            return
        try:
            result = simulate(**scenario.simulate_args())
        except np.linalg.LinAlgError as exc:
            raise AssertionError(f"LinAlgError out of simulate: {exc}") from None
        except ValueError as exc:
            _one_line(exc)
            return
    assert result.status in ("ok", "diverged", "lost_track")
