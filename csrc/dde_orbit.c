/*
 * dde_orbit.c -- collocation of periodic solutions of DDEs (see dde_orbit.h).
 *
 * The residual of collocation point s = t_i + c_g h_i is
 *     R = u'(s) - P f(u(s), u(sigma_1), ..., u(sigma_nd)),  sigma_k = s - tau_k / P,
 * with u the piecewise polynomial.  Its derivatives are exact, from the
 * emitted kernels:
 *     dR/dy(local)   = l_k'(c_g)/h_i I - P l_k(c_g) A,           A = df/du
 *     dR/dy(delayed) = -P l_k(theta_k) B_k,                      B_k = df/du(t - tau_k)
 *     dR/dP          = -f - sum_k B_k u'(sigma_k) tau_k / P
 *     dR/dp_l        = -P df/dp_l + sum_{k: tau_k = p_l} B_k u'(sigma_k).
 */
#include "dde_orbit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* P_{d-1}(z) into *p0 and P_d(z) into *p1 by the three-term recurrence; returns P_d'(z). */
static double legendre(int d, double z, double *p0, double *p1)
{
    double a = 1.0, b = z;
    for (int j = 2; j <= d; ++j) {
        double c = ((2.0 * j - 1.0) * z * b - (j - 1.0) * a) / j;
        a = b;
        b = c;
    }
    *p0 = a;
    *p1 = b;
    return d * (z * b - a) / (z * z - 1.0);
}

int dde_gauss_legendre01(int d, double *x, double *w)
{
    if (d < 1 || d > DDE_ORBIT_MAX_DEGREE || x == NULL || w == NULL)
        return DDE_ORBIT_EARG;
    const double pi = 3.14159265358979323846;
    for (int k = 0; k < d; ++k) {
        double z = cos(pi * (k + 0.75) / (d + 0.5)), p0, p1;
        for (int it = 0; it < 100; ++it) {
            double dp = legendre(d, z, &p0, &p1);
            double dz = p1 / dp;
            z -= dz;
            if (fabs(dz) < 1e-16)
                break;
        }
        /* the derivative at the converged node, for the weight */
        double dp = legendre(d, z, &p0, &p1);
        x[k] = 0.5 * (1.0 - z);                       /* ascending on [0, 1] */
        w[k] = 1.0 / ((1.0 - z * z) * dp * dp);       /* 2/((1-z^2) P'^2), halved */
    }
    return DDE_ORBIT_OK;
}

int dde_lagrange_equi(int d, double theta, double *l, double *dl)
{
    if (d < 1 || d > DDE_ORBIT_MAX_DEGREE || l == NULL || !isfinite(theta))
        return DDE_ORBIT_EARG;
    for (int k = 0; k <= d; ++k) {
        double xk = (double)k / d, v = 1.0;
        for (int m = 0; m <= d; ++m)
            if (m != k)
                v *= (theta - (double)m / d) / (xk - (double)m / d);
        l[k] = v;
        if (dl != NULL) {
            double s = 0.0;
            for (int j = 0; j <= d; ++j) {
                if (j == k)
                    continue;
                double t = 1.0 / (xk - (double)j / d);
                for (int m = 0; m <= d; ++m)
                    if (m != k && m != j)
                        t *= (theta - (double)m / d) / (xk - (double)m / d);
                s += t;
            }
            dl[k] = s;
        }
    }
    return DDE_ORBIT_OK;
}

int dde_orbit_check_mesh(int L, const double *mesh)
{
    if (L < 1 || mesh == NULL || mesh[0] != 0.0 || mesh[L] != 1.0)
        return DDE_ORBIT_EARG;
    for (int i = 0; i < L; ++i)
        if (!(mesh[i + 1] > mesh[i]))
            return DDE_ORBIT_EARG;
    return DDE_ORBIT_OK;
}

int dde_orbit_locate(int L, const double *mesh, double s, long *q, int *i, double *theta)
{
    if (!isfinite(s) || fabs(s) > 1e15)
        return DDE_ORBIT_EARG;
    double fq = floor(s);
    double r = s - fq;
    if (r >= 1.0) { r = 0.0; fq += 1.0; }
    int lo = 0, hi = L - 1;
    while (lo < hi) {                 /* largest i with mesh[i] <= r */
        int mid = (lo + hi + 1) / 2;
        if (mesh[mid] <= r) lo = mid; else hi = mid - 1;
    }
    *q = (long)fq;
    *i = lo;
    *theta = (r - mesh[lo]) / (mesh[lo + 1] - mesh[lo]);
    return DDE_ORBIT_OK;
}

long dde_orbit_nnz(const dde_model *m, int L, int d)
{
    if (m == NULL || L < 1 || d < 1)
        return 0;
    return (long)L * d * m->n * (long)m->n * (d + 1) * (1 + m->nd);
}

static int all_finite(const double *x, long k)
{
    for (long i = 0; i < k; ++i)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

int dde_orbit_assemble(const dde_model *m, const double *p, int L, int d, const double *mesh,
                       const double *y, double P, int ivary,
                       double *res, double *dres_dP, double *dres_dpar,
                       int *jrow, long *jcol, double *jval, long *nnz)
{
    if (m == NULL || p == NULL || y == NULL || res == NULL || !m->autonomous)
        return DDE_ORBIT_EARG;
    if (d < 1 || d > DDE_ORBIT_MAX_DEGREE || dde_orbit_check_mesh(L, mesh) != 0)
        return DDE_ORBIT_EARG;
    if (!(P > 0.0) || !isfinite(P) || ivary >= m->np || (jrow != NULL && (jcol == NULL || jval == NULL
                                                                         || nnz == NULL)))
        return DDE_ORBIT_EARG;
    if (ivary >= 0 && dres_dpar != NULL && m->jac_p == NULL)
        return DDE_ORBIT_ENOJACP;
    const int n = m->n, nd = m->nd, np = m->np;
    const long Ld = (long)L * d;
    for (int k = 0; k < nd; ++k)
        if (!(p[m->delay_index[k]] >= 0.0) || !isfinite(p[m->delay_index[k]]))
            return DDE_ORBIT_EARG;
    const int need_jac = jrow != NULL || dres_dP != NULL || dres_dpar != NULL;
    const int need_p = ivary >= 0 && dres_dpar != NULL;

    /* scratch: Gauss nodes/weights, basis at the Gauss points, per-point work */
    size_t nwork = (size_t)2 * d + (size_t)2 * d * (d + 1) + 2 * (size_t)(d + 1)
                   + (size_t)n * 2 + (size_t)nd * n * 2 + (size_t)n
                   + (size_t)n * n + (size_t)nd * n * n + (size_t)n * (np > 0 ? np : 1);
    double *work = malloc(nwork * sizeof(double));
    long *dbase = malloc((size_t)(nd > 0 ? nd : 1) * sizeof(long));
    double *dth = malloc((size_t)(nd > 0 ? nd : 1) * (size_t)(2 * (d + 1) + 1) * sizeof(double));
    if (work == NULL || dbase == NULL || dth == NULL) {
        free(work); free(dbase); free(dth);
        return DDE_ORBIT_ENOMEM;
    }
    double *gx = work, *gw = gx + d;
    double *Lg = gw + d, *DLg = Lg + (size_t)d * (d + 1);
    double *lt = DLg + (size_t)d * (d + 1), *dlt = lt + (d + 1);
    double *u = dlt + (d + 1), *du = u + n;
    double *ud = du + n, *dud = ud + (size_t)nd * n;
    double *f = dud + (size_t)nd * n, *A = f + n, *B = A + (size_t)n * n, *Fp = B + (size_t)nd * n * n;
    int rc = dde_gauss_legendre01(d, gx, gw);
    for (int g = 0; rc == 0 && g < d; ++g)
        rc = dde_lagrange_equi(d, gx[g], Lg + (size_t)g * (d + 1), DLg + (size_t)g * (d + 1));
    long e = 0;
    double dummy = 0.0;
    for (int i = 0; rc == 0 && i < L; ++i) {
        const double h = mesh[i + 1] - mesh[i];
        for (int g = 0; rc == 0 && g < d; ++g) {
            const double *lg = Lg + (size_t)g * (d + 1), *dlg = DLg + (size_t)g * (d + 1);
            const double s = mesh[i] + gx[g] * h;
            for (int c = 0; c < n; ++c) { u[c] = 0.0; du[c] = 0.0; }
            for (int k = 0; k <= d; ++k) {
                const double *yk = y + (((long)i * d + k) % Ld) * n;
                for (int c = 0; c < n; ++c) {
                    u[c] += lg[k] * yk[c];
                    du[c] += dlg[k] / h * yk[c];
                }
            }
            for (int kd = 0; rc == 0 && kd < nd; ++kd) {
                const double tau = p[m->delay_index[kd]];
                long q;
                int ii;
                double th;
                rc = dde_orbit_locate(L, mesh, s - tau / P, &q, &ii, &th);
                if (rc != 0)
                    break;
                const double hh = mesh[ii + 1] - mesh[ii];
                double *lk = dth + (size_t)kd * (2 * (d + 1) + 1), *dlk = lk + (d + 1);
                rc = dde_lagrange_equi(d, th, lk, dlk);
                lk[2 * (d + 1)] = hh;
                dbase[kd] = q * Ld + (long)ii * d;
                for (int c = 0; c < n; ++c) { ud[kd * n + c] = 0.0; dud[kd * n + c] = 0.0; }
                for (int k = 0; k <= d; ++k) {
                    const double *yk = y + (((long)ii * d + k) % Ld) * n;
                    for (int c = 0; c < n; ++c) {
                        ud[kd * n + c] += lk[k] * yk[c];
                        dud[kd * n + c] += dlk[k] / hh * yk[c];
                    }
                }
            }
            if (rc != 0)
                break;
            const double *udp = nd > 0 ? ud : &dummy;
            if (m->rhs(0.0, u, udp, p, f) != 0 || !all_finite(f, n)) { rc = DDE_ORBIT_EKERNEL; break; }
            if (need_jac) {
                if (m->jac_u(0.0, u, udp, p, A) != 0 || !all_finite(A, (long)n * n)) {
                    rc = DDE_ORBIT_EKERNEL;
                    break;
                }
                if (nd > 0 && (m->jac_ud(0.0, u, udp, p, B) != 0 || !all_finite(B, (long)nd * n * n))) {
                    rc = DDE_ORBIT_EKERNEL;
                    break;
                }
            }
            if (need_p && (m->jac_p(0.0, u, udp, p, Fp) != 0 || !all_finite(Fp, (long)n * np))) {
                rc = DDE_ORBIT_EKERNEL;
                break;
            }
            const long r0 = ((long)i * d + g) * n;
            for (int c = 0; c < n; ++c) {
                res[r0 + c] = du[c] - P * f[c];
                if (dres_dP != NULL) {
                    double v = -f[c];
                    for (int kd = 0; kd < nd; ++kd) {
                        double bu = 0.0;
                        for (int c2 = 0; c2 < n; ++c2)
                            bu += B[((size_t)kd * n + c) * n + c2] * dud[kd * n + c2];
                        v -= bu * p[m->delay_index[kd]] / P;
                    }
                    dres_dP[r0 + c] = v;
                }
                if (need_p) {
                    double v = -P * Fp[(size_t)c * np + ivary];
                    for (int kd = 0; kd < nd; ++kd) {
                        if (m->delay_index[kd] != ivary)
                            continue;
                        for (int c2 = 0; c2 < n; ++c2)
                            v += B[((size_t)kd * n + c) * n + c2] * dud[kd * n + c2];
                    }
                    dres_dpar[r0 + c] = v;
                }
            }
            if (jrow == NULL)
                continue;
            for (int c = 0; c < n; ++c) {
                for (int k = 0; k <= d; ++k) {
                    const long pos = (long)i * d + k;
                    for (int c2 = 0; c2 < n; ++c2) {
                        double v = -P * lg[k] * A[(size_t)c * n + c2];
                        if (c2 == c)
                            v += dlg[k] / h;
                        if (v != 0.0) {
                            jrow[e] = (int)(r0 + c);
                            jcol[e] = pos * n + c2;
                            jval[e] = v;
                            ++e;
                        }
                    }
                }
                for (int kd = 0; kd < nd; ++kd) {
                    const double *lk = dth + (size_t)kd * (2 * (d + 1) + 1);
                    for (int k = 0; k <= d; ++k) {
                        const long pos = dbase[kd] + k;
                        for (int c2 = 0; c2 < n; ++c2) {
                            double v = -P * lk[k] * B[((size_t)kd * n + c) * n + c2];
                            if (v != 0.0) {
                                jrow[e] = (int)(r0 + c);
                                jcol[e] = pos * n + c2;
                                jval[e] = v;
                                ++e;
                            }
                        }
                    }
                }
            }
        }
    }
    if (nnz != NULL)
        *nnz = e;
    free(work);
    free(dbase);
    free(dth);
    return rc;
}
