"""State estimators of the sensing chain: a Kalman filter on the planar kinematics, and the complementary filter's
pose correction.

**Kalman filter: the model it assumes.** Each of x, y, theta (world frame) moves as a double integrator whose
acceleration is white noise held over a sample ("discrete white-noise acceleration", Bar-Shalom, Li & Kirubarajan,
*Estimation with Applications to Tracking and Navigation*, 6.3.3): with s = [xi, xi_dot] (and, with an IMU, its
bias b as a seventh state, constant),

    s_k+1 = F s_k + G a_k,   F = [[I, T I], [0, I]],   G = [T^2/2 I; T I],   a_k ~ N(0, process_std^2 I),

so Q = process_std^2 G G^T. It ignores the dynamics (18) on purpose: the controller's estimator must not know the
true m, J or motor constants, and a kinematic model needs none of them. Every measurement is linear in s:
a pose z = xi + v, a velocity y = xi_dot + w, a gyro g = theta_dot + b + n, each with its own covariance. Updates use
the Joseph form, which keeps P symmetric positive semi-definite in floating point. Written in NumPy (a 7-state
linear filter is a dozen lines; filterpy, the usual package, has had no release since 2018).

**Latency.** A pose captured ``lag`` samples ago is compared with the estimate of that time (kept in a short
history), and the innovation corrects the present estimate: exact for the pose when the error has not changed
meanwhile, and the standard low-cost treatment of a delayed measurement (no re-filtering of the samples since).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

VARIANCE_FLOOR = 1e-12  # [(m or rad)^2] an exact reading's variance: keeps the innovation covariance invertible
BIAS_PRIOR_STD = 0.1  # [rad/s] prior std of the gyro bias: a few degrees a second, larger than MEMS gyros' bias


class KalmanFilter:
    """The Kalman filter of the module's model over one run.

    Parameters
    ----------
    s0 : (6,) ndarray
        Initial estimate [xi, xi_dot].
    P0 : (6,) ndarray
        Initial variances of s0 (a diagonal covariance).
    sample_time : float
        T [s].
    process_std : float
        Std of the white acceleration a_k [m/s^2 and rad/s^2].
    gyro_bias : bool
        Add the gyro bias b as a seventh state (prior N(0, BIAS_PRIOR_STD^2)).
    history : int
        Samples of past estimates kept for delayed measurements (:meth:`update_delayed`).
    """

    def __init__(self, s0: np.ndarray, P0: np.ndarray, sample_time: float, process_std: float, gyro_bias: bool,
                 history: int = 1) -> None:
        T = sample_time
        n = 7 if gyro_bias else 6
        self.s = np.zeros(n)
        self.s[:6] = s0
        self.P = np.diag(np.concatenate([np.maximum(P0, VARIANCE_FLOOR), [BIAS_PRIOR_STD ** 2] if gyro_bias else []]))
        self.F = np.eye(n)
        self.F[:3, 3:6] = T * np.eye(3)
        G = np.zeros((n, 3))
        G[:3] = 0.5 * T * T * np.eye(3)
        G[3:6] = T * np.eye(3)
        self.Q = process_std ** 2 * (G @ G.T)
        self.poses: deque[np.ndarray] = deque(maxlen=max(history, 1))  # filled by remember()

    def predict(self) -> None:
        """s <- F s, P <- F P F^T + Q (one sample ahead)."""
        self.s = self.F @ self.s
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, H: np.ndarray, innovation: np.ndarray, R: np.ndarray) -> None:
        """Correct with a measurement z = H s + noise(R), given its ``innovation`` z - H s, in the Joseph form."""
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T  # P H^T S^-1 (S and P symmetric)
        self.s = self.s + K @ innovation
        IKH = np.eye(len(self.s)) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T

    def update_velocity(self, y: np.ndarray, R: np.ndarray) -> None:
        """A world-frame velocity reading y (3,) with covariance R (3, 3)."""
        H = np.zeros((3, len(self.s)))
        H[:, 3:6] = np.eye(3)
        self.update(H, y - self.s[3:6], R)

    def update_pose(self, z: np.ndarray, R: np.ndarray, lag: int = 0) -> None:
        """A pose reading z (3,) with covariance R (3, 3), captured ``lag`` samples ago (<= ``history``)."""
        H = np.zeros((3, len(self.s)))
        H[:, :3] = np.eye(3)
        then = self.s[:3] if lag == 0 else self.poses[-lag]  # poses[-1]: the estimate kept at the last sample
        self.update(H, z - then, R)

    def update_gyro(self, g: float, var: float) -> None:
        """A gyro reading g = theta_dot (+ b, if the bias is a state) with variance ``var``."""
        H = np.zeros((1, len(self.s)))
        H[0, 5] = 1.0
        if len(self.s) == 7:
            H[0, 6] = 1.0
        self.update(H, np.array([g - float(H[0] @ self.s)]), np.array([[max(var, VARIANCE_FLOOR)]]))

    def remember(self) -> None:
        """Keep this sample's pose estimate for later delayed readings (call once per sample, after updates)."""
        self.poses.append(self.s[:3].copy())

    @property
    def estimate(self) -> np.ndarray:
        """(6,) [xi, xi_dot] estimated."""
        return self.s[:6].copy()


def complementary_gain(cutoff: float, pose_rate: float) -> float:
    """The pose correction per camera frame of the complementary filter: 1 - exp(-2 pi cutoff / pose_rate).

    Between frames the pose is integrated from the velocity reading (high-pass for the velocity's drift), and each
    frame moves it that fraction of the way to the camera (low-pass for the camera's noise), which places the
    crossover at ``cutoff`` [Hz] whatever the frame rate.

    Parameters
    ----------
    cutoff : float
        Crossover frequency [Hz], > 0.
    pose_rate : float
        Camera frame rate [Hz], > 0.

    Returns
    -------
    float
        The gain in (0, 1).
    """
    return 1.0 - math.exp(-2.0 * math.pi * cutoff / pose_rate)
