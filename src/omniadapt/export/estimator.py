"""The state estimator of a sensing chain as C99 beside the exported controller: ``<prefix>_estimator.h/.c``.

The estimator is the one a :class:`~omniadapt.simulation.Sensing` names (``estimator``), with the chain's sensors
and parameters: the encoders' counts per revolution, whether a pose sensor and an IMU are present, the frame
latency (how many past estimates to keep), the cutoff. What the chain simulates of the world (the frames' noise,
the gyro's bias, the pure ``delay_samples``) is the robot's, not the firmware's, and is not exported.

The C needs the wheel encoders: they are a robot's velocity reading (without them the chain reads the simulated
measured state, which a robot does not have). "complementary" also needs the pose sensor it fuses.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..model.kinematics import wheel_matrix_inverse
from ..simulation.estimators import VARIANCE_FLOOR, KalmanFilter, complementary_gain
from ..simulation.filters import VelocityFilter
from ..simulation.sensing import Sensing, as_sensing, odometry_covariance
from . import c_estimator as est_src
from .generate import Field

HISTORY = "OA_EST_HISTORY"  # the header's macro: samples of past estimates kept
NS = "OA_EST_NS"  # the header's macro: the Kalman filter's states (7 with the gyro's bias, else 6)

#: The estimators the C export writes.
EXPORTED_ESTIMATORS = ("none", "alpha_beta", "complementary", "kalman")


@dataclass(frozen=True)
class Member:
    """One member of ``oa_estimator_state``: its name, C type (``double``, ``long`` or ``int``) and array shape."""

    name: str
    ctype: str
    shape: tuple[int | str, ...] = ()  # a str: a macro of the header (HISTORY, NS)
    doc: str = ""

    def declaration(self) -> str:
        return f"{self.ctype} {self.name}{''.join(f'[{n}]' for n in self.shape)};"

    def dims(self, macros: dict[str, int]) -> tuple[int, ...]:
        """The shape in numbers, the header's ``macros`` replaced by their values."""
        return tuple(macros.get(n, n) for n in self.shape)


@dataclass(frozen=True)
class EstimatorExport:
    """What the C estimator is made of: its name, its ``oa_estimator_params`` members with their values, its
    ``oa_estimator_state`` members, and the header's sizes (``OA_EST_HISTORY``, and ``OA_EST_NS`` for the Kalman
    filter)."""

    name: str
    fields: tuple[Field, ...]
    state: tuple[Member, ...]
    macros: dict[str, int]
    sensing: Sensing
    sample_time: float

    @property
    def history(self) -> int:
        """OA_EST_HISTORY: the samples of past estimates kept for a late frame."""
        return self.macros[HISTORY]


def check_estimator(name: str, sensing, sample_time) -> tuple[Sensing, float]:
    """The sensing chain whose estimator ``name`` is exported, checked; ValueError (one line) naming what is wrong.

    Parameters
    ----------
    name : str
        The estimator: one of :data:`EXPORTED_ESTIMATORS`.
    sensing : Sensing or dict
        The chain: its sensors and the estimator's parameters (``cutoff``); ``sensing.estimator`` is replaced by
        ``name``.
    sample_time : float
        The controller's sample period T [s] (the estimator runs once a sample).

    Returns
    -------
    (Sensing, float)
        The chain with ``estimator = name``, and T.
    """
    if not isinstance(name, str) or name not in EXPORTED_ESTIMATORS:
        raise ValueError(f"estimator = {name!r}: the C export writes {', '.join(EXPORTED_ESTIMATORS)}")
    if sensing is None or as_sensing(sensing) is None:
        raise ValueError(f"estimator = {name!r} needs the robot's sensors: a sensing chain with encoder_cpr (the "
                         "wheel encoders, its velocity reading), e.g. a scenario's [sensing] table")
    sensing = dataclasses.replace(as_sensing(sensing), estimator=name)
    if isinstance(sample_time, bool) or not isinstance(sample_time, (int, float)) or not (
            math.isfinite(sample_time) and sample_time > 0.0):
        raise ValueError(f"sample_time = {sample_time!r}: the estimator's sample period must be a number > 0 [s]")
    sample_time = float(sample_time)
    if sensing.encoder_cpr is None:
        raise ValueError(f"estimator = {name!r} needs sensing.encoder_cpr: the C estimator reads the wheel "
                         "encoders for the velocity (a robot has no other velocity reading)")
    if name == "complementary" and sensing.pose_rate is None:
        raise ValueError("estimator = 'complementary' needs sensing.pose_rate: it fuses the pose sensor's frames "
                         "with the integrated velocity (without one, use 'alpha_beta' or 'none')")
    sensing.check(sample_time, math.inf)
    return sensing, sample_time


def estimator_export(name: str, sensing, sample_time, geometry) -> EstimatorExport:
    """The members and values of the C estimator ``name`` for the chain ``sensing`` at the sample time T.

    Parameters
    ----------
    name : str
        The estimator, one of :data:`EXPORTED_ESTIMATORS`.
    sensing : Sensing or dict
        The chain (see :func:`check_estimator`).
    sample_time : float
        T [s].
    geometry : Geometry
        The known geometry of the robot (r, l, alpha): the controller's.

    Returns
    -------
    EstimatorExport
    """
    if geometry.n_wheels != 3:
        raise ValueError(f"estimator = {name!r}: the exported estimator reads three wheel encoders, and this robot "
                         f"has {geometry.n_wheels} wheels; export the controller alone (no estimator) and run "
                         "omniadapt's sensing chain in simulation, which takes any wheel count")
    sensing, T = check_estimator(name, sensing, sample_time)
    H0_inv = wheel_matrix_inverse(0.0, geometry)
    fs = [
        Field("T", (T,), "sample period [s]: call oa_estimator_update every T seconds"),
        Field("count_rad", (2.0 * math.pi / sensing.encoder_cpr,),
              f"wheel angle of one encoder count [rad] (2 pi / {sensing.encoder_cpr} counts per revolution)"),
        Field("r", (float(geometry.r),), "wheel radius [m]"),
        Field("H0_inv", tuple(float(v) for v in H0_inv.ravel()), "H(0)^-1 of (9), row-major: body velocity per "
              "unit r omega (inverse of (8) at theta = 0)", row=3),
        Field("use_frames", (1.0 if sensing.pose_rate is not None else 0.0,),
              "1: read the pose sensor's frames; 0: none (the pose from odometry)"),
        Field("use_gyro", (1.0 if sensing.imu_std is not None else 0.0,),
              "1: theta_dot from the gyro; 0: from odometry"),
    ]
    state = [
        Member("x0", "double", (6,), "the state at the first sample"),
        Member("counts", "long", (3,), "the encoder counts of the previous sample"),
        Member("odo_pose", "double", (3,), "the odometry pose"),
        Member("pose", "double", (3,), "the pose read (the last frame, else the start), or the estimate"),
        Member("started", "int", (), "0 until the first oa_estimator_update"),
    ]
    history = max(sensing.latency_samples(T), 1)
    if name == "alpha_beta":
        alpha, beta = VelocityFilter("alpha_beta", sensing.cutoff).coefficients(T)
        fs += [Field("alpha", (alpha,), f"alpha of the velocity's alpha-beta filter (cutoff {sensing.cutoff:g} Hz)"),
               Field("beta", (beta,), "its beta")]
        state += [Member("v_hat", "double", (3,), "the filtered velocity"),
                  Member("rate", "double", (3,), "its rate")]
    if name == "complementary":
        fs += [Field("gain", (complementary_gain(sensing.cutoff, sensing.pose_rate),),
                     f"pose correction per frame: crossover {sensing.cutoff:g} Hz at {sensing.pose_rate:g} frames/s")]
        state += [Member("past", "double", (HISTORY, 3), "the last OA_EST_HISTORY pose estimates (a ring)"),
                  Member("next", "int", (), "the ring's slot for this sample's estimate")]
    macros = {HISTORY: history}
    if name == "kalman":
        gyro_bias = sensing.imu_std is not None
        kf = KalmanFilter(np.zeros(6), np.zeros(6), T, sensing.process_std, gyro_bias=gyro_bias)
        n = len(kf.s)
        macros[NS] = n
        fs += [Field("Q", tuple(float(v) for v in kf.Q.ravel()), f"process noise covariance, row-major {n} x {n}: "
                     f"white acceleration of std {sensing.process_std:g} held over a sample", row=n),
               Field("P0", tuple(float(v) for v in np.diag(kf.P)), "initial variances of [xi, xi_dot"
                     + (", gyro bias" if gyro_bias else "") + "] (the start is known: the variance floor)"),
               Field("odo_cov", tuple(float(v) for v in odometry_covariance(geometry, sensing.encoder_cpr, T).ravel()),
                     "covariance of the odometry's body velocity (counts' quantization), row-major 3 x 3", row=3),
               Field("pose_var", tuple(float(v) for v in np.maximum(sensing.pose_std_vector ** 2, VARIANCE_FLOOR)),
                     "variances of a frame's [x, y, theta] [m^2, m^2, rad^2]"),
               Field("gyro_var", (max((sensing.imu_std or 0.0) ** 2, VARIANCE_FLOOR),),
                     "variance of the gyro's yaw rate [rad^2/s^2]"),
               Field("variance_floor", (VARIANCE_FLOOR,), "an exact reading's variance: keeps S invertible")]
        state += [Member("mean", "double", (NS,), "the filter's estimate [xi, xi_dot" + (", b]" if gyro_bias else "]")),
                  Member("P", "double", (NS, NS), "its error covariance"),
                  Member("past", "double", (HISTORY, 3), "the last OA_EST_HISTORY pose estimates (a ring)"),
                  Member("next", "int", (), "the ring's slot for this sample's estimate")]
    return EstimatorExport(name, tuple(fs), tuple(state), macros, sensing, T)


def _state_members(state) -> str:
    decls = [m.declaration() for m in state]
    width = max(len(d) for d in decls)
    return "\n".join(f"    {d:<{width}} /* {m.doc} */" for d, m in zip(decls, state, strict=True))


def estimator_files(ex: EstimatorExport, render_fields, source: str, command: str, version: str) -> dict[str, str]:
    """``{"oa_estimator.h": ..., "oa_estimator.c": ...}`` (default prefix; the caller renames)."""
    members, defaults = render_fields(ex.fields)
    s = ex.sensing
    parts = []
    if s.pose_rate is not None:
        parts.append(f"a pose sensor\n * at {s.pose_rate:g} Hz with {s.latency_samples(ex.sample_time)} samples "
                     "of latency")
    if s.imu_std is not None:
        parts.append("an IMU's yaw rate")
    sensors = " and ".join(parts) or "nothing else"
    if ex.name == "complementary":
        body, init = est_src.COMPLEMENTARY, est_src.HISTORY_INIT
        helpers = est_src.VELOCITY + est_src.HISTORY_HELPERS
    elif ex.name == "kalman":
        body, init = est_src.KALMAN, est_src.KALMAN_INIT + est_src.HISTORY_INIT
        helpers = est_src.HISTORY_HELPERS + est_src.KALMAN_HELPERS
    else:
        body = est_src.DIRECT.replace("@FILTER@", est_src.ALPHA_BETA_FILTER if ex.name == "alpha_beta" else "")
        helpers, init = est_src.VELOCITY, ""
    age_rule = (" (a frame older than OA_EST_HISTORY samples is ignored)"
                if ex.name in ("complementary", "kalman") else "")
    defines = (f"#define OA_EST_NS {ex.macros[NS]} /* the Kalman filter's states: [xi, xi_dot"
               + (", gyro bias]" if ex.macros[NS] == 7 else "]") + " */\n") if NS in ex.macros else ""
    subst = {
        "@ESTIMATOR@": f'"{ex.name}"',
        "@VERSION@": version,
        "@SOURCE@": source,
        "@COMMAND@": command,
        "@SENSORS@": sensors,
        "@HISTORY@": str(ex.history),
        "@DEFINES@": defines,
        "@FIELDS@": members,
        "@STATE@": _state_members(ex.state),
        "@DEFAULTS@": defaults,
        "@AGE_RULE@": age_rule,
        "@GYRO_RULE@": "" if s.imu_std is not None else " (not read: this robot has no IMU; pass 0)",
        "@HELPERS@": helpers,
        "@INIT@": init,
        "@BODY@": body,
    }

    def render(text: str) -> str:
        for key, value in subst.items():
            text = text.replace(key, value)
        return text

    return {"oa_estimator.h": render(est_src.HEADER), "oa_estimator.c": render(est_src.SOURCE)}


def describe_estimator(ex: EstimatorExport) -> str:
    """One sentence: what the exported estimator does (for the READMEs)."""
    return {"none": est_src.DIRECT_DOC, "alpha_beta": est_src.ALPHA_BETA_DOC,
            "complementary": est_src.COMPLEMENTARY_DOC, "kalman": est_src.KALMAN_DOC}[ex.name]
