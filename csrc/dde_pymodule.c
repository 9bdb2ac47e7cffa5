/*
 * dde_pymodule.c -- CPython glue between the Python driver and the C core.
 *
 * The only file that includes Python.h.  It looks models up in the
 * generated registry (dde_registry, one per extension), converts buffers,
 * releases the GIL around dde_solve, and is the one place where core
 * status codes become Python exceptions (only for bad input and memory:
 * numerical failure is returned as a status with the partial result).
 *
 * The module name is set at compile time (DDE_MODULE_NAME), so the built-in
 * models and each user model compile into separate extensions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

#include "dde_char.h"
#include "dde_hopf.h"
#include "dde_kernel.h"
#include "dde_py_chart.h"
#include "dde_solver.h"

#ifndef DDE_MODULE_NAME
#define DDE_MODULE_NAME _dde
#endif
#define DDE_STR2(x) #x
#define DDE_STR(x) DDE_STR2(x)
#define DDE_CAT2(a, b) a##b
#define DDE_CAT(a, b) DDE_CAT2(a, b)

extern const dde_model *const dde_registry[];

static const dde_model *find_model(const char *name)
{
    for (int i = 0; dde_registry[i] != NULL; ++i)
        if (strcmp(dde_registry[i]->name, name) == 0)
            return dde_registry[i];
    return NULL;
}

static const dde_model *model_or_raise(const char *name)
{
    const dde_model *m = find_model(name);
    if (m == NULL)
        PyErr_Format(PyExc_ValueError, "model %s is not compiled into this extension", name);
    return m;
}

/* A C-contiguous buffer of doubles of the expected length (or any length if
 * want < 0).  Raises ValueError naming the argument. */
static int get_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t want, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "%s must be a contiguous float64 buffer", what);
        return -1;
    }
    if (view->format == NULL || strcmp(view->format, "d") != 0 || view->itemsize != sizeof(double)) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must hold float64 values", what);
        return -1;
    }
    Py_ssize_t len = view->len / (Py_ssize_t)sizeof(double);
    if (want >= 0 && len != want) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must have %zd values, got %zd", what, want, len);
        return -1;
    }
    return 0;
}

static PyObject *bytes_of(const double *x, Py_ssize_t count)
{
    if (count <= 0 || x == NULL)
        return PyBytes_FromStringAndSize("", 0);
    return PyBytes_FromStringAndSize((const char *)x, count * (Py_ssize_t)sizeof(double));
}

/* models() -> tuple of names */
static PyObject *py_models(PyObject *self, PyObject *noargs)
{
    (void)self; (void)noargs;
    Py_ssize_t count = 0;
    while (dde_registry[count] != NULL)
        ++count;
    PyObject *out = PyTuple_New(count);
    if (out == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < count; ++i) {
        PyObject *s = PyUnicode_FromString(dde_registry[i]->name);
        if (s == NULL) { Py_DECREF(out); return NULL; }
        PyTuple_SET_ITEM(out, i, s);
    }
    return out;
}

static PyObject *names_tuple(const char *const *names, int count)
{
    PyObject *t = PyTuple_New(count);
    if (t == NULL)
        return NULL;
    for (int i = 0; i < count; ++i) {
        PyObject *s = PyUnicode_FromString(names[i]);
        if (s == NULL) { Py_DECREF(t); return NULL; }
        PyTuple_SET_ITEM(t, i, s);
    }
    return t;
}

/* info(name) -> dict */
static PyObject *py_info(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name))
        return NULL;
    const dde_model *m = model_or_raise(name);
    if (m == NULL)
        return NULL;
    PyObject *states = names_tuple(m->state_names, m->n);
    PyObject *params = names_tuple(m->param_names, m->np);
    PyObject *delays = PyTuple_New(m->nd);
    PyObject *defaults = PyTuple_New(m->np);
    PyObject *out = NULL;
    if (states && params && delays && defaults) {
        for (int k = 0; k < m->nd; ++k)
            PyTuple_SET_ITEM(delays, k, PyLong_FromLong(m->delay_index[k]));
        for (int j = 0; j < m->np; ++j)
            PyTuple_SET_ITEM(defaults, j, PyFloat_FromDouble(m->param_defaults[j]));
        out = Py_BuildValue("{s:s,s:i,s:i,s:i,s:O,s:O,s:O,s:O,s:i,s:O,s:O}", "name", m->name,
                            "n", m->n, "np", m->np, "nd", m->nd, "states", states, "params", params,
                            "delay_index", delays, "defaults", defaults,
                            "autonomous", m->autonomous,
                            "has_char", m->char_nterms > 0 ? Py_True : Py_False,
                            "has_mms", m->mms != NULL ? Py_True : Py_False);
    }
    Py_XDECREF(states); Py_XDECREF(params); Py_XDECREF(delays); Py_XDECREF(defaults);
    return out;
}

/* kernel(name, role, t, u, ud, p) -> bytes of doubles */
static PyObject *py_kernel(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *role;
    double t;
    PyObject *ou, *oud, *op;
    if (!PyArg_ParseTuple(args, "ssdOOO", &name, &role, &t, &ou, &oud, &op))
        return NULL;
    const dde_model *m = model_or_raise(name);
    if (m == NULL)
        return NULL;
    dde_kernel k;
    Py_ssize_t nout;
    if (strcmp(role, "rhs") == 0) { k = m->rhs; nout = m->n; }
    else if (strcmp(role, "jac_u") == 0) { k = m->jac_u; nout = (Py_ssize_t)m->n * m->n; }
    else if (strcmp(role, "jac_ud") == 0) { k = m->jac_ud; nout = (Py_ssize_t)m->nd * m->n * m->n; }
    else {
        PyErr_Format(PyExc_ValueError, "role must be rhs, jac_u or jac_ud, got %s", role);
        return NULL;
    }
    Py_buffer bu, bud, bp;
    if (get_doubles(ou, &bu, m->n, "u") != 0)
        return NULL;
    if (get_doubles(oud, &bud, (Py_ssize_t)m->nd * m->n, "ud") != 0) {
        PyBuffer_Release(&bu);
        return NULL;
    }
    if (get_doubles(op, &bp, m->np, "p") != 0) {
        PyBuffer_Release(&bu); PyBuffer_Release(&bud);
        return NULL;
    }
    PyObject *out = PyBytes_FromStringAndSize(NULL, (nout > 0 ? nout : 1) * (Py_ssize_t)sizeof(double));
    int rc = -1;
    if (out != NULL) {
        double dummy = 0.0;
        rc = k(t, (const double *)bu.buf, bud.len ? (const double *)bud.buf : &dummy,
               (const double *)bp.buf, (double *)PyBytes_AS_STRING(out));
        if (nout == 0)
            _PyBytes_Resize(&out, 0);
    }
    PyBuffer_Release(&bu); PyBuffer_Release(&bud); PyBuffer_Release(&bp);
    if (out != NULL && rc != 0) {
        Py_DECREF(out);
        PyErr_Format(PyExc_RuntimeError, "kernel %s of %s returned %d", role, name, rc);
        return NULL;
    }
    return out;
}

/* History callback: calls a Python callable under the GIL. */
typedef struct {
    PyObject *fn;
    int n;
    char error[160];
} py_history_ctx;

static int py_history_call(void *vctx, double t, double *u_out)
{
    py_history_ctx *ctx = (py_history_ctx *)vctx;
    PyGILState_STATE g = PyGILState_Ensure();
    int rc = 1;
    PyObject *r = PyObject_CallFunction(ctx->fn, "d", t);
    if (r != NULL) {
        PyObject *seq = PySequence_Fast(r, "history callable must return a sequence");
        if (seq != NULL) {
            if (PySequence_Fast_GET_SIZE(seq) == ctx->n) {
                rc = 0;
                for (int i = 0; i < ctx->n; ++i) {
                    double v = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
                    if (v == -1.0 && PyErr_Occurred()) { rc = 1; break; }
                    u_out[i] = v;
                }
            } else {
                PyErr_Format(PyExc_ValueError, "history callable returned %zd values, expected %d",
                             PySequence_Fast_GET_SIZE(seq), ctx->n);
            }
            Py_DECREF(seq);
        }
        Py_DECREF(r);
    }
    if (rc != 0 && ctx->error[0] == '\0') {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        PyObject *s = value ? PyObject_Str(value) : NULL;
        const char *msg = s ? PyUnicode_AsUTF8(s) : NULL;
        snprintf(ctx->error, sizeof ctx->error, "%s", msg ? msg : "history callable failed");
        Py_XDECREF(s); Py_XDECREF(type); Py_XDECREF(value); Py_XDECREF(tb);
    }
    PyErr_Clear();
    PyGILState_Release(g);
    return rc;
}

static PyObject *result_dict(const dde_result *r, int n, const char *extra_msg)
{
    char msg[512];
    if (extra_msg != NULL && extra_msg[0] != '\0')
        snprintf(msg, sizeof msg, "%s (%s)", r->message, extra_msg);
    else
        snprintf(msg, sizeof msg, "%s", r->message);
    PyObject *t = bytes_of(r->tout, r->nout);
    PyObject *y = bytes_of(r->yout, r->nout * n);
    PyObject *pt = bytes_of(r->piece_t, r->npieces);
    PyObject *ph = bytes_of(r->piece_h, r->npieces);
    PyObject *pc = bytes_of(r->piece_c, r->npieces * DDE_NCOEF * n);
    PyObject *yf = bytes_of(r->y_final, r->y_final ? n : 0);
    PyObject *out = NULL;
    if (t && y && pt && ph && pc && yf)
        out = Py_BuildValue("{s:i,s:s,s:l,s:l,s:l,s:l,s:l,s:O,s:O,s:O,s:O,s:O,s:i,s:d,s:O,s:l}",
                            "status", r->status, "message", msg, "nfev", r->nfev, "njev", r->njev,
                            "nlu", r->nlu, "nsteps", r->nsteps, "nreject", r->nreject, "t", t, "y", y,
                            "piece_t", pt, "piece_h", ph, "piece_c", pc, "ncoef", DDE_NCOEF,
                            "t_final", r->t_final, "y_final", yf, "hist_peak", r->hist_peak);
    Py_XDECREF(t); Py_XDECREF(y); Py_XDECREF(pt); Py_XDECREF(ph); Py_XDECREF(pc); Py_XDECREF(yf);
    return out;
}

/* solve(name, p, t0, t1, hist, rtol, atol, first_step, max_step, max_steps,
 *       method, dense, disc_order, t_eval) -> dict
 * hist: ("constant", u0) | ("samples", ts, us, dus) | ("callback", fn) */
static PyObject *py_solve(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *method_name;
    PyObject *op, *ohist, *oatol, *oteval;
    double t0, t1, rtol, first_step, max_step;
    long max_steps;
    int dense, disc_order;
    if (!PyArg_ParseTuple(args, "sOddOdOddlsiiO", &name, &op, &t0, &t1, &ohist, &rtol, &oatol,
                          &first_step, &max_step, &max_steps, &method_name, &dense, &disc_order,
                          &oteval))
        return NULL;
    const dde_model *m = model_or_raise(name);
    if (m == NULL)
        return NULL;
    int method = dde_method_lookup(method_name);
    if (method < 0) {
        PyErr_Format(PyExc_ValueError, "unknown method %s", method_name);
        return NULL;
    }
    if (!PyTuple_Check(ohist) || PyTuple_GET_SIZE(ohist) < 2) {
        PyErr_SetString(PyExc_ValueError, "history must be a (kind, data...) tuple");
        return NULL;
    }
    const char *kind = PyUnicode_AsUTF8(PyTuple_GET_ITEM(ohist, 0));
    if (kind == NULL)
        return NULL;

    Py_buffer bp = {0}, batol = {0}, bteval = {0}, bh0 = {0}, bh1 = {0}, bh2 = {0};
    int have_h0 = 0, have_h1 = 0, have_h2 = 0, have_teval = 0;
    PyObject *out = NULL;
    py_history_ctx hctx;
    memset(&hctx, 0, sizeof hctx);
    hctx.n = m->n;
    dde_history_spec hs;
    memset(&hs, 0, sizeof hs);

    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    if (get_doubles(oatol, &batol, m->n, "atol") != 0)
        goto done_p;
    if (oteval != Py_None) {
        if (get_doubles(oteval, &bteval, -1, "t_eval") != 0)
            goto done_atol;
        have_teval = 1;
    }
    if (strcmp(kind, "constant") == 0 && PyTuple_GET_SIZE(ohist) == 2) {
        if (get_doubles(PyTuple_GET_ITEM(ohist, 1), &bh0, m->n, "history") != 0)
            goto done_teval;
        have_h0 = 1;
        hs.kind = DDE_HIST_CONSTANT;
        hs.u0 = (const double *)bh0.buf;
    } else if (strcmp(kind, "samples") == 0 && PyTuple_GET_SIZE(ohist) == 4) {
        if (get_doubles(PyTuple_GET_ITEM(ohist, 1), &bh0, -1, "history times") != 0)
            goto done_teval;
        have_h0 = 1;
        Py_ssize_t ns = bh0.len / (Py_ssize_t)sizeof(double);
        if (ns < 2 || ns > INT32_MAX / (m->n > 0 ? m->n : 1)) {
            PyErr_Format(PyExc_ValueError, "history needs at least 2 samples, got %zd", ns);
            goto done_teval;
        }
        if (get_doubles(PyTuple_GET_ITEM(ohist, 2), &bh1, ns * m->n, "history values") != 0)
            goto done_teval;
        have_h1 = 1;
        if (PyTuple_GET_ITEM(ohist, 3) != Py_None) {
            if (get_doubles(PyTuple_GET_ITEM(ohist, 3), &bh2, ns * m->n, "history derivatives") != 0)
                goto done_teval;
            have_h2 = 1;
        }
        hs.kind = DDE_HIST_SAMPLES;
        hs.nsamples = (int)ns;
        hs.ts = (const double *)bh0.buf;
        hs.us = (const double *)bh1.buf;
        hs.dus = have_h2 ? (const double *)bh2.buf : NULL;
    } else if (strcmp(kind, "callback") == 0 && PyTuple_GET_SIZE(ohist) == 2) {
        hctx.fn = PyTuple_GET_ITEM(ohist, 1);
        if (!PyCallable_Check(hctx.fn)) {
            PyErr_SetString(PyExc_ValueError, "history callback must be callable");
            goto done_teval;
        }
        hs.kind = DDE_HIST_CALLBACK;
        hs.fn = py_history_call;
        hs.ctx = &hctx;
    } else {
        PyErr_Format(PyExc_ValueError, "unknown history kind %s", kind);
        goto done_teval;
    }

    dde_options opt;
    memset(&opt, 0, sizeof opt);
    opt.rtol = rtol;
    opt.atol = (const double *)batol.buf;
    opt.first_step = first_step;
    opt.max_step = max_step;
    opt.max_steps = max_steps;
    opt.method = method;
    opt.dense = dense;
    opt.disc_order = disc_order;
    opt.n_eval = have_teval ? (long)(bteval.len / (Py_ssize_t)sizeof(double)) : 0;
    opt.t_eval = have_teval ? (const double *)bteval.buf : NULL;
    if (have_teval && opt.n_eval == 0) {
        PyErr_SetString(PyExc_ValueError, "t_eval must not be empty");
        goto done_hist;
    }

    dde_result res;
    memset(&res, 0, sizeof res);
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = dde_solve(m, (const double *)bp.buf, t0, t1, &hs, &opt, &res);
    Py_END_ALLOW_THREADS
    if (status == DDE_ERR_BAD_INPUT) {
        PyErr_Format(PyExc_ValueError, "%s", res.message);
    } else if (status == DDE_ERR_MEMORY) {
        PyErr_Format(PyExc_MemoryError, "%s", res.message);
    } else {
        out = result_dict(&res, m->n, hctx.error);
    }
    dde_result_free(&res);

done_hist:
    if (have_h2) PyBuffer_Release(&bh2);
    if (have_h1) PyBuffer_Release(&bh1);
    if (have_h0) PyBuffer_Release(&bh0);
done_teval:
    if (have_teval) PyBuffer_Release(&bteval);
done_atol:
    PyBuffer_Release(&batol);
done_p:
    PyBuffer_Release(&bp);
    return out;
}

static const dde_model *char_model_or_raise(const char *name)
{
    const dde_model *m = model_or_raise(name);
    if (m != NULL && m->char_nterms <= 0) {
        PyErr_Format(PyExc_ValueError, "model %s has no characteristic-function kernels "
                     "(no closed-form equilibrium)", name);
        return NULL;
    }
    return m;
}

/* char_eval(name, p, lam, with_dp) -> (D, dD/dlam, (dD/dp...) or None) */
static PyObject *py_char_eval(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    Py_complex lam;
    int with_dp;
    if (!PyArg_ParseTuple(args, "sODp", &name, &op, &lam, &with_dp))
        return NULL;
    const dde_model *m = char_model_or_raise(name);
    if (m == NULL)
        return NULL;
    Py_buffer bp;
    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    double *work = PyMem_Malloc(dde_char_work_size(m) * sizeof(double));
    double complex *dp = PyMem_Malloc((size_t)(m->np > 0 ? m->np : 1) * sizeof(double complex));
    PyObject *out = NULL;
    if (work == NULL || dp == NULL) {
        PyErr_NoMemory();
    } else {
        double complex D, Dl;
        int rc = dde_char_eval(m, (const double *)bp.buf, lam.real + I * lam.imag, &D, &Dl,
                               with_dp ? dp : NULL, work);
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
    PyMem_Free(work);
    PyMem_Free(dp);
    PyBuffer_Release(&bp);
    return out;
}

/* char_coef(name, p) -> (nterms, degree, powers, coef bytes) */
static PyObject *py_char_coef(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    if (!PyArg_ParseTuple(args, "sO", &name, &op))
        return NULL;
    const dde_model *m = char_model_or_raise(name);
    if (m == NULL)
        return NULL;
    Py_buffer bp;
    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    Py_ssize_t nc = (Py_ssize_t)m->char_nterms * (m->char_degree + 1);
    PyObject *coef = PyBytes_FromStringAndSize(NULL, nc * (Py_ssize_t)sizeof(double));
    PyObject *powers = PyTuple_New((Py_ssize_t)m->char_nterms * m->nd);
    PyObject *out = NULL;
    if (coef != NULL && powers != NULL) {
        for (Py_ssize_t i = 0; i < (Py_ssize_t)m->char_nterms * m->nd; ++i)
            PyTuple_SET_ITEM(powers, i, PyLong_FromLong(m->char_powers[i]));
        if (m->char_coef((const double *)bp.buf, (double *)PyBytes_AS_STRING(coef)) != 0)
            PyErr_Format(PyExc_ValueError, "char_coef kernel of %s failed", name);
        else
            out = Py_BuildValue("(iiOO)", m->char_nterms, m->char_degree, powers, coef);
    }
    Py_XDECREF(coef);
    Py_XDECREF(powers);
    PyBuffer_Release(&bp);
    return out;
}

/* hopf_newton(name, p, ivary, omega, tol, maxit) -> dict */
static PyObject *py_hopf_newton(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    int ivary, maxit;
    double omega, tol;
    if (!PyArg_ParseTuple(args, "sOiddi", &name, &op, &ivary, &omega, &tol, &maxit))
        return NULL;
    const dde_model *m = char_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (ivary < 0 || ivary >= m->np) {
        PyErr_Format(PyExc_ValueError, "vary index must be in [0, %d), got %d", m->np, ivary);
        return NULL;
    }
    Py_buffer bp;
    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    double *p = PyMem_Malloc((size_t)m->np * sizeof(double));
    double *work = PyMem_Malloc(dde_hopf_work_size(m) * sizeof(double));
    PyObject *out = NULL;
    if (p == NULL || work == NULL) {
        PyErr_NoMemory();
    } else {
        memcpy(p, bp.buf, (size_t)m->np * sizeof(double));
        char msg[256];
        int iters = 0, rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_newton(m, p, ivary, &omega, tol, maxit, &iters, work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        out = Py_BuildValue("{s:i,s:s,s:d,s:d,s:i}", "status", rc, "message", msg, "omega", omega,
                            "value", p[ivary], "iters", iters);
    }
    PyMem_Free(p);
    PyMem_Free(work);
    PyBuffer_Release(&bp);
    return out;
}

/* hopf_continue(name, p, ix, iy, (xlo, xhi, ylo, yhi), omega0, dir,
 *               (h0, hmin, hmax), tol, maxit, maxpts) -> dict */
static PyObject *py_hopf_continue(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    dde_cont_options o;
    double omega0;
    int dir;
    long maxpts;
    if (!PyArg_ParseTuple(args, "sOii(dddd)di(ddd)dil", &name, &op, &o.ix, &o.iy, &o.xlo, &o.xhi,
                          &o.ylo, &o.yhi, &omega0, &dir, &o.h0, &o.hmin, &o.hmax, &o.tol, &o.maxit,
                          &maxpts))
        return NULL;
    const dde_model *m = char_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (maxpts < 2 || maxpts > 10000000) {
        PyErr_Format(PyExc_ValueError, "maxpts must be in [2, 1e7], got %ld", maxpts);
        return NULL;
    }
    Py_buffer bp;
    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    double *buf = PyMem_Malloc((size_t)(3 * maxpts) * sizeof(double));
    double *work = PyMem_Malloc(dde_hopf_work_size(m) * sizeof(double));
    PyObject *out = NULL;
    if (buf == NULL || work == NULL) {
        PyErr_NoMemory();
    } else {
        char msg[256] = "";
        long npts = 0;
        int rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_continue(m, (const double *)bp.buf, &o, omega0, dir, maxpts, buf,
                               buf + maxpts, buf + 2 * maxpts, &npts, work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        if (rc == DDE_HOPF_ERR_INPUT) {
            PyErr_Format(PyExc_ValueError, "%s", msg);
        } else {
            PyObject *w = bytes_of(buf, npts), *x = bytes_of(buf + maxpts, npts),
                     *y = bytes_of(buf + 2 * maxpts, npts);
            if (w && x && y)
                out = Py_BuildValue("{s:i,s:s,s:O,s:O,s:O}", "status", rc, "message", msg,
                                    "omega", w, "x", x, "y", y);
            Py_XDECREF(w); Py_XDECREF(x); Py_XDECREF(y);
        }
    }
    PyMem_Free(buf);
    PyMem_Free(work);
    PyBuffer_Release(&bp);
    return out;
}

/* mms(name, p, omega) -> tuple of 2*np + 2 floats */
static PyObject *py_mms(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    double omega;
    if (!PyArg_ParseTuple(args, "sOd", &name, &op, &omega))
        return NULL;
    const dde_model *m = model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (m->mms == NULL) {
        PyErr_Format(PyExc_ValueError, "model %s has no MMS kernel", name);
        return NULL;
    }
    Py_buffer bp;
    if (get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    Py_ssize_t nout = 2 * (Py_ssize_t)m->np + 2;
    double *out = PyMem_Malloc((size_t)nout * sizeof(double));
    PyObject *res = NULL;
    if (out == NULL) {
        PyErr_NoMemory();
    } else if (m->mms((const double *)bp.buf, omega, out) != 0) {
        PyErr_Format(PyExc_ValueError, "MMS kernel of %s failed", name);
    } else {
        res = PyTuple_New(nout);
        for (Py_ssize_t i = 0; res && i < nout; ++i)
            PyTuple_SET_ITEM(res, i, PyFloat_FromDouble(out[i]));
    }
    PyMem_Free(out);
    PyBuffer_Release(&bp);
    return res;
}

/* dkernel(name, order, u, ud, p, q) -> bytes (n doubles): order 2 or 3 */
static PyObject *py_dkernel(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    int order;
    PyObject *ou, *oud, *op, *oq;
    if (!PyArg_ParseTuple(args, "siOOOO", &name, &order, &ou, &oud, &op, &oq))
        return NULL;
    const dde_model *m = model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (order != 2 && order != 3) {
        PyErr_Format(PyExc_ValueError, "order must be 2 or 3, got %d", order);
        return NULL;
    }
    dde_dkernel k = order == 2 ? m->d2 : m->d3;
    Py_ssize_t nx = (Py_ssize_t)m->n * (1 + m->nd);
    Py_buffer bu, bud, bp, bq;
    if (get_doubles(ou, &bu, m->n, "u") != 0)
        return NULL;
    if (get_doubles(oud, &bud, (Py_ssize_t)m->nd * m->n, "ud") != 0) {
        PyBuffer_Release(&bu);
        return NULL;
    }
    if (get_doubles(op, &bp, m->np, "p") != 0) {
        PyBuffer_Release(&bu); PyBuffer_Release(&bud);
        return NULL;
    }
    if (get_doubles(oq, &bq, order * nx, "q") != 0) {
        PyBuffer_Release(&bu); PyBuffer_Release(&bud); PyBuffer_Release(&bp);
        return NULL;
    }
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)m->n * (Py_ssize_t)sizeof(double));
    double dummy = 0.0;
    if (out != NULL && k((const double *)bu.buf, bud.len ? (const double *)bud.buf : &dummy,
                         (const double *)bp.buf, (const double *)bq.buf,
                         (double *)PyBytes_AS_STRING(out)) != 0) {
        Py_DECREF(out);
        out = NULL;
        PyErr_Format(PyExc_RuntimeError, "d%d kernel of %s failed", order, name);
    }
    PyBuffer_Release(&bu); PyBuffer_Release(&bud); PyBuffer_Release(&bp); PyBuffer_Release(&bq);
    return out;
}

static PyObject *py_methods(PyObject *self, PyObject *noargs)
{
    (void)self; (void)noargs;
    int count = dde_method_count();
    PyObject *out = PyDict_New();
    if (out == NULL)
        return NULL;
    for (int i = 0; i < count; ++i) {
        PyObject *order = PyLong_FromLong(dde_method_order(i));
        if (order == NULL || PyDict_SetItemString(out, dde_method_name(i), order) != 0) {
            Py_XDECREF(order); Py_DECREF(out);
            return NULL;
        }
        Py_DECREF(order);
    }
    return out;
}

static PyMethodDef module_methods[] = {
    {"models", py_models, METH_NOARGS, "Names of the models compiled into this extension."},
    {"info", py_info, METH_VARARGS, "info(name) -> dict describing a compiled model."},
    {"kernel", py_kernel, METH_VARARGS,
     "kernel(name, role, t, u, ud, p) -> bytes: evaluate rhs, jac_u or jac_ud."},
    {"solve", py_solve, METH_VARARGS, "Integrate a DDE (see codegen.drive.integrate)."},
    {"methods", py_methods, METH_NOARGS, "Integration methods: {name: order}."},
    {"char_eval", py_char_eval, METH_VARARGS,
     "char_eval(name, p, lam, with_dp) -> (D, dD/dlam, dD/dp or None)."},
    {"mms", py_mms, METH_VARARGS, "mms(name, p, omega) -> (Re/Im alpha per parameter..., Re beta, Im beta)."},
    {"dkernel", py_dkernel, METH_VARARGS, "dkernel(name, order, u, ud, p, q) -> directional derivative."},
    {"char_coef", py_char_coef, METH_VARARGS,
     "char_coef(name, p) -> (nterms, degree, powers, coefficients as bytes)."},
    {"hopf_newton", py_hopf_newton, METH_VARARGS,
     "hopf_newton(name, p, ivary, omega, tol, maxit) -> dict."},
    {"hopf_continue", py_hopf_continue, METH_VARARGS, "Pseudo-arclength continuation of a Hopf curve."},
    {"hopf_line", dde_py_hopf_line, METH_VARARGS,
     "hopf_line(name, p, ivary, lo, hi, grid, tol) -> dict: every Hopf point on a line."},
    {"hopf_chart", dde_py_hopf_chart, METH_VARARGS, "Every Hopf curve of a box: seeding and continuation."},
    {"chart_label", dde_py_chart_label, METH_VARARGS, "Unstable-root counts on a grid from the Hopf curves."},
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
