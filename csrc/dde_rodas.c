/*
 * dde_rodas.c -- RODAS4: stiffly accurate, L-stable Rosenbrock method of
 * order 4 with embedded order 3 and a continuous extension of order 3.
 *
 * Hairer & Wanner, Solving ODEs II, Sec. IV.7: the formulation with
 * transformed stage variables (no matrix-vector products), the RODAS
 * coefficients (set 1 of the RODAS code) and their dense output.  DDE use:
 * Bellen & Zennaro, Numerical Methods for DDEs, Ch. 4 -- delayed arguments
 * at the stage times are taken explicitly from the accepted history (the
 * step never exceeds the smallest delay).
 *
 * Stage i (k_i in the transformed variables, W = I/(h*gamma) - J):
 *   W k_i = f(t + alpha_i h, y + sum_j a_ij k_j) + sum_j (c_ij/h) k_j
 *           + h * gamma_i * f_t
 *   y1 = y + sum_j a_6j k_j + k_5 + k_6   (stiffly accurate), err = k_6.
 * J = df/du at (t, y) and
 *   f_t = partial_t f (forward difference, only if the model is not
 *         autonomous) + sum_k df/dud_k * u'(t - tau_k)
 * is the total time derivative of f along the solution for fixed u: the
 * delayed arguments move with t, and leaving that out costs the method
 * its order on e.g. y' = -y(t - 1).
 *
 * J is evaluated afresh at every new step (one njev, one LU): with a
 * non-smooth right-hand side (|v_r| friction kinks) a stale Jacobian from
 * the other side of a kink can make the step controller stall.  A retry
 * after a rejected attempt starts from the same (t, y), so J and f_t are
 * exactly those of the rejected attempt and are kept (ctx->retry); W is
 * refactored only when h changed.  When df/dud vanishes identically
 * (ctx->no_delay) the delayed lookups and jac_ud are skipped.  Both leave
 * every result unchanged.
 *
 * Before acceptance (rodas_accept), J at the step end: a step over which a
 * real eigenvalue of J crosses 1/(h gamma) is rejected (see there); that J
 * is the next step's, so the check costs one LU per step, no Jacobian.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>

#include "dde_linalg.h"
#include "dde_method.h"

static const double gam = 0.25;
static const double c2 = 0.386, c3 = 0.21, c4 = 0.63;
static const double g1 = 0.25, g2 = -0.1043, g3 = 0.1035,
                    g4 = -0.3620000000000023e-01; /* gamma_i = sum_j gamma_ij */
static const double a21 = 0.1544000000000000e+01;
static const double a31 = 0.9466785280815826e+00, a32 = 0.2557011698983284e+00;
static const double a41 = 0.3314825187068521e+01, a42 = 0.2896124015972201e+01,
                    a43 = 0.9986419139977817e+00;
static const double a51 = 0.1221224509226641e+01, a52 = 0.6019134481288629e+01,
                    a53 = 0.1253708332932087e+02,
                    a54 = -0.6878860361058950e+00;
static const double k21 = -0.5668800000000000e+01;
static const double k31 = -0.2430093356833875e+01,
                    k32 = -0.2063599157091915e+00;
static const double k41 = -0.1073529058151375e+00,
                    k42 = -0.9594562251023355e+01,
                    k43 = -0.2047028614809616e+02;
static const double k51 = 0.7496443313967647e+01, k52 = -0.1024680431464352e+02,
                    k53 = -0.3399990352819905e+02, k54 = 0.1170890893206160e+02;
static const double k61 = 0.8083246795921522e+01, k62 = -0.7981132988064893e+01,
                    k63 = -0.3152159432874371e+02, k64 = 0.1631930543123136e+02,
                    k65 = -0.6058818238834054e+01;
/* dense output: u(s) = (1-s) y0 + s y1 + s(1-s) (q2 + s q3),
 * q2 = sum_j d2j k_j, q3 = sum_j d3j k_j */
static const double d21 = 0.1012623508344586e+02, d22 = -0.7487995877610167e+01,
                    d23 = -0.3480091861555747e+02, d24 = -0.7992771707568823e+01,
                    d25 = 0.1025137723295662e+01;
static const double d31 = -0.6762803392801253e+00, d32 = 0.6087714651680015e+01,
                    d33 = 0.1643084320892478e+02, d34 = 0.2476722511418386e+02,
                    d35 = -0.6594389125716872e+01;

static size_t rodas_work(int n, int nd)
{
    /* k1..k6, stage argument, stage rhs, f_t, scratch, W, Jd, J, h of the LU in W;
     * then for the accept check: J at the step end, its W, and the cache key
     * (valid flag, t, y) under which that J serves the next step */
    return (size_t)10 * n + (size_t)2 * n * n + (size_t)nd * n * n + 1
           + (size_t)2 * n * n + 2 + (size_t)n;
}

/* The work array, in one layout for the step and its accept check. */
typedef struct {
    double *k1, *k2, *k3, *k4, *k5, *k6, *yt, *F, *ft, *tmp, *W, *Jd, *J, *hlu;
    double *Jn, *Wn, *valid, *tkey, *ykey;  /* the check, and the key of its J for the next step */
} rodas_layout;

static rodas_layout layout(dde_stepper *ctx)
{
    const size_t n = (size_t)ctx->n, nd = (size_t)ctx->nd;
    rodas_layout w;
    w.k1 = ctx->work;
    w.k2 = w.k1 + n;
    w.k3 = w.k2 + n;
    w.k4 = w.k3 + n;
    w.k5 = w.k4 + n;
    w.k6 = w.k5 + n;
    w.yt = w.k6 + n;
    w.F = w.yt + n;
    w.ft = w.F + n;
    w.tmp = w.ft + n;
    w.W = w.tmp + n;
    w.Jd = w.W + n * n;
    w.J = w.Jd + nd * n * n;
    w.hlu = w.J + n * n;
    w.Jn = w.hlu + 1;
    w.Wn = w.Jn + n * n;
    w.valid = w.Wn + n * n;
    w.tkey = w.valid + 1;
    w.ykey = w.tkey + 1;
    return w;
}

/* sign of det(LU) with the row swaps piv, 0 when singular */
static int lu_det_sign(int n, const double *lu, const int *piv)
{
    int s = 1;
    for (int i = 0; i < n; ++i) {
        const double d = lu[(size_t)i * n + i];
        if (!(d != 0.0) || !isfinite(d))
            return 0;
        if (d < 0.0)
            s = -s;
        if (piv[i] != i)
            s = -s;
    }
    return s;
}

static int rodas_step(dde_stepper *ctx, double t, double h, const double *y,
                      const double *f0, double *ynew, double *fnew,
                      double *err, double *coef)
{
    const int n = ctx->n, nd = ctx->nd;
    const rodas_layout w = layout(ctx);
    double *k1 = w.k1, *k2 = w.k2, *k3 = w.k3, *k4 = w.k4, *k5 = w.k5, *k6 = w.k6, *yt = w.yt,
           *F = w.F, *ft = w.ft, *tmp = w.tmp, *W = w.W, *Jd = w.Jd, *J = w.J, *hlu = w.hlu;
    const double fac = 1.0 / (h * gam), hinv = 1.0 / h;
    int i, j, k, rc;
    (void)fnew; /* not FSAL: the solver evaluates f(t+h, ynew) */

    const int fresh = !ctx->retry, delayed = nd > 0 && !ctx->no_delay;
    /* Jacobians and the time derivative at the step start */
    if (fresh && delayed && (rc = dde_stepper_delayed(ctx, t, 1)) != 0)
        return rc;
    if (fresh) {
        /* J at the end of the last accepted step, when it was kept for this (t, y) */
        int i2, hit = *w.valid == 1.0 && *w.tkey == t;
        for (i2 = 0; hit && i2 < n; ++i2)
            hit = w.ykey[i2] == y[i2];
        if (hit) {
            for (i2 = 0; i2 < n * n; ++i2)
                J[i2] = w.Jn[i2];
        } else if ((rc = dde_stepper_jac_u(ctx, t, y, J)) != 0) {
            return rc;
        }
        *w.valid = 0.0;
    }
    if (fresh)
        for (i = 0; i < n; ++i)
            ft[i] = 0.0;
    if (fresh && delayed) {
        if ((rc = dde_stepper_jac_ud(ctx, t, y, Jd)) != 0)
            return rc;
        for (k = 0; k < nd; ++k) {
            const double *Jk = Jd + (size_t)k * n * n;
            const double *du = ctx->dud + (size_t)k * n;
            for (i = 0; i < n; ++i) {
                double s = 0.0;
                for (j = 0; j < n; ++j)
                    s += Jk[i * n + j] * du[j];
                ft[i] += s;
            }
        }
    }
    if (fresh && !ctx->model->autonomous) {
        /* forward difference in the explicit t only (delayed states held
         * at their values at t); increment as in Hairer's RODAS */
        double delt = sqrt(DBL_EPSILON * fmax(1e-5, fabs(t)));
        if ((rc = dde_stepper_rhs_ud(ctx, t + delt, y, tmp)) != 0)
            return rc;
        for (i = 0; i < n; ++i)
            ft[i] += (tmp[i] - f0[i]) / delt;
    }

    /* W = I/(h gamma) - J, factored in place (kept from the last attempt at
     * this (t, y) when h is the same) */
    if (fresh || !(*hlu == h)) {
        for (i = 0; i < n * n; ++i)
            W[i] = -J[i];
        for (i = 0; i < n; ++i)
            W[i * n + i] += fac;
        ctx->nlu++;
        *hlu = NAN;
        if (dde_lu_factor(n, W, ctx->iwork) != 0)
            return DDE_ERR_LINSOLVE;
        *hlu = h;
    }

    /* stage 1 */
    for (i = 0; i < n; ++i)
        k1[i] = f0[i] + h * g1 * ft[i];
    dde_lu_solve(n, W, ctx->iwork, k1);
    /* stage 2 */
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + a21 * k1[i];
    if ((rc = dde_stepper_rhs(ctx, t + c2 * h, yt, F)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        k2[i] = F[i] + hinv * (k21 * k1[i]) + h * g2 * ft[i];
    dde_lu_solve(n, W, ctx->iwork, k2);
    /* stage 3 */
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + a31 * k1[i] + a32 * k2[i];
    if ((rc = dde_stepper_rhs(ctx, t + c3 * h, yt, F)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        k3[i] = F[i] + hinv * (k31 * k1[i] + k32 * k2[i]) + h * g3 * ft[i];
    dde_lu_solve(n, W, ctx->iwork, k3);
    /* stage 4 */
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + a41 * k1[i] + a42 * k2[i] + a43 * k3[i];
    if ((rc = dde_stepper_rhs(ctx, t + c4 * h, yt, F)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        k4[i] = F[i] + hinv * (k41 * k1[i] + k42 * k2[i] + k43 * k3[i])
                + h * g4 * ft[i];
    dde_lu_solve(n, W, ctx->iwork, k4);
    /* stage 5 (alpha = 1, gamma_5 = 0) */
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i];
    if ((rc = dde_stepper_rhs(ctx, t + h, yt, F)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        k5[i] = F[i] + hinv * (k51 * k1[i] + k52 * k2[i] + k53 * k3[i]
                               + k54 * k4[i]);
    dde_lu_solve(n, W, ctx->iwork, k5);
    /* stage 6: argument = embedded order-3 solution */
    for (i = 0; i < n; ++i)
        yt[i] += k5[i];
    if ((rc = dde_stepper_rhs(ctx, t + h, yt, F)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        k6[i] = F[i] + hinv * (k61 * k1[i] + k62 * k2[i] + k63 * k3[i]
                               + k64 * k4[i] + k65 * k5[i]);
    dde_lu_solve(n, W, ctx->iwork, k6);

    for (i = 0; i < n; ++i) {
        double q2, q3;
        ynew[i] = yt[i] + k6[i];
        err[i] = k6[i];
        q2 = d21 * k1[i] + d22 * k2[i] + d23 * k3[i] + d24 * k4[i]
             + d25 * k5[i];
        q3 = d31 * k1[i] + d32 * k2[i] + d33 * k3[i] + d34 * k4[i]
             + d35 * k5[i];
        coef[i] = y[i];
        coef[n + i] = ynew[i] - y[i] + q2;
        coef[2 * n + i] = q3 - q2;
        coef[3 * n + i] = -q3;
        coef[4 * n + i] = 0.0;
        coef[5 * n + i] = 0.0;
    }
    return 0;
}

/* Before a step that passed the error test is accepted: J at its end.  When
 * a real eigenvalue of J has crossed 1/(h gamma) over the step -- the sign of
 * det(I/(h gamma) - J) differs at the two ends -- a fast mode has turned
 * unstable inside the step (LuGre's bristle at the break-away that ends a
 * stick phase), which the linearisation at the start cannot see and the
 * embedded estimate does not catch: the step is rejected, and halving h
 * resolves the time scale 1/lambda of that mode.  Otherwise J is kept for the
 * next step, which starts at (tnew, ynew): no extra Jacobian evaluation. */
static int rodas_accept(dde_stepper *ctx, double t, double h, double tnew, const double *ynew)
{
    const int n = ctx->n, nd = ctx->nd;
    const rodas_layout nx = layout(ctx);
    double *W = nx.W, *hlu = nx.hlu;
    int i, rc;
    *nx.valid = 0.0;
    if (!(*hlu == h))
        return 0;  /* no factorisation of this attempt to compare with */
    const int s0 = lu_det_sign(n, W, ctx->iwork);
    const int delayed = nd > 0 && !ctx->no_delay;
    if (delayed && (rc = dde_stepper_delayed(ctx, tnew, 0)) != 0)
        return rc;
    if ((rc = dde_stepper_jac_u(ctx, tnew, ynew, nx.Jn)) != 0)
        return rc;
    const double fac = 1.0 / (h * gam);
    for (i = 0; i < n * n; ++i)
        nx.Wn[i] = -nx.Jn[i];
    for (i = 0; i < n; ++i)
        nx.Wn[i * n + i] += fac;
    ctx->nlu++;
    int s1 = dde_lu_factor(n, nx.Wn, ctx->iwork + n) == 0 ? lu_det_sign(n, nx.Wn, ctx->iwork + n) : 0;
    if (s0 != 0 && s1 != 0 && s0 != s1)
        return 1;
    /* kept for the next step (on the reference path too: it is the Jacobian at that
     * step's start), unless the next step's delayed lookups could differ from the
     * ones made here (a step as long as the smallest delay reaches into itself) */
    int keep = 1;
    for (int k = 0; keep && delayed && k < nd; ++k)
        keep = h < ctx->tau[k] * (1.0 - 1e-12);
    if (keep) {
        *nx.valid = 1.0;
        *nx.tkey = tnew;
        for (i = 0; i < n; ++i)
            nx.ykey[i] = ynew[i];
    }
    (void)t;
    return 0;
}

const dde_method dde_method_rodas4 = {
    "rodas4", 4, 3, 3, rodas_work, rodas_step, 0, 1, rodas_accept
};
