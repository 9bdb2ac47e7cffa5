/*
 * dde_history.c -- initial history and the pruned ring of solution pieces.
 *
 * Cubic Hermite conversion and continuous-extension bookkeeping follow
 * Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.6 and II.17, and
 * Bellen & Zennaro, Numerical Methods for DDEs, Ch. 3-4.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dde_history.h"

#define NC DDE_NCOEF

void dde_piece_eval(int n, const double *c, double h, double theta,
                    double *u, double *du)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        double v = c[(NC - 1) * n + i];
        for (j = NC - 2; j >= 0; --j)
            v = v * theta + c[j * n + i];
        u[i] = v;
    }
    if (du != NULL) {
        double hinv = 1.0 / h;
        for (i = 0; i < n; ++i) {
            double v = (NC - 1) * c[(NC - 1) * n + i];
            for (j = NC - 2; j >= 1; --j)
                v = v * theta + j * c[j * n + i];
            du[i] = v * hinv;
        }
    }
}

/* ---------------------------------------------------------------- checks */

int dde_history_check_spec(const dde_history_spec *spec, int n, double t0,
                           char *msg, size_t msglen)
{
    int i;
    long k;
    if (spec == NULL) {
        snprintf(msg, msglen, "hist is NULL");
        return DDE_ERR_BAD_INPUT;
    }
    switch (spec->kind) {
    case DDE_HIST_CONSTANT:
        if (spec->u0 == NULL) {
            snprintf(msg, msglen, "hist->u0 is NULL (constant history)");
            return DDE_ERR_BAD_INPUT;
        }
        for (i = 0; i < n; ++i)
            if (!isfinite(spec->u0[i])) {
                snprintf(msg, msglen, "hist->u0[%d] is not finite", i);
                return DDE_ERR_BAD_INPUT;
            }
        return 0;
    case DDE_HIST_SAMPLES:
        if (spec->nsamples < 2) {
            snprintf(msg, msglen, "hist->nsamples must be >= 2 (got %d)",
                     spec->nsamples);
            return DDE_ERR_BAD_INPUT;
        }
        if (spec->ts == NULL || spec->us == NULL) {
            snprintf(msg, msglen, "hist->%s is NULL (sampled history)",
                     spec->ts == NULL ? "ts" : "us");
            return DDE_ERR_BAD_INPUT;
        }
        for (k = 0; k < spec->nsamples; ++k) {
            if (!isfinite(spec->ts[k])) {
                snprintf(msg, msglen, "hist->ts[%ld] is not finite", k);
                return DDE_ERR_BAD_INPUT;
            }
            if (k > 0 && !(spec->ts[k] > spec->ts[k - 1])) {
                snprintf(msg, msglen,
                         "hist->ts must be strictly increasing (ts[%ld]=%.17g"
                         " <= ts[%ld]=%.17g)", k, spec->ts[k], k - 1,
                         spec->ts[k - 1]);
                return DDE_ERR_BAD_INPUT;
            }
            for (i = 0; i < n; ++i) {
                if (!isfinite(spec->us[k * n + i])) {
                    snprintf(msg, msglen, "hist->us[%ld] is not finite",
                             k * n + i);
                    return DDE_ERR_BAD_INPUT;
                }
                if (spec->dus != NULL && !isfinite(spec->dus[k * n + i])) {
                    snprintf(msg, msglen, "hist->dus[%ld] is not finite",
                             k * n + i);
                    return DDE_ERR_BAD_INPUT;
                }
            }
        }
        if (spec->ts[spec->nsamples - 1] != t0) {
            snprintf(msg, msglen,
                     "hist->ts: last sample %.17g must equal t0=%.17g",
                     spec->ts[spec->nsamples - 1], t0);
            return DDE_ERR_BAD_INPUT;
        }
        return 0;
    case DDE_HIST_CALLBACK:
        if (spec->fn == NULL) {
            snprintf(msg, msglen, "hist->fn is NULL (callback history)");
            return DDE_ERR_BAD_INPUT;
        }
        return 0;
    default:
        snprintf(msg, msglen, "hist->kind=%d is not a known history kind",
                 spec->kind);
        return DDE_ERR_BAD_INPUT;
    }
}

/* derivative at x of the parabola through three samples (used only when the
 * sampled history comes without derivatives) */
static double parabola_slope(double x, const double *t, const double *y)
{
    double l0 = ((x - t[1]) + (x - t[2])) / ((t[0] - t[1]) * (t[0] - t[2]));
    double l1 = ((x - t[0]) + (x - t[2])) / ((t[1] - t[0]) * (t[1] - t[2]));
    double l2 = ((x - t[0]) + (x - t[1])) / ((t[2] - t[0]) * (t[2] - t[1]));
    return l0 * y[0] + l1 * y[1] + l2 * y[2];
}

static double sample_slope(const dde_history_spec *s, int n, long k, int i)
{
    long m = s->nsamples, j0;
    double tt[3], yy[3];
    if (s->dus != NULL)
        return s->dus[k * n + i];
    if (m == 2)
        return (s->us[n + i] - s->us[i]) / (s->ts[1] - s->ts[0]);
    j0 = k - 1;
    if (j0 < 0)
        j0 = 0;
    if (j0 > m - 3)
        j0 = m - 3;
    for (int q = 0; q < 3; ++q) {
        tt[q] = s->ts[j0 + q];
        yy[q] = s->us[(j0 + q) * n + i];
    }
    return parabola_slope(s->ts[k], tt, yy);
}

/* ------------------------------------------------------------ lifecycle */

int dde_history_init(dde_history *hh, int n, double t0, double max_delay,
                     const dde_history_spec *spec)
{
    long k;
    int i;
    memset(hh, 0, sizeof(*hh));
    hh->n = n;
    hh->kind = spec->kind;
    hh->t0 = t0;
    hh->max_delay = max_delay;

    if (spec->kind == DDE_HIST_CONSTANT) {
        hh->u0 = malloc(sizeof(double) * n);
        if (hh->u0 == NULL)
            goto nomem;
        memcpy(hh->u0, spec->u0, sizeof(double) * n);
    } else if (spec->kind == DDE_HIST_SAMPLES) {
        long ns = spec->nsamples;
        hh->nseg = ns - 1;
        hh->seg_t = malloc(sizeof(double) * ns);
        hh->seg_c = malloc(sizeof(double) * 4 * n * hh->nseg);
        if (hh->seg_t == NULL || hh->seg_c == NULL)
            goto nomem;
        memcpy(hh->seg_t, spec->ts, sizeof(double) * ns);
        /* cubic Hermite on [ts_k, ts_k+1] in theta = (t - ts_k)/H:
         *   y0 + H d0 th + (3 dy - H(2 d0 + d1)) th^2 + (-2 dy + H(d0 + d1)) th^3 */
        for (k = 0; k < hh->nseg; ++k) {
            double H = spec->ts[k + 1] - spec->ts[k];
            double *c = hh->seg_c + k * 4 * n;
            for (i = 0; i < n; ++i) {
                double y0 = spec->us[k * n + i], y1 = spec->us[(k + 1) * n + i];
                double d0 = sample_slope(spec, n, k, i);
                double d1 = sample_slope(spec, n, k + 1, i);
                double dy = y1 - y0;
                c[i] = y0;
                c[n + i] = H * d0;
                c[2 * n + i] = 3.0 * dy - H * (2.0 * d0 + d1);
                c[3 * n + i] = -2.0 * dy + H * (d0 + d1);
            }
        }
    } else {
        hh->fn = spec->fn;
        hh->fn_ctx = spec->ctx;
        hh->scratch = malloc(sizeof(double) * 3 * n);
        if (hh->scratch == NULL)
            goto nomem;
    }

    hh->cap = 16;
    hh->ta = malloc(sizeof(double) * hh->cap);
    hh->h = malloc(sizeof(double) * hh->cap);
    hh->coef = malloc(sizeof(double) * hh->cap * NC * n);
    if (hh->ta == NULL || hh->h == NULL || hh->coef == NULL)
        goto nomem;
    return 0;
nomem:
    dde_history_free(hh);
    return DDE_ERR_MEMORY;
}

void dde_history_free(dde_history *hh)
{
    free(hh->u0);
    free(hh->seg_t);
    free(hh->seg_c);
    free(hh->scratch);
    free(hh->ta);
    free(hh->h);
    free(hh->coef);
    hh->u0 = hh->seg_t = hh->seg_c = hh->scratch = NULL;
    hh->ta = hh->h = hh->coef = NULL;
    hh->cap = hh->count = 0;
}

/* ------------------------------------------------------ initial history */

static int call_fn(dde_history *hh, double t, double *u)
{
    int i;
    /* pre-fill so a callback that leaves entries unset is caught below */
    for (i = 0; i < hh->n; ++i)
        u[i] = NAN;
    if (hh->fn(hh->fn_ctx, t, u) != 0) {
        snprintf(hh->msg, sizeof(hh->msg),
                 "history callback failed at t=%.6e", t);
        return DDE_ERR_HISTORY;
    }
    for (i = 0; i < hh->n; ++i)
        if (!isfinite(u[i])) {
            snprintf(hh->msg, sizeof(hh->msg),
                     "history callback returned a non-finite value at t=%.6e",
                     t);
            return DDE_ERR_HISTORY;
        }
    return 0;
}

static int eval_initial(dde_history *hh, double t, double *u, double *du)
{
    int i, n = hh->n, rc;
    if (t > hh->t0)
        t = hh->t0; /* only reached through rounding at t0 */
    switch (hh->kind) {
    case DDE_HIST_CONSTANT:
        memcpy(u, hh->u0, sizeof(double) * n);
        if (du != NULL)
            memset(du, 0, sizeof(double) * n);
        return 0;
    case DDE_HIST_SAMPLES: {
        long lo = 0, hi = hh->nseg - 1;
        double H, th;
        if (t < hh->seg_t[0]) {
            snprintf(hh->msg, sizeof(hh->msg),
                     "history needed at t=%.6e, before the first sample "
                     "ts[0]=%.6e", t, hh->seg_t[0]);
            return DDE_ERR_HISTORY;
        }
        /* last segment whose start is <= t */
        while (lo < hi) {
            long mid = (lo + hi + 1) / 2;
            if (hh->seg_t[mid] <= t)
                lo = mid;
            else
                hi = mid - 1;
        }
        H = hh->seg_t[lo + 1] - hh->seg_t[lo];
        th = (t - hh->seg_t[lo]) / H;
        {
            const double *c = hh->seg_c + lo * 4 * n;
            for (i = 0; i < n; ++i) {
                u[i] = c[i] + th * (c[n + i] + th * (c[2 * n + i]
                                                     + th * c[3 * n + i]));
                if (du != NULL)
                    du[i] = (c[n + i] + th * (2.0 * c[2 * n + i]
                                              + th * 3.0 * c[3 * n + i])) / H;
            }
        }
        return 0;
    }
    default: {
        double d, *a = hh->scratch, *b = hh->scratch + n;
        rc = call_fn(hh, t, u);
        if (rc != 0 || du == NULL)
            return rc;
        /* central difference, step ~ eps^(1/3) (error O(d^2)); near t0 a
         * one-sided second-order formula so phi is never asked beyond t0 */
        d = cbrt(DBL_EPSILON) * fmax(1.0, fabs(t));
        if (t + d <= hh->t0) {
            if ((rc = call_fn(hh, t + d, a)) != 0 ||
                (rc = call_fn(hh, t - d, b)) != 0)
                return rc;
            for (i = 0; i < n; ++i)
                du[i] = (a[i] - b[i]) / (2.0 * d);
        } else {
            if ((rc = call_fn(hh, t - d, a)) != 0 ||
                (rc = call_fn(hh, t - 2.0 * d, b)) != 0)
                return rc;
            for (i = 0; i < n; ++i)
                du[i] = (3.0 * u[i] - 4.0 * a[i] + b[i]) / (2.0 * d);
        }
        return 0;
    }
    }
}

int dde_history_initial_value(dde_history *hh, double *u)
{
    return eval_initial(hh, hh->t0, u, NULL);
}

/* ------------------------------------------------------------- the ring */

int dde_history_push(dde_history *hh, double ta, double h, const double *coef)
{
    const int n = hh->n;
    const size_t pw = (size_t)NC * n; /* doubles per piece */
    long slot;
    if (hh->count == hh->cap) {
        /* grow: re-slot every live piece at seq & (newcap-1), which keeps
         * sequence numbers (and callers' cursors) valid */
        long newcap = hh->cap * 2, s;
        double *nta = malloc(sizeof(double) * newcap);
        double *nh = malloc(sizeof(double) * newcap);
        double *nc = malloc(sizeof(double) * newcap * pw);
        if (nta == NULL || nh == NULL || nc == NULL) {
            free(nta);
            free(nh);
            free(nc);
            return DDE_ERR_MEMORY;
        }
        for (s = hh->first; s < hh->first + hh->count; ++s) {
            long o = s & (hh->cap - 1), q = s & (newcap - 1);
            nta[q] = hh->ta[o];
            nh[q] = hh->h[o];
            memcpy(nc + q * pw, hh->coef + o * pw, sizeof(double) * pw);
        }
        free(hh->ta);
        free(hh->h);
        free(hh->coef);
        hh->ta = nta;
        hh->h = nh;
        hh->coef = nc;
        hh->cap = newcap;
    }
    slot = (hh->first + hh->count) & (hh->cap - 1);
    hh->ta[slot] = ta;
    hh->h[slot] = h;
    memcpy(hh->coef + slot * pw, coef, sizeof(double) * pw);
    hh->count++;
    if (hh->count > hh->peak)
        hh->peak = hh->count;
    return 0;
}

void dde_history_prune(dde_history *hh, double t_now)
{
    /* Lookups come at t >= t_now - max_delay (computed the same way, and
     * floating-point subtraction is monotone).  The oldest piece is dead
     * once the next one already starts at or before that horizon. */
    double horizon = t_now - hh->max_delay;
    const long mask = hh->cap - 1;
    while (hh->count >= 2 && hh->ta[(hh->first + 1) & mask] <= horizon) {
        hh->first++;
        hh->count--;
    }
}

int dde_history_eval(dde_history *hh, double t, double *u, double *du,
                     long *cursor)
{
    const long mask = hh->cap - 1;
    const long last = hh->first + hh->count - 1;
    long s;
    double th, ta, h;

    if (hh->count == 0 || t < hh->t0 ||
        (t == hh->t0 && hh->ta[hh->first & mask] > hh->t0))
        return eval_initial(hh, t, u, du);

    s = cursor != NULL ? *cursor : last;
    if (s < hh->first || s > last)
        s = last;
    /* fast path: the cursor's piece or its successor */
    if (!(hh->ta[s & mask] <= t && (s == last || t < hh->ta[(s + 1) & mask]))) {
        if (s < last && hh->ta[(s + 1) & mask] <= t &&
            (s + 1 == last || t < hh->ta[(s + 2) & mask])) {
            s = s + 1;
        } else {
            long lo = hh->first, hi = last;
            if (t < hh->ta[lo & mask]) {
                snprintf(hh->msg, sizeof(hh->msg),
                         "history at t=%.6e is no longer retained (oldest "
                         "piece starts at %.6e)", t, hh->ta[lo & mask]);
                return DDE_ERR_HISTORY;
            }
            while (lo < hi) {
                long mid = lo + (hi - lo + 1) / 2;
                if (hh->ta[mid & mask] <= t)
                    lo = mid;
                else
                    hi = mid - 1;
            }
            s = lo;
        }
    }
    if (cursor != NULL)
        *cursor = s;
    ta = hh->ta[s & mask];
    h = hh->h[s & mask];
    th = (t - ta) / h;
    /* pieces start at rounded times (the step loop sums time with
     * compensation): an older piece can be found an ulp past its end */
    if (s != last && th > 1.0)
        th = 1.0;
    /* beyond the newest piece only by rounding (steps never exceed the
     * smallest delay); anything more is an internal error, not extrapolated */
    if (th > 1.0 + 1e-8) {
        snprintf(hh->msg, sizeof(hh->msg),
                 "history at t=%.6e is beyond the accepted solution (ends at "
                 "%.6e)", t, ta + h);
        return DDE_ERR_HISTORY;
    }
    dde_piece_eval(hh->n, hh->coef + (size_t)(s & mask) * NC * hh->n, h, th,
                   u, du);
    return 0;
}
