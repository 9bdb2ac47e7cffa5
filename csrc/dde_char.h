/*
 * dde_char.h -- the characteristic function of a model at its equilibrium,
 * evaluated in complex arithmetic from the emitted coefficient kernels:
 *
 *   D(lam; p) = sum_m c_m(lam; p) exp(-lam sum_k m_k tau_k)
 *
 * with dD/dlam and dD/dp_l (including the delays' own dependence).
 * Caller-owned work memory, no allocation, no global state.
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

#ifdef __cplusplus
}
#endif

#endif /* DDE_CHAR_H */
