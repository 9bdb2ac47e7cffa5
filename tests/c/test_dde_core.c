/*
 * test_dde_core.c -- standalone checks of the C integration core.
 *
 *   gcc -O2 -std=c99 -Wall -Wextra -Icsrc csrc/dde_solver.c csrc/dde_history.c \
 *       csrc/dde_linalg.c csrc/dde_dopri5.c csrc/dde_rodas.c csrc/dde_char.c \
 *       csrc/dde_hopf.c csrc/dde_chart.c csrc/dde_dense.c csrc/dde_tangent.c \
 *       csrc/dde_settle.c tests/c/test_dde_core.c -lm \
 *       -o /tmp/test_dde_core && /tmp/test_dde_core
 *
 * One line per check; exit status 0 when all pass.  Optional argument: a
 * method name to restrict the per-method checks.  DDE_TEST_QUICK=1 shortens the
 * long-horizon run and skips wall-clock limits; DDE_TEST_QUICK=2 (for valgrind
 * runs, which check memory, not numbers: every check still runs, on the same
 * code paths) also shortens the runs whose length only repeats the same steps
 * (the stiff 2-state problem, the dopri5 runs of the reference-path check).
 *
 * Model kernels are written by hand here, in the layout of dde_kernel.h.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dde_chart.h"
#include "dde_method.h"
#include "dde_settle.h"
#include "dde_solver.h"
#include "dde_tangent.h"

static int g_fail = 0, g_checks = 0, g_quick = 0, g_short = 0;

static void check(int ok, const char *name, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
#include <stdarg.h>
static void check(int ok, const char *name, const char *fmt, ...)
{
    va_list ap;
    g_checks++;
    if (!ok)
        g_fail++;
    printf("%s %-44s ", ok ? "PASS" : "FAIL", name);
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ================================================================ models */

/* A: y' = -y(t - tau), p = {tau} */
static int a_rhs(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)p;
    out[0] = -ud[0];
    return 0;
}
static int a_jac(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = 0.0;
    return 0;
}
static int a_jacd(double t, const double *u, const double *ud,
                  const double *p, double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = -1.0;
    return 0;
}
static const int idx0[] = {0}, idx01[] = {0, 1};
static const dde_model model_a = {"delay1", 1, 1, 1, idx0, NULL, NULL, NULL,
                                  1, a_rhs, a_jac, a_jacd};

/* A with a kernel that fails for t > 2.5 */
static int afail_rhs(double t, const double *u, const double *ud,
                     const double *p, double *out)
{
    if (t > 2.5)
        return 1;
    return a_rhs(t, u, ud, p, out);
}
static const dde_model model_afail = {"fail", 1, 1, 1, idx0, NULL, NULL, NULL,
                                      1, afail_rhs, a_jac, a_jacd};

/* A variants producing non-finite values / a broken Jacobian */
static int anan0_rhs(double t, const double *u, const double *ud,
                     const double *p, double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = NAN;
    return 0;
}
static int anan2_rhs(double t, const double *u, const double *ud,
                     const double *p, double *out)
{
    (void)u; (void)p;
    out[0] = t > 2.0 ? NAN : -ud[0];
    return 0;
}
static int anan_jac(double t, const double *u, const double *ud,
                    const double *p, double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = NAN;
    return 0;
}
static const dde_model model_anan0 = {"nan0", 1, 1, 1, idx0, NULL, NULL, NULL,
                                      1, anan0_rhs, a_jac, a_jacd};
static const dde_model model_anan2 = {"nan2", 1, 1, 1, idx0, NULL, NULL, NULL,
                                      1, anan2_rhs, a_jac, a_jacd};
static const dde_model model_abadjac = {"badjac", 1, 1, 1, idx0, NULL, NULL,
                                        NULL, 1, a_rhs, anan_jac, a_jacd};

/* O: plain ODE (no delays), y' = -y */
static int o_rhs(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)ud; (void)p;
    out[0] = -u[0];
    return 0;
}
static int o_jac(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = -1.0;
    return 0;
}
static const dde_model model_o = {"ode", 1, 0, 0, NULL, NULL, NULL, NULL, 1,
                                  o_rhs, o_jac, NULL};

/* B: y' = a y + b y(t - 1), p = {tau, a, b}; with a = lam - b exp(-lam) the
 * function exp(lam t) is an exact, smooth solution for all t. */
static int b_rhs(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t;
    out[0] = p[1] * u[0] + p[2] * ud[0];
    return 0;
}
static int b_jac(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)ud;
    out[0] = p[1];
    return 0;
}
static int b_jacd(double t, const double *u, const double *ud,
                  const double *p, double *out)
{
    (void)t; (void)u; (void)ud;
    out[0] = p[2];
    return 0;
}
static const dde_model model_b = {"expsol", 1, 3, 1, idx0, NULL, NULL, NULL,
                                  1, b_rhs, b_jac, b_jacd};
#define LAM 0.5
static int exp_hist(void *ctx, double t, double *u)
{
    (void)ctx;
    u[0] = exp(LAM * t);
    return 0;
}

/* C: y' = -0.5 y(t - 1) - 0.3 y(t - 1.5), p = {1, 1.5} */
static int c_rhs(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)p;
    out[0] = -0.5 * ud[0] - 0.3 * ud[1];
    return 0;
}
static int c_jacd(double t, const double *u, const double *ud,
                  const double *p, double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = -0.5;
    out[1] = -0.3;
    return 0;
}
static const dde_model model_c = {"twodelay", 1, 2, 2, idx01, NULL, NULL,
                                  NULL, 1, c_rhs, a_jac, c_jacd};

/* S: stiff, non-autonomous
 *   u1' = -1e5 (u1 - cos t),  u2' = u1(t - 1) - u2,  p = {tau} */
static int s_rhs(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)p;
    out[0] = -1e5 * (u[0] - cos(t));
    out[1] = ud[0] - u[1];
    return 0;
}
static int s_jac(double t, const double *u, const double *ud, const double *p,
                 double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = -1e5; out[1] = 0.0;
    out[2] = 0.0;  out[3] = -1.0;
    return 0;
}
static int s_jacd(double t, const double *u, const double *ud,
                  const double *p, double *out)
{
    (void)t; (void)u; (void)ud; (void)p;
    out[0] = 0.0; out[1] = 0.0;
    out[2] = 1.0; out[3] = 0.0;
    return 0;
}
static const dde_model model_s = {"stiff2", 2, 1, 1, idx0, NULL, NULL, NULL,
                                  0, s_rhs, s_jac, s_jacd};

/* L: friction oscillator on a moving belt with LuGre bristle state z and
 * delayed position feedback (non-smooth: |v_r|).
 *   x' = v,  m v' = -k x - c v - F - kd x(t - tau),  z' = zd
 *   v_r = v - vb,  g = Fc + (Fs - Fc) exp(-(v_r/vs)^2)
 *   zd = v_r - sigma0 |v_r| z / g,  F = sigma0 z + sigma1 zd + sigma2 v_r
 * p = {tau, m, k, c, kd, sigma0, sigma1, sigma2, Fc, Fs, vs, vb} */
enum { L_TAU, L_M, L_K, L_C, L_KD, L_S0, L_S1, L_S2, L_FC, L_FS, L_VS, L_VB,
       L_NP };
static const double lugre_p[L_NP] = {0.5, 1.0, 1.0, 0.05, 0.2, 1e5, 316.0,
                                     0.4, 1.0, 1.5, 0.05, 0.2};
static int l_rhs(double t, const double *u, const double *ud,
                 const double *p, double *out)
{
    double vr = u[1] - p[L_VB];
    double g = p[L_FC] + (p[L_FS] - p[L_FC]) * exp(-(vr / p[L_VS]) *
                                                   (vr / p[L_VS]));
    double zd = vr - p[L_S0] * fabs(vr) * u[2] / g;
    double F = p[L_S0] * u[2] + p[L_S1] * zd + p[L_S2] * vr;
    (void)t;
    out[0] = u[1];
    out[1] = (-p[L_K] * u[0] - p[L_C] * u[1] - F - p[L_KD] * ud[0]) / p[L_M];
    out[2] = zd;
    return 0;
}
static int l_jac(double t, const double *u, const double *ud,
                 const double *p, double *J)
{
    double vr = u[1] - p[L_VB], s = (vr > 0) - (vr < 0);
    double e = exp(-(vr / p[L_VS]) * (vr / p[L_VS]));
    double g = p[L_FC] + (p[L_FS] - p[L_FC]) * e;
    double gp = (p[L_FS] - p[L_FC]) * e * (-2.0 * vr / (p[L_VS] * p[L_VS]));
    double a = fabs(vr) / g, dadv = s / g - fabs(vr) * gp / (g * g);
    double dzdv = 1.0 - p[L_S0] * u[2] * dadv, dzdz = -p[L_S0] * a;
    double dFdv = p[L_S1] * dzdv + p[L_S2], dFdz = p[L_S0] + p[L_S1] * dzdz;
    (void)t; (void)ud;
    J[0] = 0.0; J[1] = 1.0; J[2] = 0.0;
    J[3] = -p[L_K] / p[L_M];
    J[4] = (-p[L_C] - dFdv) / p[L_M];
    J[5] = -dFdz / p[L_M];
    J[6] = 0.0; J[7] = dzdv; J[8] = dzdz;
    return 0;
}
static int l_jacd(double t, const double *u, const double *ud,
                  const double *p, double *J)
{
    int i;
    (void)t; (void)u; (void)ud;
    for (i = 0; i < 9; ++i)
        J[i] = 0.0;
    J[3] = -p[L_KD] / p[L_M];
    return 0;
}
static const dde_model model_l = {"lugre", 3, L_NP, 1, idx0, NULL, NULL,
                                  lugre_p, 1, l_rhs, l_jac, l_jacd};

/* T: cheap 3-state linear system for the overhead measurement,
 * u' = A u + B u(t - 1) */
static int t_rhs(double t, const double *u, const double *ud,
                 const double *p, double *out)
{
    (void)t; (void)p;
    out[0] = -u[0] + 0.5 * u[1] - 0.2 * ud[2];
    out[1] = -0.3 * u[0] - u[1] + 0.1 * ud[0];
    out[2] = 0.2 * u[1] - 0.5 * u[2] - 0.1 * ud[1];
    return 0;
}
static int t_jac(double t, const double *u, const double *ud,
                 const double *p, double *J)
{
    static const double A[9] = {-1, 0.5, 0, -0.3, -1, 0, 0, 0.2, -0.5};
    (void)t; (void)u; (void)ud; (void)p;
    memcpy(J, A, sizeof(A));
    return 0;
}
static int t_jacd(double t, const double *u, const double *ud,
                  const double *p, double *J)
{
    static const double B[9] = {0, 0, -0.2, 0.1, 0, 0, 0, -0.1, 0};
    (void)t; (void)u; (void)ud; (void)p;
    memcpy(J, B, sizeof(B));
    return 0;
}
static const dde_model model_t = {"lin3", 3, 1, 1, idx0, NULL, NULL, NULL, 1,
                                  t_rhs, t_jac, t_jacd};

/* ============================================================== helpers */

static double exact_a(double t)
{
    /* method of steps for y' = -y(t-1), phi = 1 */
    int m, k;
    double s = 0.0, fact = 1.0;
    if (t <= 0.0)
        return 1.0;
    m = (int)ceil(t);
    for (k = 0; k <= m; ++k) {
        if (k > 0)
            fact *= k;
        s += ((k & 1) ? -1.0 : 1.0) * pow(t - k + 1.0, k) / fact;
    }
    return s;
}

static dde_options opts(int method, double rtol, const double *atol)
{
    dde_options o;
    memset(&o, 0, sizeof(o));
    o.rtol = rtol;
    o.atol = atol;
    o.first_step = 0.0;
    o.max_step = INFINITY;
    o.max_steps = 10000000L;
    o.method = method;
    o.dense = 0;
    o.disc_order = -1;
    o.n_eval = 0;
    o.t_eval = NULL;
    return o;
}

static dde_history_spec hist_const(const double *u0)
{
    dde_history_spec h;
    memset(&h, 0, sizeof(h));
    h.kind = DDE_HIST_CONSTANT;
    h.u0 = u0;
    return h;
}

static double slope_fit(int m, const double *x, const double *y)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int i;
    for (i = 0; i < m; ++i) {
        sx += x[i]; sy += y[i]; sxx += x[i] * x[i]; sxy += x[i] * y[i];
    }
    return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

/* ================================================================ checks */

static void test_api(void)
{
    int m, ok = dde_method_count() >= 2;
    for (m = 0; m < dde_method_count(); ++m)
        ok = ok && dde_method_lookup(dde_method_name(m)) == m &&
             dde_method_order(m) > 0;
    ok = ok && dde_method_lookup("nope") == -1 && dde_method_name(-1) == NULL
         && dde_method_order(99) == -1 && dde_method_lookup(NULL) == -1;
    check(ok, "method table", "%d methods: dopri5 order %d, rodas4 order %d",
          dde_method_count(), dde_method_order(dde_method_lookup("dopri5")),
          dde_method_order(dde_method_lookup("rodas4")));
}

/* (1) y' = -y(t-1), phi = 1, against the exact piecewise polynomial */
static void test_exact(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0}, u0[] = {1.0}, atol[] = {1e-10};
    dde_history_spec hs = hist_const(u0);
    dde_options o = opts(method, 1e-7, atol);
    dde_result r;
    char lbl[64];
    double e5, emax = 0.0;
    long i, k;
    int st;
    memset(&r, 0, sizeof(r));
    o.dense = 1;
    st = dde_solve(&model_a, p, 0.0, 5.0, &hs, &o, &r);
    e5 = fabs(r.y_final[0] - exact_a(5.0));
    /* dense pieces at interior points */
    for (i = 0; i < r.npieces; ++i)
        for (k = 1; k < 4; ++k) {
            double th = k / 4.0, c = 0.0, pw = 1.0;
            int j;
            for (j = 0; j < DDE_NCOEF; ++j) {
                c += r.piece_c[i * DDE_NCOEF + j] * pw;
                pw *= th;
            }
            emax = fmax(emax, fabs(c - exact_a(r.piece_t[i] + th * r.piece_h[i])));
        }
    snprintf(lbl, sizeof lbl, "[%s] exact y'=-y(t-1) at t=5", name);
    check(st == DDE_OK && e5 < 1e-6 && r.t_final == 5.0, lbl,
          "err=%.2e steps=%ld rej=%ld nfev=%ld (rtol 1e-7)", e5, r.nsteps,
          r.nreject, r.nfev);
    snprintf(lbl, sizeof lbl, "[%s] dense output accuracy", name);
    check(st == DDE_OK && emax < 1e-6 && r.npieces == r.nsteps, lbl,
          "max err over %ld pieces=%.2e", r.npieces, emax);
    /* output at every step: t strictly increasing, breakpoints hit */
    {
        int okb = 1, hit[6] = {0};
        for (i = 0; i < r.nout; ++i) {
            if (i > 0 && !(r.tout[i] > r.tout[i - 1]))
                okb = 0;
            for (k = 1; k <= 5; ++k)
                if (r.tout[i] == (double)k)
                    hit[k] = 1;
        }
        snprintf(lbl, sizeof lbl, "[%s] breakpoints 1..5 hit exactly", name);
        check(okb && hit[1] && hit[2] && hit[3] && hit[4] && hit[5] &&
                  r.nout == r.nsteps + 1 && r.tout[0] == 0.0,
              lbl, "nout=%ld", r.nout);
    }
    dde_result_free(&r);

    /* t_eval output matches exact */
    {
        double te[11];
        for (k = 0; k <= 10; ++k)
            te[k] = 0.5 * k;
        o = opts(method, 1e-7, atol);
        o.n_eval = 11;
        o.t_eval = te;
        st = dde_solve(&model_a, p, 0.0, 5.0, &hs, &o, &r);
        emax = 0.0;
        for (k = 0; k < r.nout; ++k)
            emax = fmax(emax, fabs(r.yout[k] - exact_a(r.tout[k])));
        snprintf(lbl, sizeof lbl, "[%s] t_eval output", name);
        check(st == DDE_OK && r.nout == 11 && emax < 1e-6 && r.tout[0] == 0.0,
              lbl, "nout=%ld max err=%.2e", r.nout, emax);
        dde_result_free(&r);
    }
}

/* (2) observed order.  Fixed steps (first_step = max_step = h, rtol = atol =
 * 1e10 so every step is accepted) on y' = a y + b y(t-1) whose exact solution
 * exp(0.5 t) is smooth (y' = -y(t-1) with phi = 1 is piecewise polynomial
 * and dopri5 integrates it exactly).  Then adaptive: slope of log err vs
 * log nsteps over rtol = 1e-3 .. 1e-9. */
static void test_order(int method)
{
    const char *name = dde_method_name(method);
    int order = dde_method_order(method);
    double lam = LAM, b = -1.0;
    const double p[] = {1.0, lam - b * exp(-lam), b};
    double big[] = {1e10}, atol[1];
    dde_history_spec hs;
    dde_result r;
    double errs[8], hs_[8], lx[8], ly[8], exact = exp(LAM * 5.0), sl;
    char lbl[64], buf[256];
    int i, m = 0, st, okall = 1;
    size_t off = 0;
    memset(&hs, 0, sizeof(hs));
    hs.kind = DDE_HIST_CALLBACK;
    hs.fn = exp_hist;
    for (i = 0; i < 5; ++i) {
        dde_options o = opts(method, 1e10, big);
        double h = ldexp(1.0, -(i + 2)); /* 1/4 .. 1/64 */
        memset(&r, 0, sizeof(r));
        o.first_step = o.max_step = h;
        st = dde_solve(&model_b, p, 0.0, 5.0, &hs, &o, &r);
        okall = okall && st == DDE_OK && r.nsteps == (long)(5.0 / h + 0.5);
        errs[i] = fabs(r.y_final[0] - exact);
        hs_[i] = h;
        dde_result_free(&r);
    }
    off += snprintf(buf + off, sizeof buf - off, "fixed h=1/4..1/64 orders:");
    {
        double omin = 1e9, omax = -1e9;
        for (i = 1; i < 5; ++i) {
            double ob = log(errs[i - 1] / errs[i]) / log(hs_[i - 1] / hs_[i]);
            off += snprintf(buf + off, sizeof buf - off, " %.2f", ob);
            if (errs[i] > 1e-12) { /* above rounding */
                omin = fmin(omin, ob);
                omax = fmax(omax, ob);
            }
        }
        snprintf(lbl, sizeof lbl, "[%s] fixed-step order %d", name, order);
        check(okall && omin > order - 0.4 && omax < order + 0.6, lbl,
              "%s (err %.1e..%.1e)", buf, errs[0], errs[4]);
    }
    for (i = 0; i < 7; ++i) {
        double rtol = pow(10.0, -3.0 - i);
        dde_options o;
        atol[0] = rtol * 1e-2;
        o = opts(method, rtol, atol);
        memset(&r, 0, sizeof(r));
        st = dde_solve(&model_b, p, 0.0, 5.0, &hs, &o, &r);
        if (st == DDE_OK && fabs(r.y_final[0] - exact) > 1e-13) {
            lx[m] = log((double)r.nsteps);
            ly[m] = log(fabs(r.y_final[0] - exact));
            m++;
        }
        dde_result_free(&r);
    }
    sl = slope_fit(m, lx, ly);
    snprintf(lbl, sizeof lbl, "[%s] adaptive err~nsteps^-p", name);
    check(m >= 5 && -sl > order - 1.0 && -sl < order + 1.5, lbl,
          "fitted p=%.2f over %d tolerances (method order %d)", -sl, m, order);
}

/* (3) two delays against a tight reference run */
static void test_two_delays(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0, 1.5}, u0[] = {1.0}, atol_ref[] = {1e-14},
                 atol[] = {1e-9};
    dde_history_spec hs = hist_const(u0);
    dde_options o = opts(0, 1e-12, atol_ref);
    dde_result ref, r;
    double te[41], emax = 0.0;
    int k, st0, st;
    char lbl[64];
    for (k = 0; k <= 40; ++k)
        te[k] = 0.25 * k;
    memset(&ref, 0, sizeof(ref));
    memset(&r, 0, sizeof(r));
    o.n_eval = 41;
    o.t_eval = te;
    st0 = dde_solve(&model_c, p, 0.0, 10.0, &hs, &o, &ref);
    o = opts(method, 1e-6, atol);
    o.n_eval = 41;
    o.t_eval = te;
    st = dde_solve(&model_c, p, 0.0, 10.0, &hs, &o, &r);
    for (k = 0; k < 41 && st == DDE_OK && st0 == DDE_OK; ++k)
        emax = fmax(emax, fabs(r.yout[k] - ref.yout[k]));
    snprintf(lbl, sizeof lbl, "[%s] two delays vs reference", name);
    check(st0 == DDE_OK && st == DDE_OK && emax < 2e-5, lbl,
          "max err=%.2e steps=%ld (rtol 1e-6), y(10)=%.8f", emax, r.nsteps,
          r.y_final[0]);
    dde_result_free(&ref);
    dde_result_free(&r);
}

/* (4) bounded history memory over a very long run */
static void test_memory(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0}, u0[] = {1.0}, atol[] = {1e-8};
    double t1 = g_quick ? 1e5 : 1e6, te[1], t0w, dt;
    dde_history_spec hs = hist_const(u0);
    dde_options o = opts(method, 1e-6, atol);
    dde_result r;
    char lbl[64];
    int st;
    te[0] = t1;
    o.n_eval = 1;
    o.t_eval = te;
    memset(&r, 0, sizeof(r));
    t0w = now();
    st = dde_solve(&model_a, p, 0.0, t1, &hs, &o, &r);
    dt = now() - t0w;
    snprintf(lbl, sizeof lbl, "[%s] bounded history, t1=%.0e", name, t1);
    check(st == DDE_OK && r.hist_peak < 200 && r.nout == 1 &&
              r.tout[0] == t1 && (g_quick || dt < 2.0),
          lbl, "hist_peak=%ld steps=%ld time=%.3fs y=%.3g", r.hist_peak,
          r.nsteps, dt, r.y_final[0]);
    dde_result_free(&r);
}

/* (5) the three history kinds agree when they describe the same phi */
static int cos_hist(void *ctx, double t, double *u)
{
    (void)ctx;
    u[0] = cos(t);
    return 0;
}
static int one_hist(void *ctx, double t, double *u)
{
    (void)ctx; (void)t;
    u[0] = 1.0;
    return 0;
}
static void run_te(int method, const dde_model *m, const double *p,
                   const dde_history_spec *hs, const double *te, long ne,
                   dde_result *r)
{
    const double atol[] = {1e-10, 1e-10, 1e-10};
    dde_options o = opts(method, 1e-8, atol);
    o.n_eval = ne;
    o.t_eval = te;
    memset(r, 0, sizeof(*r));
    dde_solve(m, p, 0.0, 5.0, hs, &o, r);
}
static double max_diff(const dde_result *a, const dde_result *b)
{
    double d = 0.0;
    long k;
    if (a->status != DDE_OK || b->status != DDE_OK || a->nout != b->nout)
        return INFINITY;
    for (k = 0; k < a->nout; ++k)
        d = fmax(d, fabs(a->yout[k] - b->yout[k]));
    return d;
}
static void test_histories(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0}, u0[] = {1.0};
    double te[21], ts[401], us[401], dus[401];
    dde_history_spec hc = hist_const(u0), hsmp, hcb;
    dde_result rc, rs, rb, rs2;
    double d1, d2, d3, d4;
    char lbl[64];
    int k;
    for (k = 0; k <= 20; ++k)
        te[k] = 0.25 * k;
    /* phi = 1 three ways */
    for (k = 0; k < 11; ++k) {
        ts[k] = -1.5 + 0.15 * k;
        us[k] = 1.0;
        dus[k] = 0.0;
    }
    ts[10] = 0.0;
    memset(&hsmp, 0, sizeof(hsmp));
    hsmp.kind = DDE_HIST_SAMPLES;
    hsmp.nsamples = 11;
    hsmp.ts = ts;
    hsmp.us = us;
    hsmp.dus = dus;
    memset(&hcb, 0, sizeof(hcb));
    hcb.kind = DDE_HIST_CALLBACK;
    hcb.fn = one_hist;
    run_te(method, &model_a, p, &hc, te, 21, &rc);
    run_te(method, &model_a, p, &hsmp, te, 21, &rs);
    run_te(method, &model_a, p, &hcb, te, 21, &rb);
    d1 = max_diff(&rc, &rs);
    d2 = max_diff(&rc, &rb);
    snprintf(lbl, sizeof lbl, "[%s] const == samples == callback", name);
    check(d1 < 1e-13 && d2 < 1e-13, lbl, "diff samples=%.1e callback=%.1e",
          d1, d2);
    dde_result_free(&rc);
    dde_result_free(&rs);
    dde_result_free(&rb);

    /* phi = cos t: Hermite samples (with and without derivatives) vs
     * callback */
    for (k = 0; k <= 400; ++k) {
        ts[k] = -1.0 + k / 400.0;
        us[k] = cos(ts[k]);
        dus[k] = -sin(ts[k]);
    }
    ts[400] = 0.0;
    hsmp.nsamples = 401;
    hcb.fn = cos_hist;
    run_te(method, &model_a, p, &hsmp, te, 21, &rs);
    run_te(method, &model_a, p, &hcb, te, 21, &rb);
    hsmp.dus = NULL;
    run_te(method, &model_a, p, &hsmp, te, 21, &rs2);
    d3 = max_diff(&rs, &rb);
    d4 = max_diff(&rs2, &rb);
    snprintf(lbl, sizeof lbl, "[%s] phi=cos: samples vs callback", name);
    check(d3 < 1e-7 && d4 < 1e-6 && rs.status == DDE_OK, lbl,
          "diff=%.1e (no dus: %.1e), y(5)=%.10f", d3, d4,
          rs.status == DDE_OK ? rs.yout[20] : NAN);
    dde_result_free(&rs);
    dde_result_free(&rb);
    dde_result_free(&rs2);

    /* samples that do not reach back far enough */
    {
        double ts2[] = {-0.5, 0.0}, us2[] = {1.0, 1.0};
        dde_history_spec h2;
        dde_result r;
        memset(&h2, 0, sizeof(h2));
        h2.kind = DDE_HIST_SAMPLES;
        h2.nsamples = 2;
        h2.ts = ts2;
        h2.us = us2;
        run_te(method, &model_a, p, &h2, te, 21, &r);
        snprintf(lbl, sizeof lbl, "[%s] samples too short -> HISTORY", name);
        check(r.status == DDE_ERR_HISTORY, lbl, "status=%d \"%s\"", r.status,
              r.message);
        dde_result_free(&r);
    }
}

/* (6) invalid arguments */
static int fail_hist(void *ctx, double t, double *u)
{
    (void)ctx;
    u[0] = 1.0;
    return t < -0.5 ? 1 : 0;
}
static void test_bad_input(void)
{
    const double p[] = {1.0}, pneg[] = {-1.0}, u0[] = {1.0}, atol[] = {1e-8},
                 atolbad[] = {0.0}, te_bad[] = {0.0, 2.0, 1.0},
                 te_out[] = {6.0};
    double ts[] = {-1.0, -0.5, 0.5}, us[] = {1, 1, 1};
    dde_history_spec hs = hist_const(u0), hbad;
    dde_options o;
    dde_result r;
    dde_model m2 = model_a;
    int ok = 1, cnt = 0, st;
#define EXPECT_BAD(expr)                                                    \
    do {                                                                    \
        memset(&r, 0, sizeof(r));                                           \
        st = (expr);                                                        \
        cnt++;                                                              \
        if (st != DDE_ERR_BAD_INPUT || r.status != st || r.message[0] == 0)  \
            ok = 0;                                                         \
        printf("     bad input: %-40s -> %d \"%s\"\n", #expr, st, r.message); \
        dde_result_free(&r);                                                \
    } while (0)
    o = opts(0, 1e-6, atol);
    EXPECT_BAD(dde_solve(NULL, p, 0, 1, &hs, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, NULL, 0, 1, &hs, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, NULL, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, NULL, &r));
    EXPECT_BAD(dde_solve(&model_a, p, NAN, 1, &hs, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, p, 0, INFINITY, &hs, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, p, 1, 1, &hs, &o, &r));
    EXPECT_BAD(dde_solve(&model_a, pneg, 0, 1, &hs, &o, &r));
    m2.n = 0;
    EXPECT_BAD(dde_solve(&m2, p, 0, 1, &hs, &o, &r));
    o.rtol = 0.0;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(0, 1e-6, atolbad);
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(0, 1e-6, NULL);
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(0, 1e-6, atol);
    o.max_step = 0.0;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(0, 1e-6, atol);
    o.max_steps = 0;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(dde_method_count(), 1e-6, atol);
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hs, &o, &r));
    o = opts(0, 1e-6, atol);
    o.n_eval = 3;
    o.t_eval = te_bad;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 2, &hs, &o, &r));
    o.n_eval = 1;
    o.t_eval = te_out;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 2, &hs, &o, &r));
    o = opts(0, 1e-6, atol);
    memset(&hbad, 0, sizeof(hbad));
    hbad.kind = DDE_HIST_SAMPLES;
    hbad.nsamples = 3;
    hbad.ts = ts;
    hbad.us = us;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hbad, &o, &r)); /* last != t0 */
    ts[2] = -0.7;
    EXPECT_BAD(dde_solve(&model_a, p, -0.7, 1, &hbad, &o, &r)); /* not incr. */
    hbad.kind = 7;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hbad, &o, &r));
    hbad.kind = DDE_HIST_CONSTANT;
    hbad.u0 = NULL;
    EXPECT_BAD(dde_solve(&model_a, p, 0, 1, &hbad, &o, &r));
    m2 = model_a;
    m2.jac_u = NULL;
    o = opts(dde_method_lookup("rodas4"), 1e-6, atol);
    EXPECT_BAD(dde_solve(&m2, p, 0, 1, &hs, &o, &r));
    st = dde_solve(&model_a, p, 0, 1, &hs, &o, NULL);
    ok = ok && st == DDE_ERR_BAD_INPUT;
    check(ok, "bad input -> DDE_ERR_BAD_INPUT", "%d cases + NULL result",
          cnt);

    /* history callback failing -> DDE_ERR_HISTORY */
    memset(&hbad, 0, sizeof(hbad));
    hbad.kind = DDE_HIST_CALLBACK;
    hbad.fn = fail_hist;
    o = opts(0, 1e-6, atol);
    memset(&r, 0, sizeof(r));
    st = dde_solve(&model_a, p, 0, 3, &hbad, &o, &r);
    check(st == DDE_ERR_HISTORY && r.nout >= 1, "failing history callback",
          "status=%d \"%s\" nout=%ld", st, r.message, r.nout);
    dde_result_free(&r);
#undef EXPECT_BAD
}

/* (7) kernel failure and max_steps keep the partial solution */
static void test_failures(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0}, u0[] = {1.0}, atol[] = {1e-8};
    dde_history_spec hs = hist_const(u0);
    dde_options o = opts(method, 1e-6, atol);
    dde_result r;
    char lbl[64];
    int st;
    long k;
    double emax = 0.0;
    memset(&r, 0, sizeof(r));
    st = dde_solve(&model_afail, p, 0.0, 5.0, &hs, &o, &r);
    for (k = 0; k < r.nout; ++k)
        emax = fmax(emax, fabs(r.yout[k] - exact_a(r.tout[k])));
    snprintf(lbl, sizeof lbl, "[%s] failing kernel -> KERNEL", name);
    check(st == DDE_ERR_KERNEL && r.nout > 2 && r.t_final <= 2.5 &&
              r.t_final > 1.0 && r.tout[r.nout - 1] == r.t_final &&
              r.y_final[0] == r.yout[r.nout - 1] && emax < 1e-5 &&
              strstr(r.message, "rhs") != NULL,
          lbl, "\"%s\" nout=%ld t_final=%.4f", r.message, r.nout, r.t_final);
    dde_result_free(&r);

    o.max_steps = 4;
    st = dde_solve(&model_a, p, 0.0, 5.0, &hs, &o, &r);
    snprintf(lbl, sizeof lbl, "[%s] max_steps -> MAX_STEPS", name);
    check(st == DDE_ERR_MAX_STEPS && r.nsteps == 4 && r.nout == 5 &&
              r.t_final == r.tout[4] && r.t_final < 5.0,
          lbl, "\"%s\" nout=%ld", r.message, r.nout);
    dde_result_free(&r);

    o = opts(method, 1e-6, atol);
    st = dde_solve(&model_anan0, p, 0.0, 5.0, &hs, &o, &r);
    snprintf(lbl, sizeof lbl, "[%s] NaN rhs at t0 -> NONFINITE", name);
    check(st == DDE_ERR_NONFINITE && r.nout == 1 && r.t_final == 0.0, lbl,
          "\"%s\"", r.message);
    dde_result_free(&r);

    st = dde_solve(&model_anan2, p, 0.0, 5.0, &hs, &o, &r);
    snprintf(lbl, sizeof lbl, "[%s] NaN rhs after t=2 -> rejections", name);
    check(st == DDE_ERR_STEP_UNDERFLOW && r.t_final == 2.0 &&
              r.tout[r.nout - 1] == 2.0 && r.nreject > 10,
          lbl, "\"%s\" rejections=%ld", r.message, r.nreject);
    dde_result_free(&r);

    if (strcmp(name, "rodas4") == 0) {
        st = dde_solve(&model_abadjac, p, 0.0, 5.0, &hs, &o, &r);
        check(st == DDE_ERR_LINSOLVE && r.nout == 1 && r.nlu == 10,
              "[rodas4] NaN Jacobian -> LINSOLVE", "\"%s\" nlu=%ld",
              r.message, r.nlu);
        dde_result_free(&r);
    }

    /* no delays at all: a plain ODE */
    {
        const double u1[] = {1.0};
        double e;
        dde_history_spec h1 = hist_const(u1);
        o = opts(method, 1e-8, atol);
        st = dde_solve(&model_o, NULL, 0.0, 3.0, &h1, &o, &r);
        e = st == DDE_OK ? fabs(r.y_final[0] - exp(-3.0)) : INFINITY;
        snprintf(lbl, sizeof lbl, "[%s] ODE without delays", name);
        check(st == DDE_OK && e < 1e-7 && r.hist_peak <= 2, lbl,
              "err=%.1e steps=%ld hist_peak=%ld", e, r.nsteps, r.hist_peak);
        dde_result_free(&r);
    }
}

/* (8) stiff problems */
static void stiff_run(int method, double rtol, dde_result *r,
                      const dde_model *m, const double *p, const double *y0,
                      double t1)
{
    const double atol[] = {1e-9, 1e-9, 1e-9};
    dde_history_spec hs = hist_const(y0);
    dde_options o = opts(method, rtol, atol);
    double at[3];
    int i;
    for (i = 0; i < 3; ++i)
        at[i] = atol[i] * (rtol / 1e-6);
    o.atol = at;
    memset(r, 0, sizeof(*r));
    dde_solve(m, p, 0.0, t1, &hs, &o, r);
}
/* The stiff 2-state problem in closed form (t >= 1), from the constant past
 * (1, 0):  u0' = -k (u0 - cos t)  gives  u0 = A cos t + B sin t + C e^{-k t}
 * with A = k^2/(k^2+1), B = k/(k^2+1), C = 1 - A;  u1' = u0(t-1) - u1 gives
 * u1 = 1 - e^{-t} on [0, 1] (u0(t-1) = 1 there) and, for t >= 1,
 * u1(t) = e^{-t} (u1(1) e + G(t) - G(1)) with G' = e^s u0(s-1). */
static void stiff_exact(double t, double *u)
{
    const double k = 1e5, A = k * k / (k * k + 1.0), B = k / (k * k + 1.0), C = 1.0 - A;
    double g1, gt;
#define STIFF_G(s) (A * exp(s) * (cos((s) - 1.0) + sin((s) - 1.0)) / 2.0 \
                    + B * exp(s) * (sin((s) - 1.0) - cos((s) - 1.0)) / 2.0 \
                    + C * exp((s) - k * ((s) - 1.0)) / (1.0 - k))
    g1 = STIFF_G(1.0);
    gt = STIFF_G(t);
#undef STIFF_G
    u[0] = A * cos(t) + B * sin(t) + C * exp(-k * t);
    u[1] = exp(-t) * ((1.0 - exp(-1.0)) * exp(1.0) + gt - g1);
}
static void test_stiff(void)
{
    int ro = dde_method_lookup("rodas4"), dp = dde_method_lookup("dopri5");
    const double p[] = {1.0}, y0[] = {1.0, 0.0};
    /* dopri5 is held to ~3e4 steps per unit time by stability: under valgrind
     * (g_short) two units, crossing the delay's discontinuities at 1 and 2 */
    const double t1 = g_short ? 2.0 : 10.0;
    dde_result rr, rd, ref;
    double e, exact[2];
    char lbl[64];
    stiff_exact(t1, exact);
    stiff_run(ro, 1e-6, &rr, &model_s, p, y0, t1);
    stiff_run(dp, 1e-6, &rd, &model_s, p, y0, t1);
    e = rr.status ? INFINITY
        : fmax(fabs(rr.y_final[0] - exact[0]), fabs(rr.y_final[1] - exact[1]));
    snprintf(lbl, sizeof lbl, "[rodas4] stiff 2-state (lambda=-1e5), t1=%g", t1);
    check(rr.status == DDE_OK && rd.status == DDE_OK && e < 1e-5 &&
              rr.nsteps < 300 && rd.nsteps > 20 * rr.nsteps,
          lbl, "rodas4 steps=%ld rej=%ld njev=%ld nlu=%ld err=%.1e (closed form); dopri5 "
          "steps=%ld", rr.nsteps, rr.nreject, rr.njev, rr.nlu, e, rd.nsteps);
    /* J at the start, then at each step's end (the check before acceptance, kept
     * for the next step); an LU per attempt and one for each check */
    check(rr.njev == rr.nsteps + 1 && rr.nlu == 2 * rr.nsteps + rr.nreject,
          "[rodas4] one njev per step, one LU per attempt and per check",
          "njev=%ld nlu=%ld steps=%ld attempts=%ld", rr.njev, rr.nlu,
          rr.nsteps, rr.nsteps + rr.nreject);
    dde_result_free(&rr);
    dde_result_free(&rd);

    /* LuGre friction oscillator: kinks at v_r = 0, stiffness ~1e4 */
    {
        const double x0[] = {0.0, 0.0, 0.0};
        /* under valgrind (g_short) to t = 9, into the first stick phase */
        double t1 = g_short ? 9.0 : 20.0;
        stiff_run(dp, 1e-10, &ref, &model_l, lugre_p, x0, t1);
        stiff_run(ro, 1e-6, &rr, &model_l, lugre_p, x0, t1);
        stiff_run(dp, 1e-6, &rd, &model_l, lugre_p, x0, t1);
        e = (ref.status || rr.status) ? INFINITY
            : fmax(fabs(rr.y_final[0] - ref.y_final[0]),
                   fabs(rr.y_final[1] - ref.y_final[1]));
        check(rr.status == DDE_OK && rd.status == DDE_OK && e < 1e-3 &&
                  rd.nsteps > 5 * rr.nsteps,
              "[rodas4] LuGre friction oscillator",
              "rodas4 steps=%ld rej=%ld err(x,v)=%.1e; dopri5 steps=%ld; "
              "x(%g)=%.6f", rr.nsteps, rr.nreject, e, rd.nsteps, t1,
              ref.status == DDE_OK ? ref.y_final[0] : NAN);
        dde_result_free(&rr);
        dde_result_free(&rd);
        dde_result_free(&ref);
    }
}

/* per-step cost on a cheap 3-state model */
static void test_speed(int method)
{
    const char *name = dde_method_name(method);
    const double p[] = {1.0}, u0[] = {1.0, -0.5, 0.25},
                 atol[] = {1e-300, 1e-300, 1e-300};
    double t1 = g_quick ? 2e3 : 1e5, te[1], t0w, dt, per;
    dde_history_spec hs = hist_const(u0);
    dde_options o = opts(method, 1e-6, atol);
    dde_result r;
    char lbl[64];
    int st;
    te[0] = t1;
    o.n_eval = 1;
    o.t_eval = te;
    o.max_step = 0.05; /* many steps of equal size */
    memset(&r, 0, sizeof(r));
    t0w = now();
    st = dde_solve(&model_t, p, 0.0, t1, &hs, &o, &r);
    dt = now() - t0w;
    per = dt / (double)(r.nsteps > 0 ? r.nsteps : 1);
    snprintf(lbl, sizeof lbl, "[%s] cost per step (3 states)", name);
    /* the per-step cost is reported, not asserted: speed goals live in benchmarks/ */
    check(st == DDE_OK && r.nfev <= 7 * r.nsteps + 10, lbl,
          "%.0f ns/step incl. %.1f rhs calls/step (%ld steps)", per * 1e9,
          (double)r.nfev / r.nsteps, r.nsteps);
    dde_result_free(&r);
}

/* Lyapunov exponents of y' = -y(t - 1) from the constant past 1: the solution
 * decays like the rightmost root pair of lam + e^{-lam} = 0,
 * lam = -0.318131505 +- 1.337235701i, so both exponents of n = 2 equal its
 * real part.  A linear equation: d2 = 0. */
static int a_d2(const double *u, const double *ud, const double *p,
                const double *q, double *out)
{
    (void)u; (void)ud; (void)p; (void)q;
    out[0] = 0.0;
    return 0;
}
static const dde_model model_a2 = {"delay1", 1, 1, 1, idx0, NULL, NULL, NULL,
                                   1, a_rhs, a_jac, a_jacd, 0, 0, NULL, NULL,
                                   NULL, NULL, a_d2, NULL};

static void test_lyapunov(int method)
{
    const char *mn = dde_method_name(method);
    double p[1] = {1.0}, u0[1] = {1.0}, atol[3] = {1e-10, 1e-10, 1e-10};
    dde_history_spec hs = {0};
    dde_options opt = {0};
    dde_result res = {0};
    dde_lyap_record rec = {0};
    double sum[2] = {0.0, 0.0}, t_start = -1.0, t_last = 0.0;
    long r;
    int rc, j;
    hs.kind = DDE_HIST_CONSTANT;
    hs.u0 = u0;
    opt.rtol = 1e-8;
    opt.atol = atol;
    opt.max_step = INFINITY;
    opt.max_steps = 1000000;
    opt.method = method;
    opt.disc_order = -1;
    rc = dde_lyapunov(&model_a2, p, 0.0, 200.0, &hs, &opt, 2, 1.0, &res, &rec);
    check(rc == 0 && rec.count > 150, "lyapunov runs", "%s: rc=%d (%s), %ld records", mn, rc,
          res.message, rec.count);
    for (r = 0; r < rec.count; ++r) {
        if (rec.t[r] < 20.0)
            continue;
        if (t_start < 0) {
            t_start = rec.t[r];
            continue;
        }
        for (j = 0; j < 2; ++j)
            sum[j] += rec.logn[r * 2 + j];
        t_last = rec.t[r];
    }
    for (j = 0; j < 2; ++j) {
        double e = sum[j] / (t_last - t_start);
        /* the pair rotates in its plane: Gram-Schmidt splits the growth between
         * the two vectors unevenly by O(1/T) (T = 180 here) ... */
        check(fabs(e + 0.318131505) < 1e-2, "lyapunov exponent", "%s: lambda_%d = %.6f", mn,
              j + 1, e);
    }
    /* ... but the growth of the area they span is exact (no transient in a
     * linear problem): the mean to the integration tolerance */
    check(fabs(0.5 * (sum[0] + sum[1]) / (t_last - t_start) + 0.318131505) < 1e-5,
          "lyapunov area growth", "%s: (lambda_1 + lambda_2)/2 = %.8f", mn,
          0.5 * (sum[0] + sum[1]) / (t_last - t_start));
    dde_result_free(&res);
    dde_lyap_record_free(&rec);
    /* bad input: no tangent vectors, a non-positive interval */
    rc = dde_lyapunov(&model_a2, p, 0.0, 10.0, &hs, &opt, 0, 1.0, &res, &rec);
    check(rc == DDE_ERR_BAD_INPUT, "lyapunov m=0", "%s: rc=%d", mn, rc);
    dde_result_free(&res);
    dde_lyap_record_free(&rec);
    rc = dde_lyapunov(&model_a2, p, 0.0, 10.0, &hs, &opt, 1, -1.0, &res, &rec);
    check(rc == DDE_ERR_BAD_INPUT, "lyapunov interval", "%s: rc=%d", mn, rc);
    dde_result_free(&res);
    dde_lyap_record_free(&rec);
}

/* H: y' = -a y - b y(t - T), p = {a, b, T}; D = lam + a + b exp(-lam T).
 * Hopf curves in (b, T): w = sqrt(b^2 - a^2), T_k = (acos(-a/b) + 2 pi k)/w,
 * every crossing destabilising as T grows. */
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
static const int idx2[] = {2};
static const char *const h_states[] = {"y"};
static const char *const h_params[] = {"a", "b", "T"};
static const double h_defaults[] = {1.0, 2.0, 1.0};
static const int h_powers[] = {0, 1};
static int h_rhs(double t, const double *u, const double *ud, const double *p, double *out)
{
    (void)t;
    out[0] = -p[0] * u[0] - p[1] * ud[0];
    return 0;
}
static int h_jac(double t, const double *u, const double *ud, const double *p, double *J)
{
    (void)t; (void)u; (void)ud;
    J[0] = -p[0];
    return 0;
}
static int h_jacd(double t, const double *u, const double *ud, const double *p, double *J)
{
    (void)t; (void)u; (void)ud;
    J[0] = -p[1];
    return 0;
}
static int h_coef(const double *p, double *out)
{
    out[0] = p[0]; out[1] = 1.0; out[2] = p[1]; out[3] = 0.0;
    return 0;
}
static int h_coef_dp(const double *p, double *out)
{
    (void)p;
    for (int i = 0; i < 12; ++i)
        out[i] = 0.0;
    out[0] = 1.0;   /* d c_00 / d a */
    out[7] = 1.0;   /* d c_10 / d b */
    return 0;
}
static const dde_model model_h = {"hayes", 1, 3, 1, idx2, h_states, h_params, h_defaults, 1,
                                  h_rhs, h_jac, h_jacd, 2, 1, h_powers, h_coef, h_coef_dp,
                                  NULL, NULL, NULL};

static double hayes_T(double a, double b, int k)
{
    return (acos(-a / b) + 2 * M_PI * k) / sqrt(b * b - a * a);
}

static void test_chart(void)
{
    char msg[512];
    /* polynomial roots */
    {
        const double a[] = {6.0, -7.0, 0.0, 1.0};  /* (x + 3)(x - 1)(x - 2) */
        double r[4];
        int nr = dde_poly_real_roots(3, a, r);
        check(nr == 3 && fabs(r[0] + 3) < 1e-15 && fabs(r[1] - 1) < 1e-15 && fabs(r[2] - 2) < 1e-15,
              "real roots of a cubic", "%d roots %.10f %.10f %.10f", nr, r[0], r[1], r[2]);
        /* (x + 1000)(x^2 + 0.2 x + 1.01): roots -1000, -0.1 +- i */
        const double c[] = {1010.0, 201.01, 1000.2, 1.0};
        double complex z[3];
        int rc = dde_poly_roots(3, c, z);
        double worst = 0;
        const double complex want[3] = {-1000.0, -0.1 + I, -0.1 - I};
        for (int i = 0; i < 3; ++i) {
            double best = INFINITY;
            for (int j = 0; j < 3; ++j)
                best = fmin(best, cabs(z[j] - want[i]) / cabs(want[i]));
            worst = fmax(worst, best);
        }
        check(rc == 0 && worst < 1e-13, "complex roots, scales 1e3 apart", "rc=%d rel err %.1e", rc, worst);
        const double q[] = {1.0, 0.0, 1.0};
        check(dde_poly_real_roots(2, q, r) == 0, "no real roots of x^2 + 1", "%s", "none");
    }
    /* Hopf points along T at b = 2 */
    {
        double p[3] = {1.0, 2.0, 1.0}, v[8], w[8], d[8];
        long n = 0;
        double work[4096];
        int rc = dde_hopf_line(&model_h, p, 2, 0.05, 10.0, 60, 1e-13, 8, v, w, d, &n,
                               work, msg, sizeof msg);
        double err = 0;
        int dirs = 1;
        for (long k = 0; k < n; ++k) {
            err = fmax(err, fabs(v[k] - hayes_T(1.0, 2.0, (int)k)) + fabs(w[k] - sqrt(3.0)));
            dirs &= d[k] > 0;
        }
        check(rc == 0 && n == 3 && err < 1e-12 && dirs && dde_hopf_line_work_size(&model_h, 60, 8) <= 4096,
              "Hopf points on a line (closed form)", "rc=%d n=%ld err %.1e (%s)", rc, n, err, msg);
        rc = dde_hopf_line(&model_h, p, 2, 0.05, 10.0, 60, 1e-13, 2, v, w, d, &n, work, msg, sizeof msg);
        check(rc == DDE_CHART_ERR_FULL, "a full seed buffer is reported", "rc=%d (%s)", rc, msg);
        rc = dde_hopf_line(&model_h, p, 5, 0.05, 10.0, 60, 1e-13, 8, v, w, d, &n, work, msg, sizeof msg);
        check(rc == DDE_HOPF_ERR_INPUT, "bad index refused", "rc=%d (%s)", rc, msg);
    }
    /* every curve of the (b, T) box and the region labels */
    for (int box = 0; box < 2; ++box) {
        const double p[3] = {1.0, 2.0, 1.0};
        dde_chart_options o;
        memset(&o, 0, sizeof o);
        o.cont.ix = 1; o.cont.iy = 2;
        o.cont.xlo = box == 0 ? 0.0 : 0.5; o.cont.xhi = 3.0; o.cont.ylo = 0.05; o.cont.yhi = 10.0;
        o.cont.h0 = 0.01; o.cont.hmin = 1e-7; o.cont.hmax = 0.03; o.cont.tol = 1e-12; o.cont.maxit = 8;
        o.lines = 5; o.grid = 60; o.seed_tol = 1e-13; o.dedup = 0.09; o.maxpts = 20000; o.seed_cap = 256;
        const long cap = 100000;
        double *buf = malloc(sizeof(double) * 3 * cap);
        double *work = malloc(sizeof(double) * dde_hopf_chart_work_size(&model_h, &o));
        double *lwork = malloc(sizeof(double) * dde_chart_label_work_size(&model_h));
        long start[33];
        int halves[64], nc = 0;
        char *msgs = malloc(32 * DDE_CHART_MSGLEN);
        int rc = dde_hopf_chart(&model_h, p, &o, cap, buf, buf + cap, buf + 2 * cap, 32, start, halves,
                                msgs, &nc, work, msg, sizeof msg);
        double err = 0;
        for (int c = 0; c < nc; ++c)
            for (long k = start[c] + 1; k + 1 < start[c + 1]; ++k) {
                /* (end points are interpolated on the box edge) */
                double b = buf[cap + k], T = buf[2 * cap + k], best = INFINITY;
                for (int kk = 0; kk < 8; ++kk)
                    best = fmin(best, fabs(T - hayes_T(1.0, b, kk)));
                err = fmax(err, best);
            }
        check(rc == 0 && nc == 5 && err < 1e-9, box == 0 ? "Hopf curves of a box (closed form)"
                                                         : "Hopf curves of a smaller box",
              "rc=%d %d curves, err %.1e (%s)", rc, nc, err, msg);
        enum { NX = 40, NY = 40 };
        double gx[NX], gy[NY], *cnt = malloc(sizeof(double) * NX * NY);
        for (int i = 0; i < NX; ++i)
            gx[i] = o.cont.xlo + (3.0 - o.cont.xlo) * i / (NX - 1);
        for (int j = 0; j < NY; ++j)
            gy[j] = 0.05 + 9.95 * j / (NY - 1);
        rc = dde_chart_label(&model_h, p, 1, 2, buf + cap, buf + 2 * cap, buf, start, nc, gx, NX, gy, NY,
                             -1, cnt, lwork, msg, sizeof msg);
        if (box == 1) {
            check(rc == DDE_CHART_NEED_REF, "labels ask for a reference count", "rc=%d (%s)", rc, msg);
            rc = dde_chart_label(&model_h, p, 1, 2, buf + cap, buf + 2 * cap, buf, start, nc, gx, NX, gy,
                                 NY, 0, cnt, lwork, msg, sizeof msg);
        }
        int bad = 0;
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                int want = 0;
                if (gx[i] > 1.0)
                    for (int kk = 0; kk < 10; ++kk)
                        want += 2 * (hayes_T(1.0, gx[i], kk) < gy[j]);
                bad += cnt[j * NX + i] != want;
            }
        check(rc == 0 && bad == 0, "exact region labels", "rc=%d, %d of %d cells differ (%s)", rc, bad,
              NX * NY, msg);
        free(buf); free(work); free(lwork); free(msgs); free(cnt);
    }
}

/* the default path (J kept across rejected attempts; no delayed lookups
 * when df/dud vanishes identically) against the reference path */
static int same_result(const dde_result *a, const dde_result *b)
{
    if (a->status != b->status || a->nsteps != b->nsteps || a->nreject != b->nreject
        || a->nout != b->nout)
        return 0;
    for (long k = 0; k < a->nout * a->n; ++k)
        if (a->yout[k] != b->yout[k])
            return 0;
    return 1;
}

static void test_reuse(void)
{
    const int methods[2] = {dde_method_lookup("rodas4"), dde_method_lookup("dopri5")};
    double p[L_NP];
    const double x0[] = {0.0, 0.0, 0.0}, atol[] = {1e-9, 1e-9, 1e-9};
    dde_history_spec hs = hist_const(x0);
    static const int gate_kd[1] = {L_KD};
    dde_model lg = model_l;          /* the lugre test model with its exact gate: kd = 0 */
    lg.delay_gate = gate_kd;
    for (int mi = 0; mi < 2; ++mi) {
        const char *name = dde_method_name(methods[mi]);
        for (int gain = 0; gain < 2; ++gain) {
            dde_result a, b;
            dde_options o = opts(methods[mi], 1e-6, atol);
            memcpy(p, lugre_p, sizeof p);
            p[L_KD] = gain ? 0.2 : 0.0;
            memset(&a, 0, sizeof a);
            memset(&b, 0, sizeof b);
            /* dopri5 is held by stability to thousands of steps per unit time once
             * sticking: under valgrind (g_short) to t = 9, into the first stick
             * phase with either gain (9e3 and 3e4 steps instead of 9e4) */
            double t1 = g_short && methods[mi] == dde_method_lookup("dopri5") ? 9.0 : 20.0;
            dde_solve(&lg, p, 0.0, t1, &hs, &o, &a);
            o.reference = 1;
            dde_solve(&lg, p, 0.0, t1, &hs, &o, &b);
            char lbl[80];
            snprintf(lbl, sizeof lbl, "[%s] kd=%g same as the reference path, t1=%g", name, p[L_KD], t1);
            /* rodas4: J at each step's end (the check, kept for the next step) on both
             * paths; the reference path evaluates it again for every retry */
            int njev_ok = mi == 1 ? a.njev == 0 && b.njev == 0
                                  : a.njev >= a.nsteps + 1 && (gain ? b.njev == a.njev + a.nreject
                                    /* kd = 0: the reference path also looks the delayed states up,
                                     * so a step as long as the delay does not keep its J */
                                                                    : b.njev >= a.njev + a.nreject);
            check(a.status == DDE_OK && same_result(&a, &b) && a.nfev == b.nfev && njev_ok, lbl,
                  "steps=%ld rej=%ld njev %ld vs %ld (reference), nlu %ld vs %ld", a.nsteps,
                  a.nreject, a.njev, b.njev, a.nlu, b.nlu);
            dde_result_free(&a);
            dde_result_free(&b);
        }
    }
    /* the exact gate: delayed terms skipped only when the gate parameter is 0 */
    {
        static const int gate_kd[1] = {L_KD}, gate_none[1] = {DDE_GATE_NONE};
        static const int gate_never[1] = {DDE_GATE_NEVER};
        dde_model lg = model_l;
        double pp[L_NP];
        memcpy(pp, lugre_p, sizeof pp);
        int unknown = dde_delays_off(&lg, pp);          /* delay_gate NULL: nothing known */
        lg.delay_gate = gate_kd;
        pp[L_KD] = 0.2;
        int open = dde_delays_off(&lg, pp);
        pp[L_KD] = 0.0;
        int closed = dde_delays_off(&lg, pp);
        lg.delay_gate = gate_none;
        int none = dde_delays_off(&lg, pp);
        lg.delay_gate = gate_never;
        pp[L_KD] = 0.2;
        int never = dde_delays_off(&lg, pp);
        check(!unknown && !open && closed && !none && never, "exact delay gate",
              "unknown %d, kd=0.2 %d, kd=0 %d, no gate %d, never %d", unknown, open, closed, none, never);
    }
}

/* ================================================================ settle */

static dde_settle_options settle_opts(double t_max, double amp_tol)
{
    dde_settle_options so;
    memset(&so, 0, sizeof so);
    so.t_settle = 10.0;
    so.window = 5.0;
    so.t_max = t_max;
    so.tol = 1e-2;
    so.amp_tol = amp_tol;
    so.dt_eval = 0.01;
    so.dt_hist = 0.01;
    so.measure = 0;
    return so;
}

static void test_settle(void)
{
    const double atol = 1e-10, one = 1.0, tau = 1.0;
    dde_options o = opts(dde_method_lookup("rodas4"), 1e-8, &atol);
    dde_history_spec h = hist_const(&one);
    dde_settle_options so = settle_opts(400.0, 1e-6);
    dde_settle_result r;

    /* y' = -y(t - 1) decays: the windows go on until the amplitude is below amp_tol */
    int st = dde_settle(&model_a, &tau, &h, &o, &so, &r);
    double lo = INFINITY, hi = -INFINITY;
    for (long k = 0; k < r.nwin; ++k) {
        lo = fmin(lo, r.xw[k]);
        hi = fmax(hi, r.xw[k]);
    }
    check(st == DDE_OK && !r.capped && r.nwin == 501 && hi - lo <= 1e-6, "settle/decay",
          "status %d capped %d nwin %ld ptp %.3e t_used %g", st, r.capped, r.nwin, hi - lo, r.t_used);
    check(r.nhist == 101 && r.th[0] == -1.0 && r.th[100] == 0.0
          && fabs(r.uh[100] - r.xw[r.nwin - 1]) <= 1e-15 && fabs(r.duh[100] - r.dxw[r.nwin - 1]) <= 1e-15,
          "settle/history", "nhist %ld th %g..%g u_end %.3e x_end %.3e", r.nhist, r.th[0],
          r.th[r.nhist > 0 ? r.nhist - 1 : 0], r.uh[r.nhist > 0 ? r.nhist - 1 : 0], r.xw[r.nwin - 1]);
    /* continuing from the history handed on stays converged at once (two windows) */
    dde_history_spec h2;
    memset(&h2, 0, sizeof h2);
    h2.kind = DDE_HIST_SAMPLES;
    h2.nsamples = (int)r.nhist;
    h2.ts = r.th;
    h2.us = r.uh;
    h2.dus = r.duh;
    dde_settle_options so2 = so;
    so2.t_settle = 0.0;
    dde_settle_result r2;
    st = dde_settle(&model_a, &tau, &h2, &o, &so2, &r2);
    check(st == DDE_OK && !r2.capped && r2.t_used == 2 * so.window, "settle/continue",
          "status %d capped %d t_used %g", st, r2.capped, r2.t_used);
    dde_settle_result_free(&r2);
    dde_settle_result_free(&r);

    /* no delays: the history handed on is the final state */
    st = dde_settle(&model_o, NULL, &h, &o, &so, &r);
    check(st == DDE_OK && r.nhist == 1 && fabs(r.uh[0] - exp(-r.t_used)) <= 1e-8,
          "settle/ode", "status %d nhist %ld u %.6e exact %.6e", st, r.nhist, r.nhist ? r.uh[0] : NAN,
          exp(-r.t_used));
    dde_settle_result_free(&r);

    /* no room for convergence: capped after the first two windows */
    so = settle_opts(20.0, 1e-300);
    st = dde_settle(&model_a, &tau, &h, &o, &so, &r);
    check(st == DDE_OK && r.capped && r.t_used == 20.0, "settle/capped", "status %d capped %d t_used %g",
          st, r.capped, r.t_used);
    dde_settle_result_free(&r);

    /* a failing kernel: its status, the time used, no window and no history */
    so = settle_opts(400.0, 1e-6);
    st = dde_settle(&model_afail, &tau, &h, &o, &so, &r);
    check(st < 0 && st != DDE_ERR_BAD_INPUT && r.nwin == 0 && r.nhist == 0 && r.t_used == so.t_settle,
          "settle/failure", "status %d nwin %ld nhist %ld", st, r.nwin, r.nhist);
    dde_settle_result_free(&r);

    /* bad options */
    const double bad[][2] = {{0, 0.0}, {1, -1.0}, {2, 19.0}, {3, 0.0}, {4, NAN}};
    for (int b = 0; b < 5; ++b) {
        so = settle_opts(400.0, 1e-6);
        double *field[] = {&so.window, &so.dt_eval, &so.t_max, &so.amp_tol, &so.tol};
        *field[(int)bad[b][0]] = bad[b][1];
        st = dde_settle(&model_a, &tau, &h, &o, &so, &r);
        check(st == DDE_ERR_BAD_INPUT && r.nwin == 0, "settle/bad options", "case %d: status %d", b, st);
        dde_settle_result_free(&r);
    }
    so = settle_opts(400.0, 1e-6);
    so.measure = 1;
    st = dde_settle(&model_a, &tau, &h, &o, &so, &r);
    check(st == DDE_ERR_BAD_INPUT, "settle/bad measure", "status %d", st);
    dde_settle_result_free(&r);
}

int main(int argc, char **argv)
{
    int m;
    const char *only = argc > 1 ? argv[1] : NULL;
    g_quick = getenv("DDE_TEST_QUICK") != NULL &&
              strcmp(getenv("DDE_TEST_QUICK"), "0") != 0;
    g_short = g_quick && strcmp(getenv("DDE_TEST_QUICK"), "2") == 0;
    test_api();
    test_bad_input();
    for (m = 0; m < dde_method_count(); ++m) {
        if (only != NULL && strcmp(only, dde_method_name(m)) != 0)
            continue;
        test_exact(m);
        test_order(m);
        test_two_delays(m);
        test_memory(m);
        test_histories(m);
        test_failures(m);
        test_speed(m);
        test_lyapunov(m);
    }
    if (only == NULL || strcmp(only, "rodas4") == 0)
        test_stiff();
    if (only == NULL) {
        test_reuse();
        test_chart();
    }
    test_settle();
    printf("%d/%d checks passed\n", g_checks - g_fail, g_checks);
    return g_fail == 0 ? 0 : 1;
}
