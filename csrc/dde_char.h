/*
 * dde_char.h -- the characteristic function of a model at its equilibrium,
 * evaluated in complex arithmetic from the emitted coefficient kernels:
 *
 *   D(lam; p) = sum_m c_m(lam; p) exp(-lam sum_k m_k tau_k)
 *
 * with dD/dlam and dD/dp_l (including the delays' own dependence); and the
 * equilibrium by Newton for models without a closed form.  Caller-owned work
 * memory, no allocation; the only state is the equilibrium Newton's
 * thread-local fallback start.
 */
#ifndef DDE_CHAR_H
#define DDE_CHAR_H

#include <complex.h>
#include <stddef.h>

#include "dde_kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DDE_CHAR_ERR_NONE (-20)    /* the model has no characteristic kernels */
#define DDE_CHAR_ERR_KERNEL (-21)  /* a coefficient kernel failed / non-finite */

/* Number of doubles of work memory dde_char_eval needs. */
size_t dde_char_work_size(const dde_model *m);

/* D(lam), and when non-NULL dD/dlam and dD/dp[np].  Returns 0 or < 0. */
int dde_char_eval(const dde_model *m, const double *p, double complex lam,
                  double complex *D, double complex *dD_dlam,
                  double complex *dD_dp, double *work);

/* The equilibrium f(u, u, ..., u; p) = 0 by Newton on the rhs kernel with the
 * Jacobian jac_u + sum_k jac_ud_k, started from guess[n] (zeros if NULL),
 * with step halving when the residual does not decrease; when that fails, from
 * the last equilibrium this thread converged to for the same model (a
 * continuation along the parameter path of an analysis), then from
 * guess + c (1 + |guess|), c = 1, -1, 4, -4, 16, -16.  u[n] receives the
 * solution.  Returns 0, or DDE_EQ_ERR_NOCONV / DDE_EQ_ERR_KERNEL. */
#define DDE_EQ_ERR_NOCONV (-22)
#define DDE_EQ_ERR_KERNEL (-23)
int dde_equilibrium_newton(const dde_model *m, const double *p, const double *guess,
                           double *u);

/* d u* / d p at an equilibrium u: solves J dudp = -f_p (J = jac_u + sum_k jac_ud_k,
 * f_p = jac_p), dudp[n*np] row-major.  Returns 0 or < 0 (singular J: a fold). */
int dde_equilibrium_dp(const dde_model *m, const double *p, const double *u, double *dudp);

#ifdef __cplusplus
}
#endif

#endif /* DDE_CHAR_H */
