/*
 * dde_orbit.h -- the periodic boundary-value problem of a DDE with constant
 * delays, discretised by piecewise-polynomial collocation.
 *
 * Problem (rescaled time s = t/P on [0, 1], period P unknown):
 *     u'(s) = P f(u(s), u(s - tau_1/P), ..., u(s - tau_nd/P); p),   u(s + 1) = u(s).
 *
 * Discretisation (Engelborghs, Luzyanina, in 't Hout & Roose, SIAM J. Sci.
 * Comput. 22 (2000) 1593-1609): a mesh 0 = t_0 < ... < t_L = 1; on interval i
 * a polynomial of degree d, represented by its values at the d + 1
 * equidistant points t_i + k h_i / d (k = 0..d), continuous across intervals;
 * the equations are collocation at the d Gauss-Legendre points of each
 * interval.  Unknown positions j = i d + k (k < d) number the representation
 * points of [0, 1); position L d is s = 1, the same point as position 0 for a
 * periodic profile.  Delayed arguments are located on the profile continued
 * periodically (a delay may exceed the period): the Jacobian is returned with
 * *unwrapped* positions, pos = q L d + j for the point at s = q + t(j), so the
 * caller can either wrap them modulo L d (the periodic problem) or keep
 * positions <= 0 apart as history (the monodromy operator of the linearised
 * equation, after Verheyden & Lust, BIT 45 (2005)).
 *
 * The core never allocates on behalf of the caller's data and keeps no state
 * between calls; every function returns an int status.
 */
#ifndef DDE_ORBIT_H
#define DDE_ORBIT_H

#include "dde_kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
    DDE_ORBIT_OK = 0,
    DDE_ORBIT_EARG = -1,     /* bad arguments (sizes, mesh, degree) */
    DDE_ORBIT_ENOMEM = -2,   /* scratch allocation failed */
    DDE_ORBIT_EKERNEL = -3,  /* a kernel failed or returned a non-finite value */
    DDE_ORBIT_ENOJACP = -4   /* a parameter derivative was asked but the model has no jac_p */
};

#define DDE_ORBIT_MAX_DEGREE 12

/* Gauss-Legendre nodes x[d] and weights w[d] on [0, 1] (d = 1..MAX_DEGREE). */
int dde_gauss_legendre01(int d, double *x, double *w);

/* Lagrange basis on the equidistant nodes k/d (k = 0..d) at theta:
 * l[d+1] values, dl[d+1] derivatives (dl may be NULL). */
int dde_lagrange_equi(int d, double theta, double *l, double *dl);

/* Locate s on the mesh continued periodically: s = q + t_i + theta h_i with
 * theta in [0, 1).  Returns 0, or DDE_ORBIT_EARG for a non-finite s. */
int dde_orbit_locate(int L, const double *mesh, double s, long *q, int *i, double *theta);

/* Number of Jacobian triplets dde_orbit_assemble writes (an upper bound). */
long dde_orbit_nnz(const dde_model *m, int L, int d);

/* Check a mesh: L >= 1, t[0] = 0, t[L] = 1, strictly increasing. */
int dde_orbit_check_mesh(int L, const double *mesh);

/*
 * Collocation residual res[L d n] (row r = (i d + q) n + c for Gauss point q
 * of interval i and component c), its derivative dres_dP[L d n] with respect
 * to the period, and (ivary >= 0) dres_dpar[L d n] with respect to parameter
 * p[ivary] (a delay parameter included).  Any of these outputs except res
 * may be NULL.  When jrow is not NULL the Jacobian with respect to the
 * profile is written as triplets (jrow[e], jcol[e], jval[e]) with
 * jcol = pos n + component and pos the unwrapped position (see above); *nnz
 * receives the count (at most dde_orbit_nnz).  Duplicate entries are to be
 * summed.
 *
 * y[L d n]: the profile at positions 0 .. L d - 1.  Requires an autonomous
 * model and P > 0.
 */
int dde_orbit_assemble(const dde_model *m, const double *p, int L, int d, const double *mesh,
                       const double *y, double P, int ivary,
                       double *res, double *dres_dP, double *dres_dpar,
                       int *jrow, long *jcol, double *jval, long *nnz);

#ifdef __cplusplus
}
#endif

#endif /* DDE_ORBIT_H */
