/*
 * dde_solver.c -- step loop shared by all methods: input validation,
 * discontinuity tracking, step-size control, history and output.
 *
 * Literature: Hairer, Norsett & Wanner, Solving ODEs I (Sec. II.4 automatic
 * step size control and starting step, II.17 retarded equations); Hairer &
 * Wanner, Solving ODEs II (Sec. IV.7, Rosenbrock methods); Bellen & Zennaro,
 * Numerical Methods for Delay Differential Equations (Ch. 4: breakpoints and
 * the constrained step size strategy).
 *
 * Design decisions:
 *  - Steps are capped at the smallest delay tau_min (as well as at
 *    max_step).  Every delayed argument t + c*h - tau_k of a stage then lies
 *    in already-accepted history (or the initial history): no extrapolation
 *    of the current step and no iteration on it (Bellen & Zennaro's
 *    "constrained" strategy).  A DDE with tiny delays therefore takes at
 *    least (t1 - t0)/tau_min steps.
 *  - Breakpoints t0 + sum_k m_k tau_k, 1 <= sum m_k <= D, inside (t0, t1)
 *    are precomputed (D = opt->disc_order, or the method's order when < 0,
 *    clamped to DDE_MAX_DISC_ORDER), sorted and merged when within a
 *    relative 1e-12.  Steps are shortened to land exactly on them, so the
 *    low-order derivative jumps of the solution sit at piece boundaries.
 *    To avoid slivers a step that would end within 5% of a breakpoint is
 *    stretched onto it when that stays within the caps, otherwise halved.
 *  - Step control as in SciPy's solve_ivp: error norm = RMS of
 *    err_i / (atol_i + rtol*max(|y_i|, |ynew_i|)); accept when <= 1; new
 *    h = h * min(10, max(0.2, 0.9*norm^(-1/(q+1)))), q = min(order,
 *    err_order), and no increase right after a rejection.  The starting step
 *    is SciPy's select_initial_step when first_step == 0.  The smallest step
 *    is 10*eps*min(|t|, S), S = min(hcap, t1 - t0): it does not grow with |t|,
 *    so long runs at tight tolerances can take the tiny steps a kink of the
 *    right-hand side needs however late it comes (a needed step below it is
 *    DDE_ERR_STEP_UNDERFLOW).
 *  - Time is a compensated sum (t, tlo): t is the rounded time, tlo the
 *    rounding error of the steps so far (two-sum, Knuth TAOCP 2, 4.2.2).  A step
 *    h below ulp(t) is not lost: the sum of the accepted steps is exact to
 *    ~eps*ulp(t), and landing on a breakpoint or t1 resets tlo to 0.  Pieces are
 *    stored with the rounded start (lookups differ from the exact time by at
 *    most ulp(t)/2, far below any accuracy asked).
 *  - A step whose solution, error estimate or end-point derivative is not
 *    finite is rejected and h is multiplied by 0.25 (it carries no usable
 *    error information, so a fixed, stronger cut than the 0.2 floor).
 *    A singular iteration matrix (implicit methods) halves h; ten in a row
 *    at the same t give DDE_ERR_LINSOLVE.
 *  - The history is a ring pruned behind t - tau_max, so memory stays
 *    bounded however long the run; res->hist_peak reports its peak size.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dde_history.h"
#include "dde_method.h"
#include "dde_solver.h"

#define NC DDE_NCOEF
#define DDE_MAX_DISC_ORDER 64     /* deeper tracking buys nothing */
#define DDE_MAX_BREAKPOINTS 1000000L

static const dde_method *const method_table[] = {
    &dde_method_dopri5,
    &dde_method_rodas4,
};
#define NMETHODS ((int)(sizeof(method_table) / sizeof(method_table[0])))

int dde_method_count(void) { return NMETHODS; }

const char *dde_method_name(int method)
{
    return (method >= 0 && method < NMETHODS) ? method_table[method]->name
                                              : NULL;
}

int dde_method_lookup(const char *name)
{
    int m;
    if (name == NULL)
        return -1;
    for (m = 0; m < NMETHODS; ++m)
        if (strcmp(name, method_table[m]->name) == 0)
            return m;
    return -1;
}

int dde_method_order(int method)
{
    return (method >= 0 && method < NMETHODS) ? method_table[method]->order
                                              : -1;
}

/* --------------------------------------------------- stepper services */

int dde_stepper_delayed(dde_stepper *s, double t, int want_deriv)
{
    const int n = s->n;
    int k, rc;
    for (k = 0; k < s->nd; ++k) {
        rc = dde_history_eval(s->hist, t - s->tau[k], s->ud + (size_t)k * n,
                              want_deriv ? s->dud + (size_t)k * n : NULL,
                              &s->cursor[k]);
        if (rc != 0)
            return rc;
    }
    return 0;
}

static int kernel_failed(dde_stepper *s, const char *which, int code,
                         double t)
{
    s->fail_kernel = which;
    s->fail_code = code;
    s->fail_t = t;
    return DDE_ERR_KERNEL;
}

int dde_stepper_rhs_ud(dde_stepper *s, double t, const double *u, double *out)
{
    int rc = s->aug ? s->aug->rhs(s->aug->ctx, t, u, s->ud, out)
                    : s->model->rhs(t, u, s->ud, s->p, out);
    s->nfev++;
    return rc != 0 ? kernel_failed(s, "rhs", rc, t) : 0;
}

int dde_delays_off(const dde_model *m, const double *p)
{
    if (m->nd <= 0 || m->delay_gate == NULL)
        return 0;
    for (int k = 0; k < m->nd; ++k) {
        int g = m->delay_gate[k];
        if (g == DDE_GATE_NEVER)
            continue;
        if (g < 0 || g >= m->np || p[g] != 0.0)
            return 0;
    }
    return 1;
}

int dde_stepper_rhs(dde_stepper *s, double t, const double *u, double *out)
{
    if (s->nd > 0 && !s->no_delay) {
        int rc = dde_stepper_delayed(s, t, 0);
        if (rc != 0)
            return rc;
    }
    return dde_stepper_rhs_ud(s, t, u, out);
}

int dde_stepper_jac_u(dde_stepper *s, double t, const double *u, double *J)
{
    int rc = s->aug ? s->aug->jac_u(s->aug->ctx, t, u, s->ud, J)
                    : s->model->jac_u(t, u, s->ud, s->p, J);
    s->njev++;
    return rc != 0 ? kernel_failed(s, "jac_u", rc, t) : 0;
}

int dde_stepper_jac_ud(dde_stepper *s, double t, const double *u, double *Jd)
{
    int rc = s->aug ? s->aug->jac_ud(s->aug->ctx, t, u, s->ud, Jd)
                    : s->model->jac_ud(t, u, s->ud, s->p, Jd);
    return rc != 0 ? kernel_failed(s, "jac_ud", rc, t) : 0;
}

/* ------------------------------------------------------------ helpers */

#define BAD(...)                                                        \
    do {                                                                \
        snprintf(res->message, sizeof(res->message), __VA_ARGS__);      \
        res->status = DDE_ERR_BAD_INPUT;                                \
        return DDE_ERR_BAD_INPUT;                                       \
    } while (0)

static int validate(const dde_model *model, int nstate, const double *p,
                    double t0, double t1, const dde_history_spec *hist,
                    const dde_options *opt, dde_result *res)
{
    int i, k;
    long j;
    const dde_method *m;
    if (model == NULL)
        BAD("model is NULL");
    if (model->n <= 0)
        BAD("model->n must be > 0 (got %d)", model->n);
    if (model->nd < 0)
        BAD("model->nd must be >= 0 (got %d)", model->nd);
    if (model->np < 0)
        BAD("model->np must be >= 0 (got %d)", model->np);
    if (model->rhs == NULL)
        BAD("model->rhs is NULL");
    if (p == NULL && (model->np > 0 || model->nd > 0))
        BAD("p is NULL");
    if (model->nd > 0 && model->delay_index == NULL)
        BAD("model->delay_index is NULL");
    for (k = 0; k < model->nd; ++k) {
        int di = model->delay_index[k];
        double tau;
        if (di < 0 || di >= model->np)
            BAD("model->delay_index[%d]=%d is not a parameter index", k, di);
        tau = p[di];
        if (!isfinite(tau) || !(tau > 0.0))
            BAD("delay tau_%d = p[%d] = %g must be finite and > 0", k, di,
                tau);
    }
    if (!isfinite(t0))
        BAD("t0 is not finite");
    if (!isfinite(t1))
        BAD("t1 is not finite");
    if (!(t1 > t0))
        BAD("t1=%g must be > t0=%g", t1, t0);
    if (hist == NULL)
        BAD("hist is NULL");
    if (opt == NULL)
        BAD("opt is NULL");
    if (opt->method < 0 || opt->method >= NMETHODS)
        BAD("opt->method=%d is not a method index (0..%d)", opt->method,
            NMETHODS - 1);
    m = method_table[opt->method];
    if (m->needs_jacobian && model->jac_u == NULL)
        BAD("method %s needs model->jac_u", m->name);
    if (m->needs_jacobian && model->nd > 0 && model->jac_ud == NULL)
        BAD("method %s needs model->jac_ud", m->name);
    if (!isfinite(opt->rtol) || !(opt->rtol > 0.0))
        BAD("opt->rtol=%g must be finite and > 0", opt->rtol);
    if (opt->atol == NULL)
        BAD("opt->atol is NULL");
    for (i = 0; i < nstate; ++i)
        if (!isfinite(opt->atol[i]) || !(opt->atol[i] > 0.0))
            BAD("opt->atol[%d]=%g must be finite and > 0", i, opt->atol[i]);
    if (!(opt->max_step > 0.0))
        BAD("opt->max_step=%g must be > 0", opt->max_step);
    if (!isfinite(opt->first_step) || opt->first_step < 0.0)
        BAD("opt->first_step=%g must be finite and >= 0", opt->first_step);
    if (opt->max_steps <= 0)
        BAD("opt->max_steps=%ld must be > 0", opt->max_steps);
    if (!(opt->max_output_bytes >= 0))
        BAD("opt->max_output_bytes=%g must be >= 0", opt->max_output_bytes);
    if (opt->n_eval < 0)
        BAD("opt->n_eval=%ld must be >= 0", opt->n_eval);
    if (opt->n_eval > 0) {
        if (opt->t_eval == NULL)
            BAD("opt->t_eval is NULL with n_eval=%ld", opt->n_eval);
        for (j = 0; j < opt->n_eval; ++j) {
            double te = opt->t_eval[j];
            if (!isfinite(te) || te < t0 || te > t1)
                BAD("opt->t_eval[%ld]=%g is outside [t0, t1]=[%g, %g]", j,
                    te, t0, t1);
            if (j > 0 && !(te > opt->t_eval[j - 1]))
                BAD("opt->t_eval must be strictly increasing (t_eval[%ld]"
                    "=%g <= t_eval[%ld]=%g)", j, te, j - 1,
                    opt->t_eval[j - 1]);
        }
    }
    if (dde_history_check_spec(hist, nstate, t0, res->message,
                               sizeof(res->message)) != 0) {
        res->status = DDE_ERR_BAD_INPUT;
        return DDE_ERR_BAD_INPUT;
    }
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct {
    double *v;
    long n, cap;
} dvec;

static int dvec_push(dvec *d, double x)
{
    if (d->n == d->cap) {
        long nc = d->cap ? 2 * d->cap : 64;
        double *nv = realloc(d->v, sizeof(double) * nc);
        if (nv == NULL)
            return DDE_ERR_MEMORY;
        d->v = nv;
        d->cap = nc;
    }
    d->v[d->n++] = x;
    return 0;
}

/* all t0 + sum of 1..depth delays (multisets, tau sorted ascending) < t1 */
static int gen_breaks(dvec *out, const double *tau, int nd, int k0,
                      int depth, double acc, double t0, double t1)
{
    int k, rc;
    for (k = k0; k < nd; ++k) {
        double s = acc + tau[k];
        if (!(t0 + s < t1))
            break; /* larger tau only go further */
        if (out->n >= DDE_MAX_BREAKPOINTS)
            return DDE_ERR_BAD_INPUT;
        if ((rc = dvec_push(out, t0 + s)) != 0)
            return rc;
        if (depth > 1 &&
            (rc = gen_breaks(out, tau, nd, k, depth - 1, s, t0, t1)) != 0)
            return rc;
    }
    return 0;
}

static int make_breakpoints(dvec *bp, const double *tau, int nd, int depth,
                            double t0, double t1)
{
    double *ts;
    long i, m = 0;
    int rc;
    if (nd == 0 || depth <= 0)
        return 0;
    ts = malloc(sizeof(double) * nd);
    if (ts == NULL)
        return DDE_ERR_MEMORY;
    memcpy(ts, tau, sizeof(double) * nd);
    qsort(ts, nd, sizeof(double), cmp_double);
    rc = gen_breaks(bp, ts, nd, 0, depth, 0.0, t0, t1);
    free(ts);
    if (rc != 0)
        return rc;
    qsort(bp->v, bp->n, sizeof(double), cmp_double);
    /* merge near-duplicates (sums of commensurate delays) and drop points
     * that coincide with t0 or t1 */
    for (i = 0; i < bp->n; ++i) {
        double b = bp->v[i];
        double prev = m > 0 ? bp->v[m - 1] : t0;
        if (b - prev <= 1e-12 * fmax(fabs(b), fabs(prev)))
            continue;
        if (t1 - b <= 1e-12 * fmax(fabs(b), fabs(t1)))
            continue;
        bp->v[m++] = b;
    }
    bp->n = m;
    return 0;
}

static double err_norm(int n, const double *y, const double *ynew,
                       const double *err, double rtol, const double *atol)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        double sc, e;
        if (!isfinite(ynew[i]))
            return INFINITY;
        sc = atol[i] + rtol * fmax(fabs(y[i]), fabs(ynew[i]));
        e = err[i] / sc;
        s += e * e;
    }
    s = sqrt(s / n);
    return isfinite(s) ? s : INFINITY;
}

static double rms_scaled(int n, const double *v, const double *scale)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        double e = v[i] / scale[i];
        s += e * e;
    }
    return sqrt(s / n);
}

static int all_finite(int n, const double *v)
{
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* output sample (t, y); cap == 0 means preallocated to n_eval */
static int out_push(dde_result *res, long *cap, double t, const double *y)
{
    const int n = res->n;
    if (res->nout == *cap) {
        long nc = *cap ? 2 * *cap : 256;
        double *nt = realloc(res->tout, sizeof(double) * nc);
        double *ny;
        if (nt == NULL)
            return DDE_ERR_MEMORY;
        res->tout = nt;
        ny = realloc(res->yout, sizeof(double) * nc * n);
        if (ny == NULL)
            return DDE_ERR_MEMORY;
        res->yout = ny;
        *cap = nc;
    }
    res->tout[res->nout] = t;
    memcpy(res->yout + (size_t)res->nout * n, y, sizeof(double) * n);
    res->nout++;
    return 0;
}

static int dense_push(dde_result *res, long *cap, double ta, double h,
                      const double *c)
{
    const size_t pw = (size_t)NC * res->n;
    if (res->npieces == *cap) {
        long nc = *cap ? 2 * *cap : 256;
        double *a = realloc(res->piece_t, sizeof(double) * nc), *b, *d;
        if (a == NULL)
            return DDE_ERR_MEMORY;
        res->piece_t = a;
        b = realloc(res->piece_h, sizeof(double) * nc);
        if (b == NULL)
            return DDE_ERR_MEMORY;
        res->piece_h = b;
        d = realloc(res->piece_c, sizeof(double) * nc * pw);
        if (d == NULL)
            return DDE_ERR_MEMORY;
        res->piece_c = d;
        *cap = nc;
    }
    res->piece_t[res->npieces] = ta;
    res->piece_h[res->npieces] = h;
    memcpy(res->piece_c + res->npieces * pw, c, sizeof(double) * pw);
    res->npieces++;
    return 0;
}

/* SciPy's select_initial_step (Hairer, Norsett & Wanner I, Sec. II.4),
 * with h0 additionally kept within hcap so f(t0 + h0) only needs history. */
static int initial_step(dde_stepper *s, double t0, const double *y0,
                        const double *f0, double rtol, const double *atol,
                        int q, double hmax, double *scratch, double *hout)
{
    const int n = s->n;
    double *scale = scratch, *y1 = scratch + n, *f1 = scratch + 2 * n;
    double d0, d1, d2, h0, h1;
    int i, rc;
    for (i = 0; i < n; ++i)
        scale[i] = atol[i] + fabs(y0[i]) * rtol;
    d0 = rms_scaled(n, y0, scale);
    d1 = rms_scaled(n, f0, scale);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, hmax);
    for (i = 0; i < n; ++i)
        y1[i] = y0[i] + h0 * f0[i];
    if ((rc = dde_stepper_rhs(s, t0 + h0, y1, f1)) != 0)
        return rc;
    for (i = 0; i < n; ++i)
        f1[i] -= f0[i];
    d2 = rms_scaled(n, f1, scale) / h0;
    if (!isfinite(d2)) {
        *hout = h0;
        return 0;
    }
    if (d1 <= 1e-15 && d2 <= 1e-15)
        h1 = fmax(1e-6, h0 * 1e-3);
    else
        h1 = pow(0.01 / fmax(d1, d2), 1.0 / (q + 1));
    *hout = fmin(fmin(100.0 * h0, h1), hmax);
    return 0;
}

/* --------------------------------------------------------------- solve */

int dde_solve(const dde_model *model, const double *p, double t0, double t1,
              const dde_history_spec *hist, const dde_options *opt,
              dde_result *res)
{
    return dde_solve_augmented(model, NULL, p, t0, t1, hist, opt, res);
}

int dde_solve_augmented(const dde_model *model, const dde_augment *aug,
                        const double *p, double t0, double t1,
                        const dde_history_spec *hist, const dde_options *opt,
                        dde_result *res)
{
    const dde_method *meth;
    dde_history hh;
    dde_stepper st;
    dvec bp = {NULL, 0, 0};
    double *mem = NULL, *tau = NULL;
    double *y, *ynew, *f, *fnew, *err, *coef, *scratch;
    long *cursors = NULL;
    int *iwork = NULL;
    int n, nd, k, q, rc = 0, depth;
    double taumin = INFINITY, taumax = 0.0, hcap, t, h, expo;
    long outcap = 0, densecap = 0, ie = 0;
    size_t nwork;

    if (res == NULL)
        return DDE_ERR_BAD_INPUT;
    memset(res, 0, sizeof(*res));
    memset(&hh, 0, sizeof(hh));
    memset(&st, 0, sizeof(st));
    if (model != NULL)
        res->n = aug ? aug->n : model->n;
    if (aug != NULL && !(aug->n > 0)) {
        snprintf(res->message, sizeof(res->message), "aug->n must be > 0");
        res->status = DDE_ERR_BAD_INPUT;
        return DDE_ERR_BAD_INPUT;
    }
    if (validate(model, res->n, p, t0, t1, hist, opt, res) != 0)
        return res->status;

    meth = method_table[opt->method];
    n = res->n;
    nd = model->nd;

    /* ---- one allocation for everything the loop needs */
    nwork = meth->work_doubles(n, nd);
    mem = malloc(sizeof(double) * ((size_t)9 * n + (size_t)NC * n
                                   + 2 * (size_t)nd * n + nd + 1 + nwork));
    cursors = malloc(sizeof(long) * (nd + 1));
    iwork = malloc(sizeof(int) * 2 * n);
    res->y_final = malloc(sizeof(double) * n);
    if (mem == NULL || cursors == NULL || iwork == NULL ||
        res->y_final == NULL) {
        rc = DDE_ERR_MEMORY;
        snprintf(res->message, sizeof(res->message), "out of memory");
        goto done;
    }
    y = mem;
    ynew = y + n;
    f = ynew + n;
    fnew = f + n;
    err = fnew + n;
    scratch = err + n;               /* 3n */
    coef = scratch + 3 * n;          /* NC*n */
    tau = coef + (size_t)NC * n;     /* nd + 1 */
    st.ud = tau + nd + 1;            /* nd*n */
    st.dud = st.ud + (size_t)nd * n; /* nd*n */
    st.work = st.dud + (size_t)nd * n;
    memset(st.work, 0, sizeof(double) * nwork);   /* what a method carries between steps starts empty */

    for (k = 0; k < nd; ++k) {
        tau[k] = p[model->delay_index[k]];
        taumin = fmin(taumin, tau[k]);
        taumax = fmax(taumax, tau[k]);
        cursors[k] = 0;
    }
    hcap = fmin(opt->max_step, taumin);

    st.model = model;
    st.aug = aug;
    st.p = p;
    st.n = n;
    st.nd = nd;
    st.tau = tau;
    st.hist = &hh;
    st.cursor = cursors;
    st.iwork = iwork;

    if ((rc = dde_history_init(&hh, n, t0, taumax, hist)) != 0) {
        snprintf(res->message, sizeof(res->message), "out of memory");
        goto done;
    }

    depth = opt->disc_order < 0 ? meth->order : opt->disc_order;
    if (depth > DDE_MAX_DISC_ORDER)
        depth = DDE_MAX_DISC_ORDER;
    if ((rc = make_breakpoints(&bp, tau, nd, depth, t0, t1)) != 0) {
        if (rc == DDE_ERR_BAD_INPUT)
            snprintf(res->message, sizeof(res->message),
                     "discontinuity tracking needs more than %ld breakpoints;"
                     " lower opt->disc_order", DDE_MAX_BREAKPOINTS);
        else
            snprintf(res->message, sizeof(res->message), "out of memory");
        goto done;
    }

    q = meth->order < meth->err_order ? meth->order : meth->err_order;
    expo = -1.0 / (q + 1);

    /* ---- initial point */
    t = t0;
    if ((rc = dde_history_initial_value(&hh, y)) != 0) {
        snprintf(res->message, sizeof(res->message), "%s", hh.msg);
        goto done;
    }
    memcpy(res->y_final, y, sizeof(double) * n);
    res->t_final = t0;
    /* the initial point is output before anything can fail */
    if (opt->n_eval == 0) {
        if ((rc = out_push(res, &outcap, t0, y)) != 0)
            goto nomem;
    } else {
        res->tout = malloc(sizeof(double) * opt->n_eval);
        res->yout = malloc(sizeof(double) * opt->n_eval * n);
        if (res->tout == NULL || res->yout == NULL)
            goto nomem;
        outcap = opt->n_eval;
        if (opt->t_eval[0] == t0) {
            if ((rc = out_push(res, &outcap, t0, y)) != 0)
                goto nomem;
            ie = 1;
        }
    }

    /* an augmented system (tangent equations) carries delayed tangent
     * histories: no shortcut */
    if (!opt->reference && nd > 0 && aug == NULL)
        st.no_delay = dde_delays_off(model, p);
    /* the delayed states the kernels then see: looked up once, at t0 (they are
     * multiplied by an exact zero, but must not be uninitialised memory) */
    if (st.no_delay && (rc = dde_stepper_delayed(&st, t0, 0)) != 0)
        goto kernel_or_history;
    if ((rc = dde_stepper_rhs(&st, t0, y, f)) != 0)
        goto kernel_or_history;
    if (!all_finite(n, f)) {
        rc = DDE_ERR_NONFINITE;
        snprintf(res->message, sizeof(res->message),
                 "non-finite derivative at t0=%.6e", t0);
        goto done;
    }

    if (opt->first_step > 0.0) {
        h = opt->first_step;
    } else {
        rc = initial_step(&st, t0, y, f, opt->rtol, opt->atol, q,
                          fmin(hcap, t1 - t0), scratch, &h);
        if (rc != 0)
            goto kernel_or_history;
    }

    /* ---- step loop */
    {
        long ibp = 0, polls = 0;
        const double out_bytes = sizeof(double) * (1.0 + n)
            * (opt->n_eval == 0 ? 1.0 : 0.0);
        const double piece_bytes = opt->dense ? sizeof(double) * (2.0 + (double)NC * n) : 0.0;
        double stored = res->nout * sizeof(double) * (1.0 + n);
        const double hscale = fmin(hcap, t1 - t0);
        double tlo = 0.0, tnewlo = 0.0;   /* compensation of t and tnew */
        while (t < t1 || (t == t1 && tlo < 0.0)) {
            double hmin = 10.0 * DBL_EPSILON * fmin(fabs(t), hscale), tnew = t, target;
            double factor = 1.0, hprop;
            int rejected = 0, landed = 0, nsing = 0;

            if (hmin < DBL_MIN)
                hmin = DBL_MIN;
            if (res->nsteps >= opt->max_steps) {
                rc = DDE_ERR_MAX_STEPS;
                snprintf(res->message, sizeof(res->message),
                         "maximum number of steps (%ld) reached at t=%.6e",
                         opt->max_steps, t);
                goto done;
            }
            if (h > hcap)
                h = hcap;
            if (h < hmin)
                h = hmin;
            hprop = h;
            st.retry = 0;

            for (;;) { /* attempts at this t */
                double norm;
                if (opt->interrupt != NULL && ++polls % DDE_POLL_EVERY == 0
                    && opt->interrupt(opt->interrupt_ctx) != 0) {
                    rc = DDE_ERR_INTERRUPTED;
                    snprintf(res->message, sizeof(res->message),
                             "interrupted at t=%.6e", t);
                    goto done;
                }
                target = ibp < bp.n ? bp.v[ibp] : t1;
                landed = 0;
                {
                    /* exact distance to the target (Sterbenz near it) */
                    const double rem = (target - t) - tlo;
                    if (h >= rem) {
                        h = rem;
                        landed = 1;
                    } else if (1.05 * h >= rem) {
                        if (rem <= hcap) {
                            h = rem;
                            landed = 1;
                        } else {
                            h = 0.5 * rem;
                        }
                    }
                }
                if (landed) {
                    tnew = target;
                    tnewlo = 0.0;
                } else {
                    /* (t + tlo) + h as a normalised double-double */
                    const double sum = t + h, bb = sum - t;
                    const double e = (t - (sum - bb)) + (h - bb) + tlo;
                    tnew = sum + e;
                    tnewlo = e - (tnew - sum);
                }

                rc = meth->step(&st, t, h, y, f, ynew, fnew, err, coef);
                if (rc == DDE_ERR_LINSOLVE) {
                    /* 1/(h gamma) hit an eigenvalue of J: a smaller h moves
                     * off it.  Repeated failures mean J itself is broken. */
                    res->nreject++;
                    rejected = 1;
                    st.retry = !opt->reference;
                    h *= 0.5;
                    if (h < hmin || ++nsing >= 10) {
                        snprintf(res->message, sizeof(res->message),
                                 "singular iteration matrix at t=%.6e "
                                 "(h=%.3e)", t, h);
                        goto done;
                    }
                    continue;
                }
                if (rc != 0)
                    goto kernel_or_history;
                norm = err_norm(n, y, ynew, err, opt->rtol, opt->atol);
                if (norm <= 1.0 && !meth->fsal) {
                    if ((rc = dde_stepper_rhs(&st, tnew, ynew, fnew)) != 0)
                        goto kernel_or_history;
                }
                if (norm <= 1.0 && !all_finite(n, fnew))
                    norm = INFINITY;
                if (norm <= 1.0 && meth->accept != NULL) {
                    int a = meth->accept(&st, t, h, tnew, ynew);
                    if (a < 0) {
                        rc = a;
                        goto kernel_or_history;
                    }
                    if (a > 0) {
                        /* the method's own reason (see the method): a smaller step */
                        res->nreject++;
                        rejected = 1;
                        st.retry = !opt->reference;
                        h *= 0.5;
                        if (h < hmin) {
                            rc = DDE_ERR_STEP_UNDERFLOW;
                            snprintf(res->message, sizeof(res->message),
                                     "step size underflow at t=%.6e (h=%.3e)", t, h);
                            goto done;
                        }
                        continue;
                    }
                }
                if (norm <= 1.0) {
                    factor = norm == 0.0 ? 10.0
                                         : fmin(10.0, 0.9 * pow(norm, expo));
                    if (rejected && factor > 1.0)
                        factor = 1.0;
                    break;
                }
                res->nreject++;
                rejected = 1;
                /* what depends only on (t, y) -- J, f_t -- is the same for the
                 * next attempt; after a non-finite attempt it is re-evaluated */
                st.retry = !opt->reference && isfinite(norm);
                h *= isfinite(norm) ? fmax(0.2, 0.9 * pow(norm, expo)) : 0.25;
                if (h < hmin) {
                    rc = DDE_ERR_STEP_UNDERFLOW;
                    snprintf(res->message, sizeof(res->message),
                             "step size underflow at t=%.6e (h=%.3e)", t, h);
                    goto done;
                }
            }

            /* ---- accept */
            if (opt->max_output_bytes > 0
                && stored + out_bytes + piece_bytes > opt->max_output_bytes) {
                rc = DDE_ERR_OUTPUT_FULL;
                snprintf(res->message, sizeof(res->message),
                         "stored output reached max_output_bytes=%.0f at t=%.6e;"
                         " raise it, or give t_eval", opt->max_output_bytes, t);
                goto done;
            }
            if (!all_finite(NC * n, coef)) {
                rc = DDE_ERR_NONFINITE;
                snprintf(res->message, sizeof(res->message),
                         "non-finite continuous extension at t=%.6e (h=%.3e)", t, h);
                goto done;
            }
            stored += out_bytes + piece_bytes;
            if ((rc = dde_history_push(&hh, t, h, coef)) != 0)
                goto nomem;
            if (opt->dense && (rc = dense_push(res, &densecap, t, h, coef)) != 0)
                goto nomem;
            if (opt->n_eval == 0) {
                if ((rc = out_push(res, &outcap, tnew, ynew)) != 0)
                    goto nomem;
            } else {
                while (ie < opt->n_eval && opt->t_eval[ie] <= tnew) {
                    double te = opt->t_eval[ie];
                    double *yo = res->yout + (size_t)res->nout * n;
                    if (te == tnew)
                        memcpy(yo, ynew, sizeof(double) * n);
                    else
                        /* clamped: the rounded times can put te an ulp outside */
                        dde_piece_eval(n, coef, h,
                                       fmin(1.0, fmax(0.0, ((te - t) - tlo) / h)), yo, NULL);
                    res->tout[res->nout++] = te;
                    ie++;
                }
            }
            res->nsteps++;
            memcpy(y, ynew, sizeof(double) * n);
            memcpy(f, fnew, sizeof(double) * n);
            t = tnew;
            tlo = tnewlo;
            if (aug != NULL && aug->on_accept != NULL &&
                (rc = aug->on_accept(aug->ctx, &hh, t, y, f, res->message,
                                     sizeof(res->message))) != 0)
                goto done;
            res->t_final = t;
            memcpy(res->y_final, y, sizeof(double) * n);
            if (landed && ibp < bp.n && target == bp.v[ibp])
                ibp++;
            dde_history_prune(&hh, t);

            h *= factor;
            /* a step cut short only to hit a breakpoint, and accepted with
             * room to spare, says nothing against the size proposed before */
            if (landed && !rejected && factor >= 1.0 && h < hprop)
                h = hprop;
        }
    }
    rc = DDE_OK;
    snprintf(res->message, sizeof(res->message),
             "integration successful (%ld steps)", res->nsteps);
    goto done;

kernel_or_history:
    if (rc == DDE_ERR_KERNEL)
        snprintf(res->message, sizeof(res->message),
                 "%s kernel returned %d at t=%.6e", st.fail_kernel,
                 st.fail_code, st.fail_t);
    else
        snprintf(res->message, sizeof(res->message), "%s", hh.msg);
    goto done;
nomem:
    rc = DDE_ERR_MEMORY;
    snprintf(res->message, sizeof(res->message), "out of memory at t=%.6e",
             res->t_final);
done:
    res->status = rc;
    res->nfev = st.nfev;
    res->njev = st.njev;
    res->nlu = st.nlu;
    res->hist_peak = hh.peak;
    dde_history_free(&hh);
    free(bp.v);
    free(mem);
    free(cursors);
    free(iwork);
    return rc;
}

void dde_result_free(dde_result *res)
{
    if (res == NULL)
        return;
    free(res->tout);
    free(res->yout);
    free(res->piece_t);
    free(res->piece_h);
    free(res->piece_c);
    free(res->y_final);
    memset(res, 0, sizeof(*res));
}
