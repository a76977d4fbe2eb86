"""The sensing chain of the sampled mode: what the controller reads instead of the plant's true [xi, xi_dot].

Declared by :class:`Sensing` (a scenario's ``[sensing]`` table has the same keys); every element is optional, and
with all of them off the chain is absent and a run is exactly what it was without it. Per sample k (period T):

1. **Wheel encoders** (``encoder_cpr`` counts per revolution): c_i = floor(cpr (phi_i - phi_i(0)) / 2 pi) from the
   plant's own wheel angles (``PlantRun.wheel_angles()``: MuJoCo's hinge angles, so a slipping wheel's counts show
   the slip). **Wheel odometry**: wheel speeds omega = (c_k - c_k-1) 2 pi / (cpr T), body velocity
   v_b = r H^+(0) omega (the inverse of (8); H^+ the pseudo-inverse for N != 3), pose integrated with the heading
   at mid-interval: theta += T v_b,theta, [x, y] += T R(theta_mid) v_b,xy.
2. **Absolute pose sensor** (camera, motion capture): a frame every 1 / ``pose_rate`` s (frame j at the first
   sample at or after j / pose_rate), of the true pose plus N(0, ``pose_std``^2) noise, delivered
   ``pose_latency`` s later (rounded up to whole samples).
3. **IMU yaw rate**: theta_dot + ``imu_bias`` + N(0, ``imu_std``^2) every sample.
4. **Estimator** (``estimator``), fusing what is present into [xi, xi_dot]:

   - ``"none"``: no fusion, each part from its best single source. Pose: the last camera frame (held), else
     odometry, else the measured state. Velocity: odometry, else the measured state; the IMU's reading replaces
     theta_dot.
   - ``"alpha_beta"``: as "none", the velocity then through today's alpha-beta filter
     (:class:`~omniadapt.simulation.filters.VelocityFilter`, ``cutoff`` Hz).
   - ``"complementary"``: the pose integrated from the "none" velocity, each camera frame correcting it by the
     fraction :func:`~omniadapt.simulation.estimators.complementary_gain` of its error at the frame's capture
     (crossover ``cutoff`` Hz); the velocity as in "none". It does not estimate the gyro's bias.
   - ``"kalman"``: :class:`~omniadapt.simulation.estimators.KalmanFilter` (white-noise acceleration model,
     ``process_std``), updated with the velocity reading (odometry, whose covariance follows from the counts'
     quantization, or the measured velocity with ``noise_std``'s), the gyro (its bias a state) and each frame.
     Without camera or encoders, the measured pose updates it every sample.
5. **Delay** (``delay_samples`` = d): the controller reads the chain's output of sample k - d (of sample 0 before).
   With every other element off, the compiled sampled loop runs it too (``fast/loops.py``); the other elements
   run on the NumPy path only.

"The measured state" is today's measurement: the true state plus ``noise_std`` noise, through ``velocity_filter``
if one is set. Every estimate starts at the measured state of sample 0 (the controller knows where it starts).
The chain's random draws come from a Generator seeded from the run's ``rng`` (one draw, before any other), so a
run replays from its recorded ``rng_state``. Angles are not wrapped: the plant's theta is continuous.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import numpy as np

from .._checks import broadcast_vector, check_delay, describe, finite_scalar, whole_number
from ..model.kinematics import wheel_matrix_inverse
from .estimators import VARIANCE_FLOOR, KalmanFilter, complementary_gain
from .filters import VelocityFilter, check_velocity_filter

ESTIMATORS = ("none", "alpha_beta", "complementary", "kalman")
#: The largest std a sensor or the Kalman filter's process noise may have: the estimators square the stds and
#: multiply the squares (a std near 1e154 overflows), and a million metres or radians is no sensor at all.
STD_MAX = 1e6


def _std(name: str, value: float) -> None:
    if value > STD_MAX:
        raise ValueError(f"sensing.{name} = {value:g}: must be <= {STD_MAX:g} (the estimators square it)")


def _nonneg(name: str, value: object) -> float:
    x = finite_scalar(f"sensing.{name}", value)
    if x < 0.0:
        raise ValueError(f"sensing.{name} = {describe(value)}: must be >= 0")
    return x


@dataclass(frozen=True)
class Sensing:
    """The sensing chain of a sampled run (see the module for what each element does).

    Parameters
    ----------
    delay_samples : int
        Pure measurement delay d [samples], >= 0 (0: none).
    encoder_cpr : int, optional
        Encoder counts per wheel revolution, >= 1 (None: no encoders, no odometry).
    pose_rate : float, optional
        Frame rate of the absolute pose sensor [Hz], > 0 (None: no pose sensor).
    pose_latency : float
        Its latency [s], >= 0 (rounded up to whole samples).
    pose_std : float or (3,) sequence
        Std of its noise on [x, y, theta] [m, m, rad], >= 0.
    imu_std : float, optional
        Std of the IMU's yaw-rate noise [rad/s], >= 0 (None: no IMU).
    imu_bias : float
        The IMU's yaw-rate bias [rad/s] (needs ``imu_std``; 0 for a noise-free gyro).
    estimator : str
        "none", "alpha_beta", "complementary" or "kalman".
    cutoff : float
        [Hz] > 0: the alpha-beta filter's and the complementary filter's bandwidth.
    process_std : float
        [m/s^2 and rad/s^2] > 0: the Kalman filter's white-acceleration std.
    """

    delay_samples: int = 0
    encoder_cpr: int | None = None
    pose_rate: float | None = None
    pose_latency: float = 0.0
    pose_std: float | tuple[float, float, float] = 0.0
    imu_std: float | None = None
    imu_bias: float = 0.0
    estimator: str = "none"
    cutoff: float = 20.0
    process_std: float = 2.0

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731  (frozen)
        set_("delay_samples", whole_number("sensing.delay_samples", self.delay_samples, 0, 1e9))
        if self.encoder_cpr is not None:
            set_("encoder_cpr", whole_number("sensing.encoder_cpr", self.encoder_cpr, 1, 1e12))
        if self.pose_rate is not None:
            rate = finite_scalar("sensing.pose_rate", self.pose_rate)
            if rate <= 0.0:
                raise ValueError(f"sensing.pose_rate = {describe(self.pose_rate)}: must be > 0 [Hz]")
            set_("pose_rate", rate)
        set_("pose_latency", _nonneg("pose_latency", self.pose_latency))
        std = broadcast_vector("sensing.pose_std", self.pose_std, 3)
        if not (np.all(np.isfinite(std)) and np.all(std >= 0.0)):
            raise ValueError(f"sensing.pose_std = {describe(self.pose_std)}: every entry must be finite and >= 0")
        _std("pose_std", float(np.max(std)))
        set_("pose_std", float(std[0]) if np.all(std == std[0]) else tuple(float(s) for s in std))
        if self.pose_rate is None and (self.pose_latency or np.any(std)):
            raise ValueError("sensing.pose_latency and sensing.pose_std need sensing.pose_rate (the pose sensor's "
                             "frame rate [Hz])")
        if self.imu_std is not None:
            set_("imu_std", _nonneg("imu_std", self.imu_std))
            _std("imu_std", self.imu_std)
        set_("imu_bias", finite_scalar("sensing.imu_bias", self.imu_bias))
        if self.imu_std is None and self.imu_bias:
            raise ValueError("sensing.imu_bias needs sensing.imu_std (the IMU's noise std [rad/s]; 0 for a "
                             "noise-free gyro)")
        if not isinstance(self.estimator, str) or self.estimator not in ESTIMATORS:
            raise ValueError(f"sensing.estimator = {describe(self.estimator)}: must be one of "
                             f"{', '.join(map(repr, ESTIMATORS))}")
        for name in ("cutoff", "process_std"):
            value = finite_scalar(f"sensing.{name}", getattr(self, name))
            if value <= 0.0:
                raise ValueError(f"sensing.{name} = {describe(getattr(self, name))}: must be > 0")
            set_(name, value)
        _std("process_std", self.process_std)

    @property
    def active(self) -> bool:
        """Whether any element is on (an inactive chain is no chain: the run is today's, bit for bit)."""
        return bool(self.delay_samples or self.encoder_cpr is not None or self.pose_rate is not None
                    or self.imu_std is not None or self.estimator != "none")

    @property
    def random(self) -> bool:
        """Whether the chain draws noise (and so needs the run's ``rng``)."""
        return bool(np.any(self.pose_std_vector) or self.imu_std)

    @property
    def pose_std_vector(self) -> np.ndarray:
        """``pose_std`` as (3,) [m, m, rad]."""
        return broadcast_vector("sensing.pose_std", self.pose_std, 3)

    def latency_samples(self, sample_time: float) -> int:
        """The pose sensor's latency in whole samples (rounded up)."""
        return int(math.ceil(self.pose_latency / sample_time - 1e-9))

    def check(self, sample_time: float, t_final: float) -> None:
        """ValueError, naming the key, for values this run's sample time and horizon cannot serve.

        Parameters
        ----------
        sample_time : float
            The controller's sample period T [s].
        t_final : float
            The run's horizon [s].
        """
        check_delay("sensing.delay_samples", self.delay_samples, sample_time, t_final,
                    "the controller would never read a measurement")
        if self.pose_rate is not None:
            if self.pose_rate * t_final < 1.0:
                raise ValueError(f"sensing.pose_rate = {self.pose_rate:g} Hz: one frame every "
                                 f"{1.0 / self.pose_rate:g} s is slower than the horizon t_final = {t_final:g} s; "
                                 f"give at least {1.0 / t_final:g} Hz")
            if self.pose_rate * sample_time > 1.0 + 1e-9:
                raise ValueError(f"sensing.pose_rate = {self.pose_rate:g} Hz: faster than the sample rate "
                                 f"1 / sample_time = {1.0 / sample_time:g} Hz, which reads at most one frame a "
                                 "sample")
            if self.pose_latency >= t_final:
                raise ValueError(f"sensing.pose_latency = {self.pose_latency:g} s: not below t_final = "
                                 f"{t_final:g} s; no frame would arrive")
        if self.estimator == "alpha_beta":
            check_velocity_filter(VelocityFilter("alpha_beta", self.cutoff), sample_time, "sensing.cutoff")

    def record(self) -> dict:
        """The chain as plain values (what a result's options record)."""
        out = asdict(self)
        out["pose_std"] = list(self.pose_std) if isinstance(self.pose_std, tuple) else self.pose_std
        return out

    def start(self, geometry, sample_time: float, noise_var: np.ndarray, rng) -> SensingRun:
        """The chain's working memory for one run.

        Parameters
        ----------
        geometry : Geometry
            The robot's known geometry (r, l, alpha, for odometry): like the controller, the chain never sees the
            true m, J or motor constants.
        sample_time : float
            T [s].
        noise_var : (6,) ndarray
            Variances of the measured state's noise (``noise_std`` squared; zeros without it), for the Kalman
            filter.
        rng : numpy.random.Generator or None
            The run's generator (required when :attr:`random`).

        Returns
        -------
        SensingRun
        """
        return SensingRun(self, geometry, sample_time, noise_var, rng)


SENSING_KEYS = tuple(f.name for f in fields(Sensing))
#: Each key's value in ``Sensing().record()``: the chain with every element off.
SENSING_DEFAULTS = Sensing().record()


def as_sensing(spec) -> Sensing | None:
    """``spec`` (None, a :class:`Sensing` or a dict of its keys) as a Sensing, None when no element is on;
    ValueError naming the key for a bad value.

    Parameters
    ----------
    spec : Sensing, dict or None
        The option as given.

    Returns
    -------
    Sensing or None
    """
    if spec is None:
        return None
    if isinstance(spec, dict):
        unknown = sorted(set(spec) - set(SENSING_KEYS))
        if unknown:
            raise ValueError(f"sensing: unknown key {unknown[0]!r}; accepted: {', '.join(SENSING_KEYS)}")
        spec = Sensing(**spec)
    if not isinstance(spec, Sensing):
        raise ValueError(f"sensing = {describe(spec)}: must be a Sensing or a dict of its keys")
    return spec if spec.active else None


def check_sensing(spec, sample_time: float, t_final: float, rng) -> Sensing | None:
    """The ``sensing`` option of a run: None, a :class:`Sensing` or a dict of its keys; None when no element is
    on. ValueError naming the key for a bad value.

    Parameters
    ----------
    spec : Sensing, dict or None
        The option as given.
    sample_time : float
        T [s].
    t_final : float
        The horizon [s].
    rng : numpy.random.Generator or None
        The run's generator: needed when the chain draws noise.

    Returns
    -------
    Sensing or None
    """
    spec = as_sensing(spec)
    if spec is None:
        return None
    spec.check(sample_time, t_final)
    if spec.random and not isinstance(rng, np.random.Generator):
        raise ValueError("sensing with pose_std or imu_std needs rng = numpy.random.default_rng(seed), a seeded "
                         "Generator (in a scenario file: [simulation] seed)")
    return spec


#: ``Readings.frame_age`` of a sample at which no frame arrived.
NO_FRAME = -1


class Readings(NamedTuple):
    """What the sensors delivered at one sample, as a robot's firmware sees it (``SensingRun.readings``): the
    encoder counts (N,) (None without encoders), the frame [x, y, theta] that arrived at this sample (None if
    none) with the samples since its capture (``NO_FRAME``: none), the gyro's yaw rate (None without an IMU)."""

    counts: np.ndarray | None
    frame: np.ndarray | None
    frame_age: int
    gyro: float | None


def odometry_covariance(geometry, encoder_cpr: int, sample_time: float) -> np.ndarray:
    """The covariance (3, 3) of the odometry's body velocity r H^+(0) omega, as the Kalman filter assumes it.

    Each wheel speed comes from two floor-quantized angles: each reading's error is uniform over one count and
    independent, so a speed's variance is 2 count^2 / 12 / T^2; r H^+ maps it to the body frame.

    Parameters
    ----------
    geometry : Geometry
        The known geometry (r, l, alpha).
    encoder_cpr : int
        Counts per wheel revolution.
    sample_time : float
        T [s].

    Returns
    -------
    (3, 3) ndarray
    """
    H0_inv = wheel_matrix_inverse(0.0, geometry)
    count = 2.0 * math.pi / encoder_cpr
    return (geometry.r ** 2 * (2.0 * count ** 2 / 12.0) / sample_time ** 2) * (H0_inv @ H0_inv.T)


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class SensingRun:
    """The chain over one run: :meth:`read` once per sample, in order (see the module). After each,
    :attr:`readings` holds what its sensors delivered at that sample (what an exported estimator reads).

    Parameters
    ----------
    sensing : Sensing
        The chain.
    geometry : Geometry
        The known geometry (for odometry).
    sample_time : float
        T [s].
    noise_var : (6,) ndarray
        The measured state's noise variances.
    rng : numpy.random.Generator or None
        The run's generator.
    """

    def __init__(self, sensing: Sensing, geometry, sample_time: float, noise_var: np.ndarray, rng) -> None:
        self.cfg, self.T, self.k = sensing, sample_time, 0
        self.noise_var = np.asarray(noise_var, dtype=float)
        self.rng = np.random.default_rng(int(rng.integers(2 ** 63))) if sensing.random else None
        self.r = geometry.r
        self.H0_inv = wheel_matrix_inverse(0.0, geometry)  # (3, N): body velocity per unit r omega
        self.lag = sensing.latency_samples(sample_time)
        self.frames: deque[tuple[int, np.ndarray]] = deque()  # captured, not yet delivered
        self.frames_taken = 0
        self.frame: tuple[int, np.ndarray] | None = None  # the last delivered (capture sample, pose)
        self.outputs: deque[np.ndarray] = deque(maxlen=sensing.delay_samples + 1)
        self.vfilter = (VelocityFilter("alpha_beta", sensing.cutoff).start(sample_time)
                        if sensing.estimator == "alpha_beta" else None)
        self.phi0: np.ndarray | None = None  # the wheel angles the encoders count from
        self.counts = None
        self.odo_pose = None
        self.start_pose: np.ndarray | None = None  # the pose read until the first frame arrives
        self.pose_hat = None
        self.poses: deque[np.ndarray] = deque(maxlen=max(self.lag, 1))  # the complementary filter's past poses
        self.kf: KalmanFilter | None = None
        self.readings: Readings | None = None  # the last sample's, set by read()
        if sensing.encoder_cpr is not None:
            self.odo_cov_body = odometry_covariance(geometry, sensing.encoder_cpr, sample_time)
        self.gain = (complementary_gain(sensing.cutoff, sensing.pose_rate) if sensing.pose_rate is not None
                     else 0.0)

    # ------------------------------------------------------------------ the sensors
    def encoder_counts(self, phi: np.ndarray) -> np.ndarray:
        """Counts of the wheel angles ``phi`` (N,) [rad] since the run's start (the first call zeroes them).

        Parameters
        ----------
        phi : (N,) ndarray
            True wheel angles [rad].

        Returns
        -------
        (N,) ndarray of int64
        """
        if self.phi0 is None:
            self.phi0 = np.array(phi, dtype=float)
        return np.floor(self.cfg.encoder_cpr * (phi - self.phi0) / (2.0 * math.pi)).astype(np.int64)

    def _odometry(self, phi: np.ndarray, meas: np.ndarray) -> np.ndarray | None:
        """Body velocity from the counts (None at sample 0), and the odometry pose advanced."""
        counts = self.encoder_counts(phi)
        previous, self.counts = self.counts, counts
        if previous is None:
            self.odo_pose = meas[:3].copy()
            return None
        omega = (counts - previous) * (2.0 * math.pi / self.cfg.encoder_cpr) / self.T
        v_b = self.r * (self.H0_inv @ omega)  # inverse of (8) at theta = 0: the body frame
        theta_mid = self.odo_pose[2] + 0.5 * self.T * v_b[2]
        self.odo_pose = self.odo_pose + self.T * (_rotation(theta_mid) @ v_b)
        return v_b

    def _camera(self, x: np.ndarray) -> bool:
        """Capture a frame if one is due at this sample, deliver those whose latency has passed; whether a frame
        was delivered now."""
        k, rate = self.k, self.cfg.pose_rate
        due = int(math.floor(k * self.T * rate + 1e-9)) + 1  # frames j with j / rate <= k T
        if due > self.frames_taken:
            self.frames_taken = due
            z = x[:3].copy()
            if self.rng is not None and np.any(self.cfg.pose_std_vector):
                z = z + self.cfg.pose_std_vector * self.rng.standard_normal(3)
            self.frames.append((k, z))
        fresh = False
        while self.frames and self.frames[0][0] + self.lag <= k:
            self.frame = self.frames.popleft()
            fresh = True
        return fresh

    def _gyro(self, x: np.ndarray) -> float:
        g = float(x[5]) + self.cfg.imu_bias
        if self.cfg.imu_std:
            g += self.cfg.imu_std * float(self.rng.standard_normal())
        return g

    # ------------------------------------------------------------------ one sample
    def read(self, x: np.ndarray, meas: np.ndarray, run) -> np.ndarray:
        """What the controller reads at this sample (6,): the chain's output, delayed.

        Parameters
        ----------
        x : (6,) ndarray
            The plant's true state (what the camera and the IMU see).
        meas : (6,) ndarray
            The measured state (true plus ``noise_std`` noise, filtered if ``velocity_filter``).
        run : PlantRun
            The plant's run; with encoders, its ``wheel_angles()`` is read.

        Returns
        -------
        (6,) ndarray
        """
        cfg = self.cfg
        v_b = self._odometry(run.wheel_angles(), meas) if cfg.encoder_cpr is not None else None
        fresh = self._camera(x) if cfg.pose_rate is not None else False
        gyro = self._gyro(x) if cfg.imu_std is not None else None
        self.readings = Readings(self.counts, self.frame[1] if fresh else None,
                                 self.k - self.frame[0] if fresh else NO_FRAME, gyro)
        if cfg.estimator == "kalman":
            out = self._kalman(meas, v_b, gyro, fresh)
        elif cfg.estimator == "complementary":
            out = self._complementary(meas, v_b, gyro, fresh)
        else:
            if self.start_pose is None:
                self.start_pose = meas[:3].copy()
            if cfg.pose_rate is not None:
                pose = self.frame[1] if self.frame is not None else self.start_pose
            else:
                pose = self.odo_pose if cfg.encoder_cpr is not None else meas[:3]
            vel = self._velocity(pose[2], meas, v_b, gyro)
            if self.vfilter is not None:
                vel = self.vfilter.update(vel)
            out = np.concatenate([pose, vel])
        self.k += 1
        self.outputs.append(out)
        return self.outputs[0].copy()

    def _velocity(self, theta: float, meas: np.ndarray, v_b, gyro) -> np.ndarray:
        """The velocity reading: odometry rotated by ``theta`` (the measured velocity at sample 0 or without
        encoders), the gyro's theta_dot if there is one."""
        vel = meas[3:].copy() if v_b is None else _rotation(theta) @ v_b
        if gyro is not None:
            vel[2] = gyro
        return vel

    def _complementary(self, meas, v_b, gyro, fresh) -> np.ndarray:
        if self.pose_hat is None:
            self.pose_hat = meas[:3].copy()
            vel = self._velocity(self.pose_hat[2], meas, None, gyro)
        else:
            vel = self._velocity(self.pose_hat[2], meas, v_b, gyro)
            self.pose_hat = self.pose_hat + self.T * vel
        if fresh:
            k_cap, z = self.frame
            then = self.pose_hat if k_cap == self.k else self.poses[k_cap - self.k]  # its estimate at capture
            self.pose_hat = self.pose_hat + self.gain * (z - then)
        self.poses.append(self.pose_hat.copy())
        return np.concatenate([self.pose_hat, vel])

    def _kalman(self, meas, v_b, gyro, fresh) -> np.ndarray:
        cfg = self.cfg
        if self.kf is None:
            var = np.maximum(self.noise_var, VARIANCE_FLOOR)
            self.kf = KalmanFilter(meas, var, self.T, cfg.process_std, gyro_bias=gyro is not None,
                                   history=self.lag)
        else:
            kf = self.kf
            kf.predict()
            if v_b is not None:
                R = _rotation(kf.s[2])
                kf.update_velocity(R @ v_b, R @ self.odo_cov_body @ R.T + VARIANCE_FLOOR * np.eye(3))
            else:
                kf.update_velocity(meas[3:], np.diag(np.maximum(self.noise_var[3:], VARIANCE_FLOOR)))
            if gyro is not None:
                kf.update_gyro(gyro, cfg.imu_std ** 2)
            if fresh:
                k_cap, z = self.frame
                kf.update_pose(z, np.diag(np.maximum(cfg.pose_std_vector ** 2, VARIANCE_FLOOR)), self.k - k_cap)
            elif cfg.pose_rate is None and cfg.encoder_cpr is None:
                kf.update_pose(meas[:3], np.diag(np.maximum(self.noise_var[:3], VARIANCE_FLOOR)))
        self.kf.remember()
        return self.kf.estimate
