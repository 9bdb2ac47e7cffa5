/*
 * dde_py_charts.c -- CPython glue of the chart functions (csrc/dde_chart.c):
 * Hopf points on a line, every Hopf curve of a box, region labels.
 *
 * Buffers are converted and checked here, the GIL is released around each
 * core call, and full output buffers are grown and the call repeated.
 */
#include "dde_py_common.h"

/* bounds of one hopf_chart call (after them, a ValueError) */
#define CHART_MAX_SEEDS 2048L
#define CHART_MAX_CURVES 4096
#define CHART_MAX_POINTS 40000000L

#include <string.h>

#include "dde_chart.h"
#include "dde_kernel.h"

static int check_index(const dde_model *m, int i, const char *what)
{
    if (i < 0 || i >= m->np) {
        PyErr_Format(PyExc_ValueError, "%s index must be in [0, %d), got %d", what, m->np, i);
        return -1;
    }
    return 0;
}

/* hopf_line(name, p, ivary, lo, hi, grid, tol) -> dict(status, message, value, omega, re_dlam) */
PyObject *dde_py_hopf_line(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    int iv, grid;
    double lo, hi, tol;
    if (!PyArg_ParseTuple(args, "sOiddid", &name, &op, &iv, &lo, &hi, &grid, &tol))
        return NULL;
    const dde_model *m = dde_py_char_model_or_raise(name);
    if (m == NULL || check_index(m, iv, "vary") != 0)
        return NULL;
    if (grid < 8 || grid > 1000000) {
        PyErr_Format(PyExc_ValueError, "grid must be in [8, 1e6], got %d", grid);
        return NULL;
    }
    if (!(hi > lo) || !(tol > 0)) {
        PyErr_Format(PyExc_ValueError, "bounds must have hi > lo and tol > 0");
        return NULL;
    }
    Py_buffer bp;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    PyObject *out = NULL;
    for (long cap = 256; cap <= (1L << 24); cap *= 8) {
        double *buf = PyMem_Malloc((size_t)(3 * cap) * sizeof(double));
        double *work = PyMem_Malloc(dde_hopf_line_work_size(m, grid, cap) * sizeof(double));
        if (buf == NULL || work == NULL) {
            PyMem_Free(buf); PyMem_Free(work);
            PyErr_NoMemory();
            break;
        }
        char msg[512] = "";
        long n = 0;
        int rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_line(m, (const double *)bp.buf, iv, lo, hi, grid, tol, cap, buf, buf + cap,
                           buf + 2 * cap, &n, work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        if (rc == DDE_CHART_ERR_FULL) {
            PyMem_Free(buf); PyMem_Free(work);
            continue;
        }
        if (rc == DDE_HOPF_ERR_INPUT || rc == DDE_CHART_ERR_FORM) {
            PyErr_Format(PyExc_ValueError, "%s", msg);
        } else {
            PyObject *v = dde_py_bytes_of(buf, n), *w = dde_py_bytes_of(buf + cap, n), *d = dde_py_bytes_of(buf + 2 * cap, n);
            if (v && w && d)
                out = Py_BuildValue("{s:i,s:s,s:O,s:O,s:O}", "status", rc, "message", msg, "value", v,
                                    "omega", w, "re_dlam", d);
            Py_XDECREF(v); Py_XDECREF(w); Py_XDECREF(d);
        }
        PyMem_Free(buf); PyMem_Free(work);
        break;
    }
    PyBuffer_Release(&bp);
    if (out == NULL && !PyErr_Occurred())
        PyErr_SetString(PyExc_MemoryError, "too many Hopf brackets on one line");
    return out;
}

/* hopf_chart(name, p, ix, iy, (xlo, xhi, ylo, yhi), (h0, hmin, hmax), tol, maxit, lines, grid,
 *            seed_tol, dedup, maxpts) -> dict(status, message, omega, x, y, start, halves, messages) */
PyObject *dde_py_hopf_chart(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    dde_chart_options o;
    memset(&o, 0, sizeof o);
    if (!PyArg_ParseTuple(args, "sOii(dddd)(ddd)diiiddl", &name, &op, &o.cont.ix, &o.cont.iy,
                          &o.cont.xlo, &o.cont.xhi, &o.cont.ylo, &o.cont.yhi, &o.cont.h0, &o.cont.hmin,
                          &o.cont.hmax, &o.cont.tol, &o.cont.maxit, &o.lines, &o.grid, &o.seed_tol,
                          &o.dedup, &o.maxpts))
        return NULL;
    const dde_model *m = dde_py_char_model_or_raise(name);
    if (m == NULL || check_index(m, o.cont.ix, "x") != 0 || check_index(m, o.cont.iy, "y") != 0)
        return NULL;
    if (o.maxpts < 2 || o.maxpts > 10000000) {
        PyErr_Format(PyExc_ValueError, "maxpts must be in [2, 1e7], got %ld", o.maxpts);
        return NULL;
    }
    if (o.lines < 2 || o.lines > 100000 || o.grid < 8 || o.grid > 1000000) {
        PyErr_Format(PyExc_ValueError, "lines must be in [2, 1e5] and grid in [8, 1e6]");
        return NULL;
    }
    Py_buffer bp;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    PyObject *out = NULL;
    long cap = 4 * o.maxpts;
    int maxc = 64;
    o.seed_cap = 256;
    for (int attempt = 0; attempt < 12; ++attempt) {
        double *buf = PyMem_Malloc((size_t)(3 * cap) * sizeof(double));
        long *start = PyMem_Malloc((size_t)(maxc + 1) * sizeof(long));
        int *halves = PyMem_Malloc((size_t)(2 * maxc) * sizeof(int));
        char *msgs = PyMem_Malloc((size_t)maxc * DDE_CHART_MSGLEN);
        double *work = PyMem_Malloc(dde_hopf_chart_work_size(m, &o) * sizeof(double));
        if (!buf || !start || !halves || !msgs || !work) {
            PyMem_Free(buf); PyMem_Free(start); PyMem_Free(halves); PyMem_Free(msgs); PyMem_Free(work);
            PyErr_NoMemory();
            break;
        }
        char msg[512] = "";
        int nc = 0, rc;
        dde_py_pending pend = {NULL, NULL, NULL};
        o.cont.interrupt = dde_py_interrupt_poll;
        o.cont.interrupt_ctx = &pend;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_hopf_chart(m, (const double *)bp.buf, &o, cap, buf, buf + cap, buf + 2 * cap, maxc, start,
                            halves, msgs, &nc, work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        if (dde_py_pending_raise(&pend) != 0) {
            PyMem_Free(buf); PyMem_Free(start); PyMem_Free(halves); PyMem_Free(msgs); PyMem_Free(work);
            break;  /* KeyboardInterrupt (or another signal handler's exception) */
        }
        if (rc == DDE_CHART_ERR_FULL) {
            /* grow whichever ran out: seeds, curves or points, up to bounds that keep the work
             * of one chart to seconds (a box spanning millions of branches is refused) */
            const char *what = NULL;
            if (strstr(msg, "brackets") != NULL) {
                if (o.seed_cap >= CHART_MAX_SEEDS) what = "Hopf points on one seed line";
                o.seed_cap *= 8;
            } else if (nc >= maxc) {
                if (maxc >= CHART_MAX_CURVES) what = "Hopf curves";
                maxc *= 4;
            } else {
                if (cap >= CHART_MAX_POINTS) what = "curve points";
                cap *= 4;
            }
            if (what != NULL) {
                PyErr_Format(PyExc_ValueError, "the box holds more %s than one chart traces "
                             "(%s): narrow the x or y range", what, msg);
                rc = DDE_HOPF_ERR_INPUT;
            }
        } else if (rc == DDE_HOPF_ERR_INPUT || rc == DDE_CHART_ERR_FORM) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError, "%s", msg);
        } else {
            long np = start[nc];
            PyObject *w = dde_py_bytes_of(buf, np), *x = dde_py_bytes_of(buf + cap, np),
                     *y = dde_py_bytes_of(buf + 2 * cap, np);
            PyObject *ts = PyTuple_New(nc + 1), *th = PyTuple_New(2 * nc), *tm = PyTuple_New(nc);
            if (w && x && y && ts && th && tm) {
                for (int c = 0; c <= nc; ++c)
                    PyTuple_SET_ITEM(ts, c, PyLong_FromLong(start[c]));
                for (int c = 0; c < 2 * nc; ++c)
                    PyTuple_SET_ITEM(th, c, PyLong_FromLong(halves[c]));
                for (int c = 0; c < nc; ++c)
                    PyTuple_SET_ITEM(tm, c, PyUnicode_DecodeUTF8(msgs + (size_t)c * DDE_CHART_MSGLEN,
                                                                 (Py_ssize_t)strlen(msgs + (size_t)c * DDE_CHART_MSGLEN),
                                                                 "replace"));
                out = Py_BuildValue("{s:i,s:s,s:O,s:O,s:O,s:O,s:O,s:O}", "status", rc, "message", msg,
                                    "omega", w, "x", x, "y", y, "start", ts, "halves", th, "messages", tm);
            }
            Py_XDECREF(w); Py_XDECREF(x); Py_XDECREF(y); Py_XDECREF(ts); Py_XDECREF(th); Py_XDECREF(tm);
        }
        PyMem_Free(buf); PyMem_Free(start); PyMem_Free(halves); PyMem_Free(msgs); PyMem_Free(work);
        if (rc != DDE_CHART_ERR_FULL)
            break;
    }
    PyBuffer_Release(&bp);
    if (out == NULL && !PyErr_Occurred())
        PyErr_SetString(PyExc_MemoryError, "chart output exceeds the buffers");
    return out;
}

/* chart_label(name, p, ix, iy, x, y, omega, start, gx, gy, ref0) -> dict(status, message, counts) */
PyObject *dde_py_chart_label(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op, *ox, *oy, *ow, *ostart, *ogx, *ogy;
    int ix, iy, ref0;
    if (!PyArg_ParseTuple(args, "sOiiOOOOOOi", &name, &op, &ix, &iy, &ox, &oy, &ow, &ostart, &ogx, &ogy,
                          &ref0))
        return NULL;
    const dde_model *m = dde_py_char_model_or_raise(name);
    if (m == NULL || check_index(m, ix, "x") != 0 || check_index(m, iy, "y") != 0)
        return NULL;
    if (ix == iy) {
        PyErr_SetString(PyExc_ValueError, "x and y must be different parameters");
        return NULL;
    }
    PyObject *seq = PySequence_Fast(ostart, "start must be a sequence of integers");
    if (seq == NULL)
        return NULL;
    Py_ssize_t ns = PySequence_Fast_GET_SIZE(seq);
    if (ns < 1) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "start must have at least one entry");
        return NULL;
    }
    Py_buffer bp, bx, by, bw, bgx, bgy;
    int have = 0;
    PyObject *out = NULL;
    long *start = NULL;
    double *work = NULL, *counts = NULL;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        goto done;
    have = 1;
    if (dde_py_get_doubles(ox, &bx, -1, "x") != 0)
        goto done;
    have = 2;
    Py_ssize_t npts = bx.len / (Py_ssize_t)sizeof(double);
    if (dde_py_get_doubles(oy, &by, npts, "y") != 0)
        goto done;
    have = 3;
    if (dde_py_get_doubles(ow, &bw, npts, "omega") != 0)
        goto done;
    have = 4;
    if (dde_py_get_doubles(ogx, &bgx, -1, "gx") != 0)
        goto done;
    have = 5;
    if (dde_py_get_doubles(ogy, &bgy, -1, "gy") != 0)
        goto done;
    have = 6;
    Py_ssize_t nx = bgx.len / (Py_ssize_t)sizeof(double), ny = bgy.len / (Py_ssize_t)sizeof(double);
    if (nx < 2 || ny < 2 || nx > 100000 || ny > 100000) {
        PyErr_SetString(PyExc_ValueError, "gx and gy must have between 2 and 1e5 values");
        goto done;
    }
    start = PyMem_Malloc((size_t)ns * sizeof(long));
    work = PyMem_Malloc(dde_chart_label_work_size(m) * sizeof(double));
    counts = PyMem_Malloc((size_t)(nx * ny) * sizeof(double));
    if (!start || !work || !counts) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t c = 0; c < ns; ++c) {
        long v = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, c));
        if ((v == -1 && PyErr_Occurred()) || v < 0 || v > npts || (c > 0 && v < start[c - 1])) {
            PyErr_Clear();
            PyErr_SetString(PyExc_ValueError, "start must be non-decreasing offsets into the points");
            goto done;
        }
        start[c] = v;
    }
    {
        char msg[512] = "";
        int rc;
        Py_BEGIN_ALLOW_THREADS
        rc = dde_chart_label(m, (const double *)bp.buf, ix, iy, (const double *)bx.buf, (const double *)by.buf,
                             (const double *)bw.buf, start, (int)(ns - 1), (const double *)bgx.buf, (int)nx,
                             (const double *)bgy.buf, (int)ny, ref0, counts, work, msg, sizeof msg);
        Py_END_ALLOW_THREADS
        if (rc == DDE_HOPF_ERR_INPUT || rc == DDE_CHART_ERR_FORM) {
            PyErr_Format(PyExc_ValueError, "%s", msg);
        } else {
            PyObject *cb = dde_py_bytes_of(counts, rc == 0 ? nx * ny : 0);
            if (cb)
                out = Py_BuildValue("{s:i,s:s,s:O}", "status", rc, "message", msg, "counts", cb);
            Py_XDECREF(cb);
        }
    }
done:
    if (have >= 6) PyBuffer_Release(&bgy);
    if (have >= 5) PyBuffer_Release(&bgx);
    if (have >= 4) PyBuffer_Release(&bw);
    if (have >= 3) PyBuffer_Release(&by);
    if (have >= 2) PyBuffer_Release(&bx);
    if (have >= 1) PyBuffer_Release(&bp);
    PyMem_Free(start); PyMem_Free(work); PyMem_Free(counts);
    Py_DECREF(seq);
    return out;
}
