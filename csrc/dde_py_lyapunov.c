/*
 * dde_py_lyapunov.c -- glue for the Lyapunov exponents (dde_tangent.c):
 * converts the history, releases the GIL around dde_lyapunov, and turns bad
 * input and memory errors into exceptions; numerical failure (including
 * tangent vectors that lose their independence) is returned as a status
 * with the renormalisations recorded so far.  The step loop polls for
 * signals (dde_py_interrupt_poll) as the integrator does: Ctrl-C stops it
 * within milliseconds and raises KeyboardInterrupt here.
 */
#include "dde_py_common.h"

#include <stdint.h>
#include <string.h>

#include "dde_solver.h"
#include "dde_tangent.h"

/* lyapunov(name, p, t0, t1, hist, rtol, atol, first_step, max_step,
 *          max_steps, method, disc_order, m, interval) -> dict
 * hist: ("constant", u0) | ("samples", ts, us, dus or None);
 * atol: n*(1 + m) values */
PyObject *dde_py_lyapunov(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *method_name;
    PyObject *op, *ohist, *oatol;
    double t0, t1, rtol, first_step, max_step, interval;
    long max_steps;
    int disc_order, nvec;
    if (!PyArg_ParseTuple(args, "sOddOdOddlsiid", &name, &op, &t0, &t1, &ohist, &rtol, &oatol,
                          &first_step, &max_step, &max_steps, &method_name, &disc_order, &nvec,
                          &interval))
        return NULL;
    const dde_model *m;
    int method;
    const char *kind;
    if (dde_py_integration_args(name, method_name, ohist, &m, &method, &kind) != 0)
        return NULL;
    if (nvec < 1 || nvec > 4096) {
        PyErr_Format(PyExc_ValueError, "n must be in [1, 4096], got %d", nvec);
        return NULL;
    }

    Py_buffer bp = {0}, batol = {0};
    dde_py_history_args hbufs;
    memset(&hbufs, 0, sizeof hbufs);
    PyObject *out = NULL;
    dde_history_spec hs;
    memset(&hs, 0, sizeof hs);
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    if (dde_py_get_doubles(oatol, &batol, (Py_ssize_t)m->n * (1 + nvec), "atol") != 0)
        goto done_p;
    int hk = dde_py_get_history_arrays(ohist, kind, m, &hs, &hbufs);
    if (hk < 0)
        goto done_atol;
    if (hk > 0) {
        PyErr_Format(PyExc_ValueError, "history kind must be constant or samples, got %s", kind);
        goto done_atol;
    }

    dde_options opt;
    memset(&opt, 0, sizeof opt);
    opt.rtol = rtol;
    opt.atol = (const double *)batol.buf;
    opt.first_step = first_step;
    opt.max_step = max_step;
    opt.max_steps = max_steps;
    opt.method = method;
    opt.dense = 0;
    opt.disc_order = disc_order;
    opt.n_eval = 1;
    opt.t_eval = &t1;   /* no output but the end */
    dde_py_pending pend = {NULL, NULL, NULL};
    opt.interrupt = dde_py_interrupt_poll;
    opt.interrupt_ctx = &pend;

    dde_result res;
    dde_lyap_record rec;
    memset(&res, 0, sizeof res);
    memset(&rec, 0, sizeof rec);
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = dde_lyapunov(m, (const double *)bp.buf, t0, t1, &hs, &opt, nvec, interval, &res, &rec);
    Py_END_ALLOW_THREADS
    if (dde_py_pending_raise(&pend) != 0) {
        /* a signal handler raised (KeyboardInterrupt): nothing to return */
    } else if (status == DDE_ERR_BAD_INPUT) {
        PyErr_Format(PyExc_ValueError, "%s", res.message);
    } else if (status == DDE_ERR_MEMORY) {
        PyErr_Format(PyExc_MemoryError, "%s", res.message);
    } else {
        PyObject *tr = dde_py_bytes_of(rec.t, rec.count);
        PyObject *ln = dde_py_bytes_of(rec.logn, rec.count * nvec);
        PyObject *yf = dde_py_bytes_of(res.y_final, res.y_final ? (Py_ssize_t)res.n : 0);
        if (tr && ln && yf)
            out = Py_BuildValue("{s:i,s:s,s:l,s:l,s:l,s:l,s:l,s:d,s:O,s:O,s:O}",
                                "status", res.status, "message", res.message, "nfev", res.nfev,
                                "njev", res.njev, "nlu", res.nlu, "nsteps", res.nsteps,
                                "nreject", res.nreject, "t_final", res.t_final, "t_renorm", tr,
                                "log_norms", ln, "y_final", yf);
        Py_XDECREF(tr); Py_XDECREF(ln); Py_XDECREF(yf);
    }
    dde_result_free(&res);
    dde_lyap_record_free(&rec);

    dde_py_release_history_args(&hbufs);
done_atol:
    PyBuffer_Release(&batol);
done_p:
    PyBuffer_Release(&bp);
    return out;
}
