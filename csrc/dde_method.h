/*
 * dde_method.h -- internal plug-in interface for one-step methods.
 *
 * A method only advances one step [t, t+h] and writes the continuous
 * extension of that step in the shared monomial piece form (dde_solver.h).
 * Everything else -- history, delayed lookups, step-size control,
 * breakpoints, output -- lives in dde_solver.c and is shared by all methods.
 *
 * Delayed arguments: dde_solve caps h at the smallest delay, so for every
 * stage time t + c*h (0 <= c <= 1) the delayed times t + c*h - tau_k lie in
 * already accepted history; a method evaluates them explicitly through
 * dde_stepper_rhs / dde_stepper_delayed (Bellen & Zennaro, Numerical Methods
 * for DDEs, Sec. 4.1: continuous extensions + constrained step size).
 *
 * This header is internal; the glue only uses dde_solver.h.
 */
#ifndef DDE_METHOD_H
#define DDE_METHOD_H

#include <stddef.h>
#include "dde_history.h"
#include "dde_solver.h"

/* An augmented system integrated in place of the model's own (e.g. the
 * variational equations beside the solution, dde_tangent.c): n states, the
 * same delays; its kernels get their context.  on_accept (may be NULL) runs
 * after every accepted step and may change the state y, its derivative f and
 * the pieces of the history linearly (renormalisation); it returns 0 or a
 * status < 0 with a message in msg, which ends the solve. */
typedef struct dde_augment {
    int n;
    void *ctx;
    int (*rhs)(void *ctx, double t, const double *u, const double *ud,
               double *out);
    int (*jac_u)(void *ctx, double t, const double *u, const double *ud,
                 double *out);
    int (*jac_ud)(void *ctx, double t, const double *u, const double *ud,
                  double *out);
    int (*on_accept)(void *ctx, dde_history *hist, double t, double *y,
                     double *f, char *msg, size_t msglen);
} dde_augment;

/* dde_solve on the augmented system aug (NULL: the model itself); the
 * model still gives the delays, the autonomy flag and the kernel checks.
 * opt->atol and the history have aug->n entries. */
int dde_solve_augmented(const dde_model *model, const dde_augment *aug,
                        const double *p, double t0, double t1,
                        const dde_history_spec *hist, const dde_options *opt,
                        dde_result *res);

/* Per-solve context handed to a method's step function.  Owned by
 * dde_solve; all buffers are allocated once per solve. */
typedef struct dde_stepper {
    const dde_model *model;
    const dde_augment *aug;    /* NULL: integrate the model itself */
    const double *p;
    int n, nd;
    const double *tau;         /* nd delays, tau_k = p[delay_index[k]] */
    dde_history *hist;
    long *cursor;              /* nd history cursors, one per delay */
    double *ud;                /* nd*n: delayed states of the last lookup */
    double *dud;               /* nd*n: their t-derivatives (when asked for) */
    double *work;              /* method->work_doubles(n, nd) doubles */
    int *iwork;                /* 2n ints (pivots) */
    long nfev, njev, nlu;
    /* set by the solver before each attempt: 1 when the attempt is a retry
     * at the same (t, y) as the previous one (the method may reuse what
     * depends only on (t, y): the Jacobian, f_t) */
    int retry;
    /* 1 when df/dud vanishes identically (e.g. zero feedback gain): the
     * delayed states are not looked up (s->ud keeps the values at t0) */
    int no_delay;
    /* filled when a kernel fails, for the status message */
    const char *fail_kernel;   /* "rhs", "jac_u", "jac_ud" */
    int fail_code;
    double fail_t;
} dde_stepper;

/* Delayed states u(t - tau_k) into s->ud and, when want_deriv, u'(t - tau_k)
 * into s->dud.  Returns 0 or DDE_ERR_HISTORY. */
int dde_stepper_delayed(dde_stepper *s, double t, int want_deriv);

/* 1 when every delayed term of the model vanishes identically at these
 * parameters (the model's delay_gate, derived symbolically at build time:
 * e.g. a feedback gain equal to 0): the delayed lookups and jac_ud can be
 * skipped without changing a digit.  0 when anything is unknown. */
int dde_delays_off(const dde_model *m, const double *p);

/* out = f(t, u, u(t - tau_1), ...) with the delayed states looked up at t.
 * Counts one nfev.  Returns 0, DDE_ERR_HISTORY or DDE_ERR_KERNEL. */
int dde_stepper_rhs(dde_stepper *s, double t, const double *u, double *out);

/* Same, but with the delayed states already in s->ud (no lookup). */
int dde_stepper_rhs_ud(dde_stepper *s, double t, const double *u, double *out);

/* J[n*n] = df/du and Jd[nd*n*n] = df/dud at (t, u, s->ud) (the delayed
 * states must have been looked up at t).  Each counts one njev (jac_ud is
 * not counted separately).  Return 0 or DDE_ERR_KERNEL. */
int dde_stepper_jac_u(dde_stepper *s, double t, const double *u, double *J);
int dde_stepper_jac_ud(dde_stepper *s, double t, const double *u, double *Jd);

/* One step from (t, y) with size h.
 *   f0   f(t, y), always supplied (the FSAL value for FSAL methods)
 *   ynew solution at t + h
 *   fnew f(t + h, ynew), written only by FSAL methods (the solver evaluates
 *        it otherwise, after acceptance)
 *   err  embedded local error estimate (same units as y)
 *   coef DDE_NCOEF*n monomial coefficients of the continuous extension on
 *        [t, t+h] (unused high-degree coefficients set to zero)
 * Returns 0; DDE_ERR_LINSOLVE when the iteration matrix is singular (the
 * solver retries with a smaller h); DDE_ERR_KERNEL / DDE_ERR_HISTORY are
 * fatal.  Non-finite results are not an error here: the solver rejects the
 * step.  Must not allocate. */
typedef int (*dde_step_fn)(dde_stepper *ctx, double t, double h,
                           const double *y, const double *f0, double *ynew,
                           double *fnew, double *err, double *coef);

typedef struct dde_method {
    const char *name;
    int order;                 /* order of the propagated solution */
    int err_order;             /* order of the embedded solution; the step
                                  control exponent is 1/(min(order,
                                  err_order) + 1) */
    int dense_order;           /* order of the continuous extension; the
                                  default disc_order is `order` */
    size_t (*work_doubles)(int n, int nd);
    dde_step_fn step;
    int fsal;                  /* step writes fnew = f(t+h, ynew) */
    int needs_jacobian;        /* model->jac_u (and jac_ud if nd > 0) */
    /* Optional check of an attempt that passed the error test, before it is
     * accepted: 0 accept, 1 reject (the solver halves h), < 0 a fatal status.
     * NULL: every such attempt is accepted. */
    int (*accept)(dde_stepper *ctx, double t, double h, double tnew, const double *ynew);
} dde_method;

extern const dde_method dde_method_dopri5;
extern const dde_method dde_method_rodas4;

#endif /* DDE_METHOD_H */
