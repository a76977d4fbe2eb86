"""Named memory layouts of the flat float64 arrays that the kernels read.

A :class:`Layout` (omniadapt.lawspec, so that a controller module can declare its own without importing Numba)
lists named slots in order, with their sizes; the offsets are computed once, at import time, from the dataclass
fields they mirror. The kernels bind the offsets to module globals, which Numba compiles as constants, so the
names cost nothing at run time. The encoders pack the same layouts, so the two cannot drift.
"""

from __future__ import annotations

from ..lawspec import Layout, dataclass_slots, workspace_size

__all__ = ["Layout", "Workspace", "dataclass_slots"]


class Workspace:
    """Names of the slots of the scratch array ``w`` that every controller kernel shares (one size for all)."""

    S = 0           # S (22), 3
    PSI = 3         # psi (23), 3
    PSI_DOT = 6     # psi_dot, 3
    SIN = 9         # sin(theta + alpha_i), 3
    COS = 12        # cos(theta + alpha_i), 3
    HS = 15         # H S, 3
    Y = 18          # Y of (24), 3 x 7 row-major, 21
    E = 39          # e (21), 3
    W = 42          # w = k_s S + Y theta(_hat), 3
    V = 45          # H^-T w, 3
    Y_THETA = 48    # Y theta_hat, 3
    YT_S = 51       # Y^T S, 7
    RHO_OVER_Z = 58  # rho(z)/z, 3
    A_UPDATE = 61   # the vector Gamma_a multiplies in (30), 3
    SIZE = 64


# The N-wheel laws' scratch follows these slots (lawspec.workspace_size, which cannot import this module).
assert Workspace.SIZE == workspace_size(0), "lawspec.workspace_size must start at Workspace.SIZE"

# The slots as module constants (Numba compiles a module's int globals as constants, not a class's attributes).
WS_S, WS_PSI, WS_PSI_DOT, WS_SIN, WS_COS, WS_HS, WS_Y, WS_E = (Workspace.S, Workspace.PSI, Workspace.PSI_DOT,
                                                               Workspace.SIN, Workspace.COS, Workspace.HS,
                                                               Workspace.Y, Workspace.E)
WS_W, WS_V, WS_Y_THETA, WS_YT_S, WS_RHO_OVER_Z, WS_A_UPDATE = (Workspace.W, Workspace.V, Workspace.Y_THETA,
                                                               Workspace.YT_S, Workspace.RHO_OVER_Z,
                                                               Workspace.A_UPDATE)
