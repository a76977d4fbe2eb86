"""A compiled controller step for real-time loops, callable from Python at sub-microsecond overhead."""

from __future__ import annotations

from functools import partial
from operator import attrgetter

import numpy as np

from ..controllers.base import controller_wheels
from ..lawspec import workspace_size
from .layout import Workspace
from .loops import step_buffer_size, step_diagnostics, step_for
from .registry import controller_kernel, controller_params

# The public buffers: each a view into private memory that only this object owns.
_BUFFERS = ("io", "x", "xc", "ref", "u", "dxc", "diag")
_FIXED = ("law", "C", "n_states", "initial_state", "diagnostic_names", "diagnostic_sizes", "work")


class ControllerStep:
    """One controller evaluation per call, on a preallocated buffer.

    Fast use (what benchmarks/run.py times)::

        step = ControllerStep(paper_controller())
        step.xc[:] = step.initial_state
        loop:
            step.io[0] = t; step.x[:] = measured; step.ref[:] = ref9     # ref9 = [xi_d, xi_d_dot, xi_d_ddot]
            step.run()                                                  # fills step.u, step.dxc, step.diag
            step.xc += T * step.dxc                                     # the sampled mode's discrete rule

    Convenience use: ``u, dxc = step(t, x, xc, ref9)`` copies its inputs in first (slower, same numbers).

    The arrays ``io, x, xc, ref, u, dxc, diag`` are views into one private buffer ``[t, x (6), xc (n_states),
    ref (9) | u (N), dxc (n_states), diag]`` for N wheels (diag: 18 entries for a three-wheel law, 6 + 6 N for an
    any-wheel one); write into them, they cannot be rebound (``AttributeError``).
    The kernel only ever sees the private buffer, the parameters and the scratch array, checked at construction
    and bound to it once (a ``functools.partial``: no attribute holds them, so not even ``object.__setattr__``
    can swap one), so nothing a caller does to the views (rebinding, reshaping, resizing) can make it read
    memory it does not own. ``C``, ``work`` and ``initial_state`` are read-only views. ``__call__`` refuses
    inputs that are not real numbers of the right shape (``ValueError`` naming the argument): NumPy would turn a
    ``None`` time into NaN and drop the imaginary part of a complex state without a word.

    Parameters
    ----------
    controller : Controller
        A controller whose exact type has a compiled kernel (:func:`controller_kernel`).

    Raises
    ------
    ValueError
        If it has none.
    """

    __slots__ = ("_run", "_n_states", "_initial_state", "_diagnostic_names", "_diagnostic_sizes", "_inner", "_law",
                 *(f"_v_{name}" for name in _BUFFERS))

    def __init__(self, controller) -> None:
        enc = controller_params(controller)
        if enc is None:
            raise ValueError(f"no compiled kernel for {type(controller).__name__}: {controller_kernel(controller)[1]}")
        kern, C = enc
        C = np.ascontiguousarray(C, dtype=np.float64)
        nc = int(controller.n_states)
        nu = controller_wheels(controller) if kern.any_wheels else 3
        n_params = kern.spec.layout(nu).size
        n_states = nc if kern.any_wheels else kern.n_states  # an any-wheel law's state count follows N
        if C.shape != (n_params,) or nc != n_states:
            raise ValueError(f"{type(controller).__name__}: encoded parameters of shape {C.shape} and n_states "
                             f"{nc} do not match the kernel's layout ({n_params} parameters, {n_states} states "
                             "in its declaration)")  # a bug in its encoder, never the user's
        capacity = step_diagnostics(nu, kern.any_wheels)
        if sum(kern.diagnostic_sizes(nu)) > capacity:
            raise ValueError(f"{type(controller).__name__} has {len(kern.diagnostics)} diagnostics: a compiled law "
                             f"writes at most {capacity} entries (lawspec.diagnostic_capacity)")
        x0c = np.array(controller.initial_state(), dtype=np.float64)
        if x0c.shape != (nc,):
            raise ValueError(f"{type(controller).__name__}.initial_state() has shape {x0c.shape}, want ({nc},)")
        io = np.zeros(step_buffer_size(nc, nu, kern.any_wheels))
        a = 7 + nc
        b = a + 9 + nu
        views = dict(io=io[:], x=io[1:7], xc=io[7:a], ref=io[a:a + 9], u=io[a + 9:b], dxc=io[b:b + nc],
                     diag=io[b + nc:])
        put = object.__setattr__
        work = np.zeros(workspace_size(nu) if kern.any_wheels else Workspace.SIZE)
        put(self, "_run", partial(step_for(kern.family), kern.index, C, io, work))
        for name, view in views.items():
            put(self, f"_v_{name}", view)
        # __call__'s own views, never handed out: a caller reshaping a public view cannot break it
        put(self, "_inner", (io[:1], io[1:7], io[7:a], io[a:a + 9], io[a + 9:b], io[b:b + nc]))
        put(self, "_n_states", nc)
        x0c.setflags(write=False)
        put(self, "_initial_state", x0c)
        put(self, "_diagnostic_names", kern.diagnostics)
        put(self, "_diagnostic_sizes", kern.diagnostic_sizes(nu))
        put(self, "_law", kern.name)

    def run(self) -> None:
        """Evaluate at the inputs in ``io``; results land in ``u``, ``dxc`` and ``diag``."""
        self._run()

    def __call__(self, t: float, x: np.ndarray, xc: np.ndarray, ref9: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t_in, x_in, xc_in, ref_in, u_out, dxc_out = self._inner
        if type(t) is not float:
            t = _real_scalar("t", t)
        x_in[:] = _real("x", x, x_in.shape)
        xc_in[:] = _real("xc", xc, xc_in.shape)
        ref_in[:] = _real("ref9", ref9, ref_in.shape)
        t_in[0] = t
        self._run()
        return u_out.copy(), dxc_out.copy()

    # Read-only attributes. A setter that receives the very view it handed out is the second half of an augmented
    # assignment (``step.xc += T * step.dxc`` writes in place, then assigns the same object back): allowed.
    def __setattr__(self, name: str, value) -> None:
        if name in _BUFFERS:
            if value is getattr(self, f"_v_{name}"):
                return
            raise AttributeError(f"ControllerStep.{name} cannot be rebound: write into it instead "
                                 f"(step.{name}[:] = ...), it is a view of the buffer the kernel reads")
        if name in _FIXED:
            raise AttributeError(f"ControllerStep.{name} is fixed at construction: build a new ControllerStep")
        raise AttributeError(f"ControllerStep has no attribute {name!r} to set")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"ControllerStep.{name} cannot be deleted")

    # Getters only (attrgetter: no Python frame per access); every write goes through __setattr__ above.
    io = property(attrgetter("_v_io"), doc="The whole buffer [t, x, xc, ref | u, dxc, diag]; io[0] is the time.")
    x = property(attrgetter("_v_x"), doc="Measured state [xi, xi_dot] (6,), input.")
    xc = property(attrgetter("_v_xc"), doc="Controller state (n_states,), input.")
    ref = property(attrgetter("_v_ref"), doc="Reference [xi_d, xi_d_dot, xi_d_ddot] (9,), input.")
    u = property(attrgetter("_v_u"), doc="Wheel voltages (N,) [V], output.")
    dxc = property(attrgetter("_v_dxc"), doc="d/dt of the controller state (n_states,), output.")
    diag = property(attrgetter("_v_diag"), doc="Diagnostics (18, or 6 + 6 N for an any-wheel law): "
                    "diagnostic_names in order, each its entries (3, or N for a per-wheel one), then unused zeros.")
    law = property(attrgetter("_law"), doc="The name of the compiled law it runs (its LawSpec's name).")
    n_states = property(attrgetter("_n_states"))
    initial_state = property(attrgetter("_initial_state"), doc="The controller's initial state (read-only).")
    diagnostic_names = property(attrgetter("_diagnostic_names"))
    diagnostic_sizes = property(attrgetter("_diagnostic_sizes"), doc="Entries of each diagnostic in diag (3, or N).")

    @property
    def C(self) -> np.ndarray:
        """The flat controller parameters the kernel reads (a read-only view)."""
        view = self._run.args[1][:]
        view.setflags(write=False)
        return view

    @property
    def work(self) -> np.ndarray:
        """The kernel's scratch array (a read-only view; its contents are intermediate values of the last run)."""
        view = self._run.args[3][:]
        view.setflags(write=False)
        return view


def _real_scalar(name: str, value) -> float:
    """A real number as a float, or ValueError naming ``name`` (None, a complex number, text and bools refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"ControllerStep: {name} = {value!r} must be a real number")
    return float(value)


def _real(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as an array of real numbers of ``shape`` (no broadcasting), or ValueError naming ``name``."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf" or arr.shape != shape:
        raise ValueError(f"ControllerStep: {name} must be real numbers of shape {shape}, got {arr.dtype} of shape "
                         f"{arr.shape}")
    return arr
