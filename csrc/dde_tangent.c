/*
 * dde_tangent.c -- Lyapunov exponents of a DDE by the variational equations
 * (see dde_tangent.h for the method and references).
 *
 * Design: the tangent system is an augmented model plugged into the shared
 * step loop (dde_solve_augmented), so the same methods, step control,
 * breakpoints and history serve it; only the kernels and the
 * renormalisation hook live here.  Everything is allocated once per call;
 * no global state.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dde_history.h"
#include "dde_method.h"
#include "dde_tangent.h"

#define NC DDE_NCOEF

typedef struct {
    const dde_model *model;
    const double *p;
    int n, nd, m, N, nx;
    double t0, taumax, interval, next;
    double *ub;      /* nd*n delayed base states */
    double *J;       /* n*n */
    double *Jd;      /* nd*n*n */
    double *q;       /* 2*nx directions for d2 */
    double *d2;      /* n */
    double *wts;     /* 2*NC weights of the window integral */
    dde_history base;        /* the model's own initial history */
    dde_lyap_record *rec;
    long cap;
} tangent_ctx;

static void split_delayed(tangent_ctx *c, const double *ud)
{
    int k;
    for (k = 0; k < c->nd; ++k)
        memcpy(c->ub + (size_t)k * c->n, ud + (size_t)k * c->N,
               sizeof(double) * c->n);
}

static int base_jacobians(tangent_ctx *c, double t, const double *u)
{
    int rc = c->model->jac_u(t, u, c->ub, c->p, c->J);
    if (rc == 0 && c->nd > 0)
        rc = c->model->jac_ud(t, u, c->ub, c->p, c->Jd);
    return rc;
}

static int tangent_rhs(void *vc, double t, const double *u, const double *ud,
                       double *out)
{
    tangent_ctx *c = (tangent_ctx *)vc;
    const int n = c->n, N = c->N;
    int i, j, k, l, rc;
    split_delayed(c, ud);
    if ((rc = c->model->rhs(t, u, c->ub, c->p, out)) != 0)
        return rc;
    if ((rc = base_jacobians(c, t, u)) != 0)
        return rc;
    for (j = 0; j < c->m; ++j) {
        const int o = n * (1 + j);
        for (i = 0; i < n; ++i) {
            double s = 0.0;
            for (l = 0; l < n; ++l)
                s += c->J[i * n + l] * u[o + l];
            for (k = 0; k < c->nd; ++k) {
                const double *Jk = c->Jd + (size_t)k * n * n;
                const double *w = ud + (size_t)k * N + o;
                for (l = 0; l < n; ++l)
                    s += Jk[i * n + l] * w[l];
            }
            out[o + i] = s;
        }
    }
    return 0;
}

/* direction W_j = (w_j(t), w_j(t - tau_1), ...) into q + nx */
static void tangent_direction(tangent_ctx *c, const double *u,
                              const double *ud, int j)
{
    const int n = c->n, o = n * (1 + j);
    double *w = c->q + c->nx;
    int k;
    memcpy(w, u + o, sizeof(double) * n);
    for (k = 0; k < c->nd; ++k)
        memcpy(w + (size_t)(k + 1) * n, ud + (size_t)k * c->N + o,
               sizeof(double) * n);
}

/* out[N*N]: blocks J on the diagonal; block (j, 0) column l is
 * D^2 f[e_(col0 + l), W_j] */
static int coupled_block(tangent_ctx *c, const double *u, const double *ud,
                         const double *B, int col0, double *out)
{
    const int n = c->n, N = c->N;
    int i, j, l, rc;
    memset(out, 0, sizeof(double) * (size_t)N * N);
    for (j = 0; j <= c->m; ++j)
        for (i = 0; i < n; ++i)
            for (l = 0; l < n; ++l)
                out[(size_t)(n * j + i) * N + n * j + l] = B[i * n + l];
    for (j = 0; j < c->m; ++j) {
        tangent_direction(c, u, ud, j);
        for (l = 0; l < n; ++l) {
            memset(c->q, 0, sizeof(double) * c->nx);
            c->q[col0 + l] = 1.0;
            if ((rc = c->model->d2(u, c->ub, c->p, c->q, c->d2)) != 0)
                return rc;
            for (i = 0; i < n; ++i)
                out[(size_t)(n * (1 + j) + i) * N + l] = c->d2[i];
        }
    }
    return 0;
}

static int tangent_jac_u(void *vc, double t, const double *u,
                         const double *ud, double *out)
{
    tangent_ctx *c = (tangent_ctx *)vc;
    int rc;
    split_delayed(c, ud);
    if ((rc = base_jacobians(c, t, u)) != 0)
        return rc;
    return coupled_block(c, u, ud, c->J, 0, out);
}

static int tangent_jac_ud(void *vc, double t, const double *u,
                          const double *ud, double *out)
{
    tangent_ctx *c = (tangent_ctx *)vc;
    const size_t NN = (size_t)c->N * c->N;
    int k, rc;
    split_delayed(c, ud);
    if ((rc = base_jacobians(c, t, u)) != 0)
        return rc;
    for (k = 0; k < c->nd; ++k)
        if ((rc = coupled_block(c, u, ud, c->Jd + (size_t)k * c->n * c->n,
                                c->n * (1 + k), out + k * NN)) != 0)
            return rc;
    return 0;
}

/* initial history of the augmented state: the model's, and the tangent
 * functions e_(j mod n) cos((j div n) pi (t0 - s)/tau_max) */
static int tangent_history(void *vc, double t, double *U)
{
    tangent_ctx *c = (tangent_ctx *)vc;
    const int n = c->n;
    int j, i;
    /* the difference quotient of a callback history looks a hair before
     * t0 - tau_max: samples ending there are held constant for it */
    double tb = (c->base.kind == DDE_HIST_SAMPLES && t < c->base.seg_t[0])
                    ? c->base.seg_t[0] : t;
    if (dde_history_eval(&c->base, tb, U, NULL, NULL) != 0)
        return 1;
    for (j = 0; j < c->m; ++j) {
        double v = cos((j / n) * 3.14159265358979323846 * (c->t0 - t)
                          / c->taumax);
        for (i = 0; i < n; ++i)
            U[n * (1 + j) + i] = (i == j % n) ? v : 0.0;
    }
    return 0;
}

/* <w_a, w_b> = int_{t - tau_max}^{t} w_a(s) . w_b(s) ds over the ring */
static double window_inner(tangent_ctx *c, const dde_history *hh, double t,
                           int a, int b)
{
    const int n = c->n, N = c->N, oa = n * (1 + a), ob = n * (1 + b);
    const long mask = hh->cap - 1;
    const double lo = t - c->taumax;
    double s = 0.0;
    long seq;
    for (seq = hh->first; seq < hh->first + hh->count; ++seq) {
        const long slot = seq & mask;
        const double ta = hh->ta[slot], h = hh->h[slot];
        const double *cf = hh->coef + (size_t)slot * NC * N;
        double th0, pw, acc = 0.0;
        int i, j, l, d;
        if (ta + h <= lo)
            continue;
        th0 = ta >= lo ? 0.0 : (lo - ta) / h;
        pw = th0;
        for (d = 0; d < 2 * NC - 1; ++d) {
            c->wts[d] = (1.0 - pw) / (d + 1); /* int_th0^1 theta^d */
            pw *= th0;
        }
        for (j = 0; j < NC; ++j)
            for (l = 0; l < NC; ++l) {
                double e = 0.0;
                for (i = 0; i < n; ++i)
                    e += cf[j * N + oa + i] * cf[l * N + ob + i];
                acc += e * c->wts[j + l];
            }
        s += h * acc;
    }
    return s;
}

/* w_a <- alpha w_a + beta w_b everywhere it is held */
static void combine(tangent_ctx *c, dde_history *hh, double *y, double *f,
                    int a, double alpha, int b, double beta)
{
    const int n = c->n, N = c->N, oa = n * (1 + a), ob = n * (1 + b);
    const long mask = hh->cap - 1;
    long seq;
    int i, j;
    for (seq = hh->first; seq < hh->first + hh->count; ++seq) {
        double *cf = hh->coef + (size_t)(seq & mask) * NC * N;
        for (j = 0; j < NC; ++j)
            for (i = 0; i < n; ++i)
                cf[j * N + oa + i] = alpha * cf[j * N + oa + i]
                                     + beta * cf[j * N + ob + i];
    }
    for (i = 0; i < n; ++i) {
        y[oa + i] = alpha * y[oa + i] + beta * y[ob + i];
        f[oa + i] = alpha * f[oa + i] + beta * f[ob + i];
    }
}

static int renormalise(void *vc, dde_history *hh, double t, double *y,
                       double *f, char *msg, size_t msglen)
{
    tangent_ctx *c = (tangent_ctx *)vc;
    dde_lyap_record *r = c->rec;
    int a, b;
    if (t < c->next)
        return 0;
    if (r->count == c->cap) {
        long nc = c->cap ? 2 * c->cap : 256;
        double *nt = realloc(r->t, sizeof(double) * nc), *nl;
        if (nt == NULL)
            goto nomem;
        r->t = nt;
        nl = realloc(r->logn, sizeof(double) * nc * c->m);
        if (nl == NULL)
            goto nomem;
        r->logn = nl;
        c->cap = nc;
    }
    for (a = 0; a < c->m; ++a) {
        double before = sqrt(window_inner(c, hh, t, a, a)), nrm;
        for (b = 0; b < a; ++b) /* modified Gram-Schmidt */
            combine(c, hh, y, f, a, 1.0, b, -window_inner(c, hh, t, a, b));
        nrm = sqrt(window_inner(c, hh, t, a, a));
        if (!isfinite(before) || !isfinite(nrm) || !(nrm > 1e-13 * before)) {
            snprintf(msg, msglen,
                     "tangent vector %d lost its independence at t=%.6e "
                     "(norm %.3e after orthogonalisation, %.3e before): more "
                     "exponents than the history discretisation resolves, "
                     "or a non-finite tangent", a + 1, t, nrm, before);
            return DDE_ERR_TANGENT;
        }
        combine(c, hh, y, f, a, 1.0 / nrm, a, 0.0);
        r->logn[(size_t)r->count * c->m + a] = log(nrm);
    }
    r->t[r->count++] = t;
    c->next = t + c->interval;
    return 0;
nomem:
    snprintf(msg, msglen, "out of memory at t=%.6e", t);
    return DDE_ERR_MEMORY;
}

int dde_lyapunov(const dde_model *model, const double *p, double t0,
                 double t1, const dde_history_spec *hist,
                 const dde_options *opt, int m, double interval,
                 dde_result *res, dde_lyap_record *rec)
{
    tangent_ctx c;
    dde_augment aug;
    dde_history_spec hs;
    double *mem = NULL;
    int k, n, nd, rc;
    size_t nmem;

    if (res == NULL || rec == NULL)
        return DDE_ERR_BAD_INPUT;
    memset(res, 0, sizeof(*res));
    memset(rec, 0, sizeof(*rec));
    memset(&c, 0, sizeof(c));
#define BADT(...)                                                       \
    do {                                                                \
        snprintf(res->message, sizeof(res->message), __VA_ARGS__);      \
        res->status = DDE_ERR_BAD_INPUT;                                \
        return DDE_ERR_BAD_INPUT;                                       \
    } while (0)
    if (model == NULL || p == NULL || hist == NULL || opt == NULL)
        BADT("model, p, hist and opt must not be NULL");
    if (model->n <= 0 || model->nd <= 0 || model->delay_index == NULL)
        BADT("Lyapunov exponents need a model with n > 0 states and at least "
             "one delay (nd=%d)", model->nd);
    if (model->jac_u == NULL || model->jac_ud == NULL)
        BADT("the tangent equations need model->jac_u and model->jac_ud");
    if (opt->method < 0 || opt->method >= dde_method_count())
        BADT("opt->method=%d is not a method index", opt->method);
    if (strcmp(dde_method_name(opt->method), "rodas4") == 0 &&
        model->d2 == NULL)
        BADT("rodas4 on the tangent equations needs model->d2");
    if (m < 1 || m > 4096)
        BADT("m=%d tangent vectors: must be in [1, 4096]", m);
    if ((long)model->n * (1 + m) > 65536)
        BADT("n*(1+m)=%ld augmented states is too many", (long)model->n * (1 + m));
    if (!isfinite(interval) || !(interval > 0.0))
        BADT("interval=%g must be finite and > 0", interval);
    n = model->n;
    nd = model->nd;
    c.taumax = 0.0;
    for (k = 0; k < nd; ++k) {
        int di = model->delay_index[k];
        if (di < 0 || di >= model->np)
            BADT("model->delay_index[%d]=%d is not a parameter index", k, di);
        if (!isfinite(p[di]) || !(p[di] > 0.0))
            BADT("delay tau_%d = %g must be finite and > 0", k, p[di]);
        c.taumax = fmax(c.taumax, p[di]);
    }
    if (!isfinite(t0) || !isfinite(t1) || !(t1 > t0))
        BADT("need finite t0 < t1 (got %g, %g)", t0, t1);
    if (dde_history_check_spec(hist, n, t0, res->message,
                               sizeof(res->message)) != 0) {
        res->status = DDE_ERR_BAD_INPUT;
        return DDE_ERR_BAD_INPUT;
    }
#undef BADT

    c.model = model;
    c.p = p;
    c.n = n;
    c.nd = nd;
    c.m = m;
    c.N = n * (1 + m);
    c.nx = n * (1 + nd);
    c.t0 = t0;
    c.interval = interval;
    c.next = t0 + fmax(interval, c.taumax);
    c.rec = rec;
    nmem = (size_t)nd * n + (size_t)n * n + (size_t)nd * n * n
           + 2 * (size_t)c.nx + n + 2 * NC;
    mem = malloc(sizeof(double) * nmem);
    if (mem == NULL || dde_history_init(&c.base, n, t0, c.taumax, hist) != 0) {
        free(mem);
        dde_history_free(&c.base);
        snprintf(res->message, sizeof(res->message), "out of memory");
        res->status = DDE_ERR_MEMORY;
        return DDE_ERR_MEMORY;
    }
    c.ub = mem;
    c.J = c.ub + (size_t)nd * n;
    c.Jd = c.J + (size_t)n * n;
    c.q = c.Jd + (size_t)nd * n * n;
    c.d2 = c.q + 2 * (size_t)c.nx;
    c.wts = c.d2 + n;

    memset(&hs, 0, sizeof(hs));
    hs.kind = DDE_HIST_CALLBACK;
    hs.fn = tangent_history;
    hs.ctx = &c;
    aug.n = c.N;
    aug.ctx = &c;
    aug.rhs = tangent_rhs;
    aug.jac_u = tangent_jac_u;
    aug.jac_ud = tangent_jac_ud;
    aug.on_accept = renormalise;

    rc = dde_solve_augmented(model, &aug, p, t0, t1, &hs, opt, res);
    if (rc == DDE_ERR_HISTORY && c.base.msg[0] != '\0')
        snprintf(res->message, sizeof(res->message), "%s", c.base.msg);
    dde_history_free(&c.base);
    free(mem);
    return rc;
}

void dde_lyap_record_free(dde_lyap_record *rec)
{
    if (rec == NULL)
        return;
    free(rec->t);
    free(rec->logn);
    memset(rec, 0, sizeof(*rec));
}
