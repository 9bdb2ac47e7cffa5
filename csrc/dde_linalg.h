/*
 * dde_linalg.h -- dense LU factorisation with partial pivoting for the small
 * iteration matrices of linearly implicit methods (n up to a few dozen).
 *
 * Reference: G. H. Golub & C. F. Van Loan, Matrix Computations, Sec. 3.4
 * (Gaussian elimination with partial pivoting); the same algorithm as DEC/SOL
 * in Hairer & Wanner, Solving ODEs II.
 *
 * Matrices are row-major, a[i*n + j].  No allocation: the caller owns a[n*n]
 * and piv[n].
 */
#ifndef DDE_LINALG_H
#define DDE_LINALG_H

/* Factor a in place into L (unit lower, below the diagonal) and U.
 * Returns 0 on success, k+1 > 0 when the k-th pivot is exactly zero (or not
 * finite), -1 on bad arguments. */
int dde_lu_factor(int n, double *a, int *piv);

/* Solve (LU) x = b in place (b[n] becomes x).  Returns 0, or -1 on bad
 * arguments. */
int dde_lu_solve(int n, const double *lu, const int *piv, double *b);

#endif /* DDE_LINALG_H */
