/*
 * dde_hopf.h -- Hopf points and Hopf curves of a model's equilibrium.
 *
 * A Hopf point is a root lam = i*omega (omega > 0) of the characteristic
 * function D(lam; p).  Newton solves (Re D, Im D)(i omega; p) = 0 for omega
 * and one parameter; pseudo-arclength continuation follows the curve of
 * such points in a plane of two parameters.
 * Caller-owned buffers, no global state; every function returns an int
 * status (0 ok, > 0 informative end, < 0 failure) and fills a message.
 */
#ifndef DDE_HOPF_H
#define DDE_HOPF_H

#include <stddef.h>

#include "dde_kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DDE_HOPF_LEFT_BOX 0      /* the curve left the box (normal end) */
#define DDE_HOPF_CLOSED 1        /* the curve closed on itself */
#define DDE_HOPF_OMEGA_ZERO 2    /* omega reached 0: a real root, no longer Hopf */
#define DDE_HOPF_MAXPTS 3        /* the output buffer is full */
#define DDE_HOPF_ERR_NOCONV (-30)  /* Newton / corrector did not converge */
#define DDE_HOPF_ERR_EVAL (-31)    /* D could not be evaluated (non-finite, no kernels) */
#define DDE_HOPF_ERR_INPUT (-32)   /* invalid argument */
#define DDE_HOPF_INTERRUPTED (-33) /* the interrupt callback asked to stop */

/* doubles of work memory for both functions */
size_t dde_hopf_work_size(const dde_model *m);

/* Newton on (Re D, Im D)(i omega; p) = 0 for (omega, p[ivary]).  p is
 * updated in place.  Converged when the scaled step is below tol.  */
int dde_hopf_newton(const dde_model *m, double *p, int ivary, double *omega,
                    double tol, int maxit, int *iters, double *work,
                    char *msg, size_t msglen);

typedef struct {
    int ix, iy;                   /* parameter indices of the plane */
    double xlo, xhi, ylo, yhi;    /* the box */
    double h0, hmin, hmax;        /* arclength steps, box scaled to [0,1]^2 */
    double tol;                   /* corrector tolerance (scaled units) */
    int maxit;                    /* corrector iterations */
    int (*interrupt)(void *ctx);  /* optional: polled every step, non-zero stops */
    void *interrupt_ctx;
} dde_cont_options;

/* Continue the Hopf curve through (omega0, p[ix], p[iy]) in direction dir
 * (+1/-1, along the initial tangent's orientation).  Writes up to maxpts
 * points (the start first) into omega/x/y, the count into *npts. */
int dde_hopf_continue(const dde_model *m, const double *p, const dde_cont_options *o,
                      double omega0, int dir, long maxpts, double *omega_out,
                      double *x_out, double *y_out, long *npts, double *work,
                      char *msg, size_t msglen);

#ifdef __cplusplus
}
#endif

#endif /* DDE_HOPF_H */
