/*
 * dde_solver.h -- integration core for systems of DDEs with constant delays.
 *
 *   u'(t) = f(t, u(t), u(t - tau_1), ..., u(t - tau_nd); p),  t in [t0, t1]
 *   u(t)  = phi(t) for t <= t0
 *
 * Plain structs passed explicitly, no global mutable state: concurrent calls
 * on different result structs are safe.  Every function returns an int status:
 * 0 ok, > 0 informative, < 0 failure.  On failure the partial solution up to
 * the last accepted step is kept in the result.
 *
 * The solution is stored as pieces, one per accepted step:
 *   u(ta + theta*h) = sum_{j=0}^{DDE_NCOEF-1} c[j*n + i] * theta^j,  theta in [0, 1]
 * Every method (and the initial history) writes its continuous extension in
 * this monomial form, so history, delayed lookup and dense output are shared.
 */
#ifndef DDE_SOLVER_H
#define DDE_SOLVER_H

#include <stddef.h>
#include "dde_kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DDE_NCOEF 6 /* polynomial degree <= 5 per piece */

/* status codes */
#define DDE_OK 0
#define DDE_ERR_MAX_STEPS (-1)      /* too much work: max_steps reached */
#define DDE_ERR_STEP_UNDERFLOW (-2) /* step size became too small */
#define DDE_ERR_NONFINITE (-3)      /* non-finite state or derivative */
#define DDE_ERR_KERNEL (-4)         /* a model kernel returned non-zero */
#define DDE_ERR_MEMORY (-5)         /* allocation failed */
#define DDE_ERR_HISTORY (-6)        /* history callback failed / not covered */
#define DDE_ERR_BAD_INPUT (-7)      /* invalid argument reached the core */
#define DDE_ERR_LINSOLVE (-8)       /* singular iteration matrix (implicit) */
#define DDE_ERR_INTERRUPTED (-9)    /* opt->interrupt asked to stop */
#define DDE_ERR_OUTPUT_FULL (-10)   /* stored output reached opt->max_output_bytes */

/* Polled by long loops every DDE_POLL_EVERY attempts; non-zero stops the
 * loop with DDE_ERR_INTERRUPTED (the caller decides what it means, e.g. a
 * pending signal).  NULL: never polled. */
typedef int (*dde_interrupt_fn)(void *ctx);
#define DDE_POLL_EVERY 64

/* initial history kinds */
#define DDE_HIST_CONSTANT 0
#define DDE_HIST_SAMPLES 1
#define DDE_HIST_CALLBACK 2

/* Fills u_out[n] with phi(t); returns 0 on success. */
typedef int (*dde_history_fn)(void *ctx, double t, double *u_out);

typedef struct {
    int kind;
    const double *u0;            /* CONSTANT: n values */
    int nsamples;                /* SAMPLES: >= 2, ts strictly increasing, */
    const double *ts;            /*   ts[nsamples-1] == t0                   */
    const double *us;            /*   nsamples*n values                      */
    const double *dus;           /*   nsamples*n derivatives (cubic Hermite) */
    dde_history_fn fn;           /* CALLBACK */
    void *ctx;
} dde_history_spec;

typedef struct {
    double rtol;                 /* > 0 */
    const double *atol;          /* n values, > 0 */
    double first_step;           /* 0: automatic */
    double max_step;             /* > 0, may be +inf */
    long max_steps;              /* > 0 */
    int method;                  /* index into the method table */
    int dense;                   /* 1: keep every piece for dense output */
    int disc_order;              /* track t0 + sum m_k tau_k for sum m_k <= disc_order;
                                    < 0: use the method's order */
    long n_eval;                 /* 0: output at every accepted step */
    const double *t_eval;        /* n_eval increasing values in [t0, t1] */
    int reference;               /* 1: the reference path (every attempt re-evaluates the
                                    Jacobian; delayed states looked up even when df/dud
                                    vanishes identically); 0: the default, same results */
    dde_interrupt_fn interrupt;  /* optional, see DDE_POLL_EVERY */
    void *interrupt_ctx;
    double max_output_bytes;     /* > 0: cap on stored output (samples + dense
                                    pieces), DDE_ERR_OUTPUT_FULL when reached;
                                    0: no cap */
} dde_options;

typedef struct {
    int status;
    char message[256];
    long nfev, njev, nlu, nsteps, nreject;
    int n;
    /* output samples (owned, free with dde_result_free) */
    long nout;
    double *tout;                /* nout */
    double *yout;                /* nout*n, yout[k*n + i] */
    /* dense output, when options.dense: npieces pieces */
    long npieces;
    double *piece_t;             /* npieces start times */
    double *piece_h;             /* npieces step sizes */
    double *piece_c;             /* npieces*DDE_NCOEF*n coefficients */
    /* end of the integration (t1 on success, last accepted time otherwise) */
    double t_final;
    double *y_final;             /* n */
    long hist_peak;              /* largest number of pieces held in the history */
} dde_result;

/* Methods ----------------------------------------------------------------- */
int dde_method_count(void);
const char *dde_method_name(int method);
int dde_method_lookup(const char *name);  /* index, or -1 */
int dde_method_order(int method);

/* Integrate.  res must be zero-initialised or freshly freed.  Returns
 * res->status.  Does not touch Python; safe to call without the GIL (the
 * history callback, if any, is responsible for its own locking). */
int dde_solve(const dde_model *model, const double *p, double t0, double t1,
              const dde_history_spec *hist, const dde_options *opt,
              dde_result *res);

void dde_result_free(dde_result *res);

#ifdef __cplusplus
}
#endif

#endif /* DDE_SOLVER_H */
