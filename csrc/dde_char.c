/*
 * dde_char.c -- complex evaluation of the characteristic function from its
 * emitted real coefficients (see dde_char.h).
 *
 * Reference: J. K. Hale & S. M. Verduyn Lunel, Introduction to Functional
 * Differential Equations (1993), Ch. 7 (characteristic equation of linear
 * autonomous RFDEs).
 */
#include <math.h>

#include "dde_char.h"
#include "dde_linalg.h"

size_t dde_char_work_size(const dde_model *m)
{
    if (m == NULL || m->char_nterms <= 0)
        return 1;
    size_t nc = (size_t)m->char_nterms * (size_t)(m->char_degree + 1);
    return nc * (size_t)(1 + m->np);
}

int dde_char_eval(const dde_model *m, const double *p, double complex lam,
                  double complex *D, double complex *dD_dlam,
                  double complex *dD_dp, double *work)
{
    if (m == NULL || m->char_nterms <= 0 || m->char_coef == NULL)
        return DDE_CHAR_ERR_NONE;
    const int nt = m->char_nterms, deg = m->char_degree, np = m->np, nd = m->nd;
    const int ncoef = nt * (deg + 1);
    double *c = work;
    double *cdp = work + ncoef;
    if (m->char_coef(p, c) != 0)
        return DDE_CHAR_ERR_KERNEL;
    if (dD_dp != NULL && m->char_coef_dp(p, cdp) != 0)
        return DDE_CHAR_ERR_KERNEL;
    for (int i = 0; i < ncoef; ++i)
        if (!isfinite(c[i]))
            return DDE_CHAR_ERR_KERNEL;

    double complex sum = 0, dsum = 0;
    if (dD_dp != NULL)
        for (int l = 0; l < np; ++l)
            dD_dp[l] = 0;
    for (int t = 0; t < nt; ++t) {
        const double *ct = c + t * (deg + 1);
        /* Horner for c_m(lam) and c_m'(lam) */
        double complex v = ct[deg], dv = 0;
        for (int j = deg - 1; j >= 0; --j) {
            dv = dv * lam + v;
            v = v * lam + ct[j];
        }
        double s = 0;  /* sum_k m_k tau_k */
        for (int k = 0; k < nd; ++k)
            s += m->char_powers[t * nd + k] * p[m->delay_index[k]];
        double complex E = cexp(-lam * s);
        sum += v * E;
        dsum += (dv - s * v) * E;
        if (dD_dp != NULL) {
            for (int l = 0; l < np; ++l) {
                double complex dvl = 0;
                for (int j = deg; j >= 0; --j)
                    dvl = dvl * lam + cdp[(t * (deg + 1) + j) * np + l];
                dD_dp[l] += dvl * E;
            }
            /* a delay parameter also enters through the exponential */
            for (int k = 0; k < nd; ++k) {
                int mk = m->char_powers[t * nd + k];
                if (mk != 0)
                    dD_dp[m->delay_index[k]] += -lam * (double)mk * v * E;
            }
        }
    }
    *D = sum;
    if (dD_dlam != NULL)
        *dD_dlam = dsum;
    return 0;
}

/* J = jac_u + sum_k jac_ud_k and f at the constant state u (ud = u, ..., u). */
static int eq_residual(const dde_model *m, const double *p, const double *u,
                       double *ud, double *f, double *J, double *Jd)
{
    const int n = m->n, nd = m->nd;
    for (int k = 0; k < nd; ++k)
        for (int i = 0; i < n; ++i)
            ud[k * n + i] = u[i];
    if (m->rhs(0.0, u, ud, p, f) != 0)
        return DDE_EQ_ERR_KERNEL;
    if (J != NULL) {
        if (m->jac_u(0.0, u, ud, p, J) != 0)
            return DDE_EQ_ERR_KERNEL;
        if (nd > 0) {
            if (m->jac_ud(0.0, u, ud, p, Jd) != 0)
                return DDE_EQ_ERR_KERNEL;
            for (int k = 0; k < nd; ++k)
                for (int i = 0; i < n * n; ++i)
                    J[i] += Jd[k * n * n + i];
        }
        for (int i = 0; i < n * n; ++i)
            if (!isfinite(J[i]))
                return DDE_EQ_ERR_KERNEL;
    }
    for (int i = 0; i < n; ++i)
        if (!isfinite(f[i]))
            return DDE_EQ_ERR_KERNEL;
    return 0;
}

static double norm_inf(int n, const double *x)
{
    double r = 0;
    for (int i = 0; i < n; ++i)
        r = fmax(r, fabs(x[i]));
    return r;
}

static int newton_from(const dde_model *m, const double *p, const double *guess, double *u);

/* The last equilibrium each thread converged to: the second start when Newton
 * from the guess fails, i.e. continuation along the parameter path an analysis
 * walks (lines, curves).  Results from the guess never depend on it. */
#define DDE_EQ_LAST_MAX 64
static __thread const dde_model *eq_last_model = NULL;
static __thread double eq_last[DDE_EQ_LAST_MAX];

int dde_equilibrium_newton(const dde_model *m, const double *p, const double *guess,
                           double *u)
{
    int rc = newton_from(m, p, guess, u);
    if (rc == DDE_EQ_ERR_NOCONV && eq_last_model == m && m->n <= DDE_EQ_LAST_MAX)
        rc = newton_from(m, p, eq_last, u);
    if (rc == DDE_EQ_ERR_NOCONV && m->n <= DDE_EQ_LAST_MAX) {
        /* Newton stalled at a minimum of |f| (no root on that side, e.g. beyond a
         * fold): fixed further starts, guess + c (1 + |guess|), in this order */
        static const double cs[6] = {1.0, -1.0, 4.0, -4.0, 16.0, -16.0};
        double g[DDE_EQ_LAST_MAX];
        for (int k = 0; k < 6 && rc == DDE_EQ_ERR_NOCONV; ++k) {
            for (int i = 0; i < m->n; ++i) {
                double gi = guess != NULL && isfinite(guess[i]) ? guess[i] : 0.0;
                g[i] = gi + cs[k] * (1.0 + fabs(gi));
            }
            rc = newton_from(m, p, g, u);
        }
    }
    if (rc == 0 && m->n <= DDE_EQ_LAST_MAX) {
        eq_last_model = m;
        for (int i = 0; i < m->n; ++i)
            eq_last[i] = u[i];
    }
    return rc;
}

static int newton_from(const dde_model *m, const double *p, const double *guess, double *u)
{
    if (m == NULL || m->rhs == NULL || m->jac_u == NULL || m->n <= 0)
        return DDE_EQ_ERR_KERNEL;
    const int n = m->n, nd = m->nd;
    double ud[nd > 0 ? nd * n : 1], f[n], ft[n], ut[n], du[n], J[n * n];
    double Jd[nd > 0 ? nd * n * n : 1];
    int piv[n];
    for (int i = 0; i < n; ++i)
        u[i] = guess != NULL && isfinite(guess[i]) ? guess[i] : 0.0;
    int rc = eq_residual(m, p, u, ud, f, J, Jd);
    if (rc != 0)
        return rc;
    double r = norm_inf(n, f);
    for (int it = 0; it < 100; ++it) {
        if (dde_lu_factor(n, J, piv) != 0)
            return DDE_EQ_ERR_NOCONV;
        for (int i = 0; i < n; ++i)
            du[i] = -f[i];
        dde_lu_solve(n, J, piv, du);
        /* damped step: halve until the residual decreases (Newton's own
         * quadratic convergence is untouched near the root) */
        double lam = 1.0, rt = INFINITY;
        for (int h = 0; h < 30; ++h, lam *= 0.5) {
            for (int i = 0; i < n; ++i)
                ut[i] = u[i] + lam * du[i];
            if (eq_residual(m, p, ut, ud, ft, NULL, NULL) == 0 && (rt = norm_inf(n, ft)) < r)
                break;
        }
        if (!(rt < r))  /* at rounding level the residual cannot decrease further */
            return r <= 1e-11 ? 0 : DDE_EQ_ERR_NOCONV;
        double step = lam * norm_inf(n, du);
        for (int i = 0; i < n; ++i)
            u[i] = ut[i];
        if ((rc = eq_residual(m, p, u, ud, f, J, Jd)) != 0)
            return rc;
        r = norm_inf(n, f);
        if (step <= 1e-14 * fmax(1.0, norm_inf(n, u)) || r == 0.0)
            return 0;
    }
    return DDE_EQ_ERR_NOCONV;
}

int dde_equilibrium_dp(const dde_model *m, const double *p, const double *u, double *dudp)
{
    if (m == NULL || m->jac_p == NULL || m->n <= 0)
        return DDE_EQ_ERR_KERNEL;
    const int n = m->n, nd = m->nd, np = m->np;
    double ud[nd > 0 ? nd * n : 1], f[n], J[n * n], Jd[nd > 0 ? nd * n * n : 1];
    double fp[np > 0 ? n * np : 1], col[n];
    int piv[n];
    int rc = eq_residual(m, p, u, ud, f, J, Jd);
    if (rc != 0)
        return rc;
    if (np == 0)
        return 0;
    if (m->jac_p(0.0, u, ud, p, fp) != 0)
        return DDE_EQ_ERR_KERNEL;
    if (dde_lu_factor(n, J, piv) != 0)
        return DDE_EQ_ERR_NOCONV;
    for (int l = 0; l < np; ++l) {
        for (int i = 0; i < n; ++i)
            col[i] = -fp[i * np + l];
        dde_lu_solve(n, J, piv, col);
        for (int i = 0; i < n; ++i) {
            if (!isfinite(col[i]))
                return DDE_EQ_ERR_KERNEL;
            dudp[i * np + l] = col[i];
        }
    }
    return 0;
}
