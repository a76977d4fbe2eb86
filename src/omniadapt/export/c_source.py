"""The C99 text of an exported controller: one skeleton per file, one small body per adaptive law.

Every file is written with the default prefix ``oa`` spelled out (``oa_params``, ``OA_NXC``), so each template
reads, and compiles, as the C it becomes; :func:`rename` then swaps the prefix on word boundaries.

The law bodies mirror the NumPy reference line by line (``controllers/singularity_free.py``,
``pure_adaptive.py``, ``certainty_equivalence.py``, ``switching.py``), and the shared tracking step mirrors
``controllers/base.tracking`` and ``model/regressor.regressor`` in the operation order of the compiled kernel
(``fast/kernels._adaptive_common``), so that the C agrees with both to a few units in the last place. The robust
adaptation options (``ROBUST_*``) are added only when the controller uses one, and mirror
``controllers/robust.py`` in the operation order of ``fast/kernels._robust_rates`` and ``controller_project``.
"""

from __future__ import annotations

import re

from ..conventions import SERIES_BELOW

#: The prefix the templates are written with.
DEFAULT_PREFIX = "oa"

HEADER = """\
/* oa_controller.h: @LAW@ exported by omniadapt @VERSION@.
 *
 * @SOURCE@
 * Huang & Hung, "Singularity-Free Adaptive Control for Uncertain Omnidirectional Mobile Robots"; equation
 * numbers in comments are the paper's, ERRATA items those of omniadapt's docs/errata.md.
 *
 * Dependency-free C99: no heap, no mutable globals, math.h only. All state lives in the caller's oa_state.
 * Regenerate rather than edit: @COMMAND@
 */
#ifndef OA_CONTROLLER_H
#define OA_CONTROLLER_H
@HEADER_INCLUDES@
#ifdef __cplusplus
extern "C" {
#endif

/* Controller states, in the order of the Python controller's state:
@STATE_NAMES@ */
#define OA_NU @NU@         /* wheels: the entries of u and of a_hat */
#define OA_NTH (4 + OA_NU) /* entries of theta_hat: theta of (23), one friction b_i per wheel */
#define OA_NXC @NXC@
#define OA_THETA_HAT 0      /* index of theta_hat_1 in xc: estimates of theta of (23) */
#define OA_A_HAT OA_NTH     /* index of a_hat_1 in xc: estimates of the motor constants a_i of (18) */

/* What the controller knows: gains, geometry, bounds. Nothing of the true robot (m, J, d, phi, a, b). */
typedef struct {
@FIELDS@
} oa_params;

/* Everything that changes during a run. xc is the first member. */
typedef struct {
    double xc[OA_NXC];
} oa_state;

/* The exported values as an initialiser, e.g. for a const in flash: static const oa_params P = OA_DEFAULTS; */
#define OA_DEFAULTS { \\
@DEFAULTS@ \\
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
 * omniadapt's sampled mode); then the projection: @PROJECTION_DOC@.
 * Call it after oa_output, with the same t, x and ref. */
void oa_update(const oa_params *p, oa_state *s, double t,
               const double x[6], const double ref[9], double dt);

#ifdef __cplusplus
}
#endif

#endif /* OA_CONTROLLER_H */
"""

SOURCE = """\
/* oa_controller.c: @LAW@ exported by omniadapt @VERSION@ (see oa_controller.h). */
#include <math.h>

#include "oa_controller.h"

/* The signals of (21)-(24) at one instant, shared by the adaptive laws. */
typedef struct {
    double S[3];         /* S = e_dot + Lam e (22) */
    double HS[OA_NU];    /* H(theta) S */
    double Y_theta[3];   /* Y theta_hat, Y of (24) corrected per ERRATA 5 */
    double w[3];         /* w = k_s S + Y theta_hat */
    double H[OA_NU][3];  /* H(theta): @H_ROW_DOC@ */
} signals;

/* (21)-(24), w, and theta_hat_dot = Gamma_theta Y^T S of (30), as controllers/base.tracking,
 * model/regressor.regressor and AdaptiveLaw._common. Y of (24) is written out by its nonzero entries, in the
 * operation order of the compiled kernel (fast/kernels._adaptive_common), so that sums that cancel round alike. */
static void tracking(const oa_params *p, const double xc[OA_NXC], const double x[6], const double ref[9],
                     signals *g, double theta_hat_dot[OA_NTH])
{
    const double *th = xc + OA_THETA_HAT;
    double e[3], e_dot[3], psi[3], psi_dot[3], YtS[OA_NTH];
    double s = sin(x[2]), c = cos(x[2]), thd = x[5], inv_r2 = 1.0 / (p->r * p->r);
    double y02, y03, y12, y13, y22, y23, yt0, yt1, yt2;
    int i, j;

    for (i = 0; i < 3; ++i) {
        e[i] = x[i] - ref[i]; /* (21) */
        e_dot[i] = x[3 + i] - ref[3 + i];
    }
    for (i = 0; i < 3; ++i) {
        const double *L = p->Lam + 3 * i;
        double Le = L[0] * e[0] + L[1] * e[1] + L[2] * e[2];
        double Le_dot = L[0] * e_dot[0] + L[1] * e_dot[1] + L[2] * e_dot[2];
        g->S[i] = e_dot[i] + Le;           /* (22) */
        psi[i] = -ref[3 + i] + Le;         /* (23): S = xi_dot + psi */
        psi_dot[i] = -ref[6 + i] + Le_dot;
    }
    /* Y of (24), ERRATA 5: Y theta = M psi_dot + V psi - H^T I_b H xi_dot / r^2 with V at the measured
     * theta_dot, theta = [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_NU]. Columns 0-3 (inertia): */
    y02 = -s * psi_dot[2] - c * thd * psi[2]; /* Y[0][0] = psi_dot[0], Y[1][0] = psi_dot[1], Y[2][1] = psi_dot[2] */
    y03 = -c * psi_dot[2] + s * thd * psi[2];
    y12 = c * psi_dot[2] - s * thd * psi[2];
    y13 = -s * psi_dot[2] - c * thd * psi[2];
    y22 = -s * psi_dot[0] + c * psi_dot[1];
    y23 = -c * psi_dot[0] - s * psi_dot[1];
    yt0 = psi_dot[0] * th[0] + y02 * th[2] + y03 * th[3];
    yt1 = psi_dot[1] * th[0] + y12 * th[2] + y13 * th[3];
    yt2 = psi_dot[2] * th[1] + y22 * th[2] + y23 * th[3];
    YtS[0] = psi_dot[0] * g->S[0] + psi_dot[1] * g->S[1];
    YtS[1] = psi_dot[2] * g->S[2];
    YtS[2] = y02 * g->S[0] + y12 * g->S[1] + y22 * g->S[2];
    YtS[3] = y03 * g->S[0] + y13 * g->S[1] + y23 * g->S[2];
    for (i = 0; i < OA_NU; ++i) { /* H(theta) from one sin and one cos of theta */
        double *h = g->H[i], hx, f;
@H_ROW@
        g->HS[i] = h[0] * g->S[0] + h[1] * g->S[1] + h[2] * g->S[2];
        /* column 4 + i (friction b_i): -(H_i xi_dot / r^2) H_i^T */
        hx = h[0] * x[3] + h[1] * x[4] + h[2] * x[5];
        f = hx * inv_r2 * th[4 + i];
        yt0 -= f * h[0];
        yt1 -= f * h[1];
        yt2 -= f * h[2];
        YtS[4 + i] = -hx * inv_r2 * g->HS[i];
    }
    g->Y_theta[0] = yt0;
    g->Y_theta[1] = yt1;
    g->Y_theta[2] = yt2;
    for (i = 0; i < 3; ++i) g->w[i] = p->k_s * g->S[i] + g->Y_theta[i];
    for (j = 0; j < OA_NTH; ++j) { /* (30) */
        double acc = 0.0;
        for (i = 0; i < OA_NTH; ++i) acc += p->Gamma_theta[OA_NTH * j + i] * YtS[i];
        theta_hat_dot[j] = acc;
    }
}
@HELPERS@@ROBUST_HELPERS@
/* The wheel voltages u (OA_NU) and the state derivative dxc (OA_NXC) of @LAW@. */
static void law(const oa_params *p, const double xc[OA_NXC], const double x[6], const double ref[9],
                double u[OA_NU], double dxc[OA_NXC])
{
@LAW_BODY@@ROBUST_CALL@
}

void oa_default_params(oa_params *p)
{
    static const oa_params defaults = OA_DEFAULTS; /* read-only */
    *p = defaults;
}

void oa_init(const oa_params *p, oa_state *s)
{
    int k;
    for (k = 0; k < OA_NTH; ++k) s->xc[OA_THETA_HAT + k] = p->theta_hat0[k];
    for (k = 0; k < OA_NU; ++k) s->xc[OA_A_HAT + k] = p->a_hat0[k];
}

void oa_output(const oa_params *p, const oa_state *s, double t,
               const double x[6], const double ref[9], double u[OA_NU])
{
    double dxc[OA_NXC];
    (void)t; /* the adaptive laws are time-invariant: t enters through ref */
    law(p, s->xc, x, ref, u, dxc);
}

void oa_update(const oa_params *p, oa_state *s, double t,
               const double x[6], const double ref[9], double dt)
{
    double u[OA_NU], dxc[OA_NXC];
    int k;
    (void)t;
    law(p, s->xc, x, ref, u, dxc);
    for (k = 0; k < OA_NXC; ++k) s->xc[k] += dt * dxc[k]; /* the sampled mode's forward-Euler step */
@PROJECTION@}
"""

# -- the three laws --------------------------------------------------------------------------------------------

SINGULARITY_FREE_HELPERS = """
/* rho(z)/z of (26) without dividing 0 by 0 (ERRATA 7), as controllers/switching.rho_over_x: below
 * |z/delta| = @SERIES_BELOW@ the series (z/delta^2)(1 - q^2/2 + q^4/6) is exact to q^6/24 < 1e-19 relative. */
static double rho_over_z(double z, double rho_bar, double delta)
{
    double q = z / delta;
    return fabs(q) < @SERIES_BELOW@ ? (q / delta) * (1.0 - q * q * (0.5 - q * q / 6.0)) : rho_bar / z;
}
""".replace("@SERIES_BELOW@", repr(SERIES_BELOW))  # repr: the shortest literal that reads back as the same double

SINGULARITY_FREE = """\
    /* u = u_a + u_r of (27)-(28) with the update laws (30), as controllers/singularity_free.py. */
    signals g;
    const double *a_hat = xc + OA_A_HAT;
    double ro[3], v[3], rho_bar[3], nS2 = 0.0, nY2 = 0.0, gap2 = 0.0, layer, coef;
    int i, k;

    tracking(p, xc, x, ref, &g, dxc);
    for (i = 0; i < 3; ++i) {
        double z = g.HS[i] * a_hat[i], q = z / p->delta;
        rho_bar[i] = -expm1(-q * q);           /* (29): rho_bar_i = rho((H S)_i a_hat_i), rho of (26) */
        ro[i] = rho_over_z(z, rho_bar[i], p->delta); /* rho_bar * [(HS) * a_hat]^-1, ERRATA 7 */
        nS2 += g.S[i] * g.S[i];
        nY2 += g.Y_theta[i] * g.Y_theta[i];
        gap2 += (1.0 - rho_bar[i]) * (1.0 - rho_bar[i]);
    }
    layer = sqrt(nS2);
    if (p->eps > layer) layer = p->eps; /* Remark 2: H S / max(||S||, eps), ERRATA 9; eps = 0 is the exact law */
    coef = -(p->r / p->lam0) * sqrt(gap2);
    for (i = 0; i < 3; ++i) {
        double unit = layer > 0.0 ? g.HS[i] / layer : 0.0; /* S = 0 exactly: H S = 0, the zero selection */
        double u_a = -p->r * ro[i] * g.S[i] * g.w[i];                    /* (28) */
        double u_r = coef * (p->k_s * g.HS[i] + sqrt(nY2) * unit);      /* (28) */
        u[i] = u_a + u_r;                                                /* (27) */
        v[i] = ro[i] * g.HS[i] * g.S[i] * g.w[i];
    }
    for (i = 0; i < 3; ++i) { /* (30): a_hat_dot = -Gamma_a (rho(z)/z * H S * S * w) */
        double acc = 0.0;
        for (k = 0; k < 3; ++k) acc += p->Gamma_a[3 * i + k] * v[k];
        dxc[OA_A_HAT + i] = -acc;
    }"""

PURE_ADAPTIVE = """\
    /* Fig. 5's baseline (ERRATA 13), as controllers/pure_adaptive.py: u_i = -r S_i w_i / ((H S)_i a_hat_i),
     * a_hat_dot = -Gamma_a (S * w / a_hat). Singular where (H S)_i a_hat_i crosses zero: the formula's value
     * (huge, inf or nan) is returned, never a clipped one -- the caller must check it. */
    signals g;
    const double *a_hat = xc + OA_A_HAT;
    double v[3];
    int i, k;

    tracking(p, xc, x, ref, &g, dxc);
    for (i = 0; i < 3; ++i) {
        double z = g.HS[i] * a_hat[i];
        u[i] = -p->r * g.S[i] * g.w[i] / z;
        v[i] = g.S[i] * g.w[i] / a_hat[i];
    }
    for (i = 0; i < 3; ++i) {
        double acc = 0.0;
        for (k = 0; k < 3; ++k) acc += p->Gamma_a[3 * i + k] * v[k];
        dxc[OA_A_HAT + i] = -acc;
    }"""

SINGULARITY_FREE_N = """\
    /* The N-wheel singularity-free law, as controllers/singularity_free_n.py (docs/n-wheel.md): the power
     * P = S^T w split over the wheels by the weights (H S)_i^2 / ||H S||^2, u = u_a + u_r, the update laws (30)
     * with p_i in place of S_i w_i, and a_hat_dot_i = 0 while a_hat_i <= a_min would decrease (the floor). */
    signals g;
    const double *a_hat = xc + OA_A_HAT;
    double share[OA_NU], ro[OA_NU], P, q2 = 0.0, rq2 = 0.0, nS, nY, layer, gap, coef;
    int i;

    tracking(p, xc, x, ref, &g, dxc);
    P = g.S[0] * g.w[0] + g.S[1] * g.w[1] + g.S[2] * g.w[2]; /* the power the adaptive part removes */
    for (i = 0; i < OA_NU; ++i) q2 += g.HS[i] * g.HS[i];
    for (i = 0; i < OA_NU; ++i) {
        double z = g.HS[i] * a_hat[i], q = z / p->delta;
        double rho_bar = -expm1(-q * q);                            /* (29): rho_bar_i = rho(z_i), rho of (26) */
        share[i] = q2 > 0.0 ? g.HS[i] * g.HS[i] * (P / q2) : 0.0;  /* p_i; all 0 at H S = 0 (then S = 0) */
        ro[i] = rho_over_z(z, rho_bar, p->delta);                   /* rho_bar_i / z_i, ERRATA 7 */
        rq2 += rho_bar * (g.HS[i] * g.HS[i]);
    }
    gap = q2 > 0.0 ? 1.0 - rq2 / q2 : 1.0; /* g = 1 - sum_i rho_bar_i q_i^2 / ||q||^2, in (0, 1]; 1 at S = 0 */
    nS = sqrt(g.S[0] * g.S[0] + g.S[1] * g.S[1] + g.S[2] * g.S[2]);
    nY = sqrt(g.Y_theta[0] * g.Y_theta[0] + g.Y_theta[1] * g.Y_theta[1] + g.Y_theta[2] * g.Y_theta[2]);
    layer = p->eps > nS ? p->eps : nS; /* Remark 2: max(||S||, eps), ERRATA 9; eps = 0 is the exact law */
    coef = -(p->r / p->lam0) * gap;
    for (i = 0; i < OA_NU; ++i) {
        double unit = layer > 0.0 ? g.HS[i] / layer : 0.0; /* S = 0 exactly: H S = 0, the zero selection */
        double u_a = -p->r * ro[i] * share[i];
        double u_r = coef * (p->k_s * g.HS[i] + nY * unit);
        double update = -(p->Gamma_a_diag[i] * (ro[i] * g.HS[i] * share[i]));
        u[i] = u_a + u_r;
        dxc[OA_A_HAT + i] = (a_hat[i] <= p->a_min && update < 0.0) ? 0.0 : update;
    }"""

CERTAINTY_EQUIVALENCE_HELPERS = """
/* v = H(theta)^-T w by Cramer's rule on A = H^T (3 x 3; det H = -(3 sqrt(3)/2) l for the paper's wheels,
 * never 0 for a layout of rank 3). */
static void solve_3(double A[3][3], const double w[3], double v[3]) /* reads A only (const A[3][3]: not C99) */
{
    double a00 = A[0][0], a01 = A[0][1], a02 = A[0][2];
    double a10 = A[1][0], a11 = A[1][1], a12 = A[1][2];
    double a20 = A[2][0], a21 = A[2][1], a22 = A[2][2];
    double c0 = a11 * a22 - a12 * a21, c1 = a10 * a22 - a12 * a20, c2 = a10 * a21 - a11 * a20;
    double det = a00 * c0 - a01 * c1 + a02 * c2;
    v[0] = (w[0] * c0 - a01 * (w[1] * a22 - a12 * w[2]) + a02 * (w[1] * a21 - a11 * w[2])) / det;
    v[1] = (a00 * (w[1] * a22 - a12 * w[2]) - w[0] * c1 + a02 * (a10 * w[2] - w[1] * a20)) / det;
    v[2] = (a00 * (a11 * w[2] - w[1] * a21) - a01 * (a10 * w[2] - w[1] * a20) + w[0] * c2) / det;
}

/* v = (H^T)^+ w: H^-T w for three wheels; for more, the least-squares split H (H^T H)^-1 w (the
 * Moore-Penrose pseudo-inverse of H^T, as model.wheel_matrix_inverse; H has rank 3, so H^T H is invertible). */
static void solve_HT(const signals *g, const double w[3], double v[OA_NU])
{
    double A[3][3];
    int i, j;
#if OA_NU == 3
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) A[i][j] = g->H[j][i]; /* A = H^T */
    solve_3(A, w, v);
#else
    double y[3];
    int k;
    for (i = 0; i < 3; ++i) /* A = H^T H */
        for (j = 0; j < 3; ++j) {
            double acc = 0.0;
            for (k = 0; k < OA_NU; ++k) acc += g->H[k][i] * g->H[k][j];
            A[i][j] = acc;
        }
    solve_3(A, w, y);
    for (k = 0; k < OA_NU; ++k) v[k] = g->H[k][0] * y[0] + g->H[k][1] * y[1] + g->H[k][2] * y[2];
#endif
}
"""

CERTAINTY_EQUIVALENCE = """\
    /* The certainty-equivalence law, as controllers/certainty_equivalence.py: u = -r I_a_hat^-1 (H^T)^+ w,
     * a_hat_dot = Gamma_a (H S * u) / r with Gamma_a diagonal, and a_hat_dot_i = 0 while a_hat_i <= a_min
     * would decrease (the projection). */
    signals g;
    const double *a_hat = xc + OA_A_HAT;
    double v[OA_NU];
    int i;

    tracking(p, xc, x, ref, &g, dxc);
    solve_HT(&g, g.w, v);
    for (i = 0; i < OA_NU; ++i) {
        double update;
        u[i] = -p->r * v[i] / a_hat[i];
        update = p->Gamma_a_diag[i] * (g.HS[i] * u[i]) / p->r;
        dxc[OA_A_HAT + i] = (a_hat[i] <= p->a_min && update < 0.0) ? 0.0 : update;
    }"""

FLOOR_PROJECTION = """\
    for (k = 0; k < OA_NU; ++k) { /* AdaptiveLaw.project_state: a_hat = max(a_hat, a_min) */
        if (s->xc[OA_A_HAT + k] < p->a_min) s->xc[OA_A_HAT + k] = p->a_min; /* nan stays nan, as np.maximum */
    }
"""

# -- the robust adaptation options (ERRATA 15), only when the controller uses one ---------------------------------

ROBUST_HEADER_INCLUDES = """
#include <math.h> /* INFINITY: the bound of a box the controller does not use */
"""

# The semantics are those of omniadapt.controllers.robust, in the operation order (and the NaN behaviour) of the
# compiled kernel fast/kernels._robust_rates / _smooth_projection / controller_project that ControllerStep runs:
# Numba's max(v, 0.0) keeps a NaN v (it returns v unless 0.0 > v), min(v, 1.0) likewise; written out below.
ROBUST_HELPERS = """
/* The robust adaptation options (ERRATA 15), as omniadapt.controllers.robust (their derivations from V of (31))
 * and the compiled kernel fast/kernels._robust_rates. The law's update (30) tau in dxc becomes
 *     r = Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0))),
 * with c(S) the dead zone, sigma the leakage towards the initial estimates, Proj the smooth projection onto the
 * boxes. A box coordinate whose bounds are not both finite (+-INFINITY: no box) is left alone. */
#define OA_PROJECTION_BAND @BAND@ /* robust.PROJECTION_BAND: the band, a fraction of the box width */

/* min(max(v, 0), 1), a NaN v kept (as the kernel). */
static double clip01(double v)
{
    v = 0.0 > v ? 0.0 : v;
    return 1.0 < v ? 1.0 : v;
}

/* robust.smooth_projection (item 2, Lipschitz): an outward rate q of an estimate at x fades linearly to 0 over
 * the band inside its bound; inward rates are untouched, so the box [lo, hi] is forward invariant. */
static double smooth_projection(double x, double q, double lo, double hi)
{
    double band = OA_PROJECTION_BAND * (hi - lo);
    double up = clip01((hi - x) / band), down = clip01((x - lo) / band);
    return (0.0 > q ? 0.0 : q) * up + (0.0 < q ? 0.0 : q) * down;
}

/* The lower bound of a_hat_i: @A_FLOOR_DOC@ */
static double a_floor(const oa_params *p, int i)
{
@A_FLOOR@
}

/* dxc = Proj(c(S) (dxc - sigma Gamma (xc - xc0))) in place, at the estimates xc and the sliding variable S. */
static void robust_rates(const oa_params *p, const double xc[OA_NXC], const double S[3], double dxc[OA_NXC])
{
    int i, j, k;
    if (p->sigma > 0.0) { /* item 3: leakage towards the initial estimates theta_hat0, a_hat0 */
        for (j = 0; j < OA_NTH; ++j) {
            double acc = 0.0;
            for (k = 0; k < OA_NTH; ++k)
                acc += p->Gamma_theta[OA_NTH * j + k] * (xc[OA_THETA_HAT + k] - p->theta_hat0[k]);
            dxc[OA_THETA_HAT + j] = dxc[OA_THETA_HAT + j] - p->sigma * acc;
        }
        for (i = 0; i < OA_NU; ++i) {
@A_LEAK@
            dxc[OA_A_HAT + i] = dxc[OA_A_HAT + i] - p->sigma * acc;
        }
    }
    if (p->deadzone != 0.0) { /* item 1: adapt with S_Delta = S - eps sat(S/eps) = c S; frozen inside the layer */
        double nS = sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2]);
        double c = nS <= p->eps ? 0.0 : 1.0 - p->eps / nS;
        for (k = 0; k < OA_NXC; ++k) dxc[k] = c * dxc[k];
    }
    for (j = 0; j < OA_NTH; ++j) { /* item 2: the smooth projection onto the boxes */
        double lo = p->theta_lower[j], hi = p->theta_upper[j];
        k = OA_THETA_HAT + j;
        if (hi - lo < INFINITY) dxc[k] = smooth_projection(xc[k], dxc[k], lo, hi);
    }
    for (i = 0; i < OA_NU; ++i) {
        double lo = a_floor(p, i), hi = p->a_upper[i];
        k = OA_A_HAT + i;
        if (hi - lo < INFINITY) dxc[k] = smooth_projection(xc[k], dxc[k], lo, hi);
    }
}
"""

ROBUST_CALL = """
    robust_rates(p, xc, g.S, dxc); /* the robust adaptation options (ERRATA 15) */"""

ROBUST_A_LEAK_FULL = """\
            double acc = 0.0;
            for (k = 0; k < OA_NU; ++k) acc += p->Gamma_a[OA_NU * i + k] * (xc[OA_A_HAT + k] - p->a_hat0[k]);"""

ROBUST_A_LEAK_DIAG = """\
            double acc = p->Gamma_a_diag[i] * (xc[OA_A_HAT + i] - p->a_hat0[i]); /* Gamma_a is diagonal */"""

ROBUST_A_FLOOR = "    return p->a_lower[i];"
ROBUST_A_FLOOR_CE = "    return p->a_min > p->a_lower[i] ? p->a_min : p->a_lower[i];"

ROBUST_PROJECTION = """\
    for (k = 0; k < OA_NTH; ++k) { /* AdaptiveLaw.project_state: theta_hat clipped into its box (robust, item 2) */
        double *v = s->xc + OA_THETA_HAT + k;
        if (*v < p->theta_lower[k]) *v = p->theta_lower[k]; /* comparisons: nan stays nan, +-INFINITY no box */
        else if (*v > p->theta_upper[k]) *v = p->theta_upper[k];
    }
    for (k = 0; k < OA_NU; ++k) { /* ... and a_hat into [a_floor, a_upper] */
        double *v = s->xc + OA_A_HAT + k, lo = a_floor(p, k);
        if (*v < lo) *v = lo;
        else if (*v > p->a_upper[k]) *v = p->a_upper[k];
    }
"""

EXAMPLE_MAIN = """\
/* example_main.c: the shape of a sampled control loop around the exported controller. It runs on a desktop as
 * it is (the sensor and motor functions below are stand-ins); on a robot, replace them with your drivers and
 * call one tick per timer interrupt.
 *
 *   cc -std=c99 -O2 example_main.c oa_controller.c@EXAMPLE_SOURCES@ -lm -o example && ./example
 */
#include <math.h>
#include <stdio.h>

#include "oa_controller.h"@EXAMPLE_INCLUDES@

#define T_SAMPLE @EXAMPLE_T@

/* Stand-in trajectory: the Section IV circle xi_d = (0.5 cos 0.2t, 0.5 sin 0.2t, 0). */
static void trajectory(double t, double ref[9])
{
    double c = cos(0.2 * t), s = sin(0.2 * t);
    double r[9] = {0.5 * c, 0.5 * s, 0.0, -0.1 * s, 0.1 * c, 0.0, -0.02 * c, -0.02 * s, 0.0};
    int k;
    for (k = 0; k < 9; ++k) ref[k] = r[k];
}

@EXAMPLE_SENSORS@
/* Stand-in actuator: replace with your motor driver (clip to the supply voltage there). */
static void write_voltages(const double u[OA_NU])
{
    (void)u;
}

int main(void)
{
    oa_params p;
    oa_state s;
    double x[6], ref[9], u[OA_NU] = {0.0};
    long k;
    int i, finite = 1;

    oa_default_params(&p);
    oa_init(&p, &s);@EXAMPLE_SETUP@
    for (k = 0; k < 1000; ++k) { /* on a robot: one iteration per T_SAMPLE timer tick */
        double t = k * T_SAMPLE;
@EXAMPLE_READ@
        trajectory(t, ref);
        oa_output(&p, &s, t, x, ref, u);
        write_voltages(u);
        oa_update(&p, &s, t, x, ref, T_SAMPLE);
    }
    printf("after %g s: u = [", k * T_SAMPLE);
    for (i = 0; i < OA_NU; ++i) printf(i ? ", %.6g" : "%.6g", u[i]);
    printf("] V, a_hat = [");
    for (i = 0; i < OA_NU; ++i) printf(i ? ", %.6g" : "%.6g", s.xc[OA_A_HAT + i]);
    printf("]\\n");
    for (i = 0; i < OA_NU; ++i) finite = finite && isfinite(u[i]);
    return finite ? 0 : 1;
}
"""

# The example's sensor side: the state read directly, or the exported estimator fed by stand-in sensors.
EXAMPLE_STATE = {
    "@EXAMPLE_SOURCES@": "",
    "@EXAMPLE_INCLUDES@": "",
    "@EXAMPLE_T@": "1e-3 /* s: your loop's period (omniadapt's default sample time): simulate the controller at it */",
    "@EXAMPLE_SENSORS@": """\
/* Stand-in sensor: the robot sits 2 cm off the trajectory. Replace with your pose estimator. */
static void read_state(double t, double x[6])
{
    double ref[9];
    int k;
    trajectory(t, ref);
    for (k = 0; k < 6; ++k) x[k] = ref[k] + (k < 2 ? 0.02 : 0.0);
}
""",
    "@EXAMPLE_SETUP@": "",
    "@EXAMPLE_READ@": "        read_state(t, x);",
}

EXAMPLE_ESTIMATOR = {
    "@EXAMPLE_SOURCES@": " oa_estimator.c",
    "@EXAMPLE_INCLUDES@": '\n#include "oa_estimator.h"',
    "@EXAMPLE_T@": "@EST_T@ /* s: the period the estimator and the controller were exported for (ep.T) */",
    "@EXAMPLE_SENSORS@": """\
/* Stand-in sensors: a robot standing still at X0 (its encoders never move, the pose sensor sees X0 in every
 * frame, the gyro reads 0). Replace with your drivers: the encoders' counts, the newest pose frame with its age
 * in samples (OA_NO_FRAME when none arrived), the IMU's yaw rate. */
static const double X0[6] = {0.5, 0.0, 0.0, 0.0, 0.0, 0.0};

static void read_sensors(long counts[3], double frame[3], int *frame_age, double *gyro)
{
    int k;
    for (k = 0; k < 3; ++k) {
        counts[k] = 0;
        frame[k] = X0[k];
    }
    *frame_age = 0;
    *gyro = 0.0;
}
""",
    "@EXAMPLE_SETUP@": """
    oa_estimator_params ep;
    oa_estimator_state es;
    long counts[3];
    double frame[3], gyro;
    int frame_age;
    oa_estimator_default_params(&ep);
    oa_estimator_init(&ep, &es, X0); /* the state at the first sample */""",
    "@EXAMPLE_READ@": """        read_sensors(counts, frame, &frame_age, &gyro);
        oa_estimator_update(&ep, &es, counts, frame_age == OA_NO_FRAME ? 0 : frame, frame_age, gyro, x);""",
}


def rename(text: str, prefix: str) -> str:
    """Swap the template prefix ``oa_`` / ``OA_`` for ``prefix_`` / ``PREFIX_`` at the start of identifiers."""
    if prefix == DEFAULT_PREFIX:
        return text
    text = re.sub(r"\boa_", prefix + "_", text)
    return re.sub(r"\bOA_", prefix.upper() + "_", text)
