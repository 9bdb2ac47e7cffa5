/*
 * dde_kernel.h -- the tiny stable interface between emitted model kernels and
 * the integration core.
 *
 * Emitted kernels (generated/<model>_kernels.c) implement `dde_kernel` functions
 * and describe themselves with one `dde_model` table.  They never allocate, do
 * no I/O and never touch Python: the caller owns every buffer.
 *
 * Layout conventions (all row-major, all double):
 *   u[n]            current state
 *   ud[nd*n]        delayed states, ud[k*n + i] = u_i(t - tau_k)
 *   p[np]           parameters, in the model's parameter order
 *   rhs   out[n]
 *   jac_u out[n*n]       out[i*n + j]         = d f_i / d u_j
 *   jac_ud out[nd*n*n]   out[k*n*n + i*n + j] = d f_i / d u_j(t - tau_k)
 *   jac_p out[n*np]      out[i*np + l]        = d f_i / d p_l (delayed states fixed)
 */
#ifndef DDE_KERNEL_H
#define DDE_KERNEL_H

#ifdef __cplusplus
extern "C" {
#endif

/* Returns 0 on success, non-zero when the kernel could not evaluate. */
typedef int (*dde_kernel)(double t, const double *u, const double *ud,
                          const double *p, double *out);

/* Parameter-only kernels (characteristic-function coefficients). */
typedef int (*dde_pkernel)(const double *p, double *out);

/* Kernels at a Hopf frequency (MMS coefficients). */
typedef int (*dde_wkernel)(const double *p, double omega, double *out);

/* Directional derivatives of f in the stacked X = (u, ud): q holds the
 * directions one after another (nx = n*(1+nd) each). */
typedef int (*dde_dkernel)(const double *u, const double *ud, const double *p,
                           const double *q, double *out);

typedef struct dde_model {
    const char *name;
    int n;                       /* number of states */
    int np;                      /* number of parameters */
    int nd;                      /* number of constant delays */
    const int *delay_index;      /* nd entries: tau_k = p[delay_index[k]] */
    const char *const *state_names;
    const char *const *param_names;
    const double *param_defaults;
    int autonomous;              /* 1: f has no explicit dependence on t */
    dde_kernel rhs;
    dde_kernel jac_u;
    dde_kernel jac_ud;
    /* Characteristic function at the equilibrium (optional: char_nterms = 0
     * when the model has no closed-form equilibrium):
     *   D(lam) = sum_m c_m(lam) exp(-lam sum_k m_k tau_k),
     *   c_m(lam) = sum_j coef[m*(char_degree+1) + j] lam^j.
     * char_powers[m*nd + k] = m_k.  char_coef writes nterms*(degree+1)
     * values; char_coef_dp their Jacobian with respect to p, row-major
     * (coefficient-major): out[(m*(degree+1) + j)*np + l]. */
    int char_nterms;
    int char_degree;
    const int *char_powers;
    dde_pkernel char_coef;
    dde_pkernel char_coef_dp;
    /* MMS slow-flow coefficients at a Hopf point (NULL when not derived):
     * out[2l], out[2l+1] = Re, Im alpha for parameter l; out[2np], out[2np+1]
     * = Re, Im beta, with phi normalised to phi_1 = 1. */
    dde_wkernel mms;
    /* second and third directional derivatives of f: out[n] */
    dde_dkernel d2;
    dde_dkernel d3;
    /* parameter Jacobian of f (periodic-orbit continuation); may be NULL */
    dde_kernel jac_p;
    /* Exact zero test of the delayed terms, derived symbolically at build time:
     * delay_gate[k] = l >= 0 when every entry of d f / d u(t - tau_k) vanishes
     * identically for p[l] == 0 (a feedback gain), DDE_GATE_NEVER (-2) when the
     * entries vanish for all parameters, DDE_GATE_NONE (-1) otherwise.
     * NULL (hand-written models): nothing is known, the terms are evaluated. */
    const int *delay_gate;
    /* content hash of the model's equations (codegen/models/identity.py):
     * the driver compares it with the model it was asked to run */
    const char *hash;
    /* The equilibrium u*(p), out[n], and its parameter Jacobian d u* / d p,
     * out[n*np] row-major (out[i*np + l] = d u*_i / d p_l): emitted from the
     * closed form, else Newton on rhs from eq_guess (dde_char.c).  NULL in
     * hand-written models.  eq_guess (n values, may be NULL) is the start of
     * that Newton; the driver may overwrite it (the equilibrium a user names). */
    dde_pkernel equilibrium;
    dde_pkernel equilibrium_dp;
    double *eq_guess;
} dde_model;

#define DDE_GATE_NONE (-1)
#define DDE_GATE_NEVER (-2)

#ifdef __cplusplus
}
#endif

#endif /* DDE_KERNEL_H */
