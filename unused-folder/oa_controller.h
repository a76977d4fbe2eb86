/* oa_controller.h: CertaintyEquivalenceAdaptive exported by omniadapt 0.3.0.
 *
 * Built from CertaintyEquivalenceAdaptive with the gains and geometry exported in OA_DEFAULTS.
 * Huang & Hung, "Singularity-Free Adaptive Control for Uncertain Omnidirectional Mobile Robots"; equation
 * numbers in comments are the paper's, ERRATA items those of omniadapt's docs/errata.md.
 *
 * Dependency-free C99: no heap, no mutable globals, math.h only. All state lives in the caller's oa_state.
 * Regenerate rather than edit: omniadapt export-c --controller certainty_equivalence --prefix oa --out DIR
 */
#ifndef OA_CONTROLLER_H
#define OA_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

/* Controller states, in the order of the Python controller's state:
 *   xc[0] theta_hat_1
 *   xc[1] theta_hat_2
 *   xc[2] theta_hat_3
 *   xc[3] theta_hat_4
 *   xc[4] theta_hat_5
 *   xc[5] theta_hat_6
 *   xc[6] theta_hat_7
 *   xc[7] theta_hat_8
 *   xc[8] a_hat_1
 *   xc[9] a_hat_2
 *   xc[10] a_hat_3
 *   xc[11] a_hat_4 */
#define OA_NU 4         /* wheels: the entries of u and of a_hat */
#define OA_NTH (4 + OA_NU) /* entries of theta_hat: theta of (23), one friction b_i per wheel */
#define OA_NXC 12
#define OA_THETA_HAT 0      /* index of theta_hat_1 in xc: estimates of theta of (23) */
#define OA_A_HAT OA_NTH     /* index of a_hat_1 in xc: estimates of the motor constants a_i of (18) */

/* What the controller knows: gains, geometry, bounds. Nothing of the true robot (m, J, d, phi, a, b). */
typedef struct {
    double Lam[9];          /* Lambda of the sliding surface (22), row-major 3 x 3 [1/s] */
    double k_s;             /* feedback gain k_s of (28) */
    double Gamma_a_diag[4]; /* diagonal of the adaptation gain Gamma_a of a_hat (the projection needs it diagonal) */
    double Gamma_theta[64]; /* adaptation gain Gamma_theta of theta_hat (30), row-major 8 x 8 */
    double theta_hat0[8];   /* initial theta_hat: [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_4] (23) */
    double a_hat0[4];       /* initial a_hat: motor torque-per-volt constants a_i (18) [N m / V] */
    double a_min;           /* lower bound that the projection keeps a_hat_i above [N m / V] */
    double r;               /* wheel radius [m] (of a general layout: the reference radius that (8) divides by) */
    double l;               /* distance from the centre P to each wheel [m] */
    double cos_alpha[4];    /* cos(alpha_i): direction of wheel i from the body x-axis (ERRATA 2) */
    double sin_alpha[4];    /* sin(alpha_i) */
} oa_params;

/* Everything that changes during a run. xc is the first member. */
typedef struct {
    double xc[OA_NXC];
} oa_state;

/* The exported values as an initialiser, e.g. for a const in flash: static const oa_params P = OA_DEFAULTS; */
#define OA_DEFAULTS { \
    .Lam = {2.0, 0.0, 0.0,                                                  \
        0.0, 2.0, 0.0,                                                      \
        0.0, 0.0, 2.0},                                                     \
    .k_s = 2.0,                                                             \
    .Gamma_a_diag = {1.0, 1.0, 1.0, 1.0},                                   \
    .Gamma_theta = {0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,                 \
        0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,                             \
        0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0,                             \
        0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0,                             \
        0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0,                             \
        0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0,                             \
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0,                             \
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1},                            \
    .theta_hat0 = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},                 \
    .a_hat0 = {0.15, 0.15, 0.15, 0.15},                                     \
    .a_min = 0.01,                                                          \
    .r = 0.08,                                                              \
    .l = 0.3,                                                               \
    .cos_alpha = {1.0, 6.123233995736766e-17, -1.0, 6.123233995736766e-17}, \
    .sin_alpha = {0.0, 1.0, 1.2246467991473532e-16, -1.0},                  \
}

/* Fill *p with the exported values (OA_DEFAULTS). */
void oa_default_params(oa_params *p);

/* Set the initial estimates: xc = [theta_hat0, a_hat0]. */
void oa_init(const oa_params *p, oa_state *s);

/* Wheel voltages u [V] at time t [s] from the measured x = [xi, xi_dot] = [x, y, theta, x_dot, y_dot,
 * theta_dot] (world frame; m, rad, m/s, rad/s) and ref = [xi_d, xi_d_dot, xi_d_ddot]. Does not change *s. */
void oa_output(const oa_params *p, const oa_state *s, double t,
               const double x[6], const double ref[9], double u[OA_NU]);

/* Advance the estimates over one sample of dt seconds: xc += dt * dxc/dt(t, x, xc, ref) (forward Euler, as
 * omniadapt's sampled mode); then the projection: a_hat_i = max(a_hat_i, a_min) (CertaintyEquivalenceAdaptive.project_state).
 * Call it after oa_output, with the same t, x and ref. */
void oa_update(const oa_params *p, oa_state *s, double t,
               const double x[6], const double ref[9], double dt);

#ifdef __cplusplus
}
#endif

#endif /* OA_CONTROLLER_H */
