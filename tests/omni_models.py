"""Three-wheel omni robots written as a user would write them (MJCF text, or URDF), from the values a test then
expects MjcfPlant to find: r, l, wheel angles, total mass m, yaw inertia J about the centre of mass, its offset
(d, phi), the actuators.

The models are plain files (see tests/models/, written by ``python tests/omni_models.py``); the tests also build
variants in code. The whole robot's m, centre of mass and J are set by solving for the chassis' inertial: the
wheels' share is computed here by hand (hub disc, rollers on a ring), independently of MuJoCo and of omniadapt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

MODELS = Path(__file__).parent / "models"


@dataclass(frozen=True)
class OmniModel:
    """What a model is built from. ``alpha`` lists the wheels in file order (not necessarily counter-clockwise);
    ``axis_sign`` says whether each hinge axis points outward (+1) or inward (-1)."""

    m: float = 4.0
    J: float = 0.12
    d: float = 0.0
    phi: float = 0.0
    r: float = 0.04
    l: float = 0.15
    alpha: tuple[float, ...] = (math.pi / 2, math.pi / 2 + 2 * math.pi / 3, math.pi / 2 - 2 * math.pi / 3)
    axis_sign: tuple[int, ...] = (1, 1, 1)
    axle: tuple[float, ...] | None = None  # each axle's direction angle, if not radial (default: alpha)
    frame: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (x, y, yaw) of the wheel layout's centre in the chassis
    wheel_share: float = 0.005  # each wheel's mass as a share of m (small: the paper neglects wheel inertia)
    rollers: int = 12
    actuator: str = "velocity"  # velocity | motor | general
    kv: float = 0.05  # velocity servo gain [N m s]: a step of 5 rad/s pushes 6 N, within mu N = 13 N
    gear: float = 1.0  # motor gear
    a: float = 0.5  # general: gain (tau = a u - b omega)
    b: float = 0.2
    ctrlrange: float | None = 10.0  # velocity: kv 10 / r = 12.5 N, within mu N = 13 N
    timestep: float = 1e-3
    integrator: str = "implicitfast"
    friction: float = 1.0
    roller_frictionloss: float = 0.0
    roller_armature: float = 0.0
    axle_armature: float = 0.0  # the rotor's inertia reflected through its gear, on each wheel's hinge
    floor: bool = True
    names: tuple[str, ...] = ("front", "left", "right")
    extra: dict = field(default_factory=dict)  # anything else: {"free_bodies": 2} etc.

    @property
    def wheel_mass(self) -> float:
        return self.wheel_share * self.m


def _layout(p: OmniModel) -> dict:
    """Roller and hub sizes, and the chassis inertial that gives the whole robot m, (d, phi) and J."""
    rho = 0.5 * p.r  # roller cross-section radius
    R_c = p.r - rho  # ring of roller centres
    a_roll = math.sqrt(rho * p.r)  # barrel rollers: the rim rolls like a wheel of radius r (ripple ~ um)
    m_w = p.wheel_mass
    m_r = 0.4 * m_w / p.rollers
    m_hub = m_w - p.rollers * m_r
    I_r_axis, I_r_across = 0.2 * m_r * 2 * rho**2, 0.2 * m_r * (a_roll**2 + rho**2)  # solid ellipsoid
    I_hub = (0.25 * m_hub * R_c**2, 0.5 * m_hub * R_c**2)  # disc: across, about the axle
    n = len(p.alpha)
    wheels = [(p.l * math.cos(a), p.l * math.sin(a)) for a in p.alpha]
    com = (p.d * math.cos(p.phi), p.d * math.sin(p.phi))
    m_b = p.m - n * m_w
    com_b = tuple((p.m * com[k] - m_w * sum(w[k] for w in wheels)) / m_b for k in range(2))
    # A wheel's yaw inertia about its own vertical axis: the hub across, the rollers on a vertical ring
    # (sum of sin^2 over a regular ring = N/2 whatever the wheel's angle).
    I_w_yaw = I_hub[0] + p.rollers * (0.5 * (I_r_axis + I_r_across) + 0.5 * m_r * R_c**2)
    J_wheels = sum(m_w * ((w[0] - com[0]) ** 2 + (w[1] - com[1]) ** 2) + I_w_yaw for w in wheels)
    Izz_b = p.J - J_wheels - m_b * ((com_b[0] - com[0]) ** 2 + (com_b[1] - com[1]) ** 2)
    if Izz_b <= 0:
        raise ValueError(f"J = {p.J}: too small for the wheels ({J_wheels:.3g})")
    # The wheel's spin inertia about its axle: hub, rollers at R_c (each about its own across-axis: the ring's
    # tangent axes average to across), the roller masses at R_c.
    I_spin = I_hub[1] + p.rollers * (I_r_across + m_r * R_c**2)
    return dict(rho=rho, R_c=R_c, a_roll=a_roll, m_r=m_r, m_hub=m_hub, I_r=(I_r_axis, I_r_across), I_hub=I_hub,
                m_b=m_b, com_b=com_b, Izz_b=Izz_b, I_spin=I_spin)


def wheel_spin_inertia(p: OmniModel, urdf: bool = False) -> float:
    """Each wheel's inertia about its axle [kg m^2]: the hub, and the rollers at their ring radius (the URDF's
    spheres sit on a larger ring, r / 1.12) each about its across-axis (the wheel hinge has no armature)."""
    L = _layout(p)
    if not urdf:
        return L["I_spin"]
    return L["I_hub"][1] + p.rollers * (L["I_r"][1] + L["m_r"] * (p.r / 1.12) ** 2)


def _f(*v: float) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def _wheel_frame(alpha: float) -> str:
    """xyaxes of a wheel body whose z axis is the outward axle e and whose y axis is up."""
    return _f(-math.sin(alpha), math.cos(alpha), 0.0, 0.0, 0.0, 1.0)


def mjcf(p: OmniModel) -> str:
    """The MJCF text of the robot ``p``. With ``frame``, the chassis' own frame is not the layout's: its origin is
    (x, y) away from the wheels' centre P and its x-axis turned by -yaw from it (a user's base_link anywhere)."""
    L = _layout(p)
    fx, fy, fyaw = p.frame
    c, s_ = math.cos(fyaw), math.sin(fyaw)

    def at(x: float, y: float) -> tuple[float, float]:  # layout coordinates -> chassis coordinates
        return fx + c * x - s_ * y, fy + s_ * x + c * y

    z0 = p.r  # the axles start at wheel height above the floor
    lines = [f'<mujoco model="omni3_{p.actuator}">', '  <compiler angle="radian"/>',
             f'  <option timestep="{p.timestep:g}" integrator="{p.integrator}" cone="elliptic" noslip_iterations="4"/>',
             "  <default>",
             '    <default class="roller">',
             f'      <joint type="hinge" axis="1 0 0" frictionloss="{p.roller_frictionloss:g}" '
             f'armature="{p.roller_armature:g}"/>',
             f'      <geom type="ellipsoid" contype="2" conaffinity="1" condim="3" friction="{p.friction:g} 0 0" '
             'solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2" rgba="0.1 0.1 0.1 1"/>',
             "    </default>", "  </default>", "  <worldbody>"]
    if p.floor:
        lines.append(f'    <geom name="ground" type="plane" size="0 0 0.05" contype="1" conaffinity="2" '
                     f'friction="{p.friction:g} 0 0" solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2"/>')
    for k in range(p.extra.get("free_bodies", 1) - 1):
        lines.append(f'    <body name="crate{k}" pos="2 {k} 0.1"><freejoint/><geom type="box" size=".1 .1 .1"/></body>')
    lines += [f'    <body name="chassis" pos="0 0 {z0:.10g}">', "      <freejoint/>",
              f'      <inertial pos="{_f(*at(*L["com_b"]), 0.0)}" mass="{L["m_b"]:.10g}" '
              f'diaginertia="{_f(0.6 * L["Izz_b"], 0.6 * L["Izz_b"], L["Izz_b"])}"/>',
              f'      <geom type="cylinder" size="{0.8 * p.l:.10g} {0.1 * p.r:.10g}" pos="0 0 {0.5 * p.r:.10g}" '
              'contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>']
    for i, (alpha, sign) in enumerate(zip(p.alpha, p.axis_sign, strict=True)):
        name = p.names[i]
        axle = alpha if p.axle is None else p.axle[i]
        lines += [f'      <body name="{name}_wheel" pos="{_f(*at(p.l * math.cos(alpha), p.l * math.sin(alpha)), 0.0)}" '
                  f'xyaxes="{_wheel_frame(axle + fyaw)}">',
                  f'        <joint name="{name}_axle" type="hinge" axis="0 0 {sign}"'
                  + (f' armature="{p.axle_armature:.10g}"/>' if p.axle_armature else "/>"),
                  f'        <inertial pos="0 0 0" mass="{L["m_hub"]:.10g}" '
                  f'diaginertia="{_f(L["I_hub"][0], L["I_hub"][0], L["I_hub"][1])}"/>',
                  f'        <geom type="cylinder" size="{L["R_c"]:.10g} {0.25 * L["rho"]:.10g}" contype="0" '
                  'conaffinity="0" mass="0" rgba="0.3 0.3 0.3 1"/>']
        for k in range(p.rollers):
            beta = 2 * math.pi * k / p.rollers
            lines += [f'        <body pos="{_f(L["R_c"] * math.sin(beta), -L["R_c"] * math.cos(beta), 0.0)}" '
                      f'quat="{_f(math.cos(beta / 2), 0.0, 0.0, math.sin(beta / 2))}">',
                      '          <joint class="roller"/>',
                      f'          <inertial pos="0 0 0" mass="{L["m_r"]:.10g}" '
                      f'diaginertia="{_f(L["I_r"][0], L["I_r"][1], L["I_r"][1])}"/>',
                      f'          <geom class="roller" size="{_f(L["a_roll"], L["rho"], L["rho"])}" mass="0"/>',
                      "        </body>"]
        lines.append("      </body>")
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    rng = "" if p.ctrlrange is None else f' ctrllimited="true" ctrlrange="{-p.ctrlrange:g} {p.ctrlrange:g}"'
    for name in p.names[:len(p.alpha)]:
        if p.actuator == "velocity":
            lines.append(f'    <velocity name="{name}_drive" joint="{name}_axle" kv="{p.kv:g}"{rng}/>')
        elif p.actuator == "motor":
            lines.append(f'    <motor name="{name}_drive" joint="{name}_axle" gear="{p.gear:g}"{rng}/>')
        elif p.actuator == "general":
            lines.append(f'    <general name="{name}_drive" joint="{name}_axle" gainprm="{p.a:g}" biastype="affine" '
                         f'biasprm="0 0 {-p.b:g}"{rng}/>')
        elif p.actuator == "position":
            lines.append(f'    <position name="{name}_drive" joint="{name}_axle" kp="5"{rng}/>')
        elif p.actuator != "none":
            raise ValueError(p.actuator)
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def _origin(xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/>'


def _inertia(ixx: float, iyy: float, izz: float) -> str:
    return f'<inertia ixx="{ixx:.10g}" iyy="{iyy:.10g}" izz="{izz:.10g}" ixy="0" ixz="0" iyz="0"/>'


def urdf(p: OmniModel) -> str:
    """The same robot as a URDF (no actuators, no floor: MjcfPlant adds motors and a floor). Roller collision
    shapes are spheres (URDF has no ellipsoid and no collision filter), small enough that neighbours do not touch
    (rho_s = 0.12 R_s < pi / N R_s for N = 24), so the rim's lowest point varies by R_s (1 - cos(pi / N)), 0.8 % of
    r for 24 rollers. The inertias are those of the MJCF (the masses are what the tests check)."""
    L = _layout(p)
    R_s = p.r / 1.12
    rho_s = 0.12 * R_s
    out = ['<robot name="omni3_urdf">', '  <link name="base_link">', "    <inertial>",
           f'      {_origin((*L["com_b"], 0.0))}<mass value="{L["m_b"]:.10g}"/>'
           f'{_inertia(0.6 * L["Izz_b"], 0.6 * L["Izz_b"], L["Izz_b"])}', "    </inertial>", "  </link>"]
    for i, alpha in enumerate(p.alpha):
        name = p.names[i]
        # The wheel link's frame: z along the outward axle (rpy: yaw alpha, then pitch 90 deg about the new y).
        out += [f'  <link name="{name}_wheel"><inertial>{_origin((0, 0, 0))}<mass value="{L["m_hub"]:.10g}"/>'
                f'{_inertia(L["I_hub"][0], L["I_hub"][0], L["I_hub"][1])}</inertial></link>',
                f'  <joint name="{name}_axle" type="continuous"><parent link="base_link"/><child link="{name}_wheel"/>'
                f'{_origin((p.l * math.cos(alpha), p.l * math.sin(alpha), 0.0), (0.0, math.pi / 2, alpha))}'
                '<axis xyz="0 0 1"/></joint>']
        for k in range(p.rollers):
            beta = 2 * math.pi * k / p.rollers
            # In the wheel frame (z = axle): the ring lies in the x-y plane; the roller's axis is the tangent.
            pos = (R_s * math.cos(beta), R_s * math.sin(beta), 0.0)
            out += [f'  <link name="{name}_roller{k}"><inertial>{_origin((0, 0, 0))}<mass value="{L["m_r"]:.10g}"/>'
                    f'{_inertia(L["I_r"][0], L["I_r"][1], L["I_r"][1])}</inertial>'
                    f'<collision>{_origin((0, 0, 0))}<geometry><sphere radius="{rho_s:.10g}"/></geometry></collision>'
                    "</link>",
                    f'  <joint name="{name}_roller{k}_pin" type="continuous"><parent link="{name}_wheel"/>'
                    f'<child link="{name}_roller{k}"/>{_origin(pos, (0.0, 0.0, beta + math.pi / 2))}'
                    '<axis xyz="1 0 0"/></joint>']
    out += ["</robot>", ""]
    return "\n".join(out)


#: The model files of tests/models/ and examples/robots/, and what each is built from.
FILES = {
    "omni3_velocity.xml": OmniModel(),
    "omni3_motor_small.xml": OmniModel(m=0.5, J=0.0016, r=0.02, l=0.06, d=0.005, phi=1.0, actuator="motor",
                                       gear=1.0, ctrlrange=0.02, alpha=(0.0, -2 * math.pi / 3, 2 * math.pi / 3),
                                       axis_sign=(1, -1, 1)),
    "omni3_general_large.xml": OmniModel(m=50.0, J=3.0, r=0.1, l=0.35, d=0.04, phi=-2.0, actuator="general",
                                         a=0.5, b=0.4, ctrlrange=24.0, axis_sign=(-1, -1, 1),
                                         alpha=(math.pi / 6, 5 * math.pi / 6, -math.pi / 2)),
    # As the model: a default class gives the rollers joint friction and armature (MuJoCo's soft friction
    # constraint scales with the inverse inertia: without armature it barely holds a light roller).
    "omni3_locked_rollers.xml": OmniModel(roller_frictionloss=0.5, roller_armature=1e-3),
    "omni3_stiff_servo.xml": OmniModel(integrator="Euler", kv=0.0, timestep=1e-3),  # kv set below
    "omni3.urdf": OmniModel(m=3.0, J=0.05, r=0.035, l=0.12, rollers=24),
    # The design checks' light robot: 0.67 kg, r = 3.5 cm, stiff velocity servos (kv = 5, +-16 rad/s).
    "omni3_light_servo.xml": OmniModel(m=0.67, J=0.0027, r=0.035, l=0.08, kv=5.0, ctrlrange=16.0),
    # The same robot with its rotors (I_w = 5e-3 kg m^2 per wheel, the hinge's armature adds what the hub and
    # rollers lack), written another way: wheels listed clockwise, two axles pointing inward, the chassis' frame
    # off the wheels' centre and turned (the design rules' MJCF plant, 1.1-ms lag).
    "omni3_light_rotor.xml": OmniModel(m=0.67, J=0.0027, r=0.035, l=0.08, kv=5.0, ctrlrange=16.0,
                                       alpha=(math.pi / 2, -math.pi / 6, 7 * math.pi / 6),
                                       axis_sign=(-1, 1, -1), frame=(0.01, -0.015, 0.6), names=("n", "se", "sw")),
}
FILES["omni3_light_rotor.xml"] = replace(FILES["omni3_light_rotor.xml"],
                                         axle_armature=5e-3 - wheel_spin_inertia(FILES["omni3_light_rotor.xml"]))
# A servo that rings: kv dt / I = 1.5 with the model's own step (Euler treats the servo explicitly).
FILES["omni3_stiff_servo.xml"] = replace(FILES["omni3_stiff_servo.xml"],
                                         kv=1.5 * wheel_spin_inertia(FILES["omni3_stiff_servo.xml"]) / 1e-3)
EXAMPLE = OmniModel(names=("a", "b", "c"))


def write_all() -> None:
    MODELS.mkdir(exist_ok=True)
    for name, p in FILES.items():
        (MODELS / name).write_text(urdf(p) if name.endswith(".urdf") else mjcf(p))
    examples = Path(__file__).parent.parent / "examples" / "robots"
    examples.mkdir(parents=True, exist_ok=True)
    (examples / "omni3.xml").write_text(mjcf(EXAMPLE))


if __name__ == "__main__":
    write_all()
