/*
 * dde_py_common.c -- model lookup, buffer conversion and the registry queries
 * (models, info) of the CPython glue.
 */
#include "dde_py_common.h"

#include <stdint.h>
#include <string.h>

extern const dde_model *const dde_registry[];

const dde_model *dde_py_find_model(const char *name)
{
    for (int i = 0; dde_registry[i] != NULL; ++i)
        if (strcmp(dde_registry[i]->name, name) == 0)
            return dde_registry[i];
    return NULL;
}

const dde_model *dde_py_model_or_raise(const char *name)
{
    const dde_model *m = dde_py_find_model(name);
    if (m == NULL)
        PyErr_Format(PyExc_ValueError, "model %s is not compiled into this extension", name);
    return m;
}

const dde_model *dde_py_char_model_or_raise(const char *name)
{
    const dde_model *m = dde_py_model_or_raise(name);
    if (m != NULL && m->char_nterms <= 0) {
        PyErr_Format(PyExc_ValueError, "model %s has no characteristic-function kernels "
                     "(no closed-form equilibrium)", name);
        return NULL;
    }
    return m;
}

/* A C-contiguous buffer of doubles of the expected length (or any length if
 * want < 0).  Raises ValueError naming the argument. */
int dde_py_get_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t want, const char *what)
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

PyObject *dde_py_bytes_of(const double *x, Py_ssize_t count)
{
    if (count <= 0 || x == NULL)
        return PyBytes_FromStringAndSize("", 0);
    return PyBytes_FromStringAndSize((const char *)x, count * (Py_ssize_t)sizeof(double));
}

/* -- an owned array of doubles behind the buffer protocol (results without a second copy) -- */

typedef struct {
    PyObject_HEAD
    double *data;
    Py_ssize_t count;
} dde_py_doubles;

static void doubles_dealloc(PyObject *self)
{
    free(((dde_py_doubles *)self)->data);
    Py_TYPE(self)->tp_free(self);
}

static int doubles_getbuffer(PyObject *self, Py_buffer *view, int flags)
{
    dde_py_doubles *b = (dde_py_doubles *)self;
    static double empty;
    return PyBuffer_FillInfo(view, self, b->data != NULL ? (void *)b->data : (void *)&empty,
                             b->count * (Py_ssize_t)sizeof(double), 0, flags);
}

static PyBufferProcs doubles_as_buffer = {doubles_getbuffer, NULL};

static PyTypeObject doubles_type = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "dde.doubles",
    .tp_basicsize = sizeof(dde_py_doubles),
    .tp_dealloc = doubles_dealloc,
    .tp_as_buffer = &doubles_as_buffer,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "an array of doubles owned by the extension, read through the buffer protocol",
};

PyObject *dde_py_adopt_doubles(double **x, Py_ssize_t count)
{
    if (PyType_Ready(&doubles_type) < 0)
        return NULL;
    dde_py_doubles *b = PyObject_New(dde_py_doubles, &doubles_type);
    if (b == NULL)
        return NULL;
    b->data = NULL;
    b->count = 0;
    if (count > 0 && *x != NULL) {
        /* give back the growth reserve of the doubling buffers (shrinking does not copy) */
        double *fit = realloc(*x, (size_t)count * sizeof(double));
        b->data = fit != NULL ? fit : *x;
        b->count = count;
        *x = NULL;
    }
    return (PyObject *)b;
}

PyObject *dde_py_names_tuple(const char *const *names, int count)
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

int dde_py_get_state_args(const dde_model *m, PyObject *ou, PyObject *oud, PyObject *op,
                          dde_py_state_args *a)
{
    a->held = 0;
    if (dde_py_get_doubles(ou, &a->u, m->n, "u") != 0)
        return -1;
    if (dde_py_get_doubles(oud, &a->ud, (Py_ssize_t)m->nd * m->n, "ud") != 0) {
        PyBuffer_Release(&a->u);
        return -1;
    }
    if (dde_py_get_doubles(op, &a->p, m->np, "p") != 0) {
        PyBuffer_Release(&a->u);
        PyBuffer_Release(&a->ud);
        return -1;
    }
    a->held = 1;
    return 0;
}

void dde_py_release_state_args(dde_py_state_args *a)
{
    if (!a->held)
        return;
    PyBuffer_Release(&a->u);
    PyBuffer_Release(&a->ud);
    PyBuffer_Release(&a->p);
    a->held = 0;
}

int dde_py_char_call_begin(const char *name, PyObject *op, dde_py_work_size work_size,
                           dde_py_char_call *c)
{
    c->work = NULL;
    c->m = dde_py_char_model_or_raise(name);
    if (c->m == NULL)
        return -1;
    if (dde_py_get_doubles(op, &c->p, c->m->np, "params") != 0)
        return -1;
    size_t nwork = work_size != NULL ? work_size(c->m) : 0;
    c->work = PyMem_Malloc((nwork > 0 ? nwork : 1) * sizeof(double));
    if (c->work == NULL) {
        PyBuffer_Release(&c->p);
        PyErr_NoMemory();
        return -1;
    }
    return 0;
}

void dde_py_char_call_end(dde_py_char_call *c)
{
    PyMem_Free(c->work);
    c->work = NULL;
    PyBuffer_Release(&c->p);
}

/* models() -> tuple of names */
PyObject *dde_py_models(PyObject *self, PyObject *noargs)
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

/* info(name) -> dict */
PyObject *dde_py_info(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    PyObject *states = dde_py_names_tuple(m->state_names, m->n);
    PyObject *params = dde_py_names_tuple(m->param_names, m->np);
    PyObject *delays = PyTuple_New(m->nd);
    PyObject *defaults = PyTuple_New(m->np);
    PyObject *out = NULL;
    if (states && params && delays && defaults) {
        for (int k = 0; k < m->nd; ++k)
            PyTuple_SET_ITEM(delays, k, PyLong_FromLong(m->delay_index[k]));
        for (int j = 0; j < m->np; ++j)
            PyTuple_SET_ITEM(defaults, j, PyFloat_FromDouble(m->param_defaults[j]));
        out = Py_BuildValue("{s:s,s:s,s:i,s:i,s:i,s:O,s:O,s:O,s:O,s:i,s:O,s:O}", "name", m->name,
                            "hash", m->hash != NULL ? m->hash : "",
                            "n", m->n, "np", m->np, "nd", m->nd, "states", states, "params", params,
                            "delay_index", delays, "defaults", defaults,
                            "autonomous", m->autonomous,
                            "has_char", m->char_nterms > 0 ? Py_True : Py_False,
                            "has_mms", m->mms != NULL ? Py_True : Py_False);
    }
    Py_XDECREF(states); Py_XDECREF(params); Py_XDECREF(delays); Py_XDECREF(defaults);
    return out;
}

int dde_py_interrupt_poll(void *ctx)
{
    dde_py_pending *pend = (dde_py_pending *)ctx;
    if (pend->type != NULL)
        return 1;
    PyGILState_STATE g = PyGILState_Ensure();
    int stop = 0;
    if (PyErr_CheckSignals() != 0) {
        dde_py_pending_keep(pend);
        stop = 1;
    }
    PyGILState_Release(g);
    return stop;
}

void dde_py_pending_keep(dde_py_pending *pend)
{
    if (pend->type == NULL) {
        PyErr_Fetch(&pend->type, &pend->value, &pend->tb);
        if (pend->type == NULL)  /* a failure without an exception: never silent */
            pend->type = Py_NewRef(PyExc_SystemError), pend->value = PyUnicode_FromString(
                "a callback failed without setting an exception");
    }
    PyErr_Clear();
}

int dde_py_pending_raise(dde_py_pending *pend)
{
    if (pend->type == NULL)
        return 0;
    PyErr_Restore(pend->type, pend->value, pend->tb);
    pend->type = pend->value = pend->tb = NULL;
    return -1;
}

int dde_py_integration_args(const char *name, const char *method_name, PyObject *ohist,
                            const dde_model **m, int *method, const char **kind)
{
    if ((*m = dde_py_model_or_raise(name)) == NULL)
        return -1;
    if ((*method = dde_method_lookup(method_name)) < 0) {
        PyErr_Format(PyExc_ValueError, "unknown method %s", method_name);
        return -1;
    }
    if (!PyTuple_Check(ohist) || PyTuple_GET_SIZE(ohist) < 2) {
        PyErr_SetString(PyExc_ValueError, "history must be a (kind, data...) tuple");
        return -1;
    }
    *kind = PyUnicode_AsUTF8(PyTuple_GET_ITEM(ohist, 0));
    return *kind == NULL ? -1 : 0;
}

void dde_py_release_history_args(dde_py_history_args *a)
{
    for (int k = 0; k < 3; ++k)
        if (a->held[k]) {
            PyBuffer_Release(&a->buf[k]);
            a->held[k] = 0;
        }
}

static int hold(dde_py_history_args *a, int k, PyObject *obj, Py_ssize_t want, const char *what)
{
    if (dde_py_get_doubles(obj, &a->buf[k], want, what) != 0) {
        dde_py_release_history_args(a);
        return -1;
    }
    a->held[k] = 1;
    return 0;
}

int dde_py_get_history_arrays(PyObject *ohist, const char *kind, const dde_model *m,
                              dde_history_spec *hs, dde_py_history_args *a)
{
    memset(a, 0, sizeof *a);
    Py_ssize_t size = PyTuple_GET_SIZE(ohist);
    if (strcmp(kind, "constant") == 0 && size == 2) {
        if (hold(a, 0, PyTuple_GET_ITEM(ohist, 1), m->n, "history") != 0)
            return -1;
        hs->kind = DDE_HIST_CONSTANT;
        hs->u0 = (const double *)a->buf[0].buf;
        return 0;
    }
    if (strcmp(kind, "samples") != 0 || size != 4)
        return 1;
    if (hold(a, 0, PyTuple_GET_ITEM(ohist, 1), -1, "history times") != 0)
        return -1;
    Py_ssize_t ns = a->buf[0].len / (Py_ssize_t)sizeof(double);
    if (ns < 2 || ns > INT32_MAX / (m->n > 0 ? m->n : 1)) {
        dde_py_release_history_args(a);
        PyErr_Format(PyExc_ValueError, "history needs at least 2 samples, got %zd", ns);
        return -1;
    }
    if (hold(a, 1, PyTuple_GET_ITEM(ohist, 2), ns * m->n, "history values") != 0)
        return -1;
    if (PyTuple_GET_ITEM(ohist, 3) != Py_None
            && hold(a, 2, PyTuple_GET_ITEM(ohist, 3), ns * m->n, "history derivatives") != 0)
        return -1;
    hs->kind = DDE_HIST_SAMPLES;
    hs->nsamples = (int)ns;
    hs->ts = (const double *)a->buf[0].buf;
    hs->us = (const double *)a->buf[1].buf;
    hs->dus = a->held[2] ? (const double *)a->buf[2].buf : NULL;
    return 0;
}
