/*
 * dde_dense.c -- dense output at many times (see dde_dense.h).  The
 * arithmetic is that of the Python evaluator it replaces (clip, piece by
 * right-sided search, Horner for the value and its derivative, one
 * division by h), so both give the same numbers.
 */
#include <stddef.h>

#include "dde_dense.h"

int dde_dense_eval(int n, int ncoef, long np, const double *pt, const double *ph, const double *pc,
                   long nt, const double *ts, double *y, double *dy)
{
    if (n < 1 || ncoef < 1 || np < 1 || nt < 0 || pt == NULL || ph == NULL || pc == NULL
        || (nt > 0 && (ts == NULL || y == NULL || dy == NULL)))
        return -1;
    const double tmin = pt[0], tmax = pt[np - 1] + ph[np - 1];
    long a = 0;
    for (long k = 0; k < nt; ++k) {
        double t = ts[k];
        if (t < tmin) t = tmin;
        if (t > tmax) t = tmax;
        /* the last piece with pt[a] <= t (searchsorted 'right' - 1), from the previous one */
        if (!(pt[a] <= t)) {
            long lo = 0, hi = a;          /* pt[lo] <= t < pt[hi] */
            while (hi - lo > 1) {
                long mid = lo + (hi - lo) / 2;
                if (pt[mid] <= t) lo = mid; else hi = mid;
            }
            a = lo;
        }
        if (a + 1 < np && pt[a + 1] <= t) {
            long lo = a + 1, hi = np;     /* pt[lo] <= t, and t < pt[hi] when hi < np */
            long step = 1;
            while (lo + step < np && pt[lo + step] <= t) {
                lo += step;
                step *= 2;
            }
            hi = lo + step < np ? lo + step : np;
            while (hi - lo > 1) {
                long mid = lo + (hi - lo) / 2;
                if (pt[mid] <= t) lo = mid; else hi = mid;
            }
            a = lo;
        }
        const double theta = (t - pt[a]) / ph[a];
        const double *c = pc + (size_t)a * (size_t)ncoef * (size_t)n;
        for (int i = 0; i < n; ++i) {
            double v = c[(size_t)(ncoef - 1) * n + i], d = 0.0;
            for (int j = ncoef - 2; j >= 0; --j) {
                d = d * theta + v;
                v = v * theta + c[(size_t)j * n + i];
            }
            y[(size_t)i * nt + k] = v;
            dy[(size_t)i * nt + k] = d / ph[a];
        }
    }
    return 0;
}
