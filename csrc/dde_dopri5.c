/*
 * dde_dopri5.c -- Dormand-Prince 5(4), FSAL, with Hairer's 4th-order
 * continuous extension (the dense output of DOPRI5).
 *
 * J. R. Dormand & P. J. Prince, A family of embedded Runge-Kutta formulae,
 * J. Comput. Appl. Math. 6 (1980) 19-26; Hairer, Norsett & Wanner, Solving
 * ODEs I, Sec. II.5 (Table 5.2) and II.6 (continuous Dormand-Prince).
 * Used for DDEs as a continuous RK method with constrained step size
 * (Bellen & Zennaro, Numerical Methods for DDEs, Ch. 4-5).
 */
#include <stddef.h>

#include "dde_method.h"

/* nodes */
static const double c2 = 1.0 / 5.0, c3 = 3.0 / 10.0, c4 = 4.0 / 5.0,
                    c5 = 8.0 / 9.0;
/* coupling coefficients */
static const double a21 = 1.0 / 5.0;
static const double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
static const double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
static const double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0,
                    a53 = 64448.0 / 6561.0, a54 = -212.0 / 729.0;
static const double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0,
                    a63 = 46732.0 / 5247.0, a64 = 49.0 / 176.0,
                    a65 = -5103.0 / 18656.0;
/* 5th-order weights (= a7j, hence FSAL) */
static const double b1 = 35.0 / 384.0, b3 = 500.0 / 1113.0,
                    b4 = 125.0 / 192.0, b5 = -2187.0 / 6784.0,
                    b6 = 11.0 / 84.0;
/* b - bhat (bhat the 4th-order weights) */
static const double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0,
                    e4 = 71.0 / 1920.0, e5 = -17253.0 / 339200.0,
                    e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;
/* dense output */
static const double d1 = -12715105075.0 / 11282082432.0,
                    d3 = 87487479700.0 / 32700410799.0,
                    d4 = -10690763975.0 / 1880347072.0,
                    d5 = 701980252875.0 / 199316789632.0,
                    d6 = -1453857185.0 / 822651844.0,
                    d7 = 69997945.0 / 29380423.0;

static size_t dopri5_work(int n, int nd)
{
    (void)nd;
    return (size_t)6 * n; /* k2..k6, stage argument */
}

static int dopri5_step(dde_stepper *ctx, double t, double h, const double *y,
                       const double *f0, double *ynew, double *fnew,
                       double *err, double *coef)
{
    const int n = ctx->n;
    const double *k1 = f0;
    double *k2 = ctx->work, *k3 = k2 + n, *k4 = k3 + n, *k5 = k4 + n,
           *k6 = k5 + n, *yt = k6 + n, *k7 = fnew;
    int i, rc;

    for (i = 0; i < n; ++i)
        yt[i] = y[i] + h * a21 * k1[i];
    if ((rc = dde_stepper_rhs(ctx, t + c2 * h, yt, k2)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
    if ((rc = dde_stepper_rhs(ctx, t + c3 * h, yt, k3)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
    if ((rc = dde_stepper_rhs(ctx, t + c4 * h, yt, k4)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i]
                            + a54 * k4[i]);
    if ((rc = dde_stepper_rhs(ctx, t + c5 * h, yt, k5)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        yt[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i]
                            + a64 * k4[i] + a65 * k5[i]);
    if ((rc = dde_stepper_rhs(ctx, t + h, yt, k6)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        ynew[i] = y[i] + h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i]
                              + b5 * k5[i] + b6 * k6[i]);
    if ((rc = dde_stepper_rhs(ctx, t + h, ynew, k7)) != 0)
        return rc;

    for (i = 0; i < n; ++i) {
        double r1, r2, r3, r4, r5;
        err[i] = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i]
                      + e6 * k6[i] + e7 * k7[i]);
        /* Hairer's form u(s) = r1 + s(r2 + (1-s)(r3 + s(r4 + (1-s) r5)))
         * expanded into monomials in s */
        r1 = y[i];
        r2 = ynew[i] - y[i];
        r3 = h * k1[i] - r2;
        r4 = r2 - h * k7[i] - r3;
        r5 = h * (d1 * k1[i] + d3 * k3[i] + d4 * k4[i] + d5 * k5[i]
                  + d6 * k6[i] + d7 * k7[i]);
        coef[i] = r1;
        coef[n + i] = r2 + r3;
        coef[2 * n + i] = r4 + r5 - r3;
        coef[3 * n + i] = -r4 - 2.0 * r5;
        coef[4 * n + i] = r5;
        coef[5 * n + i] = 0.0;
    }
    return 0;
}

const dde_method dde_method_dopri5 = {
    "dopri5", 5, 4, 4, dopri5_work, dopri5_step, 1, 0, NULL
};
