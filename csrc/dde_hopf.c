/*
 * dde_hopf.c -- Newton for Hopf points, pseudo-arclength continuation of
 * Hopf curves in a parameter plane.
 *
 * References: E. L. Allgower & K. Georg, Introduction to Numerical
 * Continuation Methods (SIAM 2003), Ch. 2 (predictor-corrector with the
 * tangent as the bordering row); H. B. Keller (1977) pseudo-arclength.
 *
 * The unknowns of the continuation are scaled so that the box is the unit
 * square and omega is measured in units of its starting value: step sizes
 * and tolerances are then comparable across axes.
 */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dde_char.h"
#include "dde_hopf.h"
#include "dde_linalg.h"

size_t dde_hopf_work_size(const dde_model *m)
{
    return dde_char_work_size(m) + 2 * (size_t)(m != NULL ? m->np : 0);
}

/* F = (Re D, Im D) at i*omega and its derivatives w.r.t. omega and p_l. */
static int eval_F(const dde_model *m, const double *p, double omega, double F[2],
                  double dF_domega[2], double complex *dDdp, double *work)
{
    double complex D, Dl;
    int rc = dde_char_eval(m, p, I * omega, &D, &Dl, dDdp, work);
    if (rc != 0)
        return DDE_HOPF_ERR_EVAL;
    double complex dw = I * Dl;  /* d/domega D(i omega) */
    F[0] = creal(D); F[1] = cimag(D);
    dF_domega[0] = creal(dw); dF_domega[1] = cimag(dw);
    if (!isfinite(F[0]) || !isfinite(F[1]) || !isfinite(dF_domega[0]) || !isfinite(dF_domega[1]))
        return DDE_HOPF_ERR_EVAL;
    return 0;
}

int dde_hopf_newton(const dde_model *m, double *p, int ivary, double *omega,
                    double tol, int maxit, int *iters, double *work,
                    char *msg, size_t msglen)
{
    if (m == NULL || p == NULL || omega == NULL || work == NULL || ivary < 0 || ivary >= m->np
        || !(tol > 0) || maxit < 1) {
        snprintf(msg, msglen, "invalid argument to dde_hopf_newton");
        return DDE_HOPF_ERR_INPUT;
    }
    double complex *dDdp = (double complex *)(work + dde_char_work_size(m));
    double w = *omega, q = p[ivary];
    double F[2], Fw[2];
    int it;
    for (it = 1; it <= maxit; ++it) {
        p[ivary] = q;
        if (eval_F(m, p, w, F, Fw, dDdp, work) != 0 || !isfinite(creal(dDdp[ivary]))) {
            snprintf(msg, msglen, "D not finite at omega=%.6g, %s=%.6g", w, m->param_names[ivary], q);
            return DDE_HOPF_ERR_EVAL;
        }
        double a = Fw[0], b = creal(dDdp[ivary]), c = Fw[1], d = cimag(dDdp[ivary]);
        double det = a * d - b * c;
        if (det == 0 || !isfinite(det)) {
            snprintf(msg, msglen, "singular Newton matrix at omega=%.6g, %s=%.6g", w,
                     m->param_names[ivary], q);
            return DDE_HOPF_ERR_NOCONV;
        }
        double dw = -(d * F[0] - b * F[1]) / det;
        double dq = -(-c * F[0] + a * F[1]) / det;
        /* keep omega positive: a Newton step through 0 is damped */
        if (w + dw <= 0)
            dw = -0.5 * w;
        w += dw;
        q += dq;
        if (fabs(dw) <= tol * (1.0 + fabs(w)) && fabs(dq) <= tol * (1.0 + fabs(q))) {
            p[ivary] = q;
            *omega = w;
            if (iters) *iters = it;
            snprintf(msg, msglen, "converged in %d iterations", it);
            return 0;
        }
    }
    p[ivary] = q;
    *omega = w;
    if (iters) *iters = maxit;
    snprintf(msg, msglen, "Newton did not converge in %d iterations (omega=%.6g, %s=%.6g)",
             maxit, w, m->param_names[ivary], q);
    return DDE_HOPF_ERR_NOCONV;
}

typedef struct {
    const dde_model *m;
    double *p;          /* working copy of the parameters */
    const dde_cont_options *o;
    double ws, Lx, Ly;  /* scales */
    double *work;
    double complex *dDdp;
} cont_ctx;

/* scaled Z -> physical, evaluate F and the scaled Jacobian rows */
static int eval_scaled(cont_ctx *c, const double Z[3], double F[2], double J[2][3])
{
    double w = Z[0] * c->ws;
    c->p[c->o->ix] = c->o->xlo + Z[1] * c->Lx;
    c->p[c->o->iy] = c->o->ylo + Z[2] * c->Ly;
    double Fw[2];
    if (w <= 0)
        return DDE_HOPF_ERR_EVAL;
    if (eval_F(c->m, c->p, w, F, Fw, c->dDdp, c->work) != 0)
        return DDE_HOPF_ERR_EVAL;
    double complex dx = c->dDdp[c->o->ix], dy = c->dDdp[c->o->iy];
    J[0][0] = Fw[0] * c->ws; J[0][1] = creal(dx) * c->Lx; J[0][2] = creal(dy) * c->Ly;
    J[1][0] = Fw[1] * c->ws; J[1][1] = cimag(dx) * c->Lx; J[1][2] = cimag(dy) * c->Ly;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 3; ++j)
            if (!isfinite(J[i][j]))
                return DDE_HOPF_ERR_EVAL;
    return 0;
}

static int tangent(const double J[2][3], double t[3])
{
    t[0] = J[0][1] * J[1][2] - J[0][2] * J[1][1];
    t[1] = J[0][2] * J[1][0] - J[0][0] * J[1][2];
    t[2] = J[0][0] * J[1][1] - J[0][1] * J[1][0];
    double nrm = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    if (!(nrm > 0) || !isfinite(nrm))
        return -1;
    for (int i = 0; i < 3; ++i)
        t[i] /= nrm;
    return 0;
}

/* Newton on [F(Z); t.(Z - Zp)] = 0 from Zp.  Returns iterations or < 0. */
static int correct(cont_ctx *c, const double Zp[3], const double t[3], double Z[3])
{
    double F[2], J[2][3], A[9], r[3];
    int piv[3];
    memcpy(Z, Zp, 3 * sizeof(double));
    for (int it = 1; it <= c->o->maxit; ++it) {
        if (eval_scaled(c, Z, F, J) != 0)
            return -1;
        /* scale the residual rows: D can be large (stiff friction) */
        double s = 0;
        for (int j = 0; j < 3; ++j)
            s += J[0][j] * J[0][j] + J[1][j] * J[1][j];
        s = sqrt(s);
        if (!(s > 0))
            return -1;
        for (int j = 0; j < 3; ++j) {
            A[0 * 3 + j] = J[0][j] / s;
            A[1 * 3 + j] = J[1][j] / s;
            A[2 * 3 + j] = t[j];
        }
        r[0] = -F[0] / s;
        r[1] = -F[1] / s;
        r[2] = -(t[0] * (Z[0] - Zp[0]) + t[1] * (Z[1] - Zp[1]) + t[2] * (Z[2] - Zp[2]));
        if (dde_lu_factor(3, A, piv) != 0)
            return -1;
        dde_lu_solve(3, A, piv, r);
        double step = 0;
        for (int j = 0; j < 3; ++j) {
            Z[j] += r[j];
            step = fmax(step, fabs(r[j]));
        }
        if (!isfinite(step))
            return -1;
        if (step <= c->o->tol)
            return it;
    }
    return -1;
}

static int inside(const double Z[3])
{
    return Z[1] >= 0 && Z[1] <= 1 && Z[2] >= 0 && Z[2] <= 1;
}

int dde_hopf_continue(const dde_model *m, const double *p, const dde_cont_options *o,
                      double omega0, int dir, long maxpts, double *omega_out,
                      double *x_out, double *y_out, long *npts, double *work,
                      char *msg, size_t msglen)
{
    *npts = 0;
    if (m == NULL || p == NULL || o == NULL || work == NULL || omega_out == NULL || x_out == NULL
        || y_out == NULL || msg == NULL) {
        if (msg != NULL)
            snprintf(msg, msglen, "dde_hopf_continue: a NULL pointer argument");
        return DDE_HOPF_ERR_INPUT;
    }
    /* every loop below is bounded: at most maxpts accepted steps, and between
     * two of them at most log2(hmax/hmin) + 1 halvings, since all steps are finite */
#define CHECK(cond, ...) do { if (!(cond)) { snprintf(msg, msglen, __VA_ARGS__); \
        return DDE_HOPF_ERR_INPUT; } } while (0)
    CHECK(maxpts >= 2, "maxpts=%ld must be >= 2", maxpts);
    CHECK(o->ix >= 0 && o->ix < m->np, "ix=%d is not a parameter index", o->ix);
    CHECK(o->iy >= 0 && o->iy < m->np && o->iy != o->ix, "iy=%d is not a second parameter index", o->iy);
    CHECK(isfinite(o->xlo) && isfinite(o->xhi) && o->xhi > o->xlo, "x range [%g, %g] is not finite and increasing",
          o->xlo, o->xhi);
    CHECK(isfinite(o->ylo) && isfinite(o->yhi) && o->yhi > o->ylo, "y range [%g, %g] is not finite and increasing",
          o->ylo, o->yhi);
    CHECK(isfinite(o->hmin) && o->hmin > 0, "hmin=%g must be finite and > 0", o->hmin);
    CHECK(isfinite(o->hmax) && o->hmax >= o->hmin, "hmax=%g must be finite and >= hmin=%g", o->hmax, o->hmin);
    CHECK(isfinite(o->h0) && o->h0 >= o->hmin && o->h0 <= o->hmax, "h0=%g must be finite, in [hmin, hmax]",
          o->h0);
    CHECK(isfinite(omega0) && omega0 > 0, "omega0=%g must be finite and > 0", omega0);
    CHECK(isfinite(o->tol) && o->tol > 0, "tol=%g must be finite and > 0", o->tol);
    CHECK(o->maxit >= 1 && o->maxit <= 1000, "maxit=%d must be in [1, 1000]", o->maxit);
#undef CHECK
    size_t off = dde_char_work_size(m);
    cont_ctx c;
    c.m = m; c.o = o;
    c.dDdp = (double complex *)(work + off);
    c.work = work;
    double pbuf[64];  /* working copy of p: the plane's two entries vary */
    if (m->np > 64) {
        snprintf(msg, msglen, "too many parameters for continuation (%d > 64)", m->np);
        return DDE_HOPF_ERR_INPUT;
    }
    memcpy(pbuf, p, (size_t)m->np * sizeof(double));
    c.p = pbuf;
    c.ws = omega0;
    c.Lx = o->xhi - o->xlo;
    c.Ly = o->yhi - o->ylo;

    double Z[3] = {1.0, (p[o->ix] - o->xlo) / c.Lx, (p[o->iy] - o->ylo) / c.Ly};
    double Zstart[3] = {Z[0], Z[1], Z[2]};
    double F[2], J[2][3], t[3], tprev[3];
    if (eval_scaled(&c, Z, F, J) != 0 || tangent(J, t) != 0) {
        snprintf(msg, msglen, "cannot start: D or its derivatives are not finite or singular");
        return DDE_HOPF_ERR_EVAL;
    }
    if (dir < 0)
        for (int j = 0; j < 3; ++j)
            t[j] = -t[j];
#define EMIT(Zv) do { omega_out[*npts] = (Zv)[0] * c.ws; \
        x_out[*npts] = o->xlo + (Zv)[1] * c.Lx; y_out[*npts] = o->ylo + (Zv)[2] * c.Ly; \
        ++*npts; } while (0)
    EMIT(Z);
    double h = o->h0;
    while (*npts < maxpts) {
        double Zp[3], Zn[3];
        if (o->interrupt != NULL && o->interrupt(o->interrupt_ctx) != 0) {
            snprintf(msg, msglen, "interrupted after %ld points", *npts);
            return DDE_HOPF_INTERRUPTED;
        }
        for (int j = 0; j < 3; ++j)
            Zp[j] = Z[j] + h * t[j];
        int it = correct(&c, Zp, t, Zn);
        double dist = sqrt((Zn[0] - Z[0]) * (Zn[0] - Z[0]) + (Zn[1] - Z[1]) * (Zn[1] - Z[1])
                           + (Zn[2] - Z[2]) * (Zn[2] - Z[2]));
        if (it < 0 || dist > 3 * h) {  /* diverged or jumped to another branch */
            h *= 0.5;
            if (h < o->hmin) {
                snprintf(msg, msglen, "corrector failed at omega=%.6g, %s=%.6g, %s=%.6g (step %.3g)",
                         Z[0] * c.ws, m->param_names[o->ix], o->xlo + Z[1] * c.Lx,
                         m->param_names[o->iy], o->ylo + Z[2] * c.Ly, h);
                return DDE_HOPF_ERR_NOCONV;
            }
            continue;
        }
        if (Zn[0] <= 1e-9) {
            snprintf(msg, msglen, "frequency reached 0 at %s=%.6g, %s=%.6g",
                     m->param_names[o->ix], o->xlo + Zn[1] * c.Lx,
                     m->param_names[o->iy], o->ylo + Zn[2] * c.Ly);
            return DDE_HOPF_OMEGA_ZERO;
        }
        if (!inside(Zn)) {
            /* the boundary point by linear interpolation on the last secant */
            double s = 1.0;
            for (int j = 1; j <= 2; ++j) {
                double lim = Zn[j] < 0 ? 0.0 : (Zn[j] > 1 ? 1.0 : -1.0);
                if (lim >= 0 && Zn[j] != Z[j]) {
                    double sj = (lim - Z[j]) / (Zn[j] - Z[j]);
                    if (sj < s) s = sj;
                }
            }
            double Zb[3];
            for (int j = 0; j < 3; ++j)
                Zb[j] = Z[j] + s * (Zn[j] - Z[j]);
            EMIT(Zb);
            snprintf(msg, msglen, "left the box");
            return DDE_HOPF_LEFT_BOX;
        }
        memcpy(tprev, t, sizeof t);
        if (eval_scaled(&c, Zn, F, J) != 0 || tangent(J, t) != 0) {
            snprintf(msg, msglen, "singular point at omega=%.6g", Zn[0] * c.ws);
            return DDE_HOPF_ERR_EVAL;
        }
        if (t[0] * tprev[0] + t[1] * tprev[1] + t[2] * tprev[2] < 0)
            for (int j = 0; j < 3; ++j)
                t[j] = -t[j];
        memcpy(Z, Zn, sizeof Z);
        EMIT(Z);
        double back = sqrt((Z[0] - Zstart[0]) * (Z[0] - Zstart[0]) + (Z[1] - Zstart[1]) * (Z[1] - Zstart[1])
                           + (Z[2] - Zstart[2]) * (Z[2] - Zstart[2]));
        if (*npts > 10 && back < 1.5 * h) {
            EMIT(Zstart);
            snprintf(msg, msglen, "closed curve");
            return DDE_HOPF_CLOSED;
        }
        if (it <= 3)
            h = fmin(1.5 * h, o->hmax);
    }
#undef EMIT
    snprintf(msg, msglen, "output buffer full (%ld points)", maxpts);
    return DDE_HOPF_MAXPTS;
}
