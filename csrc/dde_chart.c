/*
 * dde_chart.c -- Hopf points on lines, Hopf curves of a whole box and region
 * labels in one call each (see dde_chart.h).
 *
 * References: K. L. Cooke & P. van den Driessche, Funkcialaj Ekvacioj 29
 * (1986) 77-90 (crossing polynomial |P(iw)|^2 - |Q(iw)|^2, stability
 * switches); O. Aberth, Math. Comp. 27 (1973) 339-344 and L. W. Ehrlich,
 * Comm. ACM 10 (1967) 107-108 (simultaneous polynomial roots).
 *
 * The algorithms reproduce the reference implementations of the Python
 * driver step by step (same grids, same bisection rule, same interpolation
 * and deduplication), so the two agree to the Newton tolerance.
 */
#include <complex.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dde_char.h"
#include "dde_chart.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define MAXD DDE_CHART_MAXDEG

/* ------------------------------------------------------------ polynomials */

static double peval(int deg, const double *a, double x)
{
    double v = a[deg];
    for (int j = deg - 1; j >= 0; --j)
        v = v * x + a[j];
    return v;
}

static int real_roots_rec(int deg, const double *a, double *r)
{
    while (deg > 0 && a[deg] == 0)
        --deg;
    if (deg <= 0)
        return 0;
    if (deg == 1) {
        r[0] = -a[0] / a[1];
        return isfinite(r[0]) ? 1 : 0;
    }
    double d[MAXD + 1], crit[MAXD + 1];
    for (int j = 0; j < deg; ++j)
        d[j] = (j + 1) * a[j + 1];
    int nc = real_roots_rec(deg - 1, d, crit);
    if (nc < 0)
        return nc;
    double B = 0;  /* Cauchy bound on the roots */
    for (int j = 0; j < deg; ++j)
        B = fmax(B, fabs(a[j] / a[deg]));
    B += 1;
    if (!isfinite(B))
        return -1;
    double pts[MAXD + 2];
    int np = 0;
    pts[np++] = -B;
    for (int k = 0; k < nc; ++k)
        if (crit[k] > -B && crit[k] < B)
            pts[np++] = crit[k];
    pts[np++] = B;
    int nr = 0;
    for (int k = 0; k + 1 < np; ++k) {
        double u = pts[k], v = pts[k + 1];
        double fu = peval(deg, a, u), fv = peval(deg, a, v);
        if (fu == 0) {
            if (nr == 0 || r[nr - 1] != u)
                r[nr++] = u;
            continue;
        }
        if (fv == 0) {
            if (k + 2 == np)
                r[nr++] = v;
            continue;
        }
        if ((fu < 0) == (fv < 0))
            continue;
        /* the interval holds exactly one simple root: Newton safeguarded by the
         * bracket (bisection when a step leaves it), to the last bits */
        double x = 0.5 * (u + v);
        for (int it = 0; it < 200; ++it) {
            double f = a[deg], df = 0;
            for (int j = deg - 1; j >= 0; --j) {
                df = df * x + f;
                f = f * x + a[j];
            }
            if (f == 0)
                break;
            if ((f < 0) == (fu < 0))
                u = x;
            else
                v = x;
            double xn = df != 0 ? x - f / df : 0.5 * (u + v);
            if (!(xn > u && xn < v))
                xn = 0.5 * (u + v);
            const int tiny = fabs(xn - x) <= 4 * DBL_EPSILON * fabs(x)
                             || !(v - u > 4 * DBL_EPSILON * fmax(fabs(u), fabs(v)));
            if (xn == x || tiny) {
                x = xn;
                break;
            }
            x = xn;
        }
        r[nr++] = x;
    }
    return nr;
}

int dde_poly_real_roots(int deg, const double *a, double *roots)
{
    if (deg < 0 || deg > MAXD || a == NULL || roots == NULL)
        return -1;
    for (int j = 0; j <= deg; ++j)
        if (!isfinite(a[j]))
            return -1;
    return real_roots_rec(deg, a, roots);
}

int dde_poly_roots(int deg, const double *a, double complex *z)
{
    if (deg < 0 || deg > MAXD || a == NULL || z == NULL || a[deg] == 0 || !isfinite(a[deg]))
        return DDE_CHART_ERR_ROOTS;
    if (deg == 0)
        return 0;
    double c[MAXD + 1];
    for (int j = 0; j <= deg; ++j) {
        c[j] = a[j] / a[deg];
        if (!isfinite(c[j]))
            return DDE_CHART_ERR_ROOTS;
    }
    if (deg == 1) {
        z[0] = -c[0];
        return 0;
    }
    /* start on a circle of the geometric-mean radius, off the axes */
    double R = 0;
    for (int j = 0; j < deg; ++j)
        R = fmax(R, pow(fabs(c[j]), 1.0 / (deg - j)));
    if (!(R > 0))
        R = 1;
    double rad = fabs(c[0]) > 0 ? pow(fabs(c[0]), 1.0 / deg) : R * 0.5;
    rad = fmin(fmax(rad, 1e-3 * R), R);
    for (int k = 0; k < deg; ++k)
        z[k] = rad * cexp(I * (2 * M_PI * k / deg + 0.4));
    int done = 0;
    for (int it = 0; it < 500 && !done; ++it) {
        double worst = 0;
        for (int k = 0; k < deg; ++k) {
            double complex v = 1, dv = 0;
            for (int j = deg - 1; j >= 0; --j) {
                dv = dv * z[k] + v;
                v = v * z[k] + c[j];
            }
            if (v == 0)
                continue;
            double complex ratio = v / dv, s = 0;
            for (int j = 0; j < deg; ++j)
                if (j != k)
                    s += 1.0 / (z[k] - z[j]);
            double complex w = ratio / (1.0 - ratio * s);
            if (!isfinite(creal(w)) || !isfinite(cimag(w)))
                w = ratio;
            z[k] -= w;
            double sc = cabs(z[k]);
            worst = fmax(worst, cabs(w) / (sc > 0 ? sc : 1));
        }
        if (worst < 1e-15)
            done = 1;
    }
    for (int k = 0; k < deg; ++k) {
        if (!isfinite(creal(z[k])) || !isfinite(cimag(z[k])))
            return DDE_CHART_ERR_ROOTS;
        for (int pol = 0; pol < 2; ++pol) {  /* Newton polish on the monic polynomial */
            double complex v = 1, dv = 0;
            for (int j = deg - 1; j >= 0; --j) {
                dv = dv * z[k] + v;
                v = v * z[k] + c[j];
            }
            if (dv != 0 && v != 0) {
                double complex zn = z[k] - v / dv;
                if (isfinite(creal(zn)) && isfinite(cimag(zn)))
                    z[k] = zn;
            }
        }
    }
    return done ? 0 : DDE_CHART_ERR_ROOTS;
}

/* ------------------------------------------------------------ P and Q */

int dde_chart_pq(const dde_model *m, const double *p, double *P, double *Q, int *deg)
{
    if (m == NULL || m->char_nterms <= 0 || m->char_coef == NULL)
        return DDE_CHAR_ERR_NONE;
    const int nt = m->char_nterms, d = m->char_degree;
    if (m->nd != 1 || nt > 2 || d > MAXD || d < 0
        || (nt == 2 && (m->char_powers[0] != 0 || m->char_powers[1] != 1)))
        return DDE_CHART_ERR_FORM;
    double c[2 * (MAXD + 1)];
    if (m->char_coef(p, c) != 0)
        return DDE_CHAR_ERR_KERNEL;
    for (int j = 0; j <= d; ++j) {
        P[j] = c[j];
        Q[j] = nt == 2 ? c[d + 1 + j] : 0.0;
    }
    *deg = d;
    return 0;
}

static int all_finite(int n, const double *a)
{
    for (int j = 0; j < n; ++j)
        if (!isfinite(a[j]))
            return 0;
    return 1;
}

static int all_zero(int n, const double *a)
{
    for (int j = 0; j < n; ++j)
        if (a[j] != 0)
            return 0;
    return 1;
}

/* roots of P (trailing zero coefficients trimmed); *nr roots */
static int roots_of_P(int deg, const double *P, double complex *r, int *nr)
{
    int d = deg;
    while (d > 0 && P[d] == 0)
        --d;
    *nr = d;
    if (d == 0)
        return P[0] != 0 ? 0 : DDE_CHART_ERR_ROOTS;
    return dde_poly_roots(d, P, r);
}

int dde_chart_ode_count(const dde_model *m, const double *p, int *count)
{
    double P[MAXD + 1], Q[MAXD + 1];
    int deg, rc;
    *count = -1;
    if ((rc = dde_chart_pq(m, p, P, Q, &deg)) != 0)
        return rc;
    if (!all_finite(deg + 1, P) || !all_finite(deg + 1, Q))
        return DDE_CHAR_ERR_KERNEL;
    if (!all_zero(deg + 1, Q))
        return 0;
    double complex r[MAXD];
    int nr;
    if ((rc = roots_of_P(deg, P, r, &nr)) != 0)
        return rc;
    int c = 0;
    for (int k = 0; k < nr; ++k)
        c += creal(r[k]) > 0;
    *count = c;
    return 1;
}

/* ------------------------------------------------------------ Hopf points on a line */

enum { S_NONFINITE = 0, S_ODE = 1, S_DDE = 2 };

typedef struct {
    int mode, nb;
    double w[MAXD], ph[MAXD];
} sample;

typedef struct {
    const dde_model *m;
    double *p;        /* working parameters */
    int iv, iT;
    double *fq, *fw;  /* found brackets */
    long nfound, cap;
    int full;
} line_ctx;

static void take_sample(line_ctx *L, double q, sample *s)
{
    double P[MAXD + 1], Q[MAXD + 1];
    int deg;
    L->p[L->iv] = q;
    s->nb = 0;
    s->mode = S_NONFINITE;
    if (dde_chart_pq(L->m, L->p, P, Q, &deg) != 0 || !all_finite(deg + 1, P) || !all_finite(deg + 1, Q))
        return;
    if (all_zero(deg + 1, Q)) {
        /* no delayed term: branches are the roots of P in the upper half-plane,
         * sorted by frequency, and their real parts vanish at the Hopf points */
        double complex r[MAXD];
        int nr;
        s->mode = S_ODE;
        if (roots_of_P(deg, P, r, &nr) != 0) {
            s->mode = S_NONFINITE;
            return;
        }
        for (int k = 0; k < nr; ++k) {
            if (!(cimag(r[k]) > 1e-12))
                continue;
            int at = s->nb++;
            while (at > 0 && s->w[at - 1] > cimag(r[k])) {
                s->w[at] = s->w[at - 1];
                s->ph[at] = s->ph[at - 1];
                --at;
            }
            s->w[at] = cimag(r[k]);
            s->ph[at] = creal(r[k]);
        }
        return;
    }
    s->mode = S_DDE;
    /* crossing polynomial in s = w^2: G_k = sum_{i+j=2k} (-1)^(k+j) (P_i P_j - Q_i Q_j) */
    double G[MAXD + 1], rs[MAXD + 1];
    for (int k = 0; k <= deg; ++k) {
        double g = 0;
        for (int i = 0; i <= deg; ++i) {
            int j = 2 * k - i;
            if (j < 0 || j > deg)
                continue;
            double sg = ((k + j) % 2 == 0) ? 1.0 : -1.0;
            g += sg * (P[i] * P[j] - Q[i] * Q[j]);
        }
        G[k] = g;
    }
    int nr = dde_poly_real_roots(deg, G, rs);
    if (nr < 0) {
        s->mode = S_NONFINITE;
        return;
    }
    const double T = L->p[L->iT];
    for (int k = 0; k < nr; ++k) {
        if (!(rs[k] > 1e-20))
            continue;
        double w = nearbyint(sqrt(rs[k]) * 1e12) / 1e12;  /* unique to 12 decimals */
        if (!(w > 1e-10) || (s->nb > 0 && s->w[s->nb - 1] == w))
            continue;
        double complex lam = I * w, pv = P[deg], qv = Q[deg];
        for (int j = deg - 1; j >= 0; --j) {
            pv = pv * lam + P[j];
            qv = qv * lam + Q[j];
        }
        s->w[s->nb] = w;
        s->ph[s->nb] = carg(-pv / qv * cexp(I * w * T));
        s->nb++;
    }
}

static void add_found(line_ctx *L, double q, double w)
{
    if (L->nfound >= L->cap) {
        L->full = 1;
        return;
    }
    L->fq[L->nfound] = q;
    L->fw[L->nfound] = w;
    L->nfound++;
}

static void scan(line_ctx *L, double qa, const sample *sa, double qb, const sample *sb, int depth)
{
    int ok = sa->mode == sb->mode && sa->nb == sb->nb;
    for (int i = 0; ok && i < sa->nb; ++i) {
        double d = fabs(sa->ph[i] - sb->ph[i]);
        if (!isfinite(sa->ph[i]) || !isfinite(sb->ph[i])
            || !(d < M_PI / 4 || fabs(d - 2 * M_PI) < M_PI / 4))
            ok = 0;
    }
    if (!ok && depth < 12) {
        double qm = 0.5 * (qa + qb);
        sample sm;
        take_sample(L, qm, &sm);
        scan(L, qa, sa, qm, &sm, depth + 1);
        scan(L, qm, &sm, qb, sb, depth + 1);
        return;
    }
    if (sa->mode == sb->mode && sa->nb != sb->nb) {
        /* A pair of crossing frequencies is born (or dies) inside this shortest interval: a Hopf
           point between the birth and the next sample leaves no sign change of the phase to
           bracket (e.g. a stability lobe near its lowest point), so every branch of the side
           that has them goes to Newton; a candidate that does not converge is dropped. */
        const sample *sw = sa->nb > sb->nb ? sa : sb;
        double qw = sa->nb > sb->nb ? qa : qb;
        for (int i = 0; i < sw->nb; ++i)
            add_found(L, qw, sw->w[i]);
    }
    int nb = sa->nb < sb->nb ? sa->nb : sb->nb;
    for (int i = 0; i < nb; ++i) {
        double pa = sa->ph[i], pb = sb->ph[i];
        if (pa == 0.0) {
            add_found(L, qa, sa->w[i]);
        } else if (pa * pb < 0 && fabs(pa - pb) < M_PI) {
            double s = pa / (pa - pb);
            add_found(L, qa + s * (qb - qa), sa->w[i] + s * (sb->w[i] - sa->w[i]));
        }
    }
}

size_t dde_hopf_line_work_size(const dde_model *m, int grid, long cap)
{
    size_t ns = (sizeof(sample) + sizeof(double) - 1) / sizeof(double);
    return dde_hopf_work_size(m) + (size_t)(m != NULL ? m->np : 0) + (size_t)(grid > 0 ? grid : 0) * ns
           + 2 * (size_t)(cap > 0 ? cap : 0);
}

static double re_dlam(const dde_model *m, const double *p, double omega, int iv, double *work)
{
    double complex D, Dl, *Dp = (double complex *)(work + dde_char_work_size(m));
    if (dde_char_eval(m, p, I * omega, &D, &Dl, Dp, work) != 0)
        return NAN;
    return creal(-Dp[iv] / Dl);
}

int dde_hopf_line(const dde_model *m, const double *p, int ivary, double lo, double hi,
                  int grid, double tol, long cap, double *value, double *omega,
                  double *re_dl, long *npts, double *work, char *msg, size_t msglen)
{
    *npts = 0;
    if (m == NULL || p == NULL || work == NULL || ivary < 0 || ivary >= m->np || !(hi > lo)
        || !isfinite(lo) || !isfinite(hi) || grid < 8 || !(tol > 0) || cap < 1) {
        snprintf(msg, msglen, "invalid argument to dde_hopf_line");
        return DDE_HOPF_ERR_INPUT;
    }
    if (m->char_nterms <= 0 || m->nd != 1 || m->char_nterms > 2 || m->char_degree > MAXD
        || (m->char_nterms == 2 && (m->char_powers[0] != 0 || m->char_powers[1] != 1))) {
        snprintf(msg, msglen, "model %s: D is not of the form P + Q exp(-lam T)", m->name);
        return DDE_CHART_ERR_FORM;
    }
    size_t hw = dde_hopf_work_size(m);
    size_t ns = (sizeof(sample) + sizeof(double) - 1) / sizeof(double);
    double *pw = work + hw;
    sample *S = (sample *)(pw + m->np);
    line_ctx L;
    L.m = m; L.p = pw; L.iv = ivary; L.iT = m->delay_index[0];
    L.fq = (double *)S + (size_t)grid * ns;
    L.fw = L.fq + cap;
    L.nfound = 0; L.cap = cap; L.full = 0;
    memcpy(pw, p, (size_t)m->np * sizeof(double));

    const double step = (hi - lo) / (grid - 1);
    for (int k = 0; k < grid; ++k)
        take_sample(&L, k == grid - 1 ? hi : (double)k * step + lo, &S[k]);
    for (int k = 0; k + 1 < grid; ++k) {
        double qa = (double)k * step + lo, qb = k + 1 == grid - 1 ? hi : (double)(k + 1) * step + lo;
        scan(&L, qa, &S[k], qb, &S[k + 1], 0);
    }
    for (int i = 0; i < S[grid - 1].nb; ++i)
        if (S[grid - 1].ph[i] == 0.0)
            add_found(&L, hi, S[grid - 1].w[i]);
    if (L.full) {
        snprintf(msg, msglen, "more than %ld Hopf brackets on the line", cap);
        return DDE_CHART_ERR_FULL;
    }

    char nmsg[256];
    long n = 0;
    const double slo = lo - 1e-9 * fmax(1, fabs(lo)), shi = hi + 1e-9 * fmax(1, fabs(hi));
    for (long f = 0; f < L.nfound; ++f) {
        memcpy(pw, p, (size_t)m->np * sizeof(double));
        pw[ivary] = L.fq[f];
        double w = L.fw[f];
        int rc = dde_hopf_newton(m, pw, ivary, &w, tol, 60, NULL, work, nmsg, sizeof nmsg);
        double q = pw[ivary];
        /* omega -> 0 is a real root through 0 (a birth at zero frequency), not a Hopf pair:
           the same floor as the sampled branches */
        if (rc != 0 || !(slo <= q && q <= shi) || !(w > 1e-10))
            continue;
        int dup = 0;
        for (long k = 0; k < n && !dup; ++k)
            if (fabs(value[k] - q) <= 1e-9 * fmax(1, fabs(q)) && fabs(omega[k] - w) <= 1e-9 * fmax(1, w))
                dup = 1;
        if (dup)
            continue;
        /* insertion sorted by (value, omega) */
        long at = n++;
        double d = re_dlam(m, pw, w, ivary, work);
        while (at > 0 && (value[at - 1] > q || (value[at - 1] == q && omega[at - 1] > w))) {
            value[at] = value[at - 1];
            omega[at] = omega[at - 1];
            re_dl[at] = re_dl[at - 1];
            --at;
        }
        value[at] = q;
        omega[at] = w;
        re_dl[at] = d;
    }
    *npts = n;
    snprintf(msg, msglen, "%ld Hopf points", n);
    return 0;
}

/* ------------------------------------------------------------ curves of a box */

size_t dde_hopf_chart_work_size(const dde_model *m, const dde_chart_options *o)
{
    if (o == NULL)
        return 0;
    return dde_hopf_line_work_size(m, o->grid, o->seed_cap) + 3 * (size_t)o->seed_cap
           + 6 * (size_t)(o->maxpts > 0 ? o->maxpts : 0) + (size_t)(m != NULL ? m->np : 0);
}

typedef struct {
    const dde_model *m;
    const double *p;
    const dde_chart_options *o;
    long cap;
    double *omega, *x, *y;
    int maxcurves;
    long *start;
    int *status;
    char *msgs;
    int nc;
    double *half, *pc, *work;  /* 6*maxpts halves, np params, continuation work */
} chart_ctx;

/* Whether the seed (xs, ys, ws) lies on a traced curve: within o->dedup (box
 * scaled) of one of its segments, at a frequency within 1% (two curves can
 * cross, or pass close, at other frequencies).  The same rule as _near in
 * codegen/analysis/curves.py. */
static int near_curves(const chart_ctx *C, double xs, double ys, double ws)
{
    const double Lx = C->o->cont.xhi - C->o->cont.xlo, Ly = C->o->cont.yhi - C->o->cont.ylo;
    const double t2 = C->o->dedup * C->o->dedup;
    for (int c = 0; c < C->nc; ++c) {
        const long a = C->start[c], b = C->start[c + 1];
        double best = INFINITY, wbest = 0.0;
        if (b - a == 1) {
            double dx = (C->x[a] - xs) / Lx, dy = (C->y[a] - ys) / Ly;
            best = dx * dx + dy * dy;
            wbest = C->omega[a];
        }
        for (long k = a; k + 1 < b; ++k) {
            double ax = (C->x[k] - xs) / Lx, ay = (C->y[k] - ys) / Ly;
            double ex = (C->x[k + 1] - C->x[k]) / Lx, ey = (C->y[k + 1] - C->y[k]) / Ly;
            double ll = ex * ex + ey * ey, s = 0.0;
            if (ll > 0) {
                s = -(ax * ex + ay * ey) / ll;
                s = s < 0 ? 0 : (s > 1 ? 1 : s);
            }
            double dx = ax + s * ex, dy = ay + s * ey, d2 = dx * dx + dy * dy;
            if (d2 < best) {  /* first minimum wins, as numpy's nanargmin */
                best = d2;
                wbest = C->omega[k] + s * (C->omega[k + 1] - C->omega[k]);
            }
        }
        if (best < t2 && fabs(wbest - ws) <= 1e-2 * fmax(fabs(ws), 1e-12))
            return 1;
    }
    return 0;
}

static int trace(chart_ctx *C, double xs, double ys, double ws)
{
    if (near_curves(C, xs, ys, ws))
        return 0;
    if (C->nc >= C->maxcurves)
        return DDE_CHART_ERR_FULL;
    const dde_chart_options *o = C->o;
    const dde_model *m = C->m;
    const long mp = o->maxpts;
    double *fw = C->half, *fx = fw + mp, *fy = fx + mp;          /* forward */
    double *bw = fy + mp, *bx = bw + mp, *by = bx + mp;          /* backward */
    memcpy(C->pc, C->p, (size_t)m->np * sizeof(double));
    C->pc[o->cont.ix] = xs;
    C->pc[o->cont.iy] = ys;
    char m1[256] = "", m2[256] = "";
    long n1 = 0, n2 = 0;
    int s1 = dde_hopf_continue(m, C->pc, &o->cont, ws, 1, mp, fw, fx, fy, &n1, C->work, m1, sizeof m1);
    int s2 = -100;
    if (s1 != DDE_HOPF_CLOSED)
        s2 = dde_hopf_continue(m, C->pc, &o->cont, ws, -1, mp, bw, bx, by, &n2, C->work, m2, sizeof m2);
    long at = C->start[C->nc];
    long len = s2 == -100 ? n1 : n2 + (n1 > 0 ? n1 - 1 : 0);
    if (at + len > C->cap)
        return DDE_CHART_ERR_FULL;
    if (s2 == -100) {
        memcpy(C->omega + at, fw, (size_t)n1 * sizeof(double));
        memcpy(C->x + at, fx, (size_t)n1 * sizeof(double));
        memcpy(C->y + at, fy, (size_t)n1 * sizeof(double));
        snprintf(C->msgs + (size_t)C->nc * DDE_CHART_MSGLEN, DDE_CHART_MSGLEN, "%s", m1);
    } else {
        long k = at;
        for (long i = n2 - 1; i >= 0; --i, ++k) {
            C->omega[k] = bw[i]; C->x[k] = bx[i]; C->y[k] = by[i];
        }
        for (long i = 1; i < n1; ++i, ++k) {
            C->omega[k] = fw[i]; C->x[k] = fx[i]; C->y[k] = fy[i];
        }
        snprintf(C->msgs + (size_t)C->nc * DDE_CHART_MSGLEN, DDE_CHART_MSGLEN,
                 "backward: %s; forward: %s", m2, m1);
    }
    C->status[2 * C->nc] = s2;
    C->status[2 * C->nc + 1] = s1;
    C->nc++;
    C->start[C->nc] = at + len;
    return 0;
}

int dde_hopf_chart(const dde_model *m, const double *p, const dde_chart_options *o,
                   long cap, double *omega, double *x, double *y, int maxcurves,
                   long *start, int *status, char *msgs, int *ncurves,
                   double *work, char *msg, size_t msglen)
{
    *ncurves = 0;
    if (m == NULL || p == NULL || o == NULL || omega == NULL || x == NULL || y == NULL || start == NULL
        || status == NULL || msgs == NULL || work == NULL || maxcurves < 1 || cap < 1 || o->lines < 2
        || o->grid < 8 || o->maxpts < 2 || o->seed_cap < 1 || !(o->seed_tol > 0) || !(o->dedup >= 0)) {
        snprintf(msg, msglen, "invalid argument to dde_hopf_chart");
        return DDE_HOPF_ERR_INPUT;
    }
    const dde_cont_options *co = &o->cont;
    if (co->ix < 0 || co->iy < 0 || co->ix >= m->np || co->iy >= m->np || co->ix == co->iy
        || !(co->xhi > co->xlo) || !(co->yhi > co->ylo)) {
        snprintf(msg, msglen, "invalid plane or box for dde_hopf_chart");
        return DDE_HOPF_ERR_INPUT;
    }
    size_t lw = dde_hopf_line_work_size(m, o->grid, o->seed_cap);
    double *sv = work + lw, *sw = sv + o->seed_cap, *sd = sw + o->seed_cap;
    chart_ctx C;
    C.m = m; C.p = p; C.o = o; C.cap = cap; C.omega = omega; C.x = x; C.y = y;
    C.maxcurves = maxcurves; C.start = start; C.status = status; C.msgs = msgs; C.nc = 0;
    C.half = sd + o->seed_cap;
    C.pc = C.half + 6 * o->maxpts;
    C.work = work;  /* the line's work is free while a seed is traced */
    start[0] = 0;
    char lmsg[256];
    for (int dirn = 0; dirn < 2; ++dirn) {
        /* dirn 0: lines x = const varying y; 1: lines y = const varying x */
        const int iline = dirn == 0 ? co->ix : co->iy, ivar = dirn == 0 ? co->iy : co->ix;
        const double a = dirn == 0 ? co->xlo : co->ylo, b = dirn == 0 ? co->xhi : co->yhi;
        const double lo = dirn == 0 ? co->ylo : co->xlo, hi = dirn == 0 ? co->yhi : co->xhi;
        const double step = (b - a) / (o->lines - 1);
        for (int li = 0; li < o->lines; ++li) {
            double lv = li == o->lines - 1 ? b : (double)li * step + a;
            double plv[64];
            if (m->np > 64) {
                snprintf(msg, msglen, "too many parameters (%d > 64)", m->np);
                return DDE_HOPF_ERR_INPUT;
            }
            memcpy(plv, p, (size_t)m->np * sizeof(double));
            plv[iline] = lv;
            long ns = 0;
            int rc = dde_hopf_line(m, plv, ivar, lo, hi, o->grid, o->seed_tol, o->seed_cap, sv, sw, sd,
                                   &ns, work, lmsg, sizeof lmsg);
            if (rc != 0) {
                snprintf(msg, msglen, "seed line %s = %.6g: %s", m->param_names[iline], lv, lmsg);
                *ncurves = C.nc;
                return rc;
            }
            for (long k = 0; k < ns; ++k) {
                double xs = dirn == 0 ? lv : sv[k], ys = dirn == 0 ? sv[k] : lv;
                rc = trace(&C, xs, ys, sw[k]);
                if (rc != 0) {
                    snprintf(msg, msglen, "output buffers full (%d curves, %ld points)", C.nc,
                             start[C.nc]);
                    *ncurves = C.nc;
                    return rc;
                }
            }
        }
    }
    *ncurves = C.nc;
    snprintf(msg, msglen, "%d curves", C.nc);
    return 0;
}

/* ------------------------------------------------------------ region labels */

#define LABEL_GRID 400

#define LABEL_CAP 4096  /* Hopf points on the left column */

size_t dde_chart_label_work_size(const dde_model *m)
{
    return dde_hopf_line_work_size(m, LABEL_GRID, LABEL_CAP) + 3 * (size_t)LABEL_CAP
           + 2 * (size_t)(m != NULL ? m->np : 0) + 2 * (size_t)(LABEL_CAP + 1);
}

int dde_chart_label(const dde_model *m, const double *p, int ix, int iy, const double *cx,
                    const double *cy, const double *cw, const long *start, int ncurves,
                    const double *gx, int nx, const double *gy, int ny, int ref0,
                    double *counts, double *work, char *msg, size_t msglen)
{
    const long cap = LABEL_CAP;
    if (m == NULL || p == NULL || start == NULL || gx == NULL || gy == NULL || counts == NULL
        || work == NULL || nx < 2 || ny < 2 || ix < 0 || iy < 0 || ix >= m->np || iy >= m->np || ix == iy
        || ncurves < 0 || m->np > 64) {
        snprintf(msg, msglen, "invalid argument to dde_chart_label");
        return DDE_HOPF_ERR_INPUT;
    }
    size_t lw = dde_hopf_line_work_size(m, LABEL_GRID, cap);
    double *hv = work + lw, *hw = hv + cap, *hd = hw + cap;
    double *pc = hd + cap, *pn = pc + m->np;
    double *ref = pn + m->np;            /* cap + 1 region references */
    double *known = ref + cap + 1;       /* cap + 1 flags */
    char lmsg[256];
    /* Hopf points along the left column split the rows into regions */
    memcpy(pc, p, (size_t)m->np * sizeof(double));
    pc[ix] = gx[0];
    long nh = 0;
    int rc = dde_hopf_line(m, pc, iy, gy[0], gy[ny - 1], LABEL_GRID, 1e-13, cap, hv, hw, hd, &nh, work,
                           lmsg, sizeof lmsg);
    if (rc != 0) {
        snprintf(msg, msglen, "left column: %s", lmsg);
        return rc;
    }
    for (long r = 0; r <= nh; ++r)
        known[r] = 0;
    int row0_region = -1;
    for (int j = 0; j < ny; ++j) {
        long r = 0;
        while (r < nh && hv[r] < gy[j])
            ++r;
        if (j == 0)
            row0_region = (int)r;
        if (!known[r]) {
            int c;
            memcpy(pc, p, (size_t)m->np * sizeof(double));
            pc[ix] = gx[0];
            pc[iy] = gy[j];
            rc = dde_chart_ode_count(m, pc, &c);
            if (rc < 0) {
                snprintf(msg, msglen, "reference count failed at %s=%.6g (status %d)", m->param_names[iy],
                         gy[j], rc);
                return rc;
            }
            if (rc == 1) {
                ref[r] = c;
                known[r] = 1;
            } else if (j == 0 && ref0 >= 0) {
                ref[r] = ref0;
                known[r] = 1;
            } else {
                long b = r - 1;
                while (b >= 0 && !known[b])
                    --b;
                if (b < 0) {
                    snprintf(msg, msglen, "a reference count at %s=%.6g, %s=%.6g is needed",
                             m->param_names[ix], gx[0], m->param_names[iy], gy[row0_region]);
                    return DDE_CHART_NEED_REF;
                }
                double v = ref[b];
                for (long k = b; k < r; ++k)
                    v += hd[k] > 0 ? 2 : -2;
                ref[r] = v;
                known[r] = 1;
            }
        }
        double *row = counts + (size_t)j * nx;
        for (int i = 0; i < nx; ++i)
            row[i] = ref[r];
        const double yv = gy[j];
        for (int c = 0; c < ncurves; ++c) {
            for (long k = start[c]; k + 1 < start[c + 1]; ++k) {
                double d0 = cy[k] - yv, d1 = cy[k + 1] - yv;
                if (!(d0 * d1 <= 0 && d0 != d1))
                    continue;
                double s = d0 / (d0 - d1);
                double xc = cx[k] + s * (cx[k + 1] - cx[k]), wc = cw[k] + s * (cw[k + 1] - cw[k]);
                memcpy(pc, p, (size_t)m->np * sizeof(double));
                pc[ix] = xc;
                pc[iy] = yv;
                memcpy(pn, pc, (size_t)m->np * sizeof(double));
                double wn = wc;
                if (dde_hopf_newton(m, pn, ix, &wn, 1e-13, 20, NULL, work, lmsg, sizeof lmsg) == 0) {
                    xc = pn[ix];
                    wc = wn;
                    pc[ix] = xc;
                }
                double dr = re_dlam(m, pc, wc, ix, work);
                double inc = dr > 0 ? 2 : -2;
                for (int i = 0; i < nx; ++i)
                    if (gx[i] >= xc)
                        row[i] += inc;
            }
        }
    }
    snprintf(msg, msglen, "%ld Hopf points on the left column", nh);
    return 0;
}
