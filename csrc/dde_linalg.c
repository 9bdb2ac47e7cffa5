/*
 * dde_linalg.c -- dense LU with partial pivoting (Golub & Van Loan, Matrix
 * Computations, Alg. 3.4.1; cf. DEC/SOL in Hairer & Wanner, Solving ODEs II).
 */
#include <math.h>
#include <stddef.h>

#include "dde_linalg.h"

int dde_lu_factor(int n, double *a, int *piv)
{
    int i, j, k;
    if (n <= 0 || a == NULL || piv == NULL)
        return -1;
    for (k = 0; k < n; ++k) {
        int p = k;
        double amax = fabs(a[k * n + k]);
        double *rk, pinv;
        for (i = k + 1; i < n; ++i) {
            double v = fabs(a[i * n + k]);
            if (v > amax) {
                amax = v;
                p = i;
            }
        }
        piv[k] = p;
        /* !(amax > 0) also catches NaN pivots */
        if (!(amax > 0.0) || !isfinite(amax))
            return k + 1;
        rk = a + (size_t)k * n;
        if (p != k) {
            double *rp = a + (size_t)p * n;
            for (j = 0; j < n; ++j) {
                double tmp = rk[j];
                rk[j] = rp[j];
                rp[j] = tmp;
            }
        }
        pinv = 1.0 / rk[k];
        for (i = k + 1; i < n; ++i) {
            double *ri = a + (size_t)i * n;
            double m = ri[k] * pinv;
            ri[k] = m;
            if (m != 0.0)
                for (j = k + 1; j < n; ++j)
                    ri[j] -= m * rk[j];
        }
    }
    return 0;
}

int dde_lu_solve(int n, const double *lu, const int *piv, double *b)
{
    int i, j;
    if (n <= 0 || lu == NULL || piv == NULL || b == NULL)
        return -1;
    /* apply the row interchanges in the order they were made */
    for (i = 0; i < n; ++i) {
        int p = piv[i];
        if (p != i) {
            double tmp = b[i];
            b[i] = b[p];
            b[p] = tmp;
        }
    }
    for (i = 1; i < n; ++i) {
        const double *ri = lu + (size_t)i * n;
        double s = b[i];
        for (j = 0; j < i; ++j)
            s -= ri[j] * b[j];
        b[i] = s;
    }
    for (i = n - 1; i >= 0; --i) {
        const double *ri = lu + (size_t)i * n;
        double s = b[i];
        for (j = i + 1; j < n; ++j)
            s -= ri[j] * b[j];
        b[i] = s / ri[i];
    }
    return 0;
}
