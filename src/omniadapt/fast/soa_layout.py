"""Rows of the SoA block buffer: one float64 buffer per block of L runs, each quantity a row of L lanes.

Every offset is a module constant, so the kernels index ``B[(ROW + i) * L + j]`` with compile-time constants
and LLVM can prove that the rows of a lane loop never alias.
"""

from __future__ import annotations

from .. import controllers, registry  # noqa: F401  (importing the controllers registers their declarations)
from . import kernels as k

L = 16  # lanes per block: two 512-bit vectors per row; 8 and 32 lanes measured slower on an AVX-512 machine

# The rows a law's lane form may use (three wheels in the form (9)), sized for the package's declarations with a
# lane form (a declaration from outside the package that needs more runs on the scalar loops, and
# soa.unsupported says why).
_LANE_LAWS = [(spec, e.cls) for e in registry.CONTROLLERS.values() for spec in e.specs if spec.lane is not None]
N_P = k.ROBOT.size  # kernels.P_* layout (encode.robot_params)
N_C = max(spec.params().size for spec, _ in _LANE_LAWS)  # a law's flat parameters (its declaration's layout)
N_XC = max(len(cls.STATE_NAMES) for _, cls in _LANE_LAWS)  # controller states
N_DER = max(spec.n_derived for spec, _ in _LANE_LAWS)  # a law's per-run constants
N_W = max(spec.lane_rows for spec, _ in _LANE_LAWS)  # a law's scratch rows
N_DIAG = max(3 * len(cls.DIAGNOSTICS) for _, cls in _LANE_LAWS)  # diagnostics, 3 entries each
RP = 0
RC = RP + N_P
RX = RC + N_C  # true state x (6)
RXC = RX + 6  # controller state (N_XC)
RMEAS = RXC + N_XC  # measured state (6)
RU = RMEAS + 6  # commanded voltage (3)
RDXC = RU + 3  # d/dt xc (N_XC), then the candidate new xc
RDIAG = RDXC + N_XC  # diagnostics (N_DIAG)
RW = RDIAG + N_DIAG  # the law's scratch rows (N_W)
RXN = RW + N_W  # RK4: the substep's start state (6)
RSTG = RXN + 6  # RK4: the stage state (6; entries 2..5 are read)
RACC = RSTG + 6  # RK4: k1 + 2 k2 + 2 k3 + k4 so far (6)
RALIVE = RACC + 6  # 1.0 while the run goes on
RCODE = RALIVE + 1  # status code of this sample
RSTATUS = RCODE + 1  # final status code
RTDIV = RSTATUS + 1  # when it stopped
RREC = RTDIV + 1  # 1.0 if this sample is a recorded row of the series
ROK = RREC + 1  # scratch: the new state passed its checks
RFV = ROK + 1  # the velocity filter's state: v_hat (3), its rate (3) (simulation/filters.py)
RFR = RFV + 3
RBOUND = RFR + 3  # the run's lost-track bound (DivergenceLimits.track_bound)
# Per-run constants of the law (its declaration's ``derived``, e.g. reciprocals of parameters: the lane loops
# multiply instead of dividing, and a vector division costs ~10 multiplications).
RDER = RBOUND + 1
# The plant (20) in the body frame (H(theta) = H0 Q(theta), ERRATA 2; M(theta) = Q^T M0 Q with M0 = M(0) of (17)),
# per run (fast/soa.plant_derived), row-major 3x3: N = M0^-1 K with K = H0^T diag(b) H0 / r^2, P = M0^-1 G with
# G = H0^T diag(a) / r, and the centripetal term's d cos(phi), d sin(phi) (M0^-1 m d (cos phi, sin phi, 0)).
RPK = RDER + N_DER
RPG = RPK + 9
RPMD = RPG + 9
RUS = RPMD + 2  # this sample's applied (saturated) voltage (3)
RGU = RUS + 3  # and M0^-1 G us, the body-frame acceleration the voltage gives, held over the sample (3)
# The plant's heading trigonometry (soa_step._rk4): sin, cos of theta at the substep's start (the controller
# writes those of the measured heading: the same numbers when there is no noise); of the RK4 stage angle; and
# the stage angle's increment d = c h omega over theta, from which the stage's sin/cos are formed.
RTH = RGU + 3  # sin, cos of theta_n (2)
RTST = RTH + 2  # sin, cos of the stage angle (2)
RDTH = RTST + 2  # the stage angle minus theta_n
# The streaming metrics of fast/loops.metrics_add, one lane each (same quantities, same order of operations).
RSUMSQ = RDTH + 1  # sum e_i^2 (3)
RMAXE = RSUMSQ + 3  # max |e_i| (3)
RFINAL = RMAXE + 3  # max |e_i| over the final window (3)
RSETTLE = RFINAL + 3  # settling time so far
RPEND = RSETTLE + 1  # 1.0 while the last row was above settle_tol
RENERGY = RPEND + 1  # trapezoid of ||u||^2
RMAXU = RENERGY + 1  # max |u_i|
RTV = RMAXU + 1  # total variation of u
RNROWS = RTV + 1  # rows the metrics saw
RPREVT = RNROWS + 1  # the previous row: time, ||u||^2, u (3)
RPREVSQ = RPREVT + 1
RPREVU = RPREVSQ + 1
RLOST = RPREVU + 3  # first time max |e_i| passed the bound, -1 if never
RSAT = RLOST + 1  # rows with some |u_i| at u_max
RFIRST = RSAT + 1  # the first row's time
RSROWS = RFIRST + 1  # rows of the series written
N_ROWS = RSROWS + 1
BLOCK = N_ROWS * L  # floats per block

# Absolute rows of the robot's parameters (kernels.P_*); a law's own are RC + its layout's offsets.
PM, PD, PA, PB, PL = RP + k.P_M, RP + k.P_D, RP + k.P_A, RP + k.P_B, RP + k.P_L
PCA, PSA, PCPHI, PSPHI = RP + k.P_CA, RP + k.P_SA, RP + k.P_CPHI, RP + k.P_SPHI
PIR, PIM, PIJ = RP + k.P_IR, RP + k.P_IM, RP + k.P_IJ
