/*
 * dde_settle.c -- one point of a continuation by simulation (see dde_settle.h).
 * The arithmetic follows codegen/simulate/settle.py step for step (grids as
 * numpy.linspace, peak-to-peak, the convergence and cap tests), so the
 * compiled point and its Python reference give the same numbers.
 */
#include "dde_settle.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dde_dense.h"

long dde_grid_count(double t0, double t1, double dt)
{
    double q = ceil((t1 - t0) / dt - 1e-9);
    if (!(q < 1e15))
        return 0;
    long c = (long)q + 1;
    return c < 2 ? 2 : c;
}

double dde_grid_point(double t0, double t1, long count, long k)
{
    if (k == count - 1)
        return t1;
    return (double)k * ((t1 - t0) / (double)(count - 1)) + t0;
}

void dde_settle_result_free(dde_settle_result *res)
{
    free(res->tw); free(res->xw); free(res->dxw);
    free(res->th); free(res->uh); free(res->duh);
    res->tw = res->xw = res->dxw = res->th = res->uh = res->duh = NULL;
    res->nwin = res->nhist = 0;
}

static int fail(dde_settle_result *res, int status, const char *msg)
{
    res->status = status;
    snprintf(res->message, sizeof res->message, "%s", msg);
    return status;
}

/* The work of one point: buffers sized once, reused by every window. */
typedef struct {
    int n;
    long nh;                 /* history samples (0 without delays) */
    double *hy, *hdy;        /* n*nh, state-major, from dde_dense_eval */
    double *ts;              /* nh evaluation times of the history */
    double *y, *dy;          /* n*nwin */
} work;

/* The history handed on from a dense solution of [0, length]. */
static int hand_on(dde_settle_result *res, work *w, const dde_result *r, double length, double tau,
                   dde_history_spec *next)
{
    const int n = w->n;
    memset(next, 0, sizeof *next);
    if (w->nh == 0) {
        memcpy(res->uh, r->y_final, (size_t)n * sizeof(double));
        memset(res->duh, 0, (size_t)n * sizeof(double));
        res->th[0] = 0.0;
        next->kind = DDE_HIST_CONSTANT;
        next->u0 = res->uh;
        return 0;
    }
    for (long k = 0; k < w->nh; ++k)
        res->th[k] = dde_grid_point(-tau, 0.0, w->nh, k);
    double *ts = w->ts;
    for (long k = 0; k < w->nh; ++k)
        ts[k] = res->th[k] + length;
    if (dde_dense_eval(n, DDE_NCOEF, r->npieces, r->piece_t, r->piece_h, r->piece_c, w->nh, ts,
                       w->hy, w->hdy) != 0)
        return -1;
    for (long k = 0; k < w->nh; ++k)
        for (int i = 0; i < n; ++i) {
            res->uh[k * n + i] = w->hy[(size_t)i * w->nh + k];
            res->duh[k * n + i] = w->hdy[(size_t)i * w->nh + k];
        }
    next->kind = DDE_HIST_SAMPLES;
    next->nsamples = (int)w->nh;
    next->ts = res->th;
    next->us = res->uh;
    next->dus = res->duh;
    return 0;
}

int dde_settle(const dde_model *model, const double *p, const dde_history_spec *hist,
               const dde_options *opt, const dde_settle_options *so, dde_settle_result *res)
{
    memset(res, 0, sizeof *res);
    if (model == NULL || (p == NULL && model->np > 0) || hist == NULL || opt == NULL || so == NULL)
        return fail(res, DDE_ERR_BAD_INPUT, "null argument");
    const int n = model->n;
    res->n = n;
    if (!(so->t_settle >= 0 && isfinite(so->t_settle)) || !(so->window > 0 && isfinite(so->window))
        || !(so->t_max >= so->t_settle + 2 * so->window) || !isfinite(so->t_max)
        || !(so->tol > 0) || !(so->amp_tol > 0) || !(so->dt_eval > 0) || !(so->dt_hist > 0)
        || so->measure < 0 || so->measure >= n)
        return fail(res, DDE_ERR_BAD_INPUT, "invalid settle options");
    double tau = 0.0;
    for (int k = 0; k < model->nd; ++k)
        if (p[model->delay_index[k]] > tau)
            tau = p[model->delay_index[k]];
    const long nwin = dde_grid_count(0.0, so->window, so->dt_eval);
    const long nh = tau > 0 ? dde_grid_count(-tau, 0.0, so->dt_hist) : 0;
    if (nwin == 0 || (tau > 0 && (nh == 0 || nh > 0x7fffffffL / (n > 0 ? n : 1))))
        return fail(res, DDE_ERR_BAD_INPUT, "too many samples per window or per history");
    const long nkeep = nh > 0 ? nh : 1;
    work w = {n, nh, NULL, NULL, NULL, NULL, NULL};
    w.ts = malloc((size_t)nkeep * sizeof(double));
    w.hy = malloc((size_t)n * (size_t)nkeep * sizeof(double));
    w.hdy = malloc((size_t)n * (size_t)nkeep * sizeof(double));
    w.y = malloc((size_t)n * (size_t)nwin * sizeof(double));
    w.dy = malloc((size_t)n * (size_t)nwin * sizeof(double));
    res->tw = malloc((size_t)nwin * sizeof(double));
    res->xw = malloc((size_t)nwin * sizeof(double));
    res->dxw = malloc((size_t)nwin * sizeof(double));
    res->th = malloc((size_t)nkeep * sizeof(double));
    res->uh = malloc((size_t)nkeep * (size_t)n * sizeof(double));
    res->duh = malloc((size_t)nkeep * (size_t)n * sizeof(double));
    int status = DDE_OK;
    if (!w.ts || !w.hy || !w.hdy || !w.y || !w.dy || !res->tw || !res->xw || !res->dxw || !res->th
        || !res->uh || !res->duh) {
        status = fail(res, DDE_ERR_MEMORY, "out of memory");
        goto done;
    }
    for (long k = 0; k < nwin; ++k)
        res->tw[k] = dde_grid_point(0.0, so->window, nwin, k);

    dde_options o = *opt;
    o.dense = 1;
    dde_history_spec cur = *hist;
    double prev = NAN;
    int have_prev = 0, first = 1;
    for (;;) {
        const double length = first && so->t_settle > 0 ? so->t_settle : so->window;
        const int settling = first && so->t_settle > 0;
        first = 0;
        dde_result r;
        memset(&r, 0, sizeof r);
        int st = dde_solve(model, p, 0.0, length, &cur, &o, &r);
        res->t_used += length;
        res->nsolve++;
        res->nfev += r.nfev; res->njev += r.njev; res->nlu += r.nlu;
        res->nsteps += r.nsteps; res->nreject += r.nreject;
        if (st != DDE_OK || r.npieces == 0) {
            res->status = st != DDE_OK ? st : DDE_ERR_BAD_INPUT;
            snprintf(res->message, sizeof res->message, "%s", r.message);
            dde_result_free(&r);
            status = res->status;
            res->nwin = res->nhist = 0;
            goto done;
        }
        double a = 0.0;
        if (!settling) {
            if (dde_dense_eval(n, DDE_NCOEF, r.npieces, r.piece_t, r.piece_h, r.piece_c, nwin, res->tw,
                               w.y, w.dy) != 0) {
                dde_result_free(&r);
                status = fail(res, DDE_ERR_BAD_INPUT, "invalid dense solution");
                goto done;
            }
            const double *x = w.y + (size_t)so->measure * nwin;
            double lo = x[0], hi = x[0];
            for (long k = 1; k < nwin; ++k) {
                if (x[k] < lo) lo = x[k];
                if (x[k] > hi) hi = x[k];
            }
            a = hi - lo;
        }
        dde_history_spec next;
        int hrc = hand_on(res, &w, &r, length, tau, &next);
        dde_result_free(&r);
        if (hrc != 0) {
            status = fail(res, DDE_ERR_BAD_INPUT, "invalid dense solution");
            goto done;
        }
        cur = next;
        if (settling)
            continue;
        const double big = a > prev ? a : prev;
        const int converged = have_prev && (big <= so->amp_tol || fabs(a - prev) <= so->tol * big);
        const int capped = !converged && res->t_used + so->window > so->t_max * (1 + 1e-12);
        if (converged || capped) {
            res->capped = capped;
            memcpy(res->xw, w.y + (size_t)so->measure * nwin, (size_t)nwin * sizeof(double));
            memcpy(res->dxw, w.dy + (size_t)so->measure * nwin, (size_t)nwin * sizeof(double));
            res->nwin = nwin;
            res->nhist = nkeep;
            res->status = DDE_OK;
            snprintf(res->message, sizeof res->message, "%s", capped ? "capped at t_max" : "converged");
            break;
        }
        prev = a;
        have_prev = 1;
    }
done:
    free(w.ts); free(w.hy); free(w.hdy); free(w.y); free(w.dy);
    if (status != DDE_OK) {
        res->nwin = res->nhist = 0;
    }
    return status;
}
