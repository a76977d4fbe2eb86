"""Your robot in MuJoCo: a plant loaded from a user's MJCF or URDF file, its paper parameters derived from the model.

:class:`MjcfPlant` reads the model with MuJoCo itself (``mujoco.MjSpec.from_file``; MuJoCo compiles URDF too) and
finds in it what Section II needs:

- **the base**: the one body with a free joint (a URDF gets one on its root link: URDF has no floating base);
- **the wheels**: the hinge joints that actuators drive, and under each the passive **rollers** (the hinges no
  actuator drives) and the collision geoms that touch the floor;
- **the geometry** of (9): each axle's direction e_i is turned outward, alpha_i is its angle from the base x-axis
  (ERRATA 2), and P is the point from which every wheel's contact lies the same distance l along its axle,
  e_i . (c_i - P) = l. Only e_i and that distance enter H of (9) and the wheel forces' moments, so this fits (9)
  exactly whether or not the axles pass through P; r is the axle's mean height above the lowest point of the
  wheel's collision geoms as the wheel turns;
- **the physics**: m, the centre of mass (d, phi) from P and the yaw inertia J about it (12), of the whole robot
  with its wheels at their model angles; a_i and b_i of (18) from the actuator (``motor``: gear; ``general``: gain
  and velocity bias; ``velocity``: kv, so a = b = kv and u a speed set-point) and the hinge's damping; the
  wheel-side spin inertia (hub, rollers and armature about the axle) as :attr:`MjcfPlant.wheel_inertia`.

Everything the paper's model cannot express, or that makes the model misbehave in MuJoCo, is a
:class:`Finding` with the numbers behind it and a remedy (:attr:`MjcfPlant.findings`). What cannot be driven at
all (no free body, no actuated wheel, a position servo, a geometry without rank 3) raises :class:`MjcfError`,
one line.

Conventions of the run (shared with :class:`~omniadapt.plants.mujoco.MujocoPlant`): the output is [xi, xi_dot]
of P in the world frame, theta the yaw of the base x-axis; omega_i turns about the outward axle, positive rolling
the wheel's contact along (sin(theta + alpha_i), -cos(theta + alpha_i)); the wheels are numbered counter-clockwise
from the base x-axis unless ``wheels`` names them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import finite_scalar, positive_scalar, whole_number
from ..findings import LEVELS, Finding  # noqa: F401  (re-exported: omniadapt.plants.mjcf.Finding)
from ..model import Geometry, Physics, Robot, Wheel, wheel_gram
from .mujoco import GRAVITY, MujocoRun, Rig, _require_mujoco, damped_for_settling, static_loads, support_margins

#: The largest model file read [bytes]: a robot's MJCF or URDF is kilobytes (meshes are separate files).
MAX_MODEL_BYTES = 16 << 20
#: Bodies and joints a model may have: checked before anything loops over them per wheel angle.
MAX_BODIES = 5000

INTEGRATORS = {"euler": 0, "rk4": 1, "implicit": 2, "implicitfast": 3}
# Stability limit of each explicit integrator for a velocity feedback tau = -k omega on inertia I: the step is
# stable while k dt / I stays below it (Euler: |1 - q| < 1; RK4: its real-axis stability interval).
_STABLE_Q = {0: 2.0, 1: 2.785}
_WHEEL_ANGLES = 360  # wheel angles the rim is sampled at (radius, ripple, gaps)
_GAP = 0.01  # a rim whose lowest point varies by more than this share of r has gaps between its rollers
_LOW_LOAD = 0.02  # share of the weight below which a wheel's normal load is "tiny"
_SIDE_ACCEL = 2.0  # [m/s^2] the sideways acceleration a roller must follow (a brisk robot's)
_SIDE_SPEED = 1.0  # [m/s] the sideways speed at which roller damping must not exceed the friction available


class MjcfError(ValueError):
    """A model file that cannot be driven as an omni robot, with a one-line reason and remedy."""


def _load_spec(source):
    """An MjSpec of ``source`` (a path or an MjSpec, copied) and whether it is a URDF."""
    import mujoco

    if isinstance(source, mujoco.MjSpec):
        return source.copy(), False
    if not isinstance(source, (str, Path)):
        raise MjcfError(f"source = {source!r}: must be the path of an MJCF or URDF file, or a mujoco.MjSpec")
    path = Path(source)
    try:
        with open(path, "rb") as fh:
            head = fh.read(MAX_MODEL_BYTES + 1)
    except FileNotFoundError:
        raise MjcfError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise MjcfError(f"{path}: is a folder, not a model file") from None
    except OSError as exc:
        raise MjcfError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    if len(head) > MAX_MODEL_BYTES:
        raise MjcfError(f"{path}: larger than {MAX_MODEL_BYTES >> 20} MiB; a robot's MJCF or URDF is kilobytes")
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff \t\r\n")
    if not text.startswith("<"):
        raise MjcfError(f"{path}: not an XML file (MJCF or URDF)")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        reason = " ".join(str(exc).split())
        raise MjcfError(f"{path}: MuJoCo cannot read it ({reason[:200]})") from None
    return spec, "<robot" in text[:4096].split("<mujoco")[0]


def _collides(m, g1: int, g2: int) -> bool:
    return bool((m.geom_contype[g1] & m.geom_conaffinity[g2]) or (m.geom_contype[g2] & m.geom_conaffinity[g1]))


def _subtree(m, root: int) -> list[int]:
    """The bodies of ``root``'s subtree (root included), in id order."""
    inside = {root}
    for b in range(root + 1, m.nbody):
        if m.body_parentid[b] in inside:
            inside.add(b)
    return sorted(inside)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class _Wheel:
    """One wheel as found in the model (its paper index is its place in the plant's wheel order)."""

    joint: int
    dof: int
    body: int
    actuator: int
    sign: float  # +1: the hinge axis points outward; -1: inward
    ctrl_sign: float  # ctrl = ctrl_sign u, so that a_i > 0 and u means what input_meaning says
    alpha: float
    centre: np.ndarray  # contact-ring centre on the axle, planar frame (3,)
    r: float
    ripple: float
    gap_share: float
    rho: float
    a: float
    b: float
    inertia: float
    geoms: tuple[int, ...]
    rollers: tuple[int, ...]  # roller joints


@dataclass(frozen=True)
class MjcfPlant:
    """A sampled-mode plant from a user's robot model: an MJCF file, a URDF file or a ``mujoco.MjSpec``.

    Parameters
    ----------
    source : str, Path or mujoco.MjSpec
        The model. Meshes and includes are found relative to the file, as MuJoCo does.
    wheels : sequence of str, optional
        The paper's wheels 1..N by name (an actuator's or its hinge joint's); default: every actuated hinge,
        counter-clockwise from the base x-axis. A model without actuators gets a ``motor`` (tau = u, N m) on each
        named wheel (a URDF without ``wheels``: on each hinge that carries passive rollers).
    timestep : float, optional
        MuJoCo's step [s], replacing the model's ``<option timestep>``; it must divide the sample time.
    integrator : {"euler", "rk4", "implicit", "implicitfast"}, optional
        Replaces the model's integrator (``implicitfast`` treats a stiff velocity servo implicitly).
    friction : float, optional
        Coulomb coefficient of the floor and of every wheel's collision geoms (MuJoCo takes the larger of two);
        default: the model's.
    noslip_iterations : int, optional
        MuJoCo's no-slip post-processor iterations (default: the model's).
    settle_time : float
        Time the robot rests on the floor before t = 0 (its planar pose is then reset exactly to x0) [s].
    sample_time : float
        The sample time the plant will be stepped at [s]: only checked against the timestep (a finding).
    """

    source: object
    wheels: tuple[str, ...] | None = None
    timestep: float | None = None
    integrator: str | None = None
    friction: float | None = None
    noslip_iterations: int | None = None
    settle_time: float = 0.3
    sample_time: float = 1e-3
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _require_mujoco()
        import mujoco

        if isinstance(self.source, (str, Path)):
            object.__setattr__(self, "source", str(self.source))
        elif not isinstance(self.source, mujoco.MjSpec):
            raise MjcfError(f"source = {self.source!r}: must be the path of an MJCF or URDF file, or a mujoco.MjSpec")
        if self.wheels is not None:
            if isinstance(self.wheels, str) or not all(isinstance(w, str) for w in self.wheels):
                raise ValueError(f"wheels = {self.wheels!r}: must be a list of actuator or joint names")
            object.__setattr__(self, "wheels", tuple(self.wheels))
        if self.timestep is not None:
            ts = positive_scalar("timestep", self.timestep)
            if ts > 0.01:
                raise ValueError(f"timestep = {ts!r}: must be <= 0.01 s (contact needs small steps; 1e-3 is typical)")
            object.__setattr__(self, "timestep", ts)
        if self.integrator is not None and self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator = {self.integrator!r}: accepted: {', '.join(INTEGRATORS)}")
        if self.friction is not None:
            object.__setattr__(self, "friction", positive_scalar("friction", self.friction))
        if self.noslip_iterations is not None:
            object.__setattr__(self, "noslip_iterations",
                               whole_number("noslip_iterations", self.noslip_iterations, 0, 1000))
        st = finite_scalar("settle_time", self.settle_time)
        if not 0.0 <= st <= 10.0:
            raise ValueError(f"settle_time = {st!r}: must be within [0, 10] s")
        object.__setattr__(self, "settle_time", st)
        object.__setattr__(self, "sample_time", positive_scalar("sample_time", self.sample_time))
        self._analyse()

    def __getstate__(self):  # the compiled model is rebuilt on demand, never pickled
        state = dict(self.__dict__)
        state["_cache"] = {}
        if not isinstance(self.source, str):
            pristine = self.source.copy()
            pristine.compile()  # MuJoCo writes a spec's XML from its compiled form
            state["source"] = pristine.to_xml()
            state["_from_xml"] = True
        return state

    def __setstate__(self, state):
        import mujoco

        if state.pop("_from_xml", False):
            state["source"] = mujoco.MjSpec.from_string(state["source"])
        self.__dict__.update(state)
        self._analyse()

    # ------------------------------------------------------------------ what the plant found
    @property
    def robot(self) -> Robot:
        """The derived Robot: r, l, alpha of the wheels and the nominal m, J, (d, phi), a, b and the wheels' spin
        inertia I_w (:attr:`wheel_inertia`; see the module)."""
        return self._cache["robot"]

    @property
    def findings(self) -> tuple[Finding, ...]:
        """Everything found in the model, errors first, each with its numbers and a remedy."""
        return self._cache["findings"]

    def engine_steps(self, t_final: float) -> float:
        """MuJoCo steps of a run of ``t_final`` s, its settling included: what ``Budget.engine_steps`` bounds.

        Parameters
        ----------
        t_final : float
            The run's length [s].

        Returns
        -------
        float
        """
        return (self.settle_time + t_final) / float(self.model.opt.timestep)

    @property
    def wheel_inertia(self) -> float:
        """Each wheel's spin inertia about its axle [kg m^2]: the hub, the rollers' share and the joint armature
        (the hinge's diagonal of MuJoCo's mass matrix); the mean if the wheels differ (then a finding)."""
        return self._cache["wheel_inertia"]

    @property
    def input_meaning(self) -> str:
        """One line: what u is for this robot (a voltage, a speed set-point, a torque)."""
        return self._cache["input_meaning"]

    @property
    def u_max(self) -> float | None:
        """The largest |u| every wheel's ``ctrlrange`` allows (None if unlimited): pass it to ``simulate``."""
        return self._cache["u_max"]

    @property
    def wheel_map(self) -> tuple[dict, ...]:
        """Per paper wheel i: actuator and joint names, the hinge's sign against the outward axle, alpha_i,
        the wheel's distance and radius, and a_i, b_i of (18)."""
        return self._cache["wheel_map"]

    @property
    def model(self):
        """The compiled ``mujoco.MjModel`` the plant steps (the file's model, with whatever was added)."""
        return self._cache["model"]

    @property
    def rig(self) -> Rig:
        """Where a run finds base, P, wheels (with their signs), rollers and contact sensors in :attr:`model`."""
        return self._cache["rig"]

    @property
    def P(self) -> np.ndarray:
        """The paper's reference point P in the base body's frame [m] (3,): the output xi is its pose."""
        return np.array(self.rig.P)

    def _settle_model(self):
        if "settle" not in self._cache:
            p = self.robot.physics
            self._cache["settle"] = damped_for_settling(self.model, self.rig, p.m, p.J)
        return self._cache["settle"]

    def start(self, x0: np.ndarray) -> MujocoRun:
        """A fresh run from x0 = [xi, xi_dot] (6,) of P: the robot settles on the floor at rest, then its planar
        pose is set to xi and every wheel and roller speed to the rolling that xi_dot implies."""
        from .._checks import vector

        return MujocoRun(self, vector("x0", x0, 6))

    def __repr__(self) -> str:
        src = self.source if isinstance(self.source, str) else "<MjSpec>"
        return f"MjcfPlant({src!r}, timestep={self.model.opt.timestep:g})"

    # ------------------------------------------------------------------ analysis
    def _analyse(self) -> None:
        import mujoco

        findings: list[Finding] = []
        spec, is_urdf = _load_spec(self.source)
        where = self.source if isinstance(self.source, str) else "the MjSpec"
        if self.timestep is not None:
            spec.option.timestep = self.timestep
        if self.integrator is not None:
            spec.option.integrator = INTEGRATORS[self.integrator]
        if self.noslip_iterations is not None:
            spec.option.noslip_iterations = self.noslip_iterations
        if is_urdf and not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in spec.joints):
            roots = [b for b in spec.bodies if b.parent is not None and b.parent.name == spec.worldbody.name
                     and b.name != spec.worldbody.name]
            if len(roots) == 1:
                roots[0].add_freejoint()
                findings.append(Finding("info", "free_joint_added", f"URDF has no floating base: gave its root link "
                                        f"{roots[0].name!r} a free joint"))
        m0 = self._compile(spec, where)
        if m0.nbody > MAX_BODIES or m0.njnt > MAX_BODIES:
            raise MjcfError(f"{where}: {m0.nbody} bodies and {m0.njnt} joints, more than {MAX_BODIES}; an omni "
                            "robot has a few hundred")
        free = [j for j in range(m0.njnt) if int(m0.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        if not free:
            raise MjcfError(f"{where}: no free body; the robot's base needs a <freejoint/> (it moves on the floor)")
        if len(free) > 1:
            names = ", ".join(repr(m0.body(m0.jnt_bodyid[j]).name) for j in free)
            raise MjcfError(f"{where}: {len(free)} free bodies ({names}); omniadapt drives one robot: remove the "
                            "others or fix them to the world")
        base = int(m0.jnt_bodyid[free[0]])
        bodies = set(_subtree(m0, base))
        joints, acts = self._wheel_joints(spec, m0, bodies, where, findings, is_urdf)
        # The floor: a plane in the world body; the robot's contacts are checked against it.
        planes = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
        if planes:
            floor_spec = planes[0]
            floor_spec.name = floor_spec.name or "omniadapt_floor"
        else:
            floor_spec = spec.worldbody.add_geom(name="omniadapt_floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                                 size=[0, 0, 0.05])
            findings.append(Finding("info", "floor_added", "the model has no floor (a plane in the world body): "
                                    "added one at z = 0 (contype = conaffinity = 1, friction 1)"))
        if self.friction is not None:
            for g in spec.geoms:
                g.friction[0] = self.friction
        for k, jname in enumerate(joints):
            wb = spec.joint(jname).parent
            if not wb.name:
                wb.name = f"omniadapt_wheel{k + 1}"
            s = spec.add_sensor(name=f"omniadapt_contact{k + 1}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                                objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=wb.name,
                                reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=floor_spec.name)
            s.intprm[:3] = [3, 3, 1]  # data = found | force, reduce = net force, one result
        m = self._compile(spec, where)
        self._cache["model"] = m
        floor = m.geom(floor_spec.name).id
        self._derive(m, base, joints, acts, floor, findings, where)

    def _compile(self, spec, where):
        try:
            return spec.compile()
        except ValueError as exc:
            reason = " ".join(str(exc).split())
            raise MjcfError(f"{where}: MuJoCo cannot compile it ({reason[:200]})") from None

    def _wheel_joints(self, spec, m, bodies, where, findings, is_urdf) -> tuple[list[str], list[str]]:
        """Names of the wheel hinges and their actuators, in the order ``wheels`` gives or model order."""
        import mujoco

        hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
        joint_trn = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
        driven: dict[str, str] = {}
        for k in range(m.nu):
            name = m.actuator(k).name or f"actuator {k}"
            j = int(m.actuator_trnid[k, 0])
            if int(m.actuator_trntype[k]) not in joint_trn or int(m.jnt_type[j]) != hinge:
                findings.append(Finding("warning", "actuator_unmapped", f"actuator {name!r} drives no hinge joint "
                                        "(a tendon, site or slide): it is not a wheel and stays at ctrl = 0"))
                continue
            if int(m.jnt_bodyid[j]) not in bodies:
                continue
            if m.actuator_biasprm[k, 1] != 0.0:
                kp = -m.actuator_biasprm[k, 1]
                raise MjcfError(f"{where}: actuator {name!r} is a position servo (kp = {kp:g}): it holds a wheel "
                                "angle, which tau = a u - b omega of (18) cannot express; use <velocity kv=...> or "
                                "<motor> on the wheels")
            jn = m.joint(j).name
            if jn in driven:
                raise MjcfError(f"{where}: wheel joint {jn!r} is driven by two actuators ({driven[jn]!r}, {name!r});"
                                " give each wheel one")
            driven[jn] = m.actuator(k).name
        if not driven:
            wanted = self.wheels
            if wanted is None and m.nu == 0 and is_urdf:
                # No actuators at all (a URDF): the wheels are the hinges whose subtrees carry passive hinges.
                wanted = tuple(m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == hinge
                               and m.jnt_bodyid[j] in bodies and self._carries_rollers(m, j))
            unnamed = [w for w in (wanted or ()) if w not in {m.joint(j).name for j in range(m.njnt)}]
            if not wanted or unnamed:
                raise MjcfError(f"{where}: no actuated wheel (no actuator drives a hinge of the robot); add a "
                                "<motor> or <velocity> actuator per wheel, or name the wheel joints with wheels=[...]")
            for k, jn in enumerate(wanted):
                act = spec.add_actuator(name=f"omniadapt_motor{k + 1}", target=jn,
                                        trntype=mujoco.mjtTrn.mjTRN_JOINT)
                act.gainprm[0] = 1.0
                driven[jn] = act.name
            findings.append(Finding("info", "actuators_added", f"the model has no actuators: added a motor (tau = u "
                                    f"N m) on {', '.join(map(repr, wanted))}"))
        if self.wheels is None:
            return list(driven), list(driven.values())
        by_act = {a: j for j, a in driven.items()}
        joints = []
        for w in self.wheels:
            j = w if w in driven else by_act.get(w)
            if j is None:
                raise MjcfError(f"wheels: {w!r} is neither an actuated wheel joint nor a wheel actuator; the model "
                                f"has {', '.join(repr(a) + ' on ' + repr(j) for j, a in driven.items())}")
            if j in joints:
                raise MjcfError(f"wheels: {w!r} names a wheel twice")
            joints.append(j)
        for j in driven:
            if j not in joints:
                findings.append(Finding("info", "actuator_unused", f"actuator {driven[j]!r} on {j!r} is not among "
                                        "wheels=[...]: it stays at ctrl = 0"))
        return joints, [driven[j] for j in joints]

    @staticmethod
    def _carries_rollers(m, joint: int) -> bool:
        import mujoco

        sub = set(_subtree(m, int(m.jnt_bodyid[joint]))) - {int(m.jnt_bodyid[joint])}
        return sum(1 for j in range(m.njnt) if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)
                   and int(m.jnt_bodyid[j]) in sub) >= 3

    def _derive(self, m, base, joint_names, act_names, floor, findings, where) -> None:
        import mujoco

        hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        gravity = np.asarray(m.opt.gravity)
        if d.geom_xmat[floor][8] < 0.9999 or np.abs(gravity[:2]).max() > 1e-9 * np.abs(gravity).max():
            raise MjcfError(f"{where}: the floor or gravity is not level; omniadapt's floor is horizontal, gravity -z")
        R_b = d.xmat[base].reshape(3, 3).copy()
        x_b = d.xpos[base].copy()
        # The planar frame F: x along the base x-axis projected on the floor, z up.
        fx = R_b[:, 0].copy()
        fx[2] = 0.0
        if np.linalg.norm(fx) < 0.5:
            raise MjcfError(f"{where}: the base's x-axis points within 30 deg of the vertical; omniadapt measures "
                            "theta from it: rotate the base frame so that z is up")
        fx = _unit(fx)
        fz = np.array([0.0, 0.0, 1.0])
        R_F = np.column_stack([fx, np.cross(fz, fx), fz])  # F's axes, world frame
        n = len(joint_names)
        if n < 3:
            raise MjcfError(f"{where}: {n} actuated wheel{'s' * (n != 1)} ({', '.join(joint_names)}); an "
                            "omnidirectional robot needs at least 3 (the platform has 3 degrees of freedom)")
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        mu_floor = float(m.geom_friction[floor, 0])
        wheels_raw = []
        for jn, an in zip(joint_names, act_names, strict=True):
            j = m.joint(jn).id
            wb = int(m.jnt_bodyid[j])
            sub = _subtree(m, wb)
            geoms = tuple(g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in sub and _collides(m, g, floor))
            rollers = tuple(k for k in range(m.njnt) if int(m.jnt_type[k]) == hinge and int(m.jnt_bodyid[k]) in sub
                            and int(m.jnt_bodyid[k]) != wb)
            if not geoms:
                raise MjcfError(f"{where}: wheel {jn!r} has no collision geom that can touch the floor (check "
                                "contype/conaffinity of its rollers)")
            axis = d.xaxis[j].copy()
            if abs(axis[2]) > math.sin(math.radians(2.0)):
                raise MjcfError(f"{where}: wheel {jn!r}'s axle is tilted {math.degrees(math.asin(abs(axis[2]))):.1f}"
                                " deg from the horizontal; the paper's wheels turn about horizontal axles")
            # The contact ring's centre: the collision geoms' centroid, on the axle line.
            anchor = d.xanchor[j].copy()
            centroid = d.geom_xpos[list(geoms)].mean(axis=0)
            centre = anchor + axis * float(axis @ (centroid - anchor))
            wheels_raw.append(dict(joint=j, dof=int(m.jnt_dofadr[j]), body=wb, act=m.actuator(an).id, axis=axis,
                                   centre=centre, geoms=geoms, rollers=rollers, name=jn))
        middle = np.mean([w["centre"] for w in wheels_raw], axis=0)
        for w in wheels_raw:
            w["gamma"] = _roller_angle(d, w)
        # Three omni wheels fit (9); any other layout is described wheel by wheel (Geometry.from_wheels), about
        # the wheels' centre, each hinge's positive speed as the model has it.
        general = n != 3 or any(w["gamma"] != math.pi / 2 for w in wheels_raw)
        if general:
            for w in wheels_raw:
                w["sign"], w["e"] = 1.0, w["axis"]
            P_w, l = np.array([middle[0], middle[1], x_b[2]]), 0.0
        else:
            # Outward axles: from the wheels' middle towards each wheel.
            for w in wheels_raw:
                w["sign"] = 1.0 if float(w["axis"] @ (w["centre"] - middle)) >= 0.0 else -1.0
                w["e"] = w["sign"] * w["axis"]
            # P and l: e_i . (c_i - P) = l for every wheel.
            E = np.array([[w["e"][0], w["e"][1], 1.0] for w in wheels_raw])
            rhs = np.array([w["e"][:2] @ w["centre"][:2] for w in wheels_raw])
            if np.linalg.matrix_rank(np.column_stack([E[:, :2], np.ones(3)]), tol=1e-6) < 3:
                raise MjcfError(f"{where}: the wheels cannot give rank 3 (two axles are parallel, so the robot "
                                "cannot turn and translate independently); the paper's wheels point in three "
                                "directions")
            sol = np.linalg.solve(E, rhs)
            P_w, l = np.array([sol[0], sol[1], x_b[2]]), float(sol[2])
            if l <= 0.0:
                raise MjcfError(f"{where}: the wheels' contacts lie behind their axles' common point (l = {l:.4g} "
                                "m); the paper's wheels surround the centre")
        # Radii, ripple and gaps: the lowest point of each wheel's collision geoms as the wheel turns.
        for w in wheels_raw:
            w.update(self._rim(m, w, floor))
        # The robot in F, about P.
        mass = float(m.body_subtreemass[base])
        com_w = d.subtree_com[base].copy()
        to_F = lambda p: R_F.T @ (np.asarray(p) - P_w)  # noqa: E731
        com = to_F(com_w)
        J = 0.0
        for b in _subtree(m, base):
            Rb = d.ximat[b].reshape(3, 3)
            J += float((Rb @ np.diag(m.body_inertia[b]) @ Rb.T)[2, 2])
            J += float(m.body_mass[b] * np.sum((d.xipos[b][:2] - com_w[:2]) ** 2))  # (12): yaw inertia about P_c
        # Actuators -> (18).
        for w in wheels_raw:
            k = w["act"]
            gear, gain = float(m.actuator_gear[k, 0]), float(m.actuator_gainprm[k, 0])
            b2 = float(m.actuator_biasprm[k, 2])
            damping = float(m.dof_damping[w["dof"]])
            w["ctrl_sign"] = w["sign"] * (1.0 if gear * gain >= 0.0 else -1.0)
            w["a"] = abs(gear * gain)
            w["b"] = damping - gear * gear * b2
            w["kv"] = -gear * gear * b2  # the actuator's own velocity feedback (explicit in MuJoCo's Euler)
            w["inertia"] = float(M[w["dof"], w["dof"]])
            w["alpha"] = math.atan2(float(w["e"] @ R_F[:, 1]), float(w["e"] @ R_F[:, 0]))
            if general:  # the contact's angle about P, and the direction a positive speed drives it
                c = to_F(w["centre"])
                drive = R_F.T @ np.cross(w["e"], [0.0, 0.0, 1.0])
                w["contact"], w["alpha"] = (float(c[0]), float(c[1])), math.atan2(c[1], c[0])
                w["drive_angle"] = math.atan2(drive[1], drive[0])
        order = (sorted(range(n), key=lambda i: wheels_raw[i]["alpha"] % (2 * math.pi)) if self.wheels is None
                 else list(range(n)))
        ws = [wheels_raw[i] for i in order]
        names = [m.actuator(w["act"]).name for w in ws]
        for w, name in zip(ws, names, strict=True):
            if w["a"] == 0.0:
                raise MjcfError(f"{where}: actuator {name!r} has zero gain: it cannot drive its wheel")
            if w["b"] < 0.0:
                raise MjcfError(f"{where}: actuator {name!r} has a positive velocity bias ({-w['kv']:g}): it feeds "
                                "energy in (b < 0 in (18)); its biasprm[2] must be <= 0")
        r_all = np.array([w["r"] for w in ws])
        r = float(r_all.mean())
        if np.ptp(r_all) > 0.01 * r and not general:
            raise MjcfError(f"{where}: the wheels' radii differ ({', '.join(f'{x:.4g}' for x in r_all)} m, by "
                            f"{100 * np.ptp(r_all) / r:.1f} %); the paper's wheels share one r")
        alpha = tuple(_wrap_angle(w["alpha"]) for w in ws)
        inertias = np.array([w["inertia"] for w in ws])
        self._cache["wheel_inertia"] = float(inertias.mean())
        try:
            if general:
                geometry = Geometry.from_wheels([Wheel(*w["contact"], w["drive_angle"], w["r"], w["gamma"])
                                                 for w in ws])
                alpha = geometry.alpha
            else:
                geometry = Geometry(r=r, l=l, alpha=alpha)
            physics = Physics(m=mass, J=J, d=float(math.hypot(com[0], com[1])), phi=math.atan2(com[1], com[0]),
                              a=tuple(w["a"] for w in ws), b=tuple(w["b"] for w in ws),
                              I_w=self._cache["wheel_inertia"])
            robot = Robot(geometry, physics)
        except ValueError as exc:
            raise MjcfError(f"{where}: {exc}") from None
        self._cache["robot"] = robot
        self._cache["wheel_map"] = tuple(
            dict(wheel=i + 1, actuator=names[i], joint=ws[i]["name"], sign=int(ws[i]["sign"]), alpha=alpha[i],
                 l=geometry.wheels[i].distance if general else l, r=float(ws[i]["r"]), a=ws[i]["a"], b=ws[i]["b"],
                 inertia=float(ws[i]["inertia"]), **({"roller_angle": ws[i]["gamma"]} if general else {}))
            for i in range(n))
        self._cache["input_meaning"] = self._meaning(m, ws)
        self._cache["u_max"] = self._ctrl_limit(m, ws, names, findings)
        # The run's rig: P and F in the base frame, and the pose the robot settles from (lowered onto the floor).
        rollers = tuple((int(m.jnt_bodyid[k]), int(k), w["rho"]) for w in ws for k in w["rollers"])
        free = int(m.body_jntadr[base])
        qpos_rest = d.qpos.copy()
        drop = min(w["lowest"] for w in ws) - float(d.geom_xpos[floor][2])
        qpos_rest[int(m.jnt_qposadr[free]) + 2] -= drop
        self._cache["rig"] = Rig(
            base=base, free_qpos=int(m.jnt_qposadr[free]), free_dof=int(m.jnt_dofadr[free]),
            P=tuple(float(v) for v in R_b.T @ (P_w - x_b)), R_bF=tuple(tuple(map(float, row)) for row in R_b.T @ R_F),
            wheel_dof=tuple(w["dof"] for w in ws), wheel_sign=tuple(w["sign"] for w in ws),
            ctrl=tuple(int(w["act"]) for w in ws), ctrl_sign=tuple(w["ctrl_sign"] for w in ws),
            sensor=tuple(int(m.sensor_adr[m.sensor(f"omniadapt_contact{k + 1}").id]) for k in order),
            rollers=rollers, qpos_rest=tuple(map(float, qpos_rest)))
        self._check(m, d, M, robot, ws, names, to_F, com, mu_floor, findings)
        self._contacts_at_rest(m, base, qpos_rest, floor, {g for w in ws for g in w["geoms"]}, findings)
        rank = {"error": 0, "warning": 1, "info": 2}
        self._cache["findings"] = tuple(sorted(findings, key=lambda f: rank[f.level]))

    def _rim(self, m, w, floor) -> dict:
        """The wheel's radius r (mean axle height over its lowest point as it turns), the ripple of that height,
        the share of the turn spent more than _GAP r above the highest support, and the rollers' radius rho."""
        import mujoco

        d = mujoco.MjData(m)
        qadr = int(m.jnt_qposadr[w["joint"]])
        q0 = float(m.qpos0[qadr])
        depth, rho, lowest0 = [], [], None
        roller_bodies = {int(m.jnt_bodyid[k]): k for k in w["rollers"]}
        for step in range(_WHEEL_ANGLES):
            d.qpos[:] = m.qpos0
            d.qpos[qadr] = q0 + 2.0 * math.pi * step / _WHEEL_ANGLES
            mujoco.mj_kinematics(m, d)
            dist = [mujoco.mj_geomDistance(m, d, g, floor, 1e3, None) for g in w["geoms"]]
            k = int(np.argmin(dist))
            low = float(d.geom_xpos[floor][2]) + dist[k]
            if step == 0:
                lowest0 = low
            centre = d.xanchor[w["joint"]] + d.xaxis[w["joint"]] * float(
                d.xaxis[w["joint"]] @ (w["centre"] - d.xanchor[w["joint"]]))
            depth.append(float(centre[2]) - low)
            body = int(m.geom_bodyid[w["geoms"][k]])
            # A body may sit below a roller's own body (a geom frame): walk up to the roller joint's body.
            while body not in roller_bodies and body > 0 and body != w["body"]:
                body = int(m.body_parentid[body])
            if body in roller_bodies:
                rho.append(float(d.xanchor[roller_bodies[body]][2]) - low)
        depth = np.array(depth)
        r = float(depth.mean())
        gap = float(np.mean(depth < depth.max() - _GAP * r))
        return dict(r=r, ripple=float(np.ptp(depth)), gap_share=gap, lowest=lowest0,
                    rho=float(np.median(rho)) if rho else 0.0, rho_found=bool(rho))

    @staticmethod
    def _meaning(m, ws) -> str:
        import mujoco

        kinds = []
        for w in ws:
            k = w["act"]
            if int(m.actuator_dyntype[k]) != int(mujoco.mjtDyn.mjDYN_NONE):
                kinds.append("filtered")
            elif w["kv"] > 0.0 and abs(w["kv"] - w["a"]) <= 1e-9 * w["a"]:
                kinds.append("speed")
            elif w["b"] > 0.0:
                kinds.append("voltage")
            else:
                kinds.append("torque")
        kind = kinds[0] if len(set(kinds)) == 1 else "mixed"
        gears = {float(abs(m.actuator_gear[w["act"], 0])) for w in ws}
        if kind == "speed":
            shaft = "the wheel's" if gears == {1.0} else "the motor's (gear " + ", ".join(f"{g:g}" for g in gears) + ")"
            return (f"u is {shaft} speed set-point [rad/s] about the outward axle: velocity servo tau = kv (u - omega),"
                    f" kv = {_list(w['a'] for w in ws)} N m s (a = b = kv in (18))")
        if kind == "torque":
            if all(abs(w["a"] - 1.0) < 1e-12 for w in ws):
                return "u is the wheel torque [N m] about the outward axle (motor, tau = u)"
            return (f"u is a torque command: tau = a u [N m], a = {_list(w['a'] for w in ws)} N m per "
                    "unit (motor gear x gain)")
        if kind == "voltage":
            return ("u is a DC motor's voltage-like command: tau = a u - b omega of (18), a = "
                    f"{_list(w['a'] for w in ws)}, b = {_list(w['b'] for w in ws)}")
        return "u is each actuator's ctrl (mixed or filtered actuators: see the findings); (18) holds only roughly"

    @staticmethod
    def _ctrl_limit(m, ws, names, findings) -> float | None:
        limits = []
        for w, name in zip(ws, names, strict=True):
            k = w["act"]
            if not m.actuator_ctrllimited[k]:
                continue
            lo, hi = (float(v) for v in m.actuator_ctrlrange[k])
            lo_u, hi_u = (lo, hi) if w["ctrl_sign"] > 0 else (-hi, -lo)
            if lo_u >= 0.0 or hi_u <= 0.0:
                findings.append(Finding("error", "ctrlrange", f"actuator {name!r}: ctrlrange [{lo:g}, {hi:g}] "
                                        "does not contain 0, so its wheel can turn one way only; make it [-u, u]"))
                continue
            if abs(lo_u + hi_u) > 1e-9 * max(hi_u, -lo_u):
                findings.append(Finding("info", "ctrlrange", f"actuator {name!r}: ctrlrange [{lo:g}, {hi:g}] is not "
                                        f"symmetric; u_max is its smaller side, {min(-lo_u, hi_u):g}"))
            limits.append(min(-lo_u, hi_u))
        if limits and len(limits) < len(ws):
            findings.append(Finding("info", "ctrlrange", "only some wheels have a ctrlrange; u_max is theirs"))
        return min(limits) if limits else None

    def _check(self, m, d, M, robot, ws, names, to_F, com, mu_floor, findings) -> None:
        import mujoco

        g, p = robot.geometry, robot.physics
        weight = p.m * GRAVITY
        contacts = np.array([to_F(w["centre"])[:2] for w in ws])
        loads = static_loads(contacts, com[:2], p.m)  # N > 3: the loads of equally stiff contacts
        if len(ws) == 3:
            margins, inradius, shape = _triangle_margins(contacts, com[:2])
        else:
            margins, inradius = support_margins(contacts, com[:2])
            shape = "polygon"
        worst = int(np.argmin(margins))
        if margins[worst] <= 0.0:
            findings.append(Finding("error", "com_outside", f"the centre of mass (d = {p.d:.4g} m, phi = "
                                    f"{math.degrees(p.phi):.1f} deg from P) lies {-margins[worst] * 1e3:.1f} mm "
                                    f"outside the {shape} of wheel contacts: the robot tips over; move mass towards "
                                    "the middle"))
        elif margins[worst] < 0.1 * inradius:
            findings.append(Finding("warning", "com_near_edge", f"the centre of mass lies {margins[worst] * 1e3:.1f} "
                                    f"mm inside the {shape} of wheel contacts ({100 * margins[worst] / inradius:.0f} "
                                    f"% of its inradius {inradius * 1e3:.0f} mm): accelerating outward tips it; move "
                                    "mass towards the middle"))
        for i, N in enumerate(loads):
            if 0.0 < N < _LOW_LOAD * weight:
                findings.append(Finding("warning", "low_load", f"wheel {i + 1} ({names[i]!r}) carries {N:.3g} N of the "
                                        f"{weight:.3g} N weight ({100 * N / weight:.1f} %): it slips at the smallest "
                                        f"force (mu N = {mu_floor * N:.3g} N); move the centre of mass towards it"))
        for i, w in enumerate(ws):
            name = names[i]
            mu = max(mu_floor, max(float(m.geom_friction[gg, 0]) for gg in w["geoms"]))  # MuJoCo: the larger
            N = max(float(loads[i]), 0.0)
            if not w["rollers"]:
                findings.append(Finding("error", "no_rollers", f"wheel {i + 1} ({name!r}) has no passive rollers "
                                        "(no hinge under the wheel): it cannot roll sideways, so the robot is not "
                                        "omnidirectional; model each roller as a body with a hinge along the rim"))
            elif w["rho_found"] and N > 0.0:
                self._roller_findings(m, M, i, name, w, mu, N, findings)
            if w["ripple"] > _GAP * w["r"]:
                findings.append(Finding("warning", "roller_gaps", f"wheel {i + 1} ({name!r}): its rim's lowest point "
                                        f"rises {w['ripple'] * 1e3:.2f} mm ({100 * w['ripple'] / w['r']:.1f} % of r = "
                                        f"{w['r'] * 1e3:.1f} mm) as it turns, {100 * w['gap_share']:.0f} % of a turn "
                                        "between rollers: the wheel bumps and loses contact; use more or longer "
                                        "rollers (barrels: ellipsoids with semi-axis a^2 = rho r along the rim)"))
            # The wheel servo's velocity feedback against the wheel's inertia, at MuJoCo's time step.
            dt = float(m.opt.timestep)
            limit = _STABLE_Q.get(int(m.opt.integrator))
            if limit is not None and w["kv"] > 0.0:
                q = w["kv"] * dt / w["inertia"]
                integ = "Euler" if int(m.opt.integrator) == 0 else "RK4"
                stable, calm = limit * w["inertia"] / w["kv"], w["inertia"] / w["kv"]
                below = f"stable below {stable:.3g} s"
                below += f", no ringing below {calm:.3g} s" if integ == "Euler" else ""
                fix = (f"use timestep <= {min(calm, 0.5 * stable):.3g} s ({below}) or integrator=\"implicitfast\" "
                       "(MjcfPlant(..., integrator=\"implicitfast\") or <option integrator=\"implicitfast\"/>)")
                head = (f"wheel {i + 1} ({name!r}): velocity feedback {w['kv']:.4g} N m s on the wheel's inertia "
                        f"{w['inertia']:.3g} kg m^2 at timestep {dt:g} s gives kv dt / I = {q:.3g}")
                if q >= limit:
                    findings.append(Finding("error", "servo_unstable", f"{head}: whenever the wheel lifts or slips "
                                            f"(its own inertia alone against the servo), {integ} diverges above "
                                            f"{limit:g}; {fix}"))
                elif integ == "Euler" and q > 1.0:
                    findings.append(Finding("warning", "servo_rings", f"{head}: whenever the wheel lifts or slips (its "
                                            "own inertia alone against the servo), Euler overshoots above 1 (each step "
                                            f"flips the speed error, period 2) and diverges above 2; {fix}"))
            if int(m.actuator_dyntype[w["act"]]) != int(mujoco.mjtDyn.mjDYN_NONE):
                findings.append(Finding("warning", "actuator_unmapped", f"actuator {name!r} has activation dynamics "
                                        f"(dyntype {int(m.actuator_dyntype[w['act']])}): (18) holds only after its "
                                        "lag; use dyntype none (motor, velocity or general without dyn)"))
            affine = (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE))
            if (int(m.actuator_gaintype[w["act"]]) != int(mujoco.mjtGain.mjGAIN_FIXED)
                    or int(m.actuator_biastype[w["act"]]) not in affine or m.actuator_biasprm[w["act"], 0]):
                findings.append(Finding("warning", "actuator_unmapped", f"actuator {name!r}: a gain or bias that is "
                                        "not tau = a u - b omega (non-fixed gain, or a constant bias "
                                        f"{m.actuator_biasprm[w['act'], 0]:g}); a and b are its linear part only"))
            if m.actuator_forcelimited[w["act"]]:
                lo, hi = m.actuator_forcerange[w["act"]]
                findings.append(Finding("info", "torque_limit", f"actuator {name!r} saturates at [{lo:g}, {hi:g}] "
                                        "(forcerange): (18) holds only below it"))
            if m.dof_frictionloss[w["dof"]] > 0.0:
                findings.append(Finding("warning", "wheel_friction", f"wheel {i + 1} ({name!r}) has joint friction "
                                        f"{m.dof_frictionloss[w['dof']]:g} N m, which (18) lacks; remove it or model "
                                        "it as damping (part of b)"))
            c = to_F(w["centre"])
            off = math.cos(g.alpha[i]) * c[1] - math.sin(g.alpha[i]) * c[0]  # the centre's distance beside the axle
            if g.layout is None and abs(off) > 1e-3 * g.l:
                findings.append(Finding("info", "axle_offset", f"wheel {i + 1} ({name!r}): its axle passes "
                                        f"{off * 1e3:.1f} mm beside P; (9) holds exactly (only the axle's direction "
                                        "and the contact's distance along it enter), the normal loads use the true "
                                        "contact positions"))
        u_max = self._cache["u_max"]
        if u_max is not None:
            for i, w in enumerate(ws):
                r_i = g.r if g.layout is None else w["r"]
                push = w["a"] * u_max / r_i  # [N] the force a full-range step of u asks of the floor at rest
                grip = mu_floor * max(float(loads[i]), 0.0)
                if push > grip:
                    findings.append(Finding("warning", "torque_exceeds_grip", f"wheel {i + 1} ({names[i]!r}): a step "
                                            f"of u to u_max = {u_max:g} pushes a u / r = {push:.3g} N, more than the "
                                            f"floor holds (mu N = {grip:.3g} N): steps of u beyond "
                                            f"{grip * r_i / w['a']:.3g} slip the wheel; lower the controller's gains "
                                            "or the actuator's gain, or narrow ctrlrange"))
        spread = float(np.ptp([w["inertia"] for w in ws]))
        I_w = float(np.mean([w["inertia"] for w in ws]))
        if spread > 0.01 * I_w:
            findings.append(Finding("warning", "wheel_inertia_spread", f"the wheels' spin inertias differ: "
                                    f"{_list(w['inertia'] for w in ws)} kg m^2 ({100 * spread / I_w:.1f} % "
                                    f"of their mean {I_w:.4g}, which wheel_inertia reports)"))
        dt, ts = self.sample_time, float(m.opt.timestep)
        if abs(dt / ts - round(dt / ts)) > 1e-9 * (dt / ts) or round(dt / ts) < 1:
            findings.append(Finding("error", "timestep_sample", f"the timestep {ts:g} s does not divide the sample "
                                    f"time {dt:g} s; use MjcfPlant(..., timestep={dt / math.ceil(dt / ts):.3g})"))
        w_xy = 1.5 if g.layout is None else float(wheel_gram(g)[0, 0])  # H^T H's translation share, N/2 for (9)
        share = w_xy * I_w / (p.m * g.r**2)
        if share > 0.01:
            findings.append(Finding("info", "wheel_inertia", f"the wheels' spin inertia I_w = {I_w:.3g} kg m^2 adds "
                                    f"about {100 * share:.1f} % ({w_xy:g} I_w / (m r^2)) to the robot's inertia in "
                                    "translation; the paper neglects it (13), plant.robot keeps it as I_w"))

    @staticmethod
    def _contacts_at_rest(m, base, qpos, floor, wheel_geoms, findings) -> None:
        """Collision geoms of the robot that touch one another at rest (rollers overlapping their neighbours, a
        roller in its hub), whose contact forces fight the rollers' spin; and geoms besides the wheels' that reach
        the floor (a chassis that drags)."""
        import mujoco

        d = mujoco.MjData(m)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        inside = set(_subtree(m, base))
        dragging = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in inside and g not in wheel_geoms
                    and _collides(m, g, floor) and mujoco.mj_geomDistance(m, d, g, floor, 1e-3, None) < 1e-3]
        if dragging:
            shown = ", ".join(m.geom(g).name or f"geom {g} of {m.body(m.geom_bodyid[g]).name!r}" for g in dragging[:3])
            findings.append(Finding("error", "chassis_on_floor", f"with the wheels on the floor, {shown} "
                                    f"{'reach' if len(dragging) > 1 else 'reaches'} it too (within 1 mm): the robot "
                                    "drags; raise it, or give those geoms contype = conaffinity = 0"))
        pairs = {(int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])) for c in d.contact[:d.ncon]
                 if int(m.geom_bodyid[c.geom1]) in inside and int(m.geom_bodyid[c.geom2]) in inside}
        if pairs:
            shown = ", ".join(f"{m.body(a).name or a}-{m.body(b).name or b}" for a, b in sorted(pairs)[:4])
            findings.append(Finding("warning", "self_contact", f"{len(pairs)} pairs of the robot's own bodies touch "
                                    f"at rest ({shown}{', ...' if len(pairs) > 4 else ''}): their contacts brake the "
                                    "rollers; give roller geoms contype/conaffinity that meet only the floor, or "
                                    "<exclude> the pairs"))

    @staticmethod
    def _roller_findings(m, M, i, name, w, mu, N, findings) -> None:
        """Rollers that cannot turn: their joint friction, damping and inertia against what the floor supplies at
        the contact, mu N at the roller's radius rho. (MuJoCo's joint friction is a soft constraint whose grip
        scales with the joint's inertia: on a light roller without armature it creeps where the file says it
        holds. The finding reports what the file says.)"""
        rho = w["rho"]
        available = mu * N * rho  # [N m]: the largest torque the floor can put on the roller in contact
        k = w["rollers"][0]
        dof = int(m.jnt_dofadr[k])
        fric = max(float(m.dof_frictionloss[m.jnt_dofadr[j]]) for j in w["rollers"])
        damp = max(float(m.dof_damping[m.jnt_dofadr[j]]) for j in w["rollers"])
        inertia = max(float(M[m.jnt_dofadr[j], m.jnt_dofadr[j]]) for j in w["rollers"])
        arm = float(m.dof_armature[dof])
        head = f"wheel {i + 1} ({name!r}): the floor can turn a roller with at most mu N rho = {mu:g} x {N:.3g} N x " \
               f"{rho * 1e3:.1f} mm = {available:.3g} N m"
        if fric >= available:
            findings.append(Finding("error", "rollers_locked", f"{head}, but its joint friction is {fric:.3g} N m "
                                    f"({fric / available:.1f} x): the rollers never turn and the wheel scrubs "
                                    f"sideways; set frictionloss <= {0.1 * available:.2g} N m on the roller joints "
                                    "(check the default class)"))
        elif fric > 0.3 * available:
            findings.append(Finding("warning", "rollers_stiff", f"{head}; its joint friction {fric:.3g} N m takes "
                                    f"{100 * fric / available:.0f} % of it: the wheel slips sideways early; lower the "
                                    "rollers' frictionloss"))
        if damp > 0.0 and available - fric > 0.0:
            v = (available - fric) * rho / damp  # sideways speed at which damping takes the rest
            if v < _SIDE_SPEED:
                findings.append(Finding("warning", "rollers_damped", f"{head}; its damping {damp:.3g} N m s takes all "
                                        f"of it at a sideways speed of {v:.3g} m/s: faster, the wheel scrubs; lower "
                                        "the rollers' damping"))
        if available - fric > 0.0:
            accel = (available - fric) * rho / inertia  # sideways acceleration the floor can give the roller
            if accel < _SIDE_ACCEL:
                findings.append(Finding("warning", "rollers_heavy", f"{head}; its spin inertia {inertia:.3g} kg m^2 "
                                        f"(armature {arm:.3g}) lets it follow a sideways acceleration of only "
                                        f"{accel:.3g} m/s^2; lower the rollers' armature"))


def _triangle_margins(contacts: np.ndarray, com: np.ndarray) -> tuple[list[float], float, str]:
    """The centre of mass's distance inside each edge of the support triangle, and the triangle's inradius."""
    margins = []
    for i in range(3):
        a, b = contacts[i], contacts[(i + 1) % 3]
        other = contacts[(i + 2) % 3]
        normal = np.array([b[1] - a[1], a[0] - b[0]])
        normal /= np.linalg.norm(normal)
        if normal @ (other - a) < 0:
            normal = -normal
        margins.append(float(normal @ (com - a)))
    u, v = contacts[1] - contacts[0], contacts[2] - contacts[0]
    inradius = abs(u[0] * v[1] - u[1] * v[0]) / sum(
        np.linalg.norm(contacts[i] - contacts[(i + 1) % 3]) for i in range(3))
    return margins, float(inradius), "triangle"


def _roller_angle(d, w: dict) -> float:
    """The angle gamma between wheel ``w``'s rollers' axes and its hinge axis a, in (0, pi), as
    :class:`~omniadapt.model.Wheel` takes it: for a roller at radial direction q from the axle, t = a x q is the
    ring's tangent (-d_i at the contact), so cot(gamma) = -(u . a) / (u . t) for the roller's axis u, whatever
    its sign or where it is on the ring. The median over the rollers; pi/2 (omni) within 1e-6 rad, or without
    rollers."""
    a = w["axis"]
    angles = []
    for k in w["rollers"]:
        q = d.xanchor[k] - w["centre"]
        q = q - a * float(a @ q)
        if float(q @ q) < 1e-18:
            continue
        u, t = d.xaxis[k], np.cross(a, q / np.linalg.norm(q))
        ut = float(u @ t)
        angles.append(math.atan2(abs(ut), -math.copysign(1.0, ut) * float(u @ a)))
    gamma = float(np.median(angles)) if angles else math.pi / 2
    return math.pi / 2 if abs(gamma - math.pi / 2) < 1e-6 else gamma


def _list(values) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


def _wrap_angle(a: float) -> float:
    """An angle in (-pi, pi]."""
    return float(math.atan2(math.sin(a), math.cos(a)))
