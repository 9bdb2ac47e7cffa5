/*
 * dde_py_mms.c -- glue for the MMS slow-flow kernel and the second and third
 * directional derivatives used by the numerical normal form.
 */
#include "dde_py_common.h"

/* mms(name, p, omega) -> tuple of 2*np + 2 floats */
PyObject *dde_py_mms(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op;
    double omega;
    if (!PyArg_ParseTuple(args, "sOd", &name, &op, &omega))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (m->mms == NULL) {
        PyErr_Format(PyExc_ValueError, "model %s has no MMS kernel", name);
        return NULL;
    }
    Py_buffer bp;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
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
PyObject *dde_py_dkernel(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    int order;
    PyObject *ou, *oud, *op, *oq;
    if (!PyArg_ParseTuple(args, "siOOOO", &name, &order, &ou, &oud, &op, &oq))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (order != 2 && order != 3) {
        PyErr_Format(PyExc_ValueError, "order must be 2 or 3, got %d", order);
        return NULL;
    }
    dde_dkernel k = order == 2 ? m->d2 : m->d3;
    Py_ssize_t nx = (Py_ssize_t)m->n * (1 + m->nd);
    dde_py_state_args a;
    Py_buffer bq;
    if (dde_py_get_state_args(m, ou, oud, op, &a) != 0)
        return NULL;
    if (dde_py_get_doubles(oq, &bq, order * nx, "q") != 0) {
        dde_py_release_state_args(&a);
        return NULL;
    }
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)m->n * (Py_ssize_t)sizeof(double));
    double dummy = 0.0;
    if (out != NULL && k((const double *)a.u.buf, a.ud.len ? (const double *)a.ud.buf : &dummy,
                         (const double *)a.p.buf, (const double *)bq.buf,
                         (double *)PyBytes_AS_STRING(out)) != 0) {
        Py_DECREF(out);
        out = NULL;
        PyErr_Format(PyExc_RuntimeError, "d%d kernel of %s failed", order, name);
    }
    dde_py_release_state_args(&a);
    PyBuffer_Release(&bq);
    return out;
}
