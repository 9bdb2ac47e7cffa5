/*
 * dde_py_stability.c -- glue for the characteristic function and the Hopf
 * root finder / continuation (csrc/dde_char.c, csrc/dde_hopf.c); the GIL is
 * released around the Newton iterations and the continuation.
 */
#include "dde_py_common.h"

#include <math.h>
#include <string.h>

#include "dde_char.h"
#include "dde_hopf.h"

/* char_eval(name, p, lam, with_dp) -> (D, dD/dlam, (dD/dp...) or None) */
PyObject *dde_py_char_eval(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    Py_complex lam;
    int with_dp;
    if (!PyArg_ParseTuple(args, "sODp", &name, &op, &lam, &with_dp))
        return NULL;
    dde_py_char_call c;
    if (dde_py_char_call_begin(name, op, dde_char_work_size, &c) != 0)
        return NULL;
    const dde_model *m = c.m;
    double complex *dp = PyMem_Malloc((size_t)(m->np > 0 ? m->np : 1) * sizeof(double complex));
    PyObject *out = NULL;
    if (dp == NULL) {
        PyErr_NoMemory();
    } else {
        double complex D, Dl;
        int rc = dde_char_eval(m, (const double *)c.p.buf, lam.real + I * lam.imag, &D, &Dl,
                               with_dp ? dp : NULL, c.work);
        if (rc != 0) {
            PyErr_Format(PyExc_ValueError, "characteristic function of %s not finite at these "
                         "parameters", name);
        } else {
            PyObject *tdp = Py_None;
            Py_INCREF(Py_None);
            if (with_dp) {
                Py_DECREF(Py_None);
                tdp = PyTuple_New(m->np);
                for (int l = 0; tdp && l < m->np; ++l)
                    PyTuple_SET_ITEM(tdp, l, PyComplex_FromDoubles(creal(dp[l]), cimag(dp[l])));
            }
            if (tdp != NULL)
                out = Py_BuildValue("(DDN)", &(Py_complex){creal(D), cimag(D)},
                                    &(Py_complex){creal(Dl), cimag(Dl)}, tdp);
        }
    }
    PyMem_Free(dp);
    dde_py_char_call_end(&c);
    return out;
}

/* char_coef(name, p) -> (nterms, degree, powers, coef bytes) */
PyObject *dde_py_char_coef(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    if (!PyArg_ParseTuple(args, "sO", &name, &op))
        return NULL;
    dde_py_char_call c;
    if (dde_py_char_call_begin(name, op, NULL, &c) != 0)
        return NULL;
    const dde_model *m = c.m;
    Py_ssize_t nc = (Py_ssize_t)m->char_nterms * (m->char_degree + 1);
    PyObject *coef = PyBytes_FromStringAndSize(NULL, nc * (Py_ssize_t)sizeof(double));
    PyObject *powers = PyTuple_New((Py_ssize_t)m->char_nterms * m->nd);
    PyObject *out = NULL;
    if (coef != NULL && powers != NULL) {
        for (Py_ssize_t i = 0; i < (Py_ssize_t)m->char_nterms * m->nd; ++i)
            PyTuple_SET_ITEM(powers, i, PyLong_FromLong(m->char_powers[i]));
        if (m->char_coef((const double *)c.p.buf, (double *)PyBytes_AS_STRING(coef)) != 0)
            PyErr_Format(PyExc_ValueError, "char_coef kernel of %s failed", name);
        else
            out = Py_BuildValue("(iiOO)", m->char_nterms, m->char_degree, powers, coef);
    }
    Py_XDECREF(coef);
    Py_XDECREF(powers);
    dde_py_char_call_end(&c);
    return out;
}

/* hopf_newton(name, p, ivary, omega, tol, maxit) -> dict */
PyObject *dde_py_hopf_newton(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    int ivary, maxit;
    double omega, tol;
    if (!PyArg_ParseTuple(args, "sOiddi", &name, &op, &ivary, &omega, &tol, &maxit))
        return NULL;
    dde_py_char_call c;
    if (dde_py_char_call_begin(name, op, dde_hopf_work_size, &c) != 0)
        return NULL;
    const dde_model *m = c.m;
    if (ivary < 0 || ivary >= m->np) {
        dde_py_char_call_end(&c);
        PyErr_Format(PyExc_ValueError, "vary index must be in [0, %d), got %d", m->np, ivary);
        return NULL;
    }
    double *p = PyMem_Malloc((size_t)m->np * sizeof(double));
    PyObject *out = NULL;
    if (p == NULL) {
        PyErr_NoMemory();
    } else {
        memcpy(p, c.p.buf, (size_t)m->np * sizeof(double));
        char msg[256];
        int iters = 0, rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_newton(m, p, ivary, &omega, tol, maxit, &iters, c.work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        out = Py_BuildValue("{s:i,s:s,s:d,s:d,s:i}", "status", rc, "message", msg, "omega", omega,
                            "value", p[ivary], "iters", iters);
    }
    PyMem_Free(p);
    dde_py_char_call_end(&c);
    return out;
}

/* hopf_continue(name, p, ix, iy, (xlo, xhi, ylo, yhi), omega0, dir,
 *               (h0, hmin, hmax), tol, maxit, maxpts) -> dict */
PyObject *dde_py_hopf_continue(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    dde_cont_options o;
    memset(&o, 0, sizeof o);
    double omega0;
    int dir;
    long maxpts;
    if (!PyArg_ParseTuple(args, "sOii(dddd)di(ddd)dil", &name, &op, &o.ix, &o.iy, &o.xlo, &o.xhi,
                          &o.ylo, &o.yhi, &omega0, &dir, &o.h0, &o.hmin, &o.hmax, &o.tol, &o.maxit,
                          &maxpts))
        return NULL;
    if (maxpts < 2 || maxpts > 10000000) {
        PyErr_Format(PyExc_ValueError, "maxpts must be in [2, 1e7], got %ld", maxpts);
        return NULL;
    }
    dde_py_char_call c;
    if (dde_py_char_call_begin(name, op, dde_hopf_work_size, &c) != 0)
        return NULL;
    const dde_model *m = c.m;
    double *buf = PyMem_Malloc((size_t)(3 * maxpts) * sizeof(double));
    PyObject *out = NULL;
    if (buf == NULL) {
        PyErr_NoMemory();
    } else {
        char msg[256] = "";
        long npts = 0;
        int rc;
        dde_py_pending pend = {NULL, NULL, NULL};
        o.interrupt = dde_py_interrupt_poll;
        o.interrupt_ctx = &pend;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_continue(m, (const double *)c.p.buf, &o, omega0, dir, maxpts, buf,
                               buf + maxpts, buf + 2 * maxpts, &npts, c.work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        if (dde_py_pending_raise(&pend) != 0) {
            /* KeyboardInterrupt (or another signal handler's exception) */
        } else if (rc == DDE_HOPF_ERR_INPUT) {
            PyErr_Format(PyExc_ValueError, "%s", msg);
        } else {
            PyObject *w = dde_py_bytes_of(buf, npts), *x = dde_py_bytes_of(buf + maxpts, npts),
                     *y = dde_py_bytes_of(buf + 2 * maxpts, npts);
            if (w && x && y)
                out = Py_BuildValue("{s:i,s:s,s:O,s:O,s:O}", "status", rc, "message", msg,
                                    "omega", w, "x", x, "y", y);
            Py_XDECREF(w); Py_XDECREF(x); Py_XDECREF(y);
        }
    }
    PyMem_Free(buf);
    dde_py_char_call_end(&c);
    return out;
}

/* equilibrium(name, p, guess) -> (u* bytes, d u* / d p bytes or None): the model's
 * equilibrium kernel when guess is None, else Newton on the rhs from guess. */
PyObject *dde_py_equilibrium(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op, *og;
    if (!PyArg_ParseTuple(args, "sOO", &name, &op, &og))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (m->equilibrium == NULL) {
        PyErr_Format(PyExc_ValueError, "model %s has no equilibrium kernel", name);
        return NULL;
    }
    Py_buffer bp, bg;
    if (dde_py_get_doubles(op, &bp, m->np, "p") != 0)
        return NULL;
    int have_g = og != Py_None;
    if (have_g && dde_py_get_doubles(og, &bg, m->n, "guess") != 0) {
        PyBuffer_Release(&bp);
        return NULL;
    }
    PyObject *u = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)m->n * (Py_ssize_t)sizeof(double));
    PyObject *du = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(m->n * (m->np > 0 ? m->np : 1))
                                             * (Py_ssize_t)sizeof(double));
    PyObject *out = NULL;
    if (u != NULL && du != NULL) {
        double *pu = (double *)PyBytes_AS_STRING(u);
        const double *p = (const double *)bp.buf;
        int rc = have_g ? dde_equilibrium_newton(m, p, (const double *)bg.buf, pu)
                        : m->equilibrium(p, pu);
        for (int i = 0; rc == 0 && i < m->n; ++i)
            if (!isfinite(pu[i]))
                rc = DDE_EQ_ERR_KERNEL;
        if (rc != 0) {
            PyErr_Format(PyExc_ValueError, "no equilibrium of model %s found %s", name,
                         have_g ? "by Newton from the guess" : "(Newton from the model's guess)");
        } else {
            int rd = have_g || m->equilibrium_dp == NULL || m->eq_guess == NULL
                ? dde_equilibrium_dp(m, p, pu, (double *)PyBytes_AS_STRING(du))
                : m->equilibrium_dp(p, (double *)PyBytes_AS_STRING(du));
            out = rd == 0 ? Py_BuildValue("(OO)", u, du) : Py_BuildValue("(OO)", u, Py_None);
        }
    }
    Py_XDECREF(u);
    Py_XDECREF(du);
    PyBuffer_Release(&bp);
    if (have_g)
        PyBuffer_Release(&bg);
    return out;
}

/* equilibrium_guess(name, guess or None) -> the previous guess (bytes) or None:
 * the start of the equilibrium Newton used by the characteristic and MMS kernels */
PyObject *dde_py_equilibrium_guess(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *og;
    if (!PyArg_ParseTuple(args, "sO", &name, &og))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (m->eq_guess == NULL)
        Py_RETURN_NONE;
    PyObject *prev = dde_py_bytes_of(m->eq_guess, m->n);
    if (prev == NULL || og == Py_None)
        return prev;
    Py_buffer bg;
    if (dde_py_get_doubles(og, &bg, m->n, "guess") != 0) {
        Py_DECREF(prev);
        return NULL;
    }
    const double *g = (const double *)bg.buf;
    for (int i = 0; i < m->n; ++i)
        if (!isfinite(g[i])) {
            PyBuffer_Release(&bg);
            Py_DECREF(prev);
            PyErr_SetString(PyExc_ValueError, "guess must be finite");
            return NULL;
        }
    memcpy(m->eq_guess, g, (size_t)m->n * sizeof(double));
    PyBuffer_Release(&bg);
    return prev;
}
