"""The C99 text of an exported state estimator: one skeleton (odometry, the frame history), one body per estimator.

The estimator is the one of the sensing chain (``simulation/sensing.py``, ``SensingRun``), written in its
operation order line by line, so that the C, fed the readings the chain took, returns the chain's estimate to
round-off. It takes what a robot's firmware has at a sample: the encoder counts, the newest pose frame (if one
arrived) with its age in samples, and the gyro's yaw rate. As in ``c_source``, the templates spell out the default
prefix ``oa`` and :func:`omniadapt.export.c_source.rename` swaps it.
"""

from __future__ import annotations

HEADER = """\
/* oa_estimator.h: the @ESTIMATOR@ state estimator of omniadapt's sensing chain, exported by omniadapt @VERSION@.
 *
 * @SOURCE@
 * It fuses wheel encoders (odometry through H^-1 of (8)-(9)) with @SENSORS@
 * into the x = [xi, xi_dot] that oa_output and oa_update (oa_controller.h) read.
 *
 * Dependency-free C99: no heap, no mutable globals, math.h only. All state lives in the caller's
 * oa_estimator_state. Regenerate rather than edit: @COMMAND@
 */
#ifndef OA_ESTIMATOR_H
#define OA_ESTIMATOR_H

#ifdef __cplusplus
extern "C" {
#endif

#define OA_EST_HISTORY @HISTORY@ /* samples of past estimates kept: the oldest frame_age a frame may have */
#define OA_NO_FRAME (-1) /* frame_age of a sample at which no new pose frame arrived */
@DEFINES@
/* What the estimator knows: the sample time, the encoders, the known geometry, its own gains. */
typedef struct {
@FIELDS@
} oa_estimator_params;

/* Everything that changes during a run. */
typedef struct {
@STATE@
} oa_estimator_state;

/* The exported values as an initialiser: static const oa_estimator_params EP = OA_ESTIMATOR_DEFAULTS; */
#define OA_ESTIMATOR_DEFAULTS { \\
@DEFAULTS@ \\
}

/* Fill *p with the exported values (OA_ESTIMATOR_DEFAULTS). */
void oa_estimator_default_params(oa_estimator_params *p);

/* Start a run at the state x0 = [xi, xi_dot] of its first sample (the robot knows where it starts). */
void oa_estimator_init(const oa_estimator_params *p, oa_estimator_state *s, const double x0[6]);

/* One sample, every T = p->T seconds from the first (call it before oa_output, with x going there):
 *   counts     the wheel encoders' counts (any fixed origin; only differences are used; must not wrap),
 *   frame      the newest pose frame [x, y, theta] of the absolute pose sensor, if one arrived since the last
 *              call (else a null pointer),
 *   frame_age  the samples between that frame's capture and now (0: captured at this sample), OA_NO_FRAME
 *              when none arrived@AGE_RULE@,
 *   gyro       the IMU's yaw rate [rad/s]@GYRO_RULE@,
 * and writes the estimate x = [x, y, theta, x_dot, y_dot, theta_dot] (world frame; m, rad, m/s, rad/s). */
void oa_estimator_update(const oa_estimator_params *p, oa_estimator_state *s, const long counts[3],
                         const double frame[3], int frame_age, double gyro, double x[6]);

#ifdef __cplusplus
}
#endif

#endif /* OA_ESTIMATOR_H */
"""

SOURCE = """\
/* oa_estimator.c: the @ESTIMATOR@ state estimator exported by omniadapt @VERSION@ (see oa_estimator.h). */
#include <math.h>

#include "oa_estimator.h"

/* out = R(theta) v, R the planar rotation about z (sensing._rotation), as a 3 x 3 product. */
static void rotate(double theta, const double v[3], double out[3])
{
    double c = cos(theta), s = sin(theta);
    out[0] = c * v[0] + -s * v[1] + 0.0 * v[2];
    out[1] = s * v[0] + c * v[1] + 0.0 * v[2];
    out[2] = 0.0 * v[0] + 0.0 * v[1] + 1.0 * v[2];
}

/* Wheel odometry (SensingRun._odometry): the body velocity v_b = r H^+(0) omega from the counts' difference
 * (the inverse of (8) at theta = 0), and the odometry pose advanced with the heading at mid-interval.
 * Returns 0 at the first sample (no difference yet: the counts are only kept). */
static int odometry(const oa_estimator_params *p, oa_estimator_state *s, const long counts[3], double v_b[3])
{
    double omega[3], w[3], theta_mid;
    int i;
    if (!s->started) {
        for (i = 0; i < 3; ++i) s->counts[i] = counts[i];
        return 0;
    }
    for (i = 0; i < 3; ++i) {
        omega[i] = (double)(counts[i] - s->counts[i]) * p->count_rad / p->T; /* wheel speeds [rad/s] */
        s->counts[i] = counts[i];
    }
    for (i = 0; i < 3; ++i) {
        const double *h = p->H0_inv + 3 * i;
        v_b[i] = p->r * (h[0] * omega[0] + h[1] * omega[1] + h[2] * omega[2]);
    }
    theta_mid = s->odo_pose[2] + 0.5 * p->T * v_b[2];
    rotate(theta_mid, v_b, w);
    for (i = 0; i < 3; ++i) s->odo_pose[i] = s->odo_pose[i] + p->T * w[i];
    return 1;
}

@HELPERS@
void oa_estimator_default_params(oa_estimator_params *p)
{
    static const oa_estimator_params defaults = OA_ESTIMATOR_DEFAULTS; /* read-only */
    *p = defaults;
}

void oa_estimator_init(const oa_estimator_params *p, oa_estimator_state *s, const double x0[6])
{
    int i;
    (void)p;
    s->started = 0;
    for (i = 0; i < 3; ++i) {
        s->counts[i] = 0;
        s->odo_pose[i] = x0[i];
        s->pose[i] = x0[i];
    }
    for (i = 0; i < 6; ++i) s->x0[i] = x0[i];
@INIT@}

void oa_estimator_update(const oa_estimator_params *p, oa_estimator_state *s, const long counts[3],
                         const double frame[3], int frame_age, double gyro, double x[6])
{
    double v_b[3] = {0.0, 0.0, 0.0}, vel[3];
    int moving = odometry(p, s, counts, v_b);
    int fresh = p->use_frames != 0.0 && frame != 0 && frame_age >= 0; /* OA_NO_FRAME < 0; 0: a null frame */
    int i;
@BODY@
    s->started = 1;
}
"""

VELOCITY = """
/* The velocity reading (SensingRun._velocity): odometry rotated by theta (the start's velocity at the first
 * sample), the gyro's theta_dot if the robot has one. */
static void velocity(const oa_estimator_params *p, const oa_estimator_state *s, int moving, double theta,
                     const double v_b[3], double gyro, double vel[3])
{
    int i;
    if (moving) rotate(theta, v_b, vel);
    else for (i = 0; i < 3; ++i) vel[i] = s->x0[3 + i];
    if (p->use_gyro != 0.0) vel[2] = gyro;
}
"""

# -- "none" and "alpha_beta": the pose from one source, the velocity from odometry (and the gyro) -------------

DIRECT_DOC = ("the pose from the last frame (held; the start pose until the first), else odometry; the velocity "
              "from odometry rotated by that pose's heading, theta_dot from the gyro if there is one")

DIRECT = """\
    /* The pose from its best single source: the last frame (held), else odometry (SensingRun.read). */
    if (p->use_frames != 0.0) {
        if (fresh) for (i = 0; i < 3; ++i) s->pose[i] = frame[i];
    } else {
        for (i = 0; i < 3; ++i) s->pose[i] = s->odo_pose[i];
    }
    velocity(p, s, moving, s->pose[2], v_b, gyro, vel);
@FILTER@    for (i = 0; i < 3; ++i) {
        x[i] = s->pose[i];
        x[3 + i] = vel[i];
    }"""

ALPHA_BETA_DOC = DIRECT_DOC + "; then the velocity through the alpha-beta filter (simulation/filters.py)"

ALPHA_BETA_FILTER = """\
    /* The alpha-beta filter of the velocity (VelocityFilterRun.update): predict, correct by the innovation q;
     * it starts at the first reading (v_hat = v, rate = 0). */
    if (!s->started) {
        for (i = 0; i < 3; ++i) {
            s->v_hat[i] = vel[i];
            s->rate[i] = 0.0;
        }
    } else {
        for (i = 0; i < 3; ++i) {
            double pred = s->v_hat[i] + p->T * s->rate[i];
            double q = vel[i] - pred;
            s->v_hat[i] = pred + p->alpha * q;
            s->rate[i] = s->rate[i] + (p->beta / p->T) * q;
        }
    }
    for (i = 0; i < 3; ++i) vel[i] = s->v_hat[i];
"""

# -- "complementary": the pose integrated from the velocity, corrected by each frame ---------------------------

COMPLEMENTARY_DOC = ("the pose integrated from the velocity reading (odometry, theta_dot from the gyro), each frame "
                     "moving it the fraction gain of its error at the frame's capture")

# The ring of past pose estimates, which a late frame is compared with (complementary and Kalman).
HISTORY_HELPERS = """
/* The estimate kept age samples ago (1 <= age <= OA_EST_HISTORY): the ring holds the last OA_EST_HISTORY. */
static const double *past(const oa_estimator_state *s, int age)
{
    return s->past[(s->next - age + OA_EST_HISTORY) % OA_EST_HISTORY];
}

/* Keep this sample's pose estimate, for frames that arrive later. */
static void remember(oa_estimator_state *s, const double pose[3])
{
    int i;
    for (i = 0; i < 3; ++i) s->past[s->next][i] = pose[i];
    s->next = (s->next + 1) % OA_EST_HISTORY;
}
"""

HISTORY_INIT = """\
    s->next = 0;
    for (i = 0; i < OA_EST_HISTORY; ++i) remember(s, x0); /* a frame's capture is never before the start */
"""

COMPLEMENTARY = """\
    /* SensingRun._complementary: between frames the pose integrates the velocity (high-pass for its drift); a
     * frame moves it the fraction gain of the way from the estimate at the frame's capture to the frame
     * (low-pass for the frame's noise), which puts the crossover at the cutoff whatever the frame rate. */
    velocity(p, s, moving, s->pose[2], v_b, gyro, vel);
    if (moving) {
        for (i = 0; i < 3; ++i) s->pose[i] = s->pose[i] + p->T * vel[i];
    }
    if (fresh && frame_age <= OA_EST_HISTORY) { /* an older frame has no estimate of its time to compare with */
        const double *then = frame_age == 0 ? s->pose : past(s, frame_age);
        double err[3];
        for (i = 0; i < 3; ++i) err[i] = frame[i] - then[i];
        for (i = 0; i < 3; ++i) s->pose[i] = s->pose[i] + p->gain * err[i];
    }
    remember(s, s->pose);
    for (i = 0; i < 3; ++i) {
        x[i] = s->pose[i];
        x[3 + i] = vel[i];
    }"""

# -- "kalman": the white-noise-acceleration Kalman filter of simulation/estimators.py ---------------------------

KALMAN_DOC = ("a Kalman filter on the planar kinematics (each of x, y, theta a double integrator driven by white "
              "acceleration; with an IMU, the gyro's bias a seventh state), updated each sample with the odometry "
              "velocity and the gyro, and with each frame against the estimate at its capture")

KALMAN_HELPERS = """
/* s <- F s, P <- F P F^T + Q, F = [[I, T I], [0, I]] (and 1 for the bias): KalmanFilter.predict. */
static void predict(const oa_estimator_params *p, oa_estimator_state *s)
{
    double FP[OA_EST_NS][OA_EST_NS];
    int i, j;
    for (i = 0; i < 3; ++i) s->mean[i] = s->mean[i] + p->T * s->mean[3 + i];
    for (i = 0; i < OA_EST_NS; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) FP[i][j] = i < 3 ? s->P[i][j] + p->T * s->P[3 + i][j] : s->P[i][j];
    }
    for (i = 0; i < OA_EST_NS; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double FPFt = j < 3 ? FP[i][j] + p->T * FP[i][3 + j] : FP[i][j];
            s->P[i][j] = FPFt + p->Q[OA_EST_NS * i + j];
        }
    }
}

/* X <- S^-1 X for the m x m S (m <= 3) and the m x OA_EST_NS X: Gaussian elimination with partial pivoting. */
static void solve(int m, double S[3][3], double X[3][OA_EST_NS])
{
    int i, j, k;
    for (k = 0; k < m; ++k) {
        int piv = k;
        for (i = k + 1; i < m; ++i) if (fabs(S[i][k]) > fabs(S[piv][k])) piv = i;
        if (piv != k) {
            for (j = 0; j < 3; ++j) { double t = S[k][j]; S[k][j] = S[piv][j]; S[piv][j] = t; }
            for (j = 0; j < OA_EST_NS; ++j) { double t = X[k][j]; X[k][j] = X[piv][j]; X[piv][j] = t; }
        }
        for (i = k + 1; i < m; ++i) {
            double f = S[i][k] / S[k][k];
            for (j = k; j < m; ++j) S[i][j] -= f * S[k][j];
            for (j = 0; j < OA_EST_NS; ++j) X[i][j] -= f * X[k][j];
        }
    }
    for (k = m - 1; k >= 0; --k) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double acc = X[k][j];
            for (i = k + 1; i < m; ++i) acc -= S[k][i] * X[i][j];
            X[k][j] = acc / S[k][k];
        }
    }
}

/* KalmanFilter.update: the m measurements z = H s + noise(R), given the innovation z - H s; the Joseph form
 * P = (I - K H) P (I - K H)^T + K R K^T keeps P symmetric positive semi-definite in floating point. */
static void correct(oa_estimator_state *s, int m, double H[3][OA_EST_NS], const double innovation[3],
                    double R[3][3])
{
    double HP[3][OA_EST_NS], S[3][3], K[OA_EST_NS][3], IKH[OA_EST_NS][OA_EST_NS], A[OA_EST_NS][OA_EST_NS];
    double KR[OA_EST_NS][3];
    int i, j, k;
    for (i = 0; i < m; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double acc = 0.0;
            for (k = 0; k < OA_EST_NS; ++k) acc += H[i][k] * s->P[k][j];
            HP[i][j] = acc;
        }
    }
    for (i = 0; i < m; ++i) {
        for (j = 0; j < m; ++j) {
            double acc = 0.0;
            for (k = 0; k < OA_EST_NS; ++k) acc += HP[i][k] * H[j][k];
            S[i][j] = acc + R[i][j];
        }
    }
    solve(m, S, HP); /* HP <- S^-1 H P = K^T (S and P symmetric) */
    for (j = 0; j < OA_EST_NS; ++j) {
        double acc = 0.0;
        for (i = 0; i < m; ++i) {
            K[j][i] = HP[i][j];
            acc += K[j][i] * innovation[i];
        }
        s->mean[j] = s->mean[j] + acc;
    }
    for (i = 0; i < OA_EST_NS; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double acc = 0.0;
            for (k = 0; k < m; ++k) acc += K[i][k] * H[k][j];
            IKH[i][j] = (i == j ? 1.0 : 0.0) - acc;
        }
    }
    for (i = 0; i < OA_EST_NS; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double acc = 0.0;
            for (k = 0; k < OA_EST_NS; ++k) acc += IKH[i][k] * s->P[k][j];
            A[i][j] = acc;
        }
        for (j = 0; j < m; ++j) {
            double acc = 0.0;
            for (k = 0; k < m; ++k) acc += K[i][k] * R[k][j];
            KR[i][j] = acc;
        }
    }
    for (i = 0; i < OA_EST_NS; ++i) {
        for (j = 0; j < OA_EST_NS; ++j) {
            double a = 0.0, b = 0.0;
            for (k = 0; k < OA_EST_NS; ++k) a += A[i][k] * IKH[j][k];
            for (k = 0; k < m; ++k) b += KR[i][k] * K[j][k];
            s->P[i][j] = a + b;
        }
    }
}
"""

KALMAN_INIT = """\
    for (i = 0; i < OA_EST_NS; ++i) {
        int j;
        s->mean[i] = i < 6 ? x0[i] : 0.0; /* the gyro's bias starts at 0 */
        for (j = 0; j < OA_EST_NS; ++j) s->P[i][j] = i == j ? p->P0[i] : 0.0;
    }
"""

KALMAN = """\
    /* SensingRun._kalman: predict, then the velocity reading (odometry in the world frame at the predicted
     * heading, its covariance from the counts' quantization), the gyro, and a frame against the estimate at its
     * capture. The first sample only starts the filter. */
    double H[3][OA_EST_NS], z[3], R[3][3], Rot[3][3], RC[3][3];
    int j, k;
    (void)vel;
    if (moving) {
        predict(p, s);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < OA_EST_NS; ++j) H[i][j] = j == 3 + i ? 1.0 : 0.0;
        }
        rotate(s->mean[2], v_b, z);
        Rot[0][0] = cos(s->mean[2]); Rot[0][1] = -sin(s->mean[2]); Rot[0][2] = 0.0;
        Rot[1][0] = sin(s->mean[2]); Rot[1][1] = cos(s->mean[2]); Rot[1][2] = 0.0;
        Rot[2][0] = 0.0; Rot[2][1] = 0.0; Rot[2][2] = 1.0;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                double acc = 0.0;
                for (k = 0; k < 3; ++k) acc += Rot[i][k] * p->odo_cov[3 * k + j];
                RC[i][j] = acc;
            }
        }
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                double acc = 0.0;
                for (k = 0; k < 3; ++k) acc += RC[i][k] * Rot[j][k];
                R[i][j] = acc + (i == j ? p->variance_floor : 0.0);
            }
            z[i] = z[i] - s->mean[3 + i];
        }
        correct(s, 3, H, z, R);
        if (p->use_gyro != 0.0) {
            for (j = 0; j < OA_EST_NS; ++j) H[0][j] = j == 5 || j == 6 ? 1.0 : 0.0;
            z[0] = gyro - (OA_EST_NS == 7 ? s->mean[5] + s->mean[OA_EST_NS - 1] : s->mean[5]);
            R[0][0] = p->gyro_var;
            correct(s, 1, H, z, R);
        }
        if (fresh && frame_age <= OA_EST_HISTORY) { /* an older frame has no estimate of its time to compare with */
            const double *then = frame_age == 0 ? s->mean : past(s, frame_age);
            for (i = 0; i < 3; ++i) {
                for (j = 0; j < OA_EST_NS; ++j) H[i][j] = j == i ? 1.0 : 0.0;
                for (j = 0; j < 3; ++j) R[i][j] = i == j ? p->pose_var[i] : 0.0;
                z[i] = frame[i] - then[i];
            }
            correct(s, 3, H, z, R);
        }
    }
    remember(s, s->mean);
    for (i = 0; i < 6; ++i) x[i] = s->mean[i];"""
