"""The plant, any controller and the closed loop as python-control systems (``pip install omniadapt[control]``).

Control engineers analyse loops in python-control (``input_output_response``, ``linearize``, ``interconnect``,
``find_eqpt``); these functions hand them omniadapt's model and controllers there, with named signals:

- :func:`plant_system`: states and outputs ``x, y, theta, x_dot, y_dot, theta_dot`` (xi, xi_dot of (20)), inputs
  ``u[0], u[1], u[2]`` (wheel voltages [V]);
- :func:`controller_system`: inputs ``x ... theta_dot`` (the measurement), outputs ``u[0..2]``, states the
  controller's own (``controller.STATE_NAMES``: theta_hat_1..7, a_hat_1..3 for the adaptive laws); the reference
  is evaluated inside, at the system's time;
- :func:`closed_loop`: the two joined by ``control.interconnect`` on those names; outputs xi, xi_dot and u.

``dt = 0`` gives continuous-time systems (the controller states integrated with the plant, as
``simulate(..., mode="continuous")``). ``dt = T > 0`` gives discrete-time systems with the sampled mode's update:
u held over the sample, the plant advanced by classical RK4 (``substeps`` steps per sample), the controller
states by forward Euler followed by the controller's projection (``simulate(..., mode="sampled",
sample_time=T)``). Example, the Section IV loop and its linearisation on the circle::

    import control as ct, numpy as np
    from omniadapt import PAPER_INITIAL_STATE, paper_controller, paper_reference, paper_robot
    from omniadapt.interop.control import closed_loop

    robot, ctrl, ref = paper_robot(), paper_controller(), paper_reference()
    loop = closed_loop(robot, ctrl, ref)
    t = np.linspace(0.0, 5.0, 501)
    resp = ct.input_output_response(loop, t, 0.0, [PAPER_INITIAL_STATE, ctrl.initial_state()],
                                    solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10))
    xi_d, xi_d_dot, _ = ref(0.0)                        # on the circle (S = 0), at the initial estimates
    lin = ct.linearize(loop, np.concatenate([xi_d, xi_d_dot, ctrl.initial_state()]), [], t=0.0)
    np.linalg.eigvals(lin.A)    # -6.07, -4.41, -0.70, -0.33 +- 0.51j, -0.23 and ten at 0

Ten eigenvalues are 0 at any point with S = 0: there every estimate enters u only multiplied by S or H S, and
a_hat_dot is quadratic in S (tests/test_interop_control.py derives and checks it). It is the frozen-time
Jacobian of a time-varying loop: an indication, not a stability proof.
"""

from __future__ import annotations

import numpy as np

from ..controllers.base import controller_wheels, n_states, project_state
from ..model import Robot
from ..plants import AnalyticPlant

#: Names of the measured signals: the plant's states and outputs, the controller's inputs.
__all__ = ["closed_loop", "controller_system", "plant_system"]

XI = ("x", "y", "theta")
XI_DOT = ("x_dot", "y_dot", "theta_dot")
STATE = XI + XI_DOT
#: Names of the wheel voltages of three wheels: the controller's outputs, the plant's inputs (voltage_names(N)).
U = ("u[0]", "u[1]", "u[2]")


def voltage_names(n_wheels: int) -> tuple[str, ...]:
    """The signal names of N wheel voltages, u[0] .. u[N-1].

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    tuple of str
    """
    return tuple(f"u[{i}]" for i in range(n_wheels))


def _control():
    try:
        import control
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise ImportError("omniadapt.interop.control needs python-control: pip install 'omniadapt[control]'") from None
    return control


def _check_dt(dt) -> float:
    dt = float(dt)
    if not np.isfinite(dt) or dt < 0.0:
        raise ValueError(f"dt = {dt!r}: must be 0 (continuous time) or the sample time T > 0 [s]")
    return dt


def _check_substeps(substeps) -> int:
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps = {substeps!r}: must be a whole number >= 1")
    return int(substeps)


def plant_system(plant: Robot | AnalyticPlant, dt: float = 0, *, substeps: int = 1, name: str = "plant"):
    """The true plant (8)-(20) as a ``control.NonlinearIOSystem``.

    Parameters
    ----------
    plant : Robot or AnalyticPlant
        The true robot (its physics drives the plant; a controller never sees it); a Robot means
        ``AnalyticPlant(robot, substeps)``. Plants with hidden states (e.g. a MuJoCo model, or motor currents of
        a robot with inductance) have no such state-space form and are refused.
    dt : float
        0: continuous time, d/dt [xi, xi_dot] = ``plant.rhs``. T > 0: discrete time, one sample of T with u held,
        by the plant's own step (``substeps`` classical RK4 steps, as simulate's sampled mode).
    substeps : int
        RK4 steps per sample of the AnalyticPlant a Robot becomes, a whole number >= 1.
    name : str
        The system's name in python-control.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs u[0..N-1] [V], one per wheel; states and outputs [x, y, theta, x_dot, y_dot, theta_dot].
    """
    ct = _control()
    dt = _check_dt(dt)
    if isinstance(plant, Robot):
        plant = AnalyticPlant(plant, _check_substeps(substeps))
    if type(plant) is not AnalyticPlant:
        raise ValueError(f"plant = {type(plant).__name__}: must be an omniadapt Robot or AnalyticPlant (its state "
                         "is [xi, xi_dot]; a plant with hidden states has no python-control state-space form here)")
    if plant.state_size != len(STATE):
        raise ValueError("plant_system: the motors have inductance (physics.inductance), so the plant's state holds "
                         "their currents too, which this [xi, xi_dot] form does not carry; use omniadapt.simulate "
                         "(sampled or continuous mode), or inductance = () for the torque law (18)")
    if dt == 0.0:
        def update(t, x, u, params):
            return plant.rhs(t, x, u)
    else:
        def update(t, x, u, params):
            run = plant.start(x)
            run.step(np.asarray(u, dtype=float), dt)
            return run.output()
    return ct.nlsys(update, lambda t, x, u, params: x, inputs=voltage_names(plant.robot.n_wheels), outputs=STATE,
                    states=STATE, dt=dt, name=name)


class _RecentEvaluations:
    """u and dxc/dt of the controller at (t, x, xc), remembering the last few points.

    python-control's interconnect resolves the signals by iteration: per step it asks the controller for its
    output at zero input, then several times at the true measurement, and for its update at the same point. With
    the last points remembered, the controller and the reference run once per distinct point (2 instead of ~7
    evaluations a step). The controller is a pure function of (t, x, xc), so this changes no number.
    """

    SIZE = 4

    def __init__(self, controller, reference) -> None:
        self.controller, self.reference = controller, reference
        self._memo: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, t: float, x: np.ndarray, xc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, xc = np.asarray(x, dtype=float), np.asarray(xc, dtype=float)
        key = (float(t), x.tobytes(), xc.tobytes())
        value = self._memo.get(key)
        if value is None:
            sig = self.controller.evaluate(t, x, xc, self.reference(t))
            value = (sig.u, sig.dxc)
            if len(self._memo) >= self.SIZE:
                del self._memo[next(iter(self._memo))]  # the oldest
            self._memo[key] = value
        return value


def controller_system(controller, reference, dt: float = 0, *, name: str = "controller"):
    """Any omniadapt controller as a ``control.NonlinearIOSystem``: inputs the measured [xi, xi_dot], outputs u.

    Parameters
    ----------
    controller : Controller
        Any controller of the contract (``omniadapt.controllers.Controller``: ``evaluate``, ``STATE_NAMES``,
        optionally ``project_state``).
    reference : callable
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``, evaluated inside at the system's time.
    dt : float
        0: continuous time, the states' derivative is ``controller.state_derivative``. T > 0: discrete time, the
        sampled mode's update xc + T dxc/dt followed by the controller's projection.
    name : str
        The system's name in python-control.

    Returns
    -------
    control.NonlinearIOSystem
        Its states are the controller's, named by ``STATE_NAMES``.
    """
    ct = _control()
    dt = _check_dt(dt)
    n = n_states(controller)
    names = tuple(controller.STATE_NAMES)
    at = _RecentEvaluations(controller, reference)

    def output(t, xc, x, params):
        return at(t, x, xc)[0]

    if n == 0:
        update = None
    elif dt == 0.0:
        def update(t, xc, x, params):
            return at(t, x, xc)[1]
    else:
        def update(t, xc, x, params):
            return project_state(controller, np.asarray(xc, dtype=float) + dt * at(t, x, xc)[1])
    outputs = voltage_names(controller_wheels(controller) or 3)
    return ct.nlsys(update, output, inputs=STATE, outputs=outputs, states=names if n else None, dt=dt, name=name)


def closed_loop(plant: Robot | AnalyticPlant, controller, reference, dt: float = 0, *, substeps: int = 1,
                name: str = "closed_loop"):
    """Plant and controller joined by ``control.interconnect`` on the signal names; no external inputs.

    States: the plant's (x ... theta_dot) then the controller's; outputs: x ... theta_dot and u[0..N-1]. Initial
    state for ``input_output_response``: ``[x0, controller.initial_state()]``.

    Parameters
    ----------
    plant : Robot or AnalyticPlant
        The true plant, as in :func:`plant_system`.
    controller : Controller
        Any controller of the contract, as in :func:`controller_system`.
    reference : callable
        ``reference(t) -> (xi_d, xi_d_dot, xi_d_ddot)``.
    dt : float
        0: continuous time; T > 0: discrete time with sample time T [s].
    substeps : int
        RK4 steps of the plant per sample.
    name : str
        The system's name in python-control.

    Returns
    -------
    control.InterconnectedSystem
    """
    ct = _control()
    ctrl = controller_system(controller, reference, dt)
    plant_sys = plant_system(plant, dt, substeps=substeps)
    u = voltage_names(plant_sys.ninputs)
    return ct.interconnect([plant_sys, ctrl], inplist=[], outlist=[*STATE, *u], outputs=[*STATE, *u], name=name)
