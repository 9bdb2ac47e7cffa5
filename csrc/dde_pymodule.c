/*
 * dde_pymodule.c -- the extension module: its method table and init.
 *
 * The methods live in the glue files of their area (dde_py_common.c,
 * dde_py_integrate.c, dde_py_stability.c, dde_py_charts.c, dde_py_mms.c); only the glue
 * includes Python.h.  The module name is set at compile time
 * (DDE_MODULE_NAME), so the built-in models and each user model compile into
 * separate extensions.
 */
#include "dde_py_common.h"

#ifndef DDE_MODULE_NAME
#define DDE_MODULE_NAME _dde
#endif
#define DDE_STR2(x) #x
#define DDE_STR(x) DDE_STR2(x)
#define DDE_CAT2(a, b) a##b
#define DDE_CAT(a, b) DDE_CAT2(a, b)

static PyMethodDef module_methods[] = {
    {"models", dde_py_models, METH_NOARGS, "Names of the models compiled into this extension."},
    {"info", dde_py_info, METH_VARARGS, "info(name) -> dict describing a compiled model."},
    {"kernel", dde_py_kernel, METH_VARARGS,
     "kernel(name, role, t, u, ud, p) -> bytes: evaluate rhs, jac_u or jac_ud."},
    {"solve", dde_py_solve, METH_VARARGS, "Integrate a DDE (see codegen.simulate.integrate)."},
    {"settle", dde_py_settle, METH_VARARGS,
     "settle(name, p, hist, rtol, atol, method, max_steps, max_output_bytes, t_settle, window, t_max, "
     "tol, amp_tol, dt_eval, dt_hist, measure) -> dict: one point of a continuation by simulation."},
    {"methods", dde_py_methods, METH_NOARGS, "Integration methods: {name: order}."},
    {"dense_eval", dde_py_dense_eval, METH_VARARGS,
     "dense_eval(n, ncoef, piece_t, piece_h, piece_c, t) -> (values, derivatives) as bytes."},
    {"char_eval", dde_py_char_eval, METH_VARARGS,
     "char_eval(name, p, lam, with_dp) -> (D, dD/dlam, dD/dp or None)."},
    {"mms", dde_py_mms, METH_VARARGS, "mms(name, p, omega) -> (Re/Im alpha per parameter..., Re beta, Im beta)."},
    {"dkernel", dde_py_dkernel, METH_VARARGS, "dkernel(name, order, u, ud, p, q) -> directional derivative."},
    {"char_coef", dde_py_char_coef, METH_VARARGS,
     "char_coef(name, p) -> (nterms, degree, powers, coefficients as bytes)."},
    {"equilibrium", dde_py_equilibrium, METH_VARARGS,
     "equilibrium(name, p, guess or None) -> (u* bytes, d u* / d p bytes or None)."},
    {"equilibrium_guess", dde_py_equilibrium_guess, METH_VARARGS,
     "equilibrium_guess(name, guess or None) -> previous start of the equilibrium Newton (bytes)."},
    {"hopf_newton", dde_py_hopf_newton, METH_VARARGS,
     "hopf_newton(name, p, ivary, omega, tol, maxit) -> dict."},
    {"lyapunov", dde_py_lyapunov, METH_VARARGS,
     "lyapunov(name, p, t0, t1, hist, rtol, atol, first_step, max_step, max_steps, method, "
     "disc_order, n, interval) -> dict of renormalisation times and log-norms."},
    {"hopf_continue", dde_py_hopf_continue, METH_VARARGS, "Pseudo-arclength continuation of a Hopf curve."},
    {"hopf_line", dde_py_hopf_line, METH_VARARGS,
     "hopf_line(name, p, ivary, lo, hi, grid, tol) -> dict: every Hopf point on a line."},
    {"hopf_chart", dde_py_hopf_chart, METH_VARARGS, "Every Hopf curve of a box: seeding and continuation."},
    {"chart_label", dde_py_chart_label, METH_VARARGS, "Unstable-root counts on a grid from the Hopf curves."},
    {"orbit_assemble", dde_py_orbit_assemble, METH_VARARGS,
     "orbit_assemble(name, p, mesh, degree, y, period, ivary, jacobian) -> (status, res, dres_dP, "
     "dres_dpar, rows, cols, vals): collocation residual and Jacobian of a periodic orbit."},
    {NULL, NULL, 0, NULL}
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, DDE_STR(DDE_MODULE_NAME),
    "Compiled DDE kernels and integration core.", -1, module_methods,
    NULL, NULL, NULL, NULL
};

PyMODINIT_FUNC DDE_CAT(PyInit_, DDE_MODULE_NAME)(void)
{
    return PyModule_Create(&module_def);
}
