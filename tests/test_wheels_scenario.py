"""Wheel layouts in scenario files, in ``omniadapt inspect``, and on the simulation's backends."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot, simulate
from omniadapt.cli.main import main
from omniadapt.model import Geometry, Robot, mecanum4_robot, omni4_robot
from omniadapt.plants import AnalyticPlant
from omniadapt.scenario import ScenarioError, geometry_table, parse_robot
from wheel_layouts import FIVE_WHEELS

MECANUM_TOML = """
[robot]
m = 20.0
J = 0.76
d = 0.0
phi = 0.0
a = [0.9, 0.9, 0.9, 0.9]
b = [0.8, 0.8, 0.8, 0.8]
wheels = [
  {x = 0.235, y = 0.15, drive_angle = 0.0, radius = 0.0475, roller_angle = 2.356194490192345},
  {x = 0.235, y = -0.15, drive_angle = 0.0, radius = 0.0475, roller_angle = 0.7853981633974483},
  {x = -0.235, y = 0.15, drive_angle = 0.0, radius = 0.0475, roller_angle = 0.7853981633974483},
  {x = -0.235, y = -0.15, drive_angle = 0.0, radius = 0.0475, roller_angle = 2.356194490192345},
]
"""


def test_presets_and_wheel_tables_in_a_scenario(tmp_path):
    import tomllib

    assert parse_robot("mecanum4") == mecanum4_robot() and parse_robot({"preset": "omni4"}) == omni4_robot()
    assert parse_robot({"preset": "omni4", "m": 10.0}).physics.m == 10.0
    robot = parse_robot(tomllib.loads(MECANUM_TOML)["robot"])
    assert robot.geometry == mecanum4_robot().geometry  # the preset's wheels, written out
    # geometry_table writes what parse_robot reads back: a general layout as wheels, (9) as r, l, alpha.
    for geometry in (Geometry.from_wheels(FIVE_WHEELS), paper_robot().geometry):
        p = paper_robot().physics
        n = geometry.n_wheels
        spec = {**geometry_table(geometry), "m": p.m, "J": p.J, "d": p.d, "phi": p.phi, "a": [0.2] * n,
                "b": [0.1] * n}
        assert parse_robot(json.loads(json.dumps(spec))).geometry == geometry


WHEEL = {"x": 0.2, "y": 0.1, "drive_angle": 0.0, "radius": 0.05}
BAD_ROBOTS = [
    ({"wheels": 3}, r"\[robot\] wheels = 3: must be a list of tables \{x, y, drive_angle, radius, roller_angle\}"),
    ({"wheels": [{"x": 0.1}]}, r"\[robot\] wheels\[1\] missing y, drive_angle, radius"),
    ({"wheels": [{**WHEEL, "z": 1}]}, r"\[robot\] wheels\[1\] unknown key 'z'; accepted: x, y, drive_angle"),
    ({"wheels": [{**WHEEL, "x": "a"}]}, r"\[robot\] wheels\[1\] x = 'a': must be a number"),
    ({"preset": "mecanum4", "wheels": [{**WHEEL, "roller_angle": 0}] * 4},
     r"\[robot\] wheel 1: roller_angle = 0: must be strictly between 0 and pi"),
    ({"preset": "paper", "wheels": [{**WHEEL, "drive_angle": 0.1 * i} for i in range(3)]},
     r"\[robot\] the wheel layout has rank 2, must have rank 3"),
    ({"preset": "paper", "wheels": [{**WHEEL, "x": 0, "y": 0}, {**WHEEL, "x": 0, "y": 0.2, "drive_angle": math.pi / 2},
                                    {**WHEEL, "x": 0, "y": -0.2, "drive_angle": math.pi / 2}]},  # all on the y axis
     r"wheel 1 at the centre \(x = y = 0\) cannot turn the platform"),
    ({"preset": "mecanum4", "r": 0.1}, r"preset = 'mecanum4' is a wheel layout: change it with wheels"),
    ({"wheels": [WHEEL] * 3, "r": 0.1}, r"wheels describes the whole layout: remove r, l and alpha"),
    ({"preset": "hexapod"}, r"preset = 'hexapod': accepted: paper, omni4, mecanum4"),
    ({"preset": "paper", "wheels": [{**WHEEL, "x": 0.2 * math.cos(a), "y": 0.2 * math.sin(a), "drive_angle": a + 1}
                                    for a in (0, 2, 4, 5)]},
     r"physics.a has 3 entries but geometry.alpha has 4 wheels"),
]


@pytest.mark.parametrize(("spec", "message"), BAD_ROBOTS)
def test_bad_wheel_tables_are_one_line(spec, message):
    with pytest.raises(ScenarioError, match=message) as info:
        parse_robot(spec)
    assert "\n" not in str(info.value)


def test_a_bad_wheel_in_a_scenario_file_exits_2(tmp_path, capsys):
    text = MECANUM_TOML.replace("roller_angle = 0.7853981633974483},\n  {x = -0.235", "roller_angle = 0.0},\n  "
                                "{x = -0.235", 1)
    (tmp_path / "bad.toml").write_text(text)
    assert main(["simulate", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("omniadapt: error: ") and "wheel 2: roller_angle = 0.0" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_inspect_shows_a_presets_wheel_layout(capsys, tmp_path):
    assert main(["inspect", "mecanum4"]) == 0
    out = capsys.readouterr().out
    assert "mecanum4: 4 wheels, rows of H from each wheel's rolling constraint" in out
    assert "1: at (235.0, 150.0) mm, drives along 0.00 deg, r = 47.50 mm, rollers at 135.00 deg (mecanum)" in out
    assert "H^T H constant (balanced)" in out
    assert main(["inspect", "omni4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["geometry"]["form"] == "(9)" and len(data["wheels"]) == 4 and data["balanced"]
    assert data["wheels"][0]["roller_angle"] == pytest.approx(math.pi / 2)
    (tmp_path / "s.toml").write_text(MECANUM_TOML)
    assert main(["inspect", str(tmp_path / "s.toml"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["wheels"][1]["roller_angle"] == pytest.approx(math.pi / 4)
    (tmp_path / "bad.toml").write_text("[robot]\nwheels = 1\n")
    assert main(["inspect", str(tmp_path / "bad.toml")]) == 2
    err = capsys.readouterr().err
    assert "wheels = 1: must be a list of tables" in err and err.count("\n") == 1


def test_a_general_layout_runs_on_numpy_and_reproduces_the_paper():
    """The paper's wheels through Geometry.from_wheels: the compiled path (rows of (9) from r, l, alpha) refuses
    them and says why; the NumPy run equals the paper robot's to 1e-9 (H differs by round-off, 1e-16), and so does
    its Lyapunov series V, whose wheel term (I_w / r^2) |H S|^2 takes the layout's own path."""
    import dataclasses

    paper = paper_robot()
    paper = dataclasses.replace(paper, physics=dataclasses.replace(paper.physics, I_w=0.004))
    general = Robot(Geometry.from_wheels(paper.geometry.wheels), paper.physics)
    args = (paper_reference(), PAPER_INITIAL_STATE, 1.0)
    res = simulate(general, paper_controller(general.geometry), *args)
    assert res.backend == "numpy" and "a general wheel layout (Geometry.from_wheels)" in res.backend_reason
    ref = simulate(paper, paper_controller(paper.geometry), *args, backend="numpy")
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-9)
    assert res.V is not None and ref.V is not None
    np.testing.assert_allclose(res.V, ref.V, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="backend='numba' does not support this: .*general wheel layout"):
        simulate(general, paper_controller(general.geometry), *args, backend="numba")


def test_n_wheels_are_refused_by_the_compiled_plant_with_a_reason():
    from omniadapt.simulation.backends.numba import plan

    for robot, why in ((omni4_robot(), "4 wheels: the compiled kernels hold three"),
                       (mecanum4_robot(), "a general wheel layout")):
        fp, reason = plan(AnalyticPlant(robot), paper_controller(paper_robot().geometry), paper_reference(),
                          "sampled")
        assert fp is None and reason.startswith("the compiled plant cannot run this robot: ") and why in reason


def test_the_c_export_takes_a_general_layout_as_its_rows():
    """A layout of Geometry.from_wheels is exported as H(0)'s rows (H0), not as r, l, alpha, which it may not
    have (tests/test_export_c_n_wheels.py holds its numbers to the alpha form's)."""
    from omniadapt.export import generate_c

    geometry = Geometry.from_wheels(paper_robot().geometry.wheels)
    h = generate_c(paper_controller(geometry))["oa_controller.h"]
    assert "double H0[9];" in h and "double cos_alpha" not in h
