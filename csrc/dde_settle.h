/*
 * dde_settle.h -- one point of a continuation by simulation: integrate a
 * transient, then window after window until the peak-to-peak amplitude of
 * one state converges (codegen/simulate/settle.py is the Python reference
 * with the same arithmetic).
 *
 * Every integration is a dde_solve call on [0, length] with dense output;
 * the next one starts from the last max-delay time units of its dense
 * solution, sampled every dt_hist with exact derivatives and shifted to end
 * at t = 0 (a constant y_final without delays).  No Python, no global state:
 * safe to run on many threads at once.
 */
#ifndef DDE_SETTLE_H
#define DDE_SETTLE_H

#include "dde_solver.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double t_settle;   /* >= 0: transient before the first window */
    double window;     /* > 0: window length */
    double t_max;      /* >= t_settle + 2 window: cap on the time integrated */
    double tol;        /* > 0: relative change of the amplitude that counts as converged */
    double amp_tol;    /* > 0: amplitude below which the motion is an equilibrium */
    double dt_eval;    /* > 0: sample spacing over a window */
    double dt_hist;    /* > 0: sample spacing of the history handed on */
    int measure;       /* index of the measured state */
} dde_settle_options;

typedef struct {
    int status;                  /* of the last dde_solve (DDE_OK when converged or capped) */
    char message[256];
    int capped;                  /* 1: t_max reached before convergence */
    double t_used;               /* time integrated */
    long nsolve, nfev, njev, nlu, nsteps, nreject;
    int n;
    long nwin;                   /* samples of the last window (0 after a failure) */
    double *tw, *xw, *dxw;       /* nwin: times in [0, window], the measured state, its derivative */
    long nhist;                  /* history handed on: 1 sample (no delays) or nhist >= 2 */
    double *th;                  /* nhist times ending at 0 */
    double *uh, *duh;            /* nhist*n values and derivatives, uh[k*n + i] */
} dde_settle_result;

/* Sample count of an evenly spaced grid on [t0, t1] with spacing <= dt (as
 * codegen.simulate.measures.window_times); 0 when the count does not fit. */
long dde_grid_count(double t0, double t1, double dt);

/* Point k of that grid, as numpy.linspace computes it. */
double dde_grid_point(double t0, double t1, long count, long k);

/* Returns res->status; DDE_ERR_BAD_INPUT for invalid options, DDE_ERR_MEMORY
 * when out of memory.  res must be zero-initialised; free with
 * dde_settle_result_free.  opt->dense is forced on. */
int dde_settle(const dde_model *model, const double *p, const dde_history_spec *hist,
               const dde_options *opt, const dde_settle_options *so, dde_settle_result *res);

void dde_settle_result_free(dde_settle_result *res);

#ifdef __cplusplus
}
#endif

#endif /* DDE_SETTLE_H */
