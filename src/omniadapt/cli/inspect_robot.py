"""``omniadapt inspect``: what omniadapt finds in a robot's MJCF or URDF file (see :mod:`omniadapt.plants.mjcf`)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

DESCRIPTION = (
    "Load ROBOT (an MJCF or URDF file with a free base and actuated omni wheels) as MuJoCo does, and print what "
    "the paper's model needs: r, l, alpha, m, J, (d, phi), a, b of (18), the wheels' spin inertia, which actuator "
    "drives the paper's wheel i and with which sign, what u means for this robot, and the findings (errors, "
    "warnings, notes) with the numbers behind them and how to fix them. Use the file in a scenario with [plant] "
    "kind = \"mjcf\", file = \"ROBOT\". ROBOT may also be a preset (paper, omni4, mecanum4) or a scenario file "
    "(.toml): then the analytic robot is shown, its wheel layout first.")


def add_parser(sub) -> None:
    """Register the subcommand on the subparsers ``sub`` of the main parser."""
    p = sub.add_parser("inspect", help="derive the paper's parameters from a robot's MJCF/URDF and check it",
                       description=DESCRIPTION,
                       epilog="exit status: 0 done (whatever the findings); 2 a file that cannot be read or driven "
                              "(not XML, no free body, no actuated wheel, two free bodies, no rank 3, ...); 130 "
                              "interrupted (Ctrl-C), 143 terminated (SIGTERM): nothing is written.")
    p.add_argument("robot", metavar="ROBOT", help="path of the .xml (MJCF) or .urdf file, a preset (paper, omni4, "
                   "mecanum4) or a scenario .toml")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--timestep", type=float, default=None, help="replace the model's timestep [s]")
    p.add_argument("--integrator", choices=("euler", "rk4", "implicit", "implicitfast"), default=None,
                   help="replace the model's integrator")
    p.add_argument("--sample-time", type=float, default=None,
                   help="the controller's sample period of the design checks [s] (default: the plant's, 1e-3)")
    p.set_defaults(func=run)


def design_findings(plant, sample_time: float | None = None) -> list:
    """:func:`omniadapt.check_design` of the paper's default controller (``paper_controller`` on the model's
    geometry) on the model's derived robot, at ``sample_time`` (default: the plant's) and the model's u_max,
    along Section IV's circle; empty for a robot that is not three-wheeled (the paper's law needs three)."""
    from ..controllers import check_design, paper_controller
    from ..references import paper_reference

    robot = plant.robot
    if robot.n_wheels != 3:
        return []
    T = plant.sample_time if sample_time is None else sample_time
    return list(check_design(robot, paper_controller(robot.geometry), sample_time=T, u_max=plant.u_max,
                             reference=paper_reference()))


def layout(geometry) -> list[dict]:
    """Each wheel of ``geometry`` as {x, y, drive_angle, radius, roller_angle} (:class:`omniadapt.model.Wheel`)."""
    import dataclasses

    return [dataclasses.asdict(w) for w in geometry.wheels]


def robot_report(robot) -> dict:
    """The JSON-safe content of ``omniadapt inspect PRESET --json`` (or a scenario's robot): geometry, wheel layout,
    physics, whether H^T H is constant (balanced), the rank-3 margin (H's smallest singular value at theta = 0
    over its largest), the wheels' static loads at rest [N] (``normal_loads``: for N > 3 a rigid base on equal
    wheel springs) and how far [m] the centre of mass lies inside the support polygon (negative: outside); both
    None for contacts on one line."""
    import numpy as np

    from ..model import balanced_wheels
    from ..plants.mujoco import normal_loads, support_margins

    g, p = robot.geometry, robot.physics
    sv = np.linalg.svd(g.body_rows(), compute_uv=False)
    try:
        loads = normal_loads(robot).tolist()
        contacts = np.array([[w.x, w.y] for w in g.wheels])
        margin = min(support_margins(contacts, p.d * np.array([math.cos(p.phi), math.sin(p.phi)]))[0])
    except ValueError:  # contacts on one line: no load balances a moment about it
        loads, margin = None, None
    return {
        "geometry": {"r": g.r, "l": g.l, "alpha": list(g.alpha), "form": "(9)" if g.layout is None else "wheels"},
        "wheels": layout(g),
        "balanced": balanced_wheels(g),
        "conditioning": float(sv[-1] / sv[0]),
        "physics": {"m": p.m, "J": p.J, "d": p.d, "phi": p.phi, "a": list(p.a), "b": list(p.b), "I_w": p.I_w},
        "static_loads": loads,
        "support_margin": margin,
    }


def _print_layout(wheels: list[dict]) -> None:
    print("  wheel layout (contact from P in the body frame; drive direction from the body x-axis; rollers from the "
          "axle):")
    for i, w in enumerate(wheels):
        gamma = math.degrees(w["roller_angle"])
        kind = "omni" if abs(gamma - 90.0) < 1e-9 else "mecanum" if abs(abs(gamma) % 90.0 - 45.0) < 1e-6 else "rollers"
        drive = math.degrees(math.remainder(w["drive_angle"], 2 * math.pi))
        print(f"    {i + 1}: at ({1e3 * w['x']:.1f}, {1e3 * w['y']:.1f}) mm, drives along {drive:.2f} deg, "
              f"r = {1e3 * w['radius']:.2f} mm, rollers at {gamma:.2f} deg ({kind})")


def _accepted() -> str:
    """What ROBOT may be, for a message: the file kinds inspect reads and the presets."""
    from ..scenario import ROBOT_PRESETS

    return (f"ROBOT is an MJCF (.xml) or URDF (.urdf) model file, a scenario file (.toml) or a preset "
            f"({', '.join(ROBOT_PRESETS)})")


def _refuse_unknown(name: str) -> None:
    """_BadInput for a ROBOT that is no preset and no file, saying what ROBOT may be."""
    from ..scenario import ROBOT_PRESETS
    from .main import _BadInput

    path = Path(name)
    if name in ROBOT_PRESETS or (name and path.exists() and not path.is_dir()):
        return
    what = "is a folder" if name and path.is_dir() else "is neither a preset nor a file"
    raise _BadInput(f"{name or repr(name)}: {what}; {_accepted()}")


def _analytic_robot(name: str):
    """The robot of a preset name or of a scenario file's [robot] (nothing else of it is read), or None if
    ``name`` is neither."""
    from ..errors import ScenarioError
    from ..scenario import ROBOT_PRESETS, parse_robot, read_toml
    from .main import _BadInput

    if name in ROBOT_PRESETS:
        return ROBOT_PRESETS[name]()
    if not name.endswith(".toml"):
        return None
    try:
        data = read_toml(name)
        if not isinstance(data, dict) or "robot" not in data:
            raise ScenarioError(f"{name}: {_no_robot(name, data)}")
        return parse_robot(data["robot"])
    except ScenarioError as exc:
        raise _BadInput(str(exc)) from None


def _no_robot(name: str, data: object) -> str:
    """Why a scenario file without [robot] has no analytic robot to show, and what to inspect instead."""
    plant = data.get("plant") if isinstance(data, dict) else None
    if isinstance(plant, dict) and plant.get("kind") == "mjcf" and isinstance(plant.get("file"), str):
        model = Path(name).parent / plant["file"]
        return f"no [robot] section: its robot is [plant]'s model file; inspect that: omniadapt inspect {model}"
    return ("no [robot] section (or robot = \"<preset>\") to inspect; without one the scenario runs the paper "
            "robot: omniadapt inspect paper")


def _run_analytic(robot, args: argparse.Namespace) -> int:
    data = robot_report(robot)
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    g, p = data["geometry"], data["physics"]
    print(f"{args.robot}: {len(data['wheels'])} wheels, " + (
        f"the symmetric case of (9): r = {g['r']:.4g} m, l = {g['l']:.4g} m" if g["form"] == "(9)"
        else "rows of H from each wheel's rolling constraint (docs/wheels.md)"))
    _print_layout(data["wheels"])
    print(f"  H^T H {'constant (balanced)' if data['balanced'] else 'depends on theta'}; smallest / largest singular "
          f"value of H: {data['conditioning']:.3g}")
    print(f"  physics:  m = {p['m']:.5g} kg, J = {p['J']:.5g} kg m^2 (about the centre of mass), d = {p['d']:.4g} m, "
          f"phi = {math.degrees(p['phi']):.2f} deg, I_w = {p['I_w']:.4g} kg m^2")
    print(f"            a = {_nums(p['a'])}, b = {_nums(p['b'])} (18)")
    if data["static_loads"] is None:
        print("  wheel contacts on one line: the robot tips over it (no static loads)")
    else:
        from ..plants.mujoco import GRAVITY

        closure = "statically determinate" if len(data["wheels"]) == 3 else "a rigid base on equal wheel springs"
        margin = 1e3 * data["support_margin"]
        where = f"{margin:.1f} mm inside" if margin > 0.0 else f"{-margin:.1f} mm outside (the robot tips)"
        print(f"  static wheel loads ({closure}): {', '.join(f'{v:.4g}' for v in data['static_loads'])} N of "
              f"{p['m'] * GRAVITY:.4g} N\n  the centre of mass lies {where} the support polygon of the wheel contacts")
    return 0


def report(plant, sample_time: float | None = None) -> dict:
    """The JSON-safe content of ``omniadapt inspect --json`` for ``plant`` (an MjcfPlant); ``sample_time`` is the
    design checks' (default: the plant's)."""
    g, p = plant.robot.geometry, plant.robot.physics
    return {
        "file": plant.source if isinstance(plant.source, str) else None,
        "geometry": {"r": g.r, "l": g.l, "alpha": list(g.alpha)},
        "physics": {"m": p.m, "J": p.J, "d": p.d, "phi": p.phi, "a": list(p.a), "b": list(p.b)},
        "wheel_inertia": plant.wheel_inertia,
        "P": plant.P.tolist(),
        "timestep": float(plant.model.opt.timestep),
        "input_meaning": plant.input_meaning,
        "u_max": plant.u_max,
        "wheels": [dict(w) for w in plant.wheel_map],
        "layout": layout(g),
        "findings": [{"level": f.level, "code": f.code, "message": f.message} for f in plant.findings],
        "design_sample_time": plant.sample_time if sample_time is None else sample_time,
        "design_checks": [{"level": f.level, "code": f.code, "message": f.message}
                          for f in design_findings(plant, sample_time)],
    }


def run(args: argparse.Namespace) -> int:
    from ..plants.mjcf import MjcfPlant
    from ..plants.mujoco import _require_mujoco
    from .main import _BadInput

    if args.sample_time is not None and not (0.0 < args.sample_time <= 1.0):
        raise _BadInput(f"--sample-time {args.sample_time:g}: must be within (0, 1] s")
    _refuse_unknown(args.robot)
    robot = _analytic_robot(args.robot)
    if robot is not None:
        given = [flag for flag, value in (("--timestep", args.timestep), ("--integrator", args.integrator),
                                          ("--sample-time", args.sample_time)) if value is not None]
        if given:
            raise _BadInput(f"{given[0]}: {args.robot} is an analytic robot (a preset or a scenario's [robot]); "
                            "--timestep, --integrator and --sample-time apply to a model file (MJCF or URDF)")
        return _run_analytic(robot, args)
    try:
        _require_mujoco()
        plant = MjcfPlant(args.robot, timestep=args.timestep, integrator=args.integrator)
    except (ImportError, ValueError) as exc:
        raise _BadInput(str(exc)) from None
    data = report(plant, args.sample_time)
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    g, p = data["geometry"], data["physics"]
    deg = [round(math.degrees(a), 2) for a in g["alpha"]]
    print(f"{args.robot}")
    print(f"  geometry: r = {g['r']:.4g} m, l = {g['l']:.4g} m, alpha = {deg} deg (ERRATA 2)")
    print(f"  physics:  m = {p['m']:.5g} kg, J = {p['J']:.5g} kg m^2 (about the centre of mass), d = {p['d']:.4g} m, "
          f"phi = {math.degrees(p['phi']):.2f} deg")
    print(f"            a = {_nums(p['a'])}, b = {_nums(p['b'])} (18); wheel spin inertia I_w = "
          f"{data['wheel_inertia']:.4g} kg m^2")
    print(f"  input:    {data['input_meaning']}; u_max = {data['u_max']} (ctrlrange); timestep {data['timestep']:g} s")
    P = data["P"]
    print(f"  P (the output's reference point) in the base frame: ({P[0]:.4g}, {P[1]:.4g}, {P[2]:.4g}) m")
    print("  wheels (counter-clockwise from the base x-axis unless wheels=[...] named them):")
    general = "roller_angle" in data["wheels"][0]
    for w in data["wheels"]:
        turn = ("as in the file" if general else "outward") if w["sign"] > 0 else "inward (omega = -hinge speed)"
        print(f"    {w['wheel']}: actuator {w['actuator']!r} on joint {w['joint']!r}, axis {turn}, "
              f"alpha = {math.degrees(w['alpha']):.2f} deg")
    if general:
        _print_layout(data["layout"])
    findings = data["findings"]
    print(f"  findings: {len(findings) or 'none'}")
    for f in findings:
        print(f"    {f['level']}: {f['code']}: {f['message']}")
    checks = data["design_checks"]
    if checks:
        print(f"  design checks of paper_controller() at T = {data['design_sample_time']:g} s, u_max = "
              f"{data['u_max']}, along Section IV's circle (docs/design.md):")
    for f in checks:
        print(f"    {f['level']}: {f['code']}: {f['message']}")
    return 0


def _nums(values) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"
