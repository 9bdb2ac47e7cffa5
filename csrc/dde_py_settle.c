/*
 * dde_py_settle.c -- glue for one point of a continuation by simulation
 * (dde_settle.c): converts the history and options, releases the GIL for
 * the whole point, and returns the last window and the history handed on.
 */
#include "dde_py_common.h"

#include <string.h>

#include "dde_settle.h"

/* settle(name, p, hist, rtol, atol, method, max_steps, max_output_bytes, t_settle, window, t_max,
 *        tol, amp_tol, dt_eval, dt_hist, measure, poll) -> dict
 * hist: ("constant", u0) | ("samples", ts, us, dus)
 * poll: 1 to poll for signals (the main thread; Python runs signal handlers
 * there only, so other threads skip the poll and its GIL round trips) */
PyObject *dde_py_settle(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name, *method_name;
    PyObject *op, *ohist, *oatol;
    double rtol, max_output_bytes;
    long max_steps;
    int poll = 1;
    dde_settle_options so;
    memset(&so, 0, sizeof so);
    if (!PyArg_ParseTuple(args, "sOOdOslddddddddip", &name, &op, &ohist, &rtol, &oatol, &method_name,
                          &max_steps, &max_output_bytes, &so.t_settle, &so.window, &so.t_max, &so.tol,
                          &so.amp_tol, &so.dt_eval, &so.dt_hist, &so.measure, &poll))
        return NULL;
    const dde_model *m;
    int method;
    const char *kind;
    if (dde_py_integration_args(name, method_name, ohist, &m, &method, &kind) != 0)
        return NULL;
    Py_buffer bp, batol;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    if (dde_py_get_doubles(oatol, &batol, m->n, "atol") != 0) {
        PyBuffer_Release(&bp);
        return NULL;
    }
    PyObject *out = NULL;
    dde_history_spec hs;
    memset(&hs, 0, sizeof hs);
    dde_py_history_args hbufs;
    int hk = dde_py_get_history_arrays(ohist, kind, m, &hs, &hbufs);
    if (hk != 0) {
        if (hk > 0)
            PyErr_Format(PyExc_ValueError, "history kind must be constant or samples, got %s", kind);
        goto done;
    }
    dde_options opt;
    memset(&opt, 0, sizeof opt);
    opt.rtol = rtol;
    opt.atol = (const double *)batol.buf;
    opt.max_step = HUGE_VAL;
    opt.max_steps = max_steps;
    opt.method = method;
    opt.disc_order = -1;
    dde_py_pending pend = {NULL, NULL, NULL};
    opt.interrupt = poll ? dde_py_interrupt_poll : NULL;
    opt.interrupt_ctx = &pend;
    opt.max_output_bytes = max_output_bytes;

    dde_settle_result res;
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = dde_settle(m, (const double *)bp.buf, &hs, &opt, &so, &res);
    Py_END_ALLOW_THREADS
    if (dde_py_pending_raise(&pend) != 0) {
        /* KeyboardInterrupt from a signal */
    } else if (status == DDE_ERR_BAD_INPUT) {
        PyErr_Format(PyExc_ValueError, "%s", res.message);
    } else if (status == DDE_ERR_MEMORY) {
        PyErr_Format(PyExc_MemoryError, "%s", res.message);
    } else {
        const int n = m->n;
        PyObject *tw = dde_py_bytes_of(res.tw, res.nwin), *xw = dde_py_bytes_of(res.xw, res.nwin);
        PyObject *dxw = dde_py_bytes_of(res.dxw, res.nwin), *th = dde_py_bytes_of(res.th, res.nhist);
        PyObject *uh = dde_py_bytes_of(res.uh, res.nhist * n);
        PyObject *duh = dde_py_bytes_of(res.duh, res.nhist * n);
        if (tw && xw && dxw && th && uh && duh)
            out = Py_BuildValue("{s:i,s:s,s:O,s:d,s:l,s:l,s:l,s:l,s:l,s:l,s:O,s:O,s:O,s:O,s:O,s:O}",
                                "status", res.status, "message", res.message, "capped",
                                res.capped ? Py_True : Py_False, "t_used", res.t_used,
                                "nsolve", res.nsolve, "nfev", res.nfev, "njev", res.njev, "nlu", res.nlu,
                                "nsteps", res.nsteps, "nreject", res.nreject, "t", tw, "x", xw, "dx", dxw,
                                "hist_t", th, "hist_u", uh, "hist_du", duh);
        Py_XDECREF(tw); Py_XDECREF(xw); Py_XDECREF(dxw); Py_XDECREF(th); Py_XDECREF(uh);
        Py_XDECREF(duh);
    }
    dde_settle_result_free(&res);
    dde_py_release_history_args(&hbufs);
done:
    PyBuffer_Release(&batol);
    PyBuffer_Release(&bp);
    return out;
}
