/*
 * dde_dense.h -- evaluation of a dense (piecewise-polynomial) solution at
 * many times: values and time derivatives, as the result's pieces store them
 * (monomial coefficients in theta = (t - t_a)/h, DDE_NCOEF per state).
 */
#ifndef DDE_DENSE_H
#define DDE_DENSE_H

#ifdef __cplusplus
extern "C" {
#endif

/* y[i*nt + k] = u_i(ts[k]), dy[i*nt + k] = u_i'(ts[k]) for k < nt, with ts
 * clipped to [pt[0], pt[np-1] + ph[np-1]]; pc[(a*ncoef + j)*n + i] is the
 * j-th coefficient of state i on piece a.  Returns 0, or -1 on bad input. */
int dde_dense_eval(int n, int ncoef, long np, const double *pt, const double *ph, const double *pc,
                   long nt, const double *ts, double *y, double *dy);

#ifdef __cplusplus
}
#endif

#endif /* DDE_DENSE_H */
