/*
 * dde_history.h -- the solution history u(t), t <= t_current, of a DDE run.
 *
 * Two parts:
 *   - the initial history phi(t), t <= t0, given by kind (constant, cubic
 *     Hermite samples, or a callback), and
 *   - a ring of accepted solution pieces {ta, h, coef[DDE_NCOEF*n]} in the
 *     monomial form of dde_solver.h.  The ring grows by realloc when full and
 *     is pruned of pieces that end before t_current - max_delay, so its size
 *     is bounded by (max_delay / typical step) whatever the end time.
 *
 * SAMPLES: each interval becomes a cubic Hermite piece; when hist->dus is
 * NULL the sample derivatives are taken from the parabola through each
 * sample and its neighbours.  CALLBACK: u'(t) by a central difference
 * (one-sided next to t0, so phi is never asked for beyond t0).
 *
 * Lookups are right-continuous: at a piece boundary the later piece is used
 * (this matters for derivatives at breakpoints).  Pieces are addressed by a
 * sequence number that never changes (physical slot = seq & (cap-1)), so a
 * caller may keep one cursor per delay and most lookups cost O(1); a miss
 * falls back to binary search.
 *
 * Reference for the DDE side: A. Bellen & M. Zennaro, Numerical Methods for
 * Delay Differential Equations, Oxford 2003 (continuous extensions as the
 * carrier of the delayed values).
 */
#ifndef DDE_HISTORY_H
#define DDE_HISTORY_H

#include <stddef.h>
#include "dde_solver.h"

typedef struct dde_history {
    int n;
    int kind;                  /* DDE_HIST_* */
    double t0;
    double max_delay;          /* pruning horizon */

    /* initial history */
    double *u0;                /* CONSTANT: copy of the n values */
    long nseg;                 /* SAMPLES: nsamples - 1 Hermite segments */
    double *seg_t;             /*   segment start times (nseg + 1 entries: ts) */
    double *seg_c;             /*   nseg * 4 * n monomial coefficients */
    dde_history_fn fn;         /* CALLBACK */
    void *fn_ctx;
    double *scratch;           /*   3*n scratch for finite differences */

    /* ring of accepted pieces */
    long cap;                  /* power of two */
    long first;                /* sequence number of the oldest live piece */
    long count;                /* live pieces */
    long peak;                 /* max count ever */
    double *ta;                /* cap */
    double *h;                 /* cap */
    double *coef;              /* cap * DDE_NCOEF * n */

    char msg[192];             /* set when a function returns an error */
} dde_history;

/* Check a history spec against n and t0 without allocating.  Returns 0 or
 * DDE_ERR_BAD_INPUT with a message naming the offending field in msg. */
int dde_history_check_spec(const dde_history_spec *spec, int n, double t0,
                           char *msg, size_t msglen);

/* Set up (spec must have passed dde_history_check_spec).  Returns 0 or
 * DDE_ERR_MEMORY.  hh must be zeroed or freed before. */
int dde_history_init(dde_history *hh, int n, double t0, double max_delay,
                     const dde_history_spec *spec);
void dde_history_free(dde_history *hh);

/* phi(t0), the initial state.  Returns 0 or DDE_ERR_HISTORY. */
int dde_history_initial_value(dde_history *hh, double *u);

/* Append the piece for [ta, ta+h].  Returns 0 or DDE_ERR_MEMORY. */
int dde_history_push(dde_history *hh, double ta, double h, const double *coef);

/* Drop pieces no lookup at t >= t_now - max_delay can need any more. */
void dde_history_prune(dde_history *hh, double t_now);

/* u(t) into u[n] and, if du != NULL, u'(t) into du[n].  cursor (may be NULL)
 * is an in/out hint: the sequence number of the piece last used.  Returns 0
 * or DDE_ERR_HISTORY (message in hh->msg). */
int dde_history_eval(dde_history *hh, double t, double *u, double *du,
                     long *cursor);

/* Evaluate a monomial piece c[DDE_NCOEF*n] at theta (and its derivative
 * w.r.t. t, dividing by h, if du != NULL). */
void dde_piece_eval(int n, const double *c, double h, double theta,
                    double *u, double *du);

#endif /* DDE_HISTORY_H */
