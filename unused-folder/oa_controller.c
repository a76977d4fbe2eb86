/* oa_controller.c: CertaintyEquivalenceAdaptive exported by omniadapt 0.3.0 (see oa_controller.h). */
#include <math.h>

#include "oa_controller.h"

/* The signals of (21)-(24) at one instant, shared by the adaptive laws. */
typedef struct {
    double S[3];         /* S = e_dot + Lam e (22) */
    double HS[OA_NU];    /* H(theta) S */
    double Y_theta[3];   /* Y theta_hat, Y of (24) corrected per ERRATA 5 */
    double w[3];         /* w = k_s S + Y theta_hat */
    double H[OA_NU][3];  /* H(theta): row i = [sin(theta + alpha_i), -cos(theta + alpha_i), -l] (9), ERRATA 2 */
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
        h[0] = s * p->cos_alpha[i] + c * p->sin_alpha[i];    /* sin(theta + alpha_i) */
        h[1] = -(c * p->cos_alpha[i] - s * p->sin_alpha[i]); /* -cos(theta + alpha_i) */
        h[2] = -p->l;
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

/* The wheel voltages u (OA_NU) and the state derivative dxc (OA_NXC) of CertaintyEquivalenceAdaptive. */
static void law(const oa_params *p, const double xc[OA_NXC], const double x[6], const double ref[9],
                double u[OA_NU], double dxc[OA_NXC])
{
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
    }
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
    for (k = 0; k < OA_NU; ++k) { /* AdaptiveLaw.project_state: a_hat = max(a_hat, a_min) */
        if (s->xc[OA_A_HAT + k] < p->a_min) s->xc[OA_A_HAT + k] = p->a_min; /* nan stays nan, as np.maximum */
    }
}
