"""A high-fidelity plant: the robot of Section II rebuilt in MuJoCo, with passive rollers, contact and friction.

The model is built programmatically (``mujoco.MjSpec``) from the same :class:`~omniadapt.Robot` the analytic
plant uses, so the two cannot drift apart. What it keeps from the paper and what it adds:

- **Base** (a free body). Its frame origin is the geometric centre P (the paper's P0) at axle height; the output
  is [xi, xi_dot] of P in the world frame, exactly what the analytic plant reports.
- **Mass and inertia.** The paper's J is the yaw inertia about the centre of mass: (12) writes
  T = 1/2 (m |v_c|^2 + J theta_dot^2) with v_c the velocity of P_c, and (17) has J + m d^2, the parallel-axis
  inertia about P. So the whole robot (base + wheels + rollers) is given total mass m, centre of mass at (d, phi)
  in the body frame and yaw inertia J about that centre of mass: the wheels' share is subtracted from the base.
  ``tests/test_mujoco_plant.py`` checks that MuJoCo's planar mass matrix equals M of (17).
- **Wheels.** N = len(alpha) wheels at distance l, angles alpha_i, spinning about the radial axis e_i. Positive
  hinge speed rolls the wheel centre along (sin(theta + alpha_i), -cos(theta + alpha_i)), so that
  r omega_i = (H xi_dot)_i of (8)-(9) when nothing slips.
- **Rollers.** Each wheel carries ``rollers`` passive rollers on hinge joints whose axes are tangent to the rim
  (the Menagerie's robot_soccer_kit models its omni wheels the same way); they are the only collision geometry.
  Each roller is a barrel: an ellipsoid with semi-axes (a, rho, rho) along (axis, radial, lateral), centred on a
  ring of radius R_c = r - rho. With a^2 = rho r the lowest point of a roller tilted by gamma from the vertical
  lies r - gamma^4 R_c r / (8 rho) below the axle, so the ring rolls like a wheel of radius r with a ripple of
  6 um for 20 rollers (spheres would give R_c (1 - cos(pi/N)) = 0.5 mm, enough to bounce the paper's nearly
  unloaded wheel 3 off the floor).
- **Contact.** Coulomb friction ``friction`` on an elliptic cone (a contact slips when its tangential force
  would pass mu N), MuJoCo's no-slip post-processor (no creep while a contact holds), and soft contacts of time
  constant ``contact_timeconst`` whose impedance ramps up over the first 0.1 mm of penetration (see _SOLIMP);
  the loaded rollers sink ~0.08 mm.
- **Motors.** A ``general`` actuator per wheel with gain a_i and velocity bias -b_i on the wheel hinge realises
  tau_i = a_i u_i - b_i omega_i of (18) exactly (omega_i the hinge speed: the motor's shaft speed), clipped to
  +-``torque_limit`` if one is given (the actuator's force range). A motor with inductance
  (``Physics.inductance``) is instead an actuator whose activation is its current i (filterexact, time constant
  L/R, gain k_t = a R), driven each MuJoCo step towards (u - k_e omega) / R (docs/actuation.md).
- **Wheel and rotor inertia.** Each wheel hinge spins the hub and rollers (``wheel_mass``) plus a joint
  ``armature``, the motor's rotor inertia reflected through the gearbox. Their sum, :attr:`MujocoPlant.wheel_inertia`,
  is the I_w of the analytic model (``Physics.I_w``): a robot with I_w > 0 gets the armature that makes the sum
  I_w, so that MuJoCo's mass matrix reduced through the rolling constraint is the analytic M with I_w
  (``tests/test_mujoco_inertia.py``, to 1e-12). With I_w = 0 (the paper's (13)) there is no armature and the
  hub and rollers' spin is physics that the model leaves out.
- **What the paper neglects and MuJoCo does not:** wheel and roller inertia (assumption (13); set by
  ``wheel_mass``), finite friction (``friction``), soft contact, and the normal loads. With the centre of mass at
  ground level (``com_height = 0``, the default) the normal loads stay at their static values, because the
  ground forces then have no moment arm about the centre of mass; a higher centre of mass adds load transfer.
  Note the paper's robot: d = 0.15 m is the inradius l/2 of the wheels' triangle, so its centre of mass sits
  5 mm inside the support triangle and wheel 3 carries 0.89 N of the 78.5 N weight (:func:`normal_loads`).

Only sampled-data closed loops can run on this plant (no right-hand side: contact makes the dynamics
non-smooth), with a step ``dt`` a whole multiple of ``timestep``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from .._checks import finite_scalar, positive_scalar, vector, whole_number
from .._interrupt import checkpoint
from ..model import Robot, wheel_matrix

GRAVITY = 9.81

# Collision bits: rollers touch the floor only (never each other, never the base).
_FLOOR_BITS = (1, 2)  # contype, conaffinity
_ROLLER_BITS = (2, 1)

# Share of a wheel's mass in its rollers (the rest is the hub), and the rollers' cross-section radius rho / r.
_ROLLER_MASS_SHARE = 0.4
_ROLLER_RADIUS_SHARE = 0.5

# Contact impedance (solimp d0, d_width, width [m]): a roller entering contact starts soft (d = 0.1) and stiffens
# over its first 0.1 mm of penetration. With the default (0.9, 0.95, 1 mm) every roller entering or leaving
# contact jolts the normal force, and the paper's wheel 3, which carries 1 % of the weight, loses contact.
_SOLIMP = [0.1, 0.99, 1e-4, 0.5, 2.0]

# A base tilted beyond this [rad] lies on its side: the planar output means nothing any more.
_TIPPED = math.radians(45.0)

# Damping of the base while it settles, per unit mass or inertia [1/s]: about critical for the contact modes.
_SETTLE_DAMPING = 100.0
_SETTLE_CHUNK = 1000  # MuJoCo steps per call while settling (~50 ms): the interrupt checkpoint runs between calls
_MAX_STEPS = 1e15  # settle_time / timestep beyond this is no whole number of steps a run could take


def _require_mujoco() -> None:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise ImportError("MujocoPlant needs the mujoco package: pip install 'omniadapt[mujoco]'") from None


@dataclass(frozen=True)
class Rig:
    """Where a run finds the paper's quantities in a MuJoCo model, and how it drives them.

    The planar frame F of the paper (origin P, x-axis the body x-axis, z vertical) is fixed in the free base:
    ``P`` is its origin in the base frame and ``R_bF`` its axes as columns in the base frame. Wheel i of the paper
    is the hinge dof ``wheel_dof[i]``, turning by ``wheel_sign[i]`` (+1 or -1) about the outward axle, and driven by
    actuator ``ctrl[i]`` with ``ctrl = ctrl_sign[i] u_i``. ``rollers`` lists (body, joint) of the passive rollers
    with their radius rho [m] (to start them rolling), ``sensor`` the contact-sensor address of each wheel.
    """

    base: int
    free_qpos: int
    free_dof: int
    P: tuple[float, float, float]
    R_bF: tuple[tuple[float, float, float], ...]
    wheel_dof: tuple[int, ...]
    wheel_sign: tuple[float, ...]
    ctrl: tuple[int, ...]
    ctrl_sign: tuple[float, ...]
    sensor: tuple[int, ...]
    rollers: tuple[tuple[int, int, float], ...]
    qpos_rest: tuple[float, ...] | None = None  # the pose to settle from (None: the model's qpos0)


def damped_for_settling(model, rig: Rig, m: float, J: float):
    """A copy of ``model`` with heavy damping on the base's six degrees of freedom, used only to settle at rest:
    a robot's large roll inertia (J/2 or more) would otherwise rock on the soft contacts for seconds."""
    settle = copy.copy(model)
    k = rig.free_dof
    settle.dof_damping[k:k + 6] = [_SETTLE_DAMPING * m] * 3 + [_SETTLE_DAMPING * J] * 3
    return settle


def normal_loads(robot: Robot, com_acceleration=(0.0, 0.0), com_height: float = 0.0,
                 gravity: float = GRAVITY) -> np.ndarray:
    """Normal force the floor must exert on each wheel [N], shape (N,), for a robot of N >= 3 wheels.

    Force balance and moment balance about the two horizontal axes, for contacts below the wheel centres
    (x_i, y_i) (each wheel's own, ``Geometry.wheels``), the weight at the centre of mass (d, phi) and its
    d'Alembert force -m a_c at height ``com_height``: sum N_i = m g, sum N_i p_i = m g c - m h a_c. At rest
    (a_c = 0), or with the centre of mass at floor level (h = 0), these are the static loads: they depend only on m
    and (d, phi), not on how the mass is split between base and wheels. Three wheels are statically determinate;
    for N > 3 the loads are those of a rigid base on equally stiff vertical wheel springs (:func:`static_loads`).
    Neglected: the spin angular momentum of wheels and rollers and the base's yaw-tilt products of inertia. A
    negative entry means that wheel would lift: for N = 3 the robot tips; for N > 3 it rests on the others
    instead, and these loads no longer hold.
    """
    g, p = robot.geometry, robot.physics
    a_c = vector("com_acceleration", com_acceleration, 2)
    h = finite_scalar("com_height", com_height)
    contacts = np.array([[w.x, w.y] for w in g.wheels])
    c = np.array([p.d * math.cos(p.phi), p.d * math.sin(p.phi)])
    return static_loads(contacts, c, p.m, gravity * c - h * a_c, gravity)


def static_loads(contacts: np.ndarray, com: np.ndarray, m: float, moment=None, gravity: float = GRAVITY):
    """Normal forces [N] (N,) at N >= 3 floor contacts ``contacts`` (N, 2) carrying mass m with its centre of mass
    over ``com`` (2,): sum N_i = m g and sum N_i p_i = m g com (or m ``moment`` if given, the d'Alembert form).

    Three contacts not on one line are statically determinate. More are not: the closure is a rigid base on equal
    vertical contact stiffnesses k, so that wheel i sinks by w + beta . p_i (heave w, tilt beta) and carries
    N_i = k (w + beta . p_i) = c0 + c . p_i, affine in its contact position, with (c0, c) fixed by the three
    balance equations A N = m rhs, A = [1; p^T] (3, N). Then N = A^T z with A A^T z = m rhs: the minimum-norm
    solution of the balance (least squares); for N = 3 it is the determinate A^-1 m rhs (to round-off). Identical
    wheels on MuJoCo's soft contacts are nearly such springs (at rest within 0.5 % of the weight on the four-wheel
    presets, tests/test_mujoco_n_wheels.py). A negative entry is a wheel that would lift. ValueError if the
    contacts lie on one line (no third balance equation can hold: the robot tips over that line)."""
    P = np.asarray(contacts, dtype=float)
    centred = P - P.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[-1] <= 1e-9 * max(sv[0], np.finfo(float).tiny):
        raise ValueError(f"the {len(P)} wheel contacts lie on one line, so no load can balance a moment about it "
                         "(the robot tips over it); place at least three wheels off one line")
    A = np.vstack([np.ones(len(P)), P.T])
    rhs = np.concatenate([[gravity], gravity * np.asarray(com) if moment is None else moment])
    return A.T @ np.linalg.solve(A @ A.T, m * rhs)


def support_margins(contacts: np.ndarray, com: np.ndarray) -> tuple[list[float], float]:
    """The distance [m] of ``com`` (2,) inside each edge of the convex hull of ``contacts`` (N, 2) (negative:
    outside), and the distance of the contacts' centre from the nearest edge (the inradius of a regular polygon).

    Parameters
    ----------
    contacts : (N, 2) ndarray
        Floor contacts, N >= 3 not on one line [m].
    com : (2,) ndarray
        The point whose margins are wanted, e.g. the centre of mass over the floor [m].

    Returns
    -------
    tuple of (list of float, float)
    """
    from scipy.spatial import ConvexHull

    hull = ConvexHull(np.asarray(contacts, dtype=float))
    normals, offsets = hull.equations[:, :2], hull.equations[:, 2]  # n . p + c <= 0 inside, |n| = 1
    margins = [float(-(n @ com + c)) for n, c in zip(normals, offsets, strict=True)]
    centre = np.mean(contacts, axis=0)
    return margins, float(min(-(n @ centre + c) for n, c in zip(normals, offsets, strict=True)))


@dataclass(frozen=True)
class MujocoPlant:
    """The robot in MuJoCo: a free base on passive-roller omni wheels over a flat floor with Coulomb friction.

    Parameters
    ----------
    robot : Robot
        The true robot (geometry and physics) the model is built from.
    rollers : int
        Passive rollers per wheel (>= 6; the Menagerie's robot_soccer_kit has 20). Fewer than ~16 make the
        rolling bumpy enough (12: a 46 um ripple) to lift the paper's wheel 3 now and then.
    friction : float
        Coulomb coefficient mu between rollers and floor (> 0; elliptic cone, so a contact slips when its
        tangential force would exceed mu N).
    timestep : float
        MuJoCo's step [s]; every ``run.step(u, dt)`` must be a whole number of these.
    wheel_mass : float
        Mass of each wheel with its rollers [kg], part of m (the base gets m - N wheel_mass). The paper neglects
        the wheels' dynamics (13); this sets how much they add. The default 0.05 kg (0.6 % of m) keeps the
        open-loop residual smallest: 0.2 kg adds spin inertia (0.22 % of the distance travelled), 0.01 kg makes
        the rollers so light that their soft contacts give (0.44 %).
    com_height : float
        Height of the centre of mass above the floor [m], >= 0. 0 keeps the normal loads static (the planar model
        has no load transfer); a positive value adds the tipping moments of a real platform.
    contact_timeconst : float, optional
        Time constant of MuJoCo's soft contact (solref) [s]; default 2 timestep, the stiffest MuJoCo advises.
    noslip_iterations : int
        Iterations of MuJoCo's no-slip post-processor (0 turns it off). It removes the creep of soft friction
        (a contact that holds still should not drift), so that slip means real Coulomb slip.
    settle_time : float
        Time the robot rests on the floor at ``start`` before t = 0 (to let the soft contacts reach their
        static depth); its planar pose is then reset exactly to x0. Its steps count against the run's budget
        (``Budget.engine_steps``, see ``engine_steps``) like the run's own.
    armature : float, optional
        Rotor inertia reflected through the gearbox (n^2 I_rotor) [kg m^2], >= 0, the wheel hinges' joint
        armature. Default: what the robot's I_w asks for beyond the hub and rollers' own spin inertia (0 for
        I_w = 0). Given with I_w > 0, it must agree with I_w (``wheel_inertia`` = I_w); with I_w = 0 it is
        inertia the analytic model leaves out.
    torque_limit : float, optional
        Largest motor torque ``|tau_i|`` [N m], > 0, on the actuators' force range; None (the default): unlimited,
        as in the analytic model.
    """

    robot: Robot
    rollers: int = 20
    friction: float = 1.0
    timestep: float = 1e-3
    wheel_mass: float = 0.05
    com_height: float = 0.0
    contact_timeconst: float | None = None
    noslip_iterations: int = 4
    settle_time: float = 0.3
    armature: float | None = None
    torque_limit: float | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _require_mujoco()
        if not isinstance(self.robot, Robot):
            raise ValueError(f"robot = {self.robot!r}: must be an omniadapt Robot (the model is built from it)")
        # Bounded before the model is built: 3 x rollers bodies (the Menagerie's kit has 20 per wheel).
        object.__setattr__(self, "rollers", whole_number("rollers", self.rollers, 6, 200))
        object.__setattr__(self, "friction", positive_scalar("friction", self.friction))
        ts = positive_scalar("timestep", self.timestep)
        if ts > 0.01:
            raise ValueError(f"timestep = {ts!r}: must be <= 0.01 s (contact needs small steps; 1e-3 is typical)")
        object.__setattr__(self, "timestep", ts)
        object.__setattr__(self, "wheel_mass", positive_scalar("wheel_mass", self.wheel_mass))
        h = finite_scalar("com_height", self.com_height)
        if h < 0.0:
            raise ValueError(f"com_height = {h!r}: must be >= 0 (height of the centre of mass above the floor)")
        object.__setattr__(self, "com_height", h)
        if self.contact_timeconst is None:
            object.__setattr__(self, "contact_timeconst", 2.0 * ts)
        tc = positive_scalar("contact_timeconst", self.contact_timeconst)
        if tc < 2.0 * ts * (1 - 1e-9):
            raise ValueError(f"contact_timeconst = {tc!r}: must be >= 2 timestep = {2 * ts:g} s (MuJoCo's "
                             "soft contact is unstable when stiffer than its step allows)")
        object.__setattr__(self, "contact_timeconst", tc)
        ns = whole_number("noslip_iterations", self.noslip_iterations, 0, 1000)
        object.__setattr__(self, "noslip_iterations", ns)
        st = finite_scalar("settle_time", self.settle_time)
        if st < 0.0:
            raise ValueError(f"settle_time = {st!r}: must be >= 0")
        if st / ts > _MAX_STEPS:  # a whole number of steps; the run budget (engine_steps) bounds what is sensible
            raise ValueError(f"settle_time = {st!r}: more than {_MAX_STEPS:.0e} MuJoCo steps of timestep {ts:g} s "
                             f"(the default {MujocoPlant.settle_time:g} s lets the contacts settle)")
        object.__setattr__(self, "settle_time", st)
        if self.armature is not None:
            arm = finite_scalar("armature", self.armature)
            if arm < 0.0:
                raise ValueError(f"armature = {self.armature!r}: must be >= 0 (the rotor inertia reflected through "
                                 "the gearbox, kg m^2)")
            object.__setattr__(self, "armature", arm)
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", positive_scalar("torque_limit", self.torque_limit))
        n = self.robot.n_wheels
        p = self.robot.physics
        if n * self.wheel_mass >= p.m:
            raise ValueError(f"wheel_mass = {self.wheel_mass!r}: the {n} wheels would weigh at least the whole "
                             f"robot (m = {p.m!r} kg); give each wheel less than m / {n}")
        loads = normal_loads(self.robot)  # raises for contacts on one line
        if n == 3 and np.min(loads) <= 0.0:
            raise ValueError(f"d = {p.d!r}, phi = {p.phi!r}: the centre of mass lies outside the triangle of wheel "
                             "contacts, so the robot would tip over; move it inside (smaller d)")
        if n != 3:  # a negative equal-stiffness load lifts a wheel onto the others' support: tipping is geometric
            contacts = np.array([[w.x, w.y] for w in self.robot.geometry.wheels])
            com = np.array([p.d * math.cos(p.phi), p.d * math.sin(p.phi)])
            if min(support_margins(contacts, com)[0]) <= 0.0:
                raise ValueError(f"d = {p.d!r}, phi = {p.phi!r}: the centre of mass lies outside the polygon of wheel "
                                 "contacts, so the robot would tip over; move it inside (smaller d)")
        self._layout()  # raises if the base inertia would be negative
        _ = self.wheel_armatures  # raises if the armature and the robot's I_w disagree
        self.model  # noqa: B018  (compiled now, ~10 ms: a model MuJoCo refuses is bad input, named here)

    def __getstate__(self):  # the compiled model is rebuilt on demand, never pickled
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state

    # ------------------------------------------------------------------ layout and model
    def _layout(self) -> dict:
        """Masses, positions and inertias of base, hubs and rollers, so that the whole robot has mass m, centre
        of mass (d, phi) and yaw inertia J about it (the convention of (12) and (17)). Per wheel (``wheels``): its
        mount (centre, axle, wheel frame) and parts (:func:`_wheel_parts`)."""
        if "layout" in self._cache:
            return self._cache["layout"]
        g, p = self.robot.geometry, self.robot.physics
        n, N = self.robot.n_wheels, self.rollers
        mounts = _wheel_mounts(g)
        radii = [w.radius for w in g.wheels]
        z0 = max(radii)  # the base frame at the largest wheel's axle height; the floor at z = -z0
        wheels = [dict(_wheel_parts(r_i, gamma, self.wheel_mass, N), centre=centre, axle=axle, x_w=x_w,
                       z=r_i - z0, gamma=gamma)
                  for (centre, axle, x_w), r_i, gamma in zip(mounts, radii, (w.roller_angle for w in g.wheels),
                                                             strict=True)]
        if g.layout is None:
            al = np.asarray(g.alpha)
            p_w = np.column_stack([g.l * np.cos(al), g.l * np.sin(al)])  # wheel centres, body frame
        else:
            p_w = np.array([w["centre"] for w in wheels])
        com = np.array([p.d * math.cos(p.phi), p.d * math.sin(p.phi)])
        m_b = p.m - n * self.wheel_mass
        com_b = (p.m * com - self.wheel_mass * p_w.sum(axis=0)) / m_b
        z_com = self.com_height - z0
        z_b = (p.m * z_com - self.wheel_mass * sum(w["z"] for w in wheels)) / m_b
        I_yaw = np.array([w["I_yaw"] for w in wheels])
        J_wheels = float(np.sum(self.wheel_mass * np.sum((p_w - com) ** 2, axis=1) + I_yaw))
        Izz_b = p.J - J_wheels - m_b * float(np.sum((com_b - com) ** 2))
        if Izz_b <= 0.0:
            raise ValueError(f"J = {p.J!r}: too small for wheels of wheel_mass = {self.wheel_mass!r} kg at l = "
                             f"{g.l!r} m (their share alone is {J_wheels:.4g} kg m^2); lower wheel_mass")
        layout = dict(wheels=wheels, p_w=p_w, m_b=m_b, com_b=np.array([*com_b, z_b]), Izz_b=Izz_b, z0=z0,
                      J_wheels=J_wheels)
        self._cache["layout"] = layout
        return layout

    @property
    def wheel_armatures(self) -> tuple[float, ...]:
        """The armature of each wheel hinge [kg m^2]: ``armature``, or what the robot's I_w asks for beyond the
        wheel's own hub and rollers (wheels of other radii or roller angles have other own inertias)."""
        I_w = self.robot.physics.I_w
        out = []
        for i, w in enumerate(self._layout()["wheels"]):
            own = w["I_spin"]
            if self.armature is None:
                if I_w and I_w < own:
                    raise ValueError(f"I_w = {I_w!r} kg m^2 is less than the spin inertia of the wheels themselves "
                                     f"({own:.4g} kg m^2 with wheel_mass = {self.wheel_mass!r} kg); raise I_w or "
                                     "lower wheel_mass")
                out.append(max(I_w - own, 0.0))
                continue
            if I_w and abs(own + self.armature - I_w) > 1e-9 * I_w:
                alike = len({v["I_spin"] for v in self._layout()["wheels"]}) == 1
                wheel = "the wheels'" if alike else f"wheel {i + 1}'s"
                raise ValueError(f"armature = {self.armature!r} and the robot's I_w = {I_w!r} kg m^2 disagree: {wheel} "
                                 f"own spin inertia {own:.6g} plus the armature must be I_w (leave armature unset to "
                                 "take it from I_w)")
            out.append(self.armature)
        return tuple(out)

    @property
    def wheel_armature(self) -> float:
        """The armature every wheel hinge gets [kg m^2] (:attr:`wheel_armatures`, when they are all alike)."""
        return _common("wheel_armature", self.wheel_armatures)

    @property
    def wheel_inertias(self) -> tuple[float, ...]:
        """Spin inertia of each wheel hinge about its axle: hub, rollers and armature [kg m^2]. All equal to the
        robot's I_w when it is > 0."""
        return tuple(w["I_spin"] + arm for w, arm in zip(self._layout()["wheels"], self.wheel_armatures, strict=True))

    @property
    def wheel_inertia(self) -> float:
        """Spin inertia of each wheel hinge about its axle: hub, rollers and armature [kg m^2]. The I_w of the
        analytic model that has this plant's mass matrix; their mean where the wheels differ (I_w = 0 on wheels
        of other radii or roller angles: inertia the analytic model leaves out)."""
        inertias = self.wheel_inertias
        return inertias[0] if len(set(inertias)) == 1 else float(np.mean(inertias))

    @property
    def model(self):
        """The compiled ``mujoco.MjModel`` (built once per plant)."""
        if "model" not in self._cache:
            try:
                self._cache["model"] = self.spec().compile()
            except ValueError as exc:  # MuJoCo's "Error: <what>\nElement name '<body>', id <n>": one line
                what = "; ".join(line.strip() for line in str(exc).removeprefix("Error: ").splitlines() if line.strip())
                raise ValueError(f"MuJoCo cannot build this robot: {what} (check wheel_mass, rollers, and the "
                                 "robot's m and J)") from None
        return self._cache["model"]

    def engine_steps(self, t_final: float) -> float:
        """MuJoCo steps of a run of ``t_final`` s, its settling included: what ``Budget.engine_steps`` bounds."""
        return (self.settle_time + t_final) / self.timestep

    def _settle_model(self):
        """The model with heavy damping on the base's six degrees of freedom, used only to settle at rest: the
        robot's large roll inertia (J/2 or more) would otherwise rock on the soft contacts for seconds."""
        if "settle" not in self._cache:
            p = self.robot.physics
            self._cache["settle"] = damped_for_settling(self.model, self.rig, p.m, p.J)
        return self._cache["settle"]

    @property
    def rig(self) -> Rig:
        """Where a run finds base, wheels, rollers and sensors in :attr:`model` (built by :meth:`spec`)."""
        if "rig" not in self._cache:
            m, n = self.model, self.robot.n_wheels
            rho = [w["rho"] for w in self._layout()["wheels"]]
            rollers = tuple((b, int(m.body_jntadr[b]), rho[int(m.body(b).name[6:].split("_")[0]) - 1])
                            for b in range(m.nbody) if m.body(b).name.startswith("roller"))
            self._cache["rig"] = Rig(
                base=m.body("base").id, free_qpos=0, free_dof=0, P=(0.0, 0.0, 0.0),
                R_bF=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                wheel_dof=tuple(int(m.jnt_dofadr[m.joint(f"wheel{i + 1}").id]) for i in range(n)),
                wheel_sign=(1.0,) * n, ctrl=tuple(range(n)), ctrl_sign=(1.0,) * n,
                sensor=tuple(int(m.sensor_adr[m.sensor(f"contact{i + 1}").id]) for i in range(n)),
                rollers=rollers)
        return self._cache["rig"]

    def spec(self):
        """A fresh ``mujoco.MjSpec`` of this plant (edit it to experiment; the plant itself stays as built)."""
        import mujoco

        L = self._layout()
        g, p = self.robot.geometry, self.robot.physics
        spec = mujoco.MjSpec()
        spec.modelname = "omniadapt_robot"
        opt = spec.option
        opt.timestep = self.timestep
        opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # the motor's -b omega is treated implicitly
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # |f_t| <= mu f_n: the Coulomb criterion the tests compare with
        opt.noslip_iterations = self.noslip_iterations
        opt.gravity = [0.0, 0.0, -GRAVITY]
        solref = [self.contact_timeconst, 1.0]

        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                                contype=_FLOOR_BITS[0], conaffinity=_FLOOR_BITS[1],
                                friction=[self.friction, 0.0, 0.0], solref=solref, solimp=_SOLIMP,
                                rgba=[0.85, 0.85, 0.8, 1])

        base = spec.worldbody.add_body(name="base", pos=[0, 0, L["z0"]])
        base.add_freejoint(name="base")
        base.mass = L["m_b"]
        base.ipos = L["com_b"].tolist()
        Izz = L["Izz_b"]
        base.inertia = [0.6 * Izz, 0.6 * Izz, Izz]  # a flat body: roll/pitch inertia satisfy A + B >= C
        base.explicitinertial = True
        base.add_geom(name="chassis", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.8 * g.l, 0.01, 0],
                      pos=[0, 0, 0.02], contype=0, conaffinity=0, mass=0, rgba=[0.2, 0.45, 0.8, 1])
        base.add_geom(name="com_marker", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0],
                      pos=[p.d * math.cos(p.phi), p.d * math.sin(p.phi), 0.04], contype=0, conaffinity=0, mass=0,
                      rgba=[0.85, 0.2, 0.15, 1])
        base.add_site(name="P", pos=[0, 0, 0])

        for i, W in enumerate(L["wheels"]):
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.column_stack([W["x_w"], [0.0, 0.0, 1.0], W["axle"]]).ravel())
            wheel = base.add_body(name=f"wheel{i + 1}", pos=[*W["centre"], W["z"]], quat=quat.tolist())
            wheel.add_joint(name=f"wheel{i + 1}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                            armature=self.wheel_armatures[i])
            wheel.mass = W["m_hub"]
            wheel.ipos = [0, 0, 0]
            wheel.inertia = list(W["I_hub"])
            wheel.explicitinertial = True
            wheel.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[W["R_c"], 0.25 * W["rho"], 0],
                           contype=0, conaffinity=0, mass=0, rgba=[0.25, 0.25, 0.25, 1])
            # A spoke, so that the wheel's spin shows in renderings.
            wheel.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1 * W["R_c"], 0.9 * W["R_c"], 0.3 * W["rho"]],
                           contype=0, conaffinity=0, mass=0, rgba=[0.95, 0.75, 0.1, 1])
            # A mecanum roller's axis lies at gamma to the axle: in the roller frame (x tangent to the ring, z
            # along the axle) it is (sin gamma, 0, -cos gamma), x turned about y by pi/2 - gamma.
            omni = W["gamma"] == math.pi / 2.0
            tilt = 0.5 * (0.5 * math.pi - W["gamma"])
            tilt_quat = [math.cos(tilt), 0.0, math.sin(tilt), 0.0]
            roller_axis = [1, 0, 0] if omni else [math.sin(W["gamma"]), 0.0, -math.cos(W["gamma"])]
            for k in range(self.rollers):
                beta = 2.0 * math.pi * k / self.rollers
                # Roller 0 is at the bottom (-y of the wheel frame); the roller frame's x axis is tangent to the
                # ring (an omni roller's spin axis).
                pos = W["R_c"] * np.array([math.sin(beta), -math.cos(beta), 0.0])
                roller = wheel.add_body(name=f"roller{i + 1}_{k}", pos=pos.tolist(),
                                        quat=[math.cos(0.5 * beta), 0.0, 0.0, math.sin(0.5 * beta)])
                roller.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, axis=roller_axis)
                roller.mass = W["m_r"]
                roller.ipos = [0, 0, 0]
                roller.inertia = [W["I_r"][0], W["I_r"][1], W["I_r"][1]]
                if not omni:
                    roller.iquat = tilt_quat  # the principal axes along the roller's axis
                roller.explicitinertial = True
                geom = roller.add_geom(name=f"roller{i + 1}_{k}", type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                                       size=[W["a_roll"], W["rho"], W["rho"]], contype=_ROLLER_BITS[0],
                                       conaffinity=_ROLLER_BITS[1], condim=3, friction=[self.friction, 0.0, 0.0],
                                       solref=solref, solimp=_SOLIMP, mass=0, rgba=[0.1, 0.1, 0.1, 0.5])
                if not omni:
                    geom.quat = tilt_quat
            act = spec.add_actuator(name=f"motor{i + 1}", target=f"wheel{i + 1}",
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.gainprm[0] = p.a[i]  # tau = a u ...
            act.biasprm[:3] = [0.0, 0.0, -p.b[i]]  # ... - b omega  (18)
            if p.inductance and p.inductance[i] > 0.0:
                # The motor's current is the actuator's activation: di/dt = ((u - k_e omega) / R - i) / (L/R),
                # exact over a step (filterexact); the run sets ctrl = (u - k_e omega) / R each step, and
                # tau = k_t i = a R i (docs/actuation.md).
                act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
                act.dynprm[0] = p.inductance[i] / p.resistance[i]
                act.gainprm[0] = p.a[i] * p.resistance[i]
                act.biasprm[:3] = [0.0, 0.0, 0.0]
            if self.torque_limit is not None:
                act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                act.forcerange = [-self.torque_limit, self.torque_limit]
        for i in range(len(L["wheels"])):
            # Per wheel: how many roller contacts it has with the floor, and their net force (world frame).
            sens = spec.add_sensor(name=f"contact{i + 1}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                                   objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=f"wheel{i + 1}",
                                   reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="floor")
            sens.intprm[:3] = [3, 3, 1]  # data = found | force, reduce = net force, one result
        cam = spec.worldbody.add_camera(name="overview", pos=[0.0, -2.2, 2.2], xyaxes=[1, 0, 0, 0, 0.7, 0.7])
        cam.fovy = 45
        return spec

    # ------------------------------------------------------------------ the Plant contract
    def start(self, x0: np.ndarray) -> MujocoRun:
        """A fresh run from x0 = [xi, xi_dot] (6,) of P: the robot settles on the floor at rest, then its planar
        pose is set to xi and every wheel and roller speed to the rolling that xi_dot implies."""
        return MujocoRun(self, vector("x0", x0, 6))

    def __repr__(self) -> str:
        extra = "".join(f", {name}={getattr(self, name):g}" for name in ("armature", "torque_limit")
                        if getattr(self, name) is not None)
        return (f"MujocoPlant(rollers={self.rollers}, friction={self.friction:g}, timestep={self.timestep:g}, "
                f"wheel_mass={self.wheel_mass:g}, com_height={self.com_height:g}, settle_time={self.settle_time:g}"
                f"{extra})")


def _wheel_mounts(g) -> list[tuple[tuple[float, float], np.ndarray, np.ndarray]]:
    """Per wheel: its centre (x, y) in the body frame, its axle a_i and the x axis of its frame, -d_i (the frame's
    y axis is up, z the axle; a positive hinge speed then drives along d_i, ``omniadapt.model.wheels``). The
    form (9): wheel i at l (cos alpha_i, sin alpha_i) with the radial axle."""
    if g.layout is None:
        out = []
        for alpha in g.alpha:
            e = np.array([math.cos(alpha), math.sin(alpha), 0.0])  # the axle, radial
            out.append(((g.l * e[0], g.l * e[1]), e, np.array([-math.sin(alpha), math.cos(alpha), 0.0])))
        return out
    return [((w.x, w.y), np.array([-math.sin(w.drive_angle), math.cos(w.drive_angle), 0.0]),
             np.array([-math.cos(w.drive_angle), -math.sin(w.drive_angle), 0.0])) for w in g.layout]


def _wheel_parts(r: float, gamma: float, wheel_mass: float, N: int) -> dict:
    """Hub and rollers of one wheel of radius r with N rollers at gamma to the axle, and its inertias.

    Barrel rollers: ellipsoids with semi-axes (a, rho, rho), a along the roller's axis, centred on a ring of radius
    R_c = r - rho. The depth below the axle of the lowest point of a roller turned by delta from the bottom is
    R_c cos(delta) + sqrt(rho^2 + (a^2 - rho^2) sin(gamma)^2 sin(delta)^2); a^2 = rho^2 + rho R_c / sin(gamma)^2
    makes it r + O(delta^4), so that the ring rolls like a wheel of radius r (a^2 = rho r for an omni wheel: a
    ripple of 6 um with 20 rollers; spheres would give R_c (1 - cos(pi/N)) = 0.5 mm). In the wheel frame (z the
    axle) the ring's inertia is diagonal (N >= 3): per roller the axis term (I_axis - I_across) u u^T sums to
    diag(N/2 sin^2 gamma, N/2 sin^2 gamma, N cos^2 gamma)."""
    rho = _ROLLER_RADIUS_SHARE * r
    R_c = r - rho
    omni = gamma == math.pi / 2.0
    a_roll = math.sqrt(rho * r) if omni else math.sqrt(rho * rho + rho * R_c / math.sin(gamma) ** 2)
    m_r = _ROLLER_MASS_SHARE * wheel_mass / N
    m_hub = wheel_mass - N * m_r
    I_r = (0.2 * m_r * 2 * rho**2, 0.2 * m_r * (a_roll**2 + rho**2))  # solid ellipsoid: about its axis, across
    I_hub = (0.25 * m_hub * R_c**2, 0.25 * m_hub * R_c**2, 0.5 * m_hub * R_c**2)  # a disc; local z = axle
    if omni:
        # About the wheel's own vertical axis: hub, plus N rollers on a ring of radius R_c in a vertical plane
        # (sum of sin^2 over a regular ring = N/2, whatever the wheel's angle). About the axle (the hinge): the hub
        # disc, and each roller at R_c, whose own inertia about the axle is its cross inertia.
        I_yaw = I_hub[0] + N * (0.5 * (I_r[0] + I_r[1]) + 0.5 * m_r * R_c**2)
        I_spin = I_hub[2] + N * (m_r * R_c**2 + I_r[1])
    else:
        s2, c2 = math.sin(gamma) ** 2, math.cos(gamma) ** 2
        I_yaw = I_hub[0] + N * (I_r[1] + 0.5 * s2 * (I_r[0] - I_r[1]) + 0.5 * m_r * R_c**2)
        I_spin = I_hub[2] + N * (m_r * R_c**2 + I_r[1] + c2 * (I_r[0] - I_r[1]))
    return dict(rho=rho, R_c=R_c, a_roll=a_roll, m_r=m_r, m_hub=m_hub, I_r=I_r, I_hub=I_hub, I_yaw=I_yaw,
                I_spin=I_spin)


def _common(name: str, values: tuple[float, ...]) -> float:
    if len(set(values)) != 1:
        raise ValueError(f"{name}: the wheels differ ({', '.join(f'{v:.6g}' for v in values)}); see {name}s")
    return values[0]


def _check_inductive_timestep(plant) -> None:
    """ValueError unless the timestep is within every inductive motor's free-wheel mechanical time constant
    I_w / b_i: a step drives the current from the wheel speed at its start (the back-EMF enters explicitly), which
    a wheel off the floor, spun by its motor alone, follows stably only below that time constant."""
    p = plant.robot.physics
    taus = [plant.wheel_inertia / b for L, b in zip(p.inductance, p.b, strict=True) if L > 0.0 and b > 0.0]
    if taus and plant.timestep > min(taus):
        raise ValueError(f"timestep = {plant.timestep:g} s: with motor inductance the back-EMF enters MuJoCo's step "
                         f"explicitly, stable only within a free wheel's mechanical time constant I_w / b = "
                         f"{min(taus):.3g} s; use a timestep <= {min(taus):.3g} s that divides the sample time")


def _yaw(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class MujocoRun:
    """The working memory of one run on a :class:`MujocoPlant`: a ``mujoco.MjData`` plus the diagnostics.

    Besides the plant-run contract (``output``, ``step``, ``summary``) it exposes the current per-wheel
    ``wheel_slip()``, ``wheel_loads()`` and ``wheel_contacts()``, and ``data`` for anything else.
    """

    def __init__(self, plant, x0: np.ndarray) -> None:
        import mujoco

        if not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 = {x0.tolist()}: must be finite")
        self._mj = mujoco
        self.plant = plant
        self.model = m = plant.model
        self.data = d = mujoco.MjData(m)
        self._rig = rig = plant.rig
        g = plant.robot.geometry
        self._r, self._l = g.r, g.l
        self._alpha = np.asarray(g.alpha)
        self._n = n = plant.robot.n_wheels
        self._wheel_dof = np.array(rig.wheel_dof)
        self._wheel_dof_list = list(rig.wheel_dof)
        self._wheel_sign = np.array(rig.wheel_sign)
        self._wheel_sign_list = list(rig.wheel_sign)
        self._ctrl = np.array(rig.ctrl)
        self._ctrl_sign = np.array(rig.ctrl_sign)
        self._alpha_list = self._alpha.tolist()
        # A general layout: H(0)'s rows (k_x, k_y, c x k), turned by theta at each sample (model.kinematics).
        self._rows = None if g.layout is None else g.body_rows().tolist()
        self._base = rig.base
        self._qa, self._va = rig.free_qpos, rig.free_dof
        self._P = list(rig.P)
        self._Fx = [row[0] for row in rig.R_bF]  # F's x- and z-axes in the base frame
        self._Fz = [row[2] for row in rig.R_bF]
        self._sensor = np.array(rig.sensor)
        self._sensor_list = list(rig.sensor)
        self._failed: str | None = None
        p = plant.robot.physics
        if p.has_inductance:
            _check_inductive_timestep(plant)
        # Motors with inductance: (which, k_e = b / a, R) per wheel, or None (the actuators realise (18) alone).
        self._inductive = None if not p.has_inductance else (
            np.asarray(p.inductance) > 0.0, np.asarray(p.b) / np.asarray(p.a), np.asarray(p.resistance))
        self._badqacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]  # live views: .number counts the events
        self._badctrl = d.warning[mujoco.mjtWarning.mjWARN_BADCTRL]
        # Settle at rest (u = 0): only the vertical sinks into the soft contacts; then place the robot at x0.
        mujoco.mj_resetData(m, d)
        if rig.qpos_rest is not None:
            d.qpos[:] = rig.qpos_rest
        self._timestep = float(m.opt.timestep)
        n_settle = int(round(plant.settle_time / self._timestep))
        for done in range(0, n_settle, _SETTLE_CHUNK):  # in chunks: Ctrl-C is honoured while it settles
            checkpoint()
            mujoco.mj_step(plant._settle_model(), d, nstep=min(_SETTLE_CHUNK, n_settle - done))
        self._theta = float(x0[2])
        self._place(x0)
        d.time = 0.0
        self._x = self._measure()
        self._samples = 0
        self._slip_sq = [0.0] * n
        self._slip_max = [0.0] * n
        self._slip_max_t = [0.0] * n
        self._lost = [0] * n
        self._lost_first: list[float | None] = [None] * n
        self._load_min = self.wheel_loads().tolist()
        self._tilt_max = 0.0
        self._cos_tilt_min = 1.0

    def _base_rotation(self) -> np.ndarray:
        R = np.zeros(9)
        self._mj.mju_quat2Mat(R, self.data.qpos[self._qa + 3:self._qa + 7])
        return R.reshape(3, 3)

    def _place(self, x0: np.ndarray) -> None:
        """Rotate and translate the settled robot about the vertical to xi0 (a symmetry of a robot at rest on a
        flat floor), then give base, wheels and rollers the velocities of rolling without slip at xi_dot0."""
        mj, m, d = self._mj, self.model, self.data
        qa, va = self._qa, self._va
        xi, xi_dot = x0[:3], x0[3:]
        q = d.qpos[qa + 3:qa + 7].copy()
        fx = self._base_rotation() @ np.array(self._Fx)
        half = 0.5 * (xi[2] - math.atan2(fx[1], fx[0]))
        qn = np.zeros(4)
        mj.mju_mulQuat(qn, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), q)
        d.qpos[qa + 3:qa + 7] = qn
        R = self._base_rotation()
        p_P = R @ np.array(self._P)  # base origin -> P, world frame
        d.qpos[qa:qa + 2] = xi[:2] - p_P[:2]
        spin = np.array([0.0, 0.0, xi_dot[2]])
        d.qvel[:] = 0.0
        d.qvel[va:va + 3] = np.array([xi_dot[0], xi_dot[1], 0.0]) - np.cross(spin, p_P)
        d.qvel[va + 3:va + 6] = R.T @ spin  # free-joint spin is in the body frame
        d.qvel[self._wheel_dof] = self._wheel_sign * (wheel_matrix(xi[2], self.plant.robot) @ xi_dot) / self._r  # (8)
        mj.mj_forward(m, d)
        # Spin each roller so that its lowest point does not move across the rolling direction, as the floor
        # would impose on a roller in contact (a roller off the floor spins freely anyway).
        jacp = np.zeros((3, m.nv))
        for body, joint, rho in self._rig.rollers:
            dof = m.jnt_dofadr[joint]
            mj.mj_jac(m, d, jacp, None, d.xanchor[joint] - np.array([0.0, 0.0, rho]), body)
            w = jacp[:2, dof]
            if w @ w > 1e-14:
                d.qvel[dof] -= (jacp[:2] @ d.qvel) @ w / (w @ w)
        mj.mj_forward(m, d)

    def _measure(self) -> np.ndarray:
        """[xi, xi_dot] of P from MuJoCo's state, theta unwrapped to stay continuous with the previous sample."""
        d, qa, va = self.data, self._qa, self._va
        x, y, _, qw, qx, qy, qz = d.qpos[qa:qa + 7].tolist()
        vx, vy, _, wx, wy, wz = d.qvel[va:va + 6].tolist()
        # The base's rotation from its quaternion (rows of R), then F's x-axis, P and the spin in the world frame.
        r0 = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy))
        r1 = (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx))
        r2 = (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy))
        fx, P = self._Fx, self._P
        yaw = math.atan2(r1[0] * fx[0] + r1[1] * fx[1] + r1[2] * fx[2], r0[0] * fx[0] + r0[1] * fx[1] + r0[2] * fx[2])
        self._theta += _wrap(yaw - self._theta)
        px = r0[0] * P[0] + r0[1] * P[1] + r0[2] * P[2]
        py = r1[0] * P[0] + r1[1] * P[1] + r1[2] * P[2]
        pz = r2[0] * P[0] + r2[1] * P[1] + r2[2] * P[2]
        ox = r0[0] * wx + r0[1] * wy + r0[2] * wz
        oy = r1[0] * wx + r1[1] * wy + r1[2] * wz
        oz = r2[0] * wx + r2[1] * wy + r2[2] * wz
        # v_P = v_base + omega x (R P): the free joint's linear velocity is that of the base origin, world frame.
        self._xl = [x + px, y + py, self._theta, vx + oy * pz - oz * py, vy + oz * px - ox * pz, oz]
        return np.array(self._xl)

    # ------------------------------------------------------------------ PlantRun contract
    @property
    def time(self) -> float:
        """Simulated time since x0 [s]."""
        return float(self.data.time)

    def output(self) -> np.ndarray:
        """[xi, xi_dot] of P in the world frame, shape (6,), a fresh array; theta is continuous (unwrapped)
        from x0's. All NaN once the physics has failed (see ``summary()['failure']``)."""
        if self._failed is not None:
            return np.full(6, np.nan)
        return self._x.copy()

    def step(self, u: np.ndarray, dt: float) -> None:
        """Hold the voltages u (N,) for dt seconds: dt / timestep MuJoCo steps (dt must be a whole multiple)."""
        ts = self._timestep
        nstep = int(round(dt / ts)) if math.isfinite(dt) else 0
        if nstep < 1 or abs(nstep * ts - dt) > 1e-9 * max(1.0, dt):
            raise ValueError(f"dt = {dt!r}: must be a whole multiple of the plant's timestep {ts:g} s "
                             f"(e.g. sample_time = {max(1, nstep) * ts:g})")
        u = np.asarray(u, dtype=float)
        if u.shape != (self._n,):
            raise ValueError(f"u must have shape ({self._n},), got {u.shape}")
        if self._failed is not None:
            return
        if not math.isfinite(float(u.sum())):
            self._failed = f"non-finite voltage u = {u.tolist()} at t = {self.time:.6g} s"
            return
        d = self.data
        t0, before, ctrl_before = d.time, self._badqacc.number, self._badctrl.number
        if self._inductive is None:
            d.ctrl[self._ctrl] = self._ctrl_sign * u
            self._mj.mj_step(self.model, d, nstep=nstep)
        else:
            self._step_inductive(u, nstep)
        if self._badctrl.number != ctrl_before:  # MuJoCo zeroes a control beyond 1e10 instead of applying it
            self._failed = f"voltage u = {u.tolist()} beyond what MuJoCo applies (1e10) at t = {t0:.6g} s"
            return
        if self._badqacc.number != before or not math.isfinite(float(np.sum(d.qpos))):
            # MuJoCo resets the state after a bad acceleration: never report that teleport as the robot's motion.
            self._failed = (f"MuJoCo's physics became unstable (bad acceleration) between t = {t0:.6g} and "
                            f"{t0 + dt:.6g} s; lower the voltages or the timestep")
            return
        self._x = self._measure()
        self._record()
        if self._tilt_max > _TIPPED:
            self._failed = f"the robot tipped over (tilt {math.degrees(self._tilt_max):.0f} deg) at t = {d.time:.6g} s"

    def _step_inductive(self, u: np.ndarray, nstep: int) -> None:
        """``nstep`` MuJoCo steps one at a time: a motor with inductance is driven by the current it tends to,
        (u - k_e omega) / R, with omega its wheel's speed at the start of each step."""
        d, inductive, k_e, R = self.data, *self._inductive
        for _ in range(nstep):
            omega = d.qvel[self._wheel_dof] * self._wheel_sign
            d.ctrl[self._ctrl] = self._ctrl_sign * np.where(inductive, (u - k_e * omega) / R, u)
            self._mj.mj_step(self.model, d)

    def currents(self) -> np.ndarray:
        """The motor currents now [A], shape (N,): the actuators' activations (NaN for a motor without
        inductance, whose current has no state)."""
        adr = self.model.actuator_actadr[self._ctrl]
        return np.where(adr >= 0, self.data.act[np.maximum(adr, 0)] if self.model.na else np.nan, np.nan)

    def summary(self) -> dict:
        """JSON-safe diagnostics of the run so far, sampled at the end of each ``step``, per wheel: slip
        |r omega_i - (H xi_dot)_i| RMS and maximum [m/s] (and when the maximum happened), the fraction of samples
        with no roller touching the floor and the first such time, the smallest normal load [N]; the largest tilt
        of the base [deg]; and the failure, if the physics failed (else None)."""
        k = max(self._samples, 1)
        return {
            "plant": "mujoco",
            "samples": self._samples,
            "slip_rms": [math.sqrt(v / k) for v in self._slip_sq],
            "slip_max": list(self._slip_max),
            "slip_max_t": list(self._slip_max_t),
            "contact_lost": any(self._lost),
            "contact_loss_fraction": [v / k for v in self._lost],
            "contact_loss_first_t": list(self._lost_first),
            "normal_load_min": [max(0.0, v) for v in self._load_min],
            "tilt_max_deg": math.degrees(self._tilt_max),
            "failure": self._failed,
        }

    # ------------------------------------------------------------------ per-wheel diagnostics, now
    def wheel_slip(self) -> np.ndarray:
        """Slip speed of each wheel now, |r omega_i - (H xi_dot)_i| [m/s], shape (N,): how far the rolling
        constraint (8) is from holding (including the tiny rolling-radius ripple and contact compliance)."""
        qvel, r = self.data.qvel, self._r
        return np.array([abs(r * sg * qvel[dof] - h)  # (8)
                         for dof, sg, h in zip(self._wheel_dof_list, self._wheel_sign_list, self._rolling(),
                                               strict=True)])

    def _rolling(self) -> list[float]:
        """(H xi_dot)_i of (8)-(9) at the current output, per wheel: r omega_i when nothing slips."""
        _, _, th, xd, yd, thd = self._xl
        if self._rows is None:
            l = self._l
            return [math.sin(th + al) * xd - math.cos(th + al) * yd - l * thd for al in self._alpha_list]
        c, s = math.cos(th), math.sin(th)
        return [(c * kx - s * ky) * xd + (s * kx + c * ky) * yd + q * thd for kx, ky, q in self._rows]

    def wheel_loads(self) -> np.ndarray:
        """Normal force of the floor on each wheel now [N], shape (N,) (from MuJoCo contact sensors)."""
        return -self.data.sensordata[self._sensor + 3]

    def wheel_contacts(self) -> np.ndarray:
        """Whether each wheel touches the floor now (some roller in contact), shape (N,) bool."""
        return self.data.sensordata[self._sensor] > 0.0

    def wheel_angles(self) -> np.ndarray:
        """Each wheel's hinge angle now [rad], shape (N,), signed as (8) (r d/dt = (H xi_dot)_i without slip):
        what a wheel encoder reads, slip included."""
        m = self.model
        qpos = [int(m.jnt_qposadr[m.dof_jntid[dof]]) for dof in self._wheel_dof_list]
        return self._wheel_sign * self.data.qpos[qpos]

    def _record(self) -> None:
        """Fold the current slip, contact and tilt into the run's diagnostics (plain floats: ~3 us a step)."""
        d = self.data
        t = d.time
        qvel, sd = d.qvel, d.sensordata
        r = self._r
        self._samples += 1
        rolling = self._rolling()
        for i in range(self._n):
            omega = float(qvel[self._wheel_dof_list[i]]) * self._wheel_sign_list[i]
            slip = abs(omega * r - rolling[i])
            self._slip_sq[i] += slip * slip
            if slip > self._slip_max[i]:
                self._slip_max[i], self._slip_max_t[i] = slip, t
            adr = self._sensor_list[i]
            if sd[adr] <= 0.0:
                self._lost[i] += 1
                if self._lost_first[i] is None:
                    self._lost_first[i] = float(t)
            load = -float(sd[adr + 3])
            if load < self._load_min[i]:
                self._load_min[i] = load
        R, fz = d.xmat[self._base], self._Fz
        cz = R[6] * fz[0] + R[7] * fz[1] + R[8] * fz[2]  # cos of the tilt: F's z axis against the vertical
        if cz < self._cos_tilt_min:
            self._cos_tilt_min = cz
            self._tilt_max = math.acos(max(-1.0, min(1.0, cz)))
