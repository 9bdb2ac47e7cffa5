/*
 * dde_chart.h -- stability charts of a one-delay equilibrium in one call:
 * Hopf points along lines (crossing-polynomial brackets), seeding and
 * deduplication of Hopf curves, their continuation, and exact region labels
 * (unstable-root counts) on a grid.
 *
 * The model's characteristic function must have the form
 * D(lam) = P(lam) + Q(lam) exp(-lam T) (char_nterms 1 or 2, powers 0 and 1).
 * Caller-owned buffers (sizes from the *_work_size functions), no
 * allocation, no global state; int status returns (0 ok, < 0 failure) with a
 * message.
 */
#ifndef DDE_CHART_H
#define DDE_CHART_H

#include <complex.h>
#include <stddef.h>

#include "dde_hopf.h"
#include "dde_kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DDE_CHART_MAXDEG 32          /* largest characteristic degree handled */
#define DDE_CHART_MSGLEN 320         /* bytes per curve message */
#define DDE_CHART_ERR_FORM (-40)     /* D is not P + Q exp(-lam T) (or degree too high) */
#define DDE_CHART_ERR_FULL (-41)     /* an output or seed buffer is full: call again with more room */
#define DDE_CHART_ERR_ROOTS (-42)    /* polynomial roots did not converge */
#define DDE_CHART_NEED_REF (-43)     /* a reference count is needed and cannot be computed here */

/* Real roots of sum a[j] x^j (ascending, degree deg), sorted ascending.
 * Returns their number (>= 0) or < 0.  Simple roots are bracketed between
 * consecutive critical points (found recursively) and bisected to the last
 * bit. */
int dde_poly_real_roots(int deg, const double *a, double *roots);

/* All deg complex roots of sum a[j] x^j (a[deg] != 0) by the Aberth-Ehrlich
 * iteration with Newton polishing.  Returns 0 or DDE_CHART_ERR_ROOTS. */
int dde_poly_roots(int deg, const double *a, double complex *roots);

/* Coefficients of P and Q (ascending in lam, deg+1 each) at p.  Returns 0,
 * DDE_CHART_ERR_FORM, or DDE_CHAR_ERR_* when a kernel fails. */
int dde_chart_pq(const dde_model *m, const double *p, double *P, double *Q, int *deg);

/* Number of roots with Re lam > 0 when Q vanishes identically at p (no
 * delayed term, e.g. zero gain): *count >= 0 and returns 1.  Returns 0 (and
 * *count = -1) when Q does not vanish, < 0 on failure. */
int dde_chart_ode_count(const dde_model *m, const double *p, int *count);

/* doubles of work for dde_hopf_line with a given grid and found capacity */
size_t dde_hopf_line_work_size(const dde_model *m, int grid, long cap);

/* All Hopf points as p[ivary] runs over [lo, hi] (the method of
 * codegen.analysis hopf_points): crossing-polynomial branches w_i(q) on a
 * grid of `grid` points, intervals bisected (up to 12 times) until every
 * branch's phase changes by less than pi/4, phase zeros interpolated, then
 * Newton (tol, 60 iterations) and deduplication.  Writes up to cap points,
 * sorted by (value, omega): value, omega, re_dlam (Re dlam/dq).
 * Returns 0, DDE_CHART_ERR_FULL, or another < 0 status. */
int dde_hopf_line(const dde_model *m, const double *p, int ivary, double lo, double hi,
                  int grid, double tol, long cap, double *value, double *omega,
                  double *re_dlam, long *npts, double *work, char *msg, size_t msglen);

typedef struct {
    dde_cont_options cont;       /* plane, box, steps and corrector */
    int lines;                   /* seed lines per direction, box edges included (>= 2) */
    int grid;                    /* grid points per seed line (>= 8) */
    double seed_tol;             /* Newton tolerance of the seeds */
    double dedup;                /* a seed within this scaled distance of a curve is skipped */
    long maxpts;                 /* points per half curve */
    long seed_cap;               /* seeds per line */
} dde_chart_options;

size_t dde_hopf_chart_work_size(const dde_model *m, const dde_chart_options *o);

/* Every Hopf curve in the box: seeds on o->lines lines of each direction,
 * each seed not within o->dedup (box-scaled) of a traced curve continued
 * both ways (one way when the curve closes).  Curve c has the points
 * [start[c], start[c+1]) of omega/x/y (capacity cap), half-curve statuses
 * status[2c] (backward), status[2c+1] (forward; DDE_HOPF_* codes, backward
 * is -100 when not run) and a message msgs + c*DDE_CHART_MSGLEN.
 * Returns 0, DDE_CHART_ERR_FULL (more room needed), or < 0. */
int dde_hopf_chart(const dde_model *m, const double *p, const dde_chart_options *o,
                   long cap, double *omega, double *x, double *y, int maxcurves,
                   long *start, int *status, char *msgs, int *ncurves,
                   double *work, char *msg, size_t msglen);

size_t dde_chart_label_work_size(const dde_model *m);

/* Region labels: counts[j*nx + i] = number of roots with Re lam > 0 at
 * (gx[i], gy[j]).  Along the left column x = gx[0] the Hopf points in y
 * (dde_hopf_line, grid 400) split the rows into regions; each region's
 * reference count is computed once (exactly, when there is no delayed term
 * there), or else propagated by +-2 across the Hopf point below it from
 * the region below; ref0 (>= 0) is the count at (gx[0], gy[0]) when known,
 * -1 otherwise.  Each row is then updated by +-2 where it crosses a curve
 * (crossing polished by Newton onto the row, direction the sign of
 * Re dlam/dx).  Returns 0, DDE_CHART_NEED_REF (ref0 needed), or < 0. */
int dde_chart_label(const dde_model *m, const double *p, int ix, int iy, const double *cx,
                    const double *cy, const double *cw, const long *start, int ncurves,
                    const double *gx, int nx, const double *gy, int ny, int ref0,
                    double *counts, double *work, char *msg, size_t msglen);

#ifdef __cplusplus
}
#endif

#endif /* DDE_CHART_H */
