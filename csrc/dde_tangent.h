/*
 * dde_tangent.h -- Lyapunov exponents of a DDE: the variational equations
 * integrated beside the solution, renormalised by Gram-Schmidt in a function
 * space of the history.
 *
 * The augmented state is U = (u, w_1, ..., w_m), each block n values:
 *   u'   = f(u, u(t - tau_1), ...)
 *   w_j' = J(t) w_j + sum_k Jd_k(t) w_j(t - tau_k),
 * J = df/du, Jd_k = df/du(t - tau_k) from the model's jac_u / jac_ud
 * kernels.  The integrator core (dde_solver.c, any method) advances U through
 * the augmented-model interface of dde_method.h; the tangent histories live
 * in the same history ring as the solution.  The Jacobian of the augmented
 * system (needed by Rosenbrock methods) couples w_j to u through the second
 * derivatives of f, taken from the model's d2 kernel.
 *
 * Every `interval` (first at t0 + max(interval, tau_max), so that the
 * segments [t - tau_max, t] lie in computed history), the tangent segments
 * are orthonormalised by modified Gram-Schmidt in L2(t - tau_max, t; R^n):
 * the linear combinations are applied to the polynomial pieces of the ring,
 * the current state and its derivative.  Each renormalisation records the
 * time and the m log-norms; the exponents are sums of log-norms over time.
 *
 * References: J. D. Farmer, Chaotic attractors of an infinite-dimensional
 * dynamical system, Physica D 4 (1982) 366-393; G. Benettin, L. Galgani,
 * A. Giorgilli, J.-M. Strelcyn, Meccanica 15 (1980) 9-20 (the renormalised
 * tangent-vector algorithm).
 */
#ifndef DDE_TANGENT_H
#define DDE_TANGENT_H

#include "dde_solver.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DDE_ERR_TANGENT (-11) /* tangent vectors became linearly dependent */

typedef struct {
    long count;       /* renormalisations recorded */
    double *t;        /* count times */
    double *logn;     /* count*m log-norms, logn[r*m + j] */
} dde_lyap_record;

/* Integrate the model with m tangent vectors on [t0, t1] and record the
 * renormalisations into rec (zero-initialised; free with
 * dde_lyap_record_free).  hist is the model's history (n states); the
 * tangent vectors start from m linearly independent functions (unit vectors
 * times cos(k pi (t0 - s)/tau_max)).  opt->atol has n*(1 + m) entries
 * (state, then each tangent block).  res receives the integration status
 * and counts (and the final augmented state).  Returns res->status;
 * DDE_ERR_TANGENT when a Gram-Schmidt norm vanishes (m larger than the
 * dimension the history resolves). */
int dde_lyapunov(const dde_model *model, const double *p, double t0,
                 double t1, const dde_history_spec *hist,
                 const dde_options *opt, int m, double interval,
                 dde_result *res, dde_lyap_record *rec);

void dde_lyap_record_free(dde_lyap_record *rec);

#ifdef __cplusplus
}
#endif

#endif /* DDE_TANGENT_H */
