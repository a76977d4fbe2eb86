"""A minimal closed loop integrated with SciPy, independent of omniadapt.simulate, for controller tests."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from omniadapt.model import forward_dynamics


def circle(t: float):
    """The paper's reference 0.5 [cos 0.2t, sin 0.2t, 0] and its derivatives."""
    c, s = np.cos(0.2 * t), np.sin(0.2 * t)
    return (0.5 * np.array([c, s, 0.0]), 0.1 * np.array([-s, c, 0.0]), 0.02 * np.array([-c, -s, 0.0]))


def rhs(robot, controller, ref=circle):
    """d/dt [x, xc] of the closed loop, from forward_dynamics and the controller's own methods."""

    def f(t, z):
        x, xc = z[:6], z[6:]
        r = ref(t)
        u = controller.output(t, x, xc, r)
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot),
                               controller.state_derivative(t, x, xc, r)])

    return f


def integrate(robot, controller, x0, t_final, t_eval, ref=circle, rtol=1e-9):
    n = controller.n_states
    z0 = np.concatenate([x0, controller.initial_state()])
    sol = solve_ivp(rhs(robot, controller, ref), (0.0, t_final), z0, method="DOP853", rtol=rtol, atol=1e-10,
                    t_eval=t_eval)
    assert sol.success, sol.message
    return sol.t, sol.y[:6].T, sol.y[6:6 + n].T
