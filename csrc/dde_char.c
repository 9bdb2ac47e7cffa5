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
