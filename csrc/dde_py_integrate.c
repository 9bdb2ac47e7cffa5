/*
 * dde_py_integrate.c -- glue for kernel evaluation and integration: converts
 * the history, releases the GIL around dde_solve, and turns core status codes
 * into Python exceptions (only for bad input and memory: numerical failure
 * is returned as a status with the partial result).
 */
#include "dde_py_common.h"

#include "dde_dense.h"

#include <stdint.h>
#include <string.h>

#include "dde_solver.h"

/* kernel(name, role, t, u, ud, p) -> bytes of doubles */
PyObject *dde_py_kernel(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *role;
    double t;
    PyObject *ou, *oud, *op;
    if (!PyArg_ParseTuple(args, "ssdOOO", &name, &role, &t, &ou, &oud, &op))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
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
    dde_py_state_args a;
    if (dde_py_get_state_args(m, ou, oud, op, &a) != 0)
        return NULL;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (nout > 0 ? nout : 1) * (Py_ssize_t)sizeof(double));
    int rc = -1;
    if (out != NULL) {
        double dummy = 0.0;
        rc = k(t, (const double *)a.u.buf, a.ud.len ? (const double *)a.ud.buf : &dummy,
               (const double *)a.p.buf, (double *)PyBytes_AS_STRING(out));
        if (nout == 0)
            _PyBytes_Resize(&out, 0);
    }
    dde_py_release_state_args(&a);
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
    dde_py_pending *pend;  /* the callback's exception, raised after the call */
} py_history_ctx;

static int history_call(void *vctx, double t, double *u_out)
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
    if (rc != 0) {
        /* the exception propagates as itself once the integration has stopped */
        snprintf(ctx->error, sizeof ctx->error, "history callable raised");
        dde_py_pending_keep(ctx->pend);
    }
    PyErr_Clear();
    PyGILState_Release(g);
    return rc;
}

/* The result as a dict; its large arrays are handed over, not copied (r gives them up). */
static PyObject *result_dict(dde_result *r, int n, const char *extra_msg)
{
    char msg[512];
    if (extra_msg != NULL && extra_msg[0] != '\0')
        snprintf(msg, sizeof msg, "%s (%s)", r->message, extra_msg);
    else
        snprintf(msg, sizeof msg, "%s", r->message);
    /* the output and the dense pieces can fill max_output_bytes: adopted, so that the peak
     * memory is that of one copy (a copy into bytes doubled it) */
    PyObject *t = dde_py_adopt_doubles(&r->tout, r->nout);
    PyObject *y = dde_py_adopt_doubles(&r->yout, r->nout * n);
    PyObject *pt = dde_py_adopt_doubles(&r->piece_t, r->npieces);
    PyObject *ph = dde_py_adopt_doubles(&r->piece_h, r->npieces);
    PyObject *pc = dde_py_adopt_doubles(&r->piece_c, r->npieces * DDE_NCOEF * n);
    PyObject *yf = dde_py_bytes_of(r->y_final, r->y_final ? n : 0);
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
 *       method, dense, disc_order, t_eval[, reference]) -> dict
 * hist: ("constant", u0) | ("samples", ts, us, dus) | ("callback", fn) */
PyObject *dde_py_solve(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *method_name;
    PyObject *op, *ohist, *oatol, *oteval;
    double t0, t1, rtol, first_step, max_step;
    long max_steps;
    int dense, disc_order, reference = 0;
    double max_output_bytes = 0.0;
    if (!PyArg_ParseTuple(args, "sOddOdOddlsiiO|pd", &name, &op, &t0, &t1, &ohist, &rtol, &oatol,
                          &first_step, &max_step, &max_steps, &method_name, &dense, &disc_order,
                          &oteval, &reference, &max_output_bytes))
        return NULL;
    const dde_model *m;
    int method;
    const char *kind;
    if (dde_py_integration_args(name, method_name, ohist, &m, &method, &kind) != 0)
        return NULL;

    Py_buffer bp = {0}, batol = {0}, bteval = {0};
    dde_py_history_args hbufs;
    memset(&hbufs, 0, sizeof hbufs);
    int have_teval = 0;
    PyObject *out = NULL;
    py_history_ctx hctx;
    dde_py_pending pend = {NULL, NULL, NULL};
    memset(&hctx, 0, sizeof hctx);
    hctx.n = m->n;
    hctx.pend = &pend;
    dde_history_spec hs;
    memset(&hs, 0, sizeof hs);

    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    if (dde_py_get_doubles(oatol, &batol, m->n, "atol") != 0)
        goto done_p;
    if (oteval != Py_None) {
        if (dde_py_get_doubles(oteval, &bteval, -1, "t_eval") != 0)
            goto done_atol;
        have_teval = 1;
    }
    int hk = dde_py_get_history_arrays(ohist, kind, m, &hs, &hbufs);
    if (hk < 0)
        goto done_teval;
    if (hk == 0) {
        /* constant or samples: held in hbufs until done_hist */
    } else if (strcmp(kind, "callback") == 0 && PyTuple_GET_SIZE(ohist) == 2) {
        hctx.fn = PyTuple_GET_ITEM(ohist, 1);
        if (!PyCallable_Check(hctx.fn)) {
            PyErr_SetString(PyExc_ValueError, "history callback must be callable");
            goto done_teval;
        }
        hs.kind = DDE_HIST_CALLBACK;
        hs.fn = history_call;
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
    opt.reference = reference;
    opt.n_eval = have_teval ? (long)(bteval.len / (Py_ssize_t)sizeof(double)) : 0;
    opt.t_eval = have_teval ? (const double *)bteval.buf : NULL;
    opt.interrupt = dde_py_interrupt_poll;
    opt.interrupt_ctx = &pend;
    opt.max_output_bytes = max_output_bytes;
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
    if (dde_py_pending_raise(&pend) != 0) {
        /* KeyboardInterrupt from a signal, or the history callable's own exception */
    } else if (status == DDE_ERR_BAD_INPUT) {
        PyErr_Format(PyExc_ValueError, "%s", res.message);
    } else if (status == DDE_ERR_MEMORY) {
        PyErr_Format(PyExc_MemoryError, "%s", res.message);
    } else {
        out = result_dict(&res, m->n, hctx.error);
    }
    dde_result_free(&res);

done_hist:
    dde_py_release_history_args(&hbufs);
done_teval:
    if (have_teval) PyBuffer_Release(&bteval);
done_atol:
    PyBuffer_Release(&batol);
done_p:
    PyBuffer_Release(&bp);
    return out;
}

PyObject *dde_py_methods(PyObject *self, PyObject *noargs)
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

/* dense_eval(n, ncoef, piece_t, piece_h, piece_c, ts) -> (y bytes, dy bytes), each n*len(ts) */
PyObject *dde_py_dense_eval(PyObject *self, PyObject *args)
{
    (void)self;
    int n, ncoef;
    PyObject *opt, *oph, *opc, *ots;
    if (!PyArg_ParseTuple(args, "iiOOOO", &n, &ncoef, &opt, &oph, &opc, &ots))
        return NULL;
    if (n < 1 || ncoef < 1 || ncoef > 64) {
        PyErr_Format(PyExc_ValueError, "n must be >= 1 and ncoef in [1, 64], got %d, %d", n, ncoef);
        return NULL;
    }
    Py_buffer bt, bh, bc, bs;
    if (dde_py_get_doubles(opt, &bt, -1, "piece_t") != 0)
        return NULL;
    Py_ssize_t np = bt.len / (Py_ssize_t)sizeof(double);
    PyObject *out = NULL;
    if (np < 1) {
        PyErr_SetString(PyExc_ValueError, "the dense solution is empty");
        PyBuffer_Release(&bt);
        return NULL;
    }
    if (dde_py_get_doubles(oph, &bh, np, "piece_h") != 0) {
        PyBuffer_Release(&bt);
        return NULL;
    }
    if (dde_py_get_doubles(opc, &bc, np * ncoef * n, "piece_c") != 0) {
        PyBuffer_Release(&bt); PyBuffer_Release(&bh);
        return NULL;
    }
    if (dde_py_get_doubles(ots, &bs, -1, "t") != 0) {
        PyBuffer_Release(&bt); PyBuffer_Release(&bh); PyBuffer_Release(&bc);
        return NULL;
    }
    Py_ssize_t nt = bs.len / (Py_ssize_t)sizeof(double);
    PyObject *y = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)n * nt * (Py_ssize_t)sizeof(double));
    PyObject *dy = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)n * nt * (Py_ssize_t)sizeof(double));
    if (y != NULL && dy != NULL) {
        double *yp = (double *)PyBytes_AS_STRING(y), *dyp = (double *)PyBytes_AS_STRING(dy);
        int rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_dense_eval(n, ncoef, (long)np, (const double *)bt.buf, (const double *)bh.buf,
                            (const double *)bc.buf, (long)nt, (const double *)bs.buf, yp, dyp);
        Py_END_ALLOW_THREADS
        if (rc != 0)
            PyErr_SetString(PyExc_ValueError, "invalid dense solution");
        else
            out = Py_BuildValue("(OO)", y, dy);
    }
    Py_XDECREF(y); Py_XDECREF(dy);
    PyBuffer_Release(&bt); PyBuffer_Release(&bh); PyBuffer_Release(&bc); PyBuffer_Release(&bs);
    return out;
}
