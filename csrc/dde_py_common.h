/*
 * dde_py_common.h -- what the CPython glue files share: model lookup, buffer
 * conversion, and the declarations of every method of the extension.
 *
 * Only glue files (dde_py*.c) include this header (and Python.h); the C core
 * never does.  One glue file per area: dde_py_common.c (models, buffers),
 * dde_py_integrate.c (kernels, integration), dde_py_stability.c
 * (characteristic function, Hopf points and curves), dde_py_mms.c (MMS and
 * normal-form derivatives); dde_pymodule.c holds the method table.
 */
#ifndef DDE_PY_COMMON_H
#define DDE_PY_COMMON_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "dde_kernel.h"
#include "dde_solver.h"

/* Model lookup in this extension's registry; ValueError when absent. */
const dde_model *dde_py_find_model(const char *name);
const dde_model *dde_py_model_or_raise(const char *name);
/* ... and with characteristic-function kernels (ValueError otherwise). */
const dde_model *dde_py_char_model_or_raise(const char *name);

/* A C-contiguous buffer of float64 of length `want` (any length if want < 0);
 * ValueError naming `what` otherwise. Returns 0 or -1. */
int dde_py_get_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t want, const char *what);
PyObject *dde_py_bytes_of(const double *x, Py_ssize_t count);
/* A buffer object that takes over the malloc'd array *x of count doubles (no
 * copy: *x is set to NULL and freed with the object; NumPy reads it through
 * the buffer protocol).  NULL with an exception set, *x untouched, on failure. */
PyObject *dde_py_adopt_doubles(double **x, Py_ssize_t count);
PyObject *dde_py_names_tuple(const char *const *names, int count);

/* The (u, ud, p) buffers of a kernel call, acquired together and released
 * together: u has n values, ud nd*n, p np. */
typedef struct {
    Py_buffer u, ud, p;
    int held;
} dde_py_state_args;
int dde_py_get_state_args(const dde_model *m, PyObject *ou, PyObject *oud, PyObject *op,
                          dde_py_state_args *a);
void dde_py_release_state_args(dde_py_state_args *a);

/* A model with characteristic kernels, its parameter buffer and a work array
 * of work_size(m) doubles (none if work_size is NULL), for the stability
 * entry points: acquired together, released together. */
typedef size_t (*dde_py_work_size)(const dde_model *m);
typedef struct {
    const dde_model *m;
    Py_buffer p;
    double *work;
} dde_py_char_call;
int dde_py_char_call_begin(const char *name, PyObject *op, dde_py_work_size work_size,
                           dde_py_char_call *c);
void dde_py_char_call_end(dde_py_char_call *c);

/* Signals during long calls: the C core polls dde_py_interrupt_poll (with the
 * GIL released); it takes the GIL briefly and runs PyErr_CheckSignals.  When a
 * handler raised (KeyboardInterrupt for SIGINT), the exception is kept in the
 * context and the core is told to stop; after the call, with the GIL held,
 * dde_py_interrupt_raise restores it (returns -1) or returns 0.  The same
 * context keeps the first exception raised by a Python callback. */
typedef struct {
    PyObject *type, *value, *tb;
} dde_py_pending;
int dde_py_interrupt_poll(void *ctx);
void dde_py_pending_keep(dde_py_pending *pend);  /* GIL held, exception set */
int dde_py_pending_raise(dde_py_pending *pend);

/* The common arguments of an integration call (solve, lyapunov, settle): the model,
 * the method index and the kind of the history tuple (kind, data...).  Returns 0,
 * or -1 with ValueError set. */
int dde_py_integration_args(const char *name, const char *method_name, PyObject *ohist,
                            const dde_model **m, int *method, const char **kind);

/* The array forms of a history argument: ("constant", u0) or ("samples", ts,
 * us, dus or None), validated against the model and held until released.
 * Returns 0 with *hs filled, 1 when `kind` is neither (nothing held, the
 * caller handles other kinds), -1 with ValueError set (nothing held). */
typedef struct {
    Py_buffer buf[3];
    int held[3];
} dde_py_history_args;
int dde_py_get_history_arrays(PyObject *ohist, const char *kind, const dde_model *m,
                              dde_history_spec *hs, dde_py_history_args *a);
void dde_py_release_history_args(dde_py_history_args *a);

/* methods, one per entry of the table in dde_pymodule.c */
PyObject *dde_py_models(PyObject *self, PyObject *noargs);
PyObject *dde_py_info(PyObject *self, PyObject *args);
PyObject *dde_py_kernel(PyObject *self, PyObject *args);
PyObject *dde_py_solve(PyObject *self, PyObject *args);
PyObject *dde_py_methods(PyObject *self, PyObject *noargs);
PyObject *dde_py_char_eval(PyObject *self, PyObject *args);
PyObject *dde_py_char_coef(PyObject *self, PyObject *args);
PyObject *dde_py_equilibrium(PyObject *self, PyObject *args);
PyObject *dde_py_equilibrium_guess(PyObject *self, PyObject *args);
PyObject *dde_py_hopf_newton(PyObject *self, PyObject *args);
PyObject *dde_py_hopf_continue(PyObject *self, PyObject *args);
PyObject *dde_py_dense_eval(PyObject *self, PyObject *args);
PyObject *dde_py_hopf_line(PyObject *self, PyObject *args);
PyObject *dde_py_hopf_chart(PyObject *self, PyObject *args);
PyObject *dde_py_chart_label(PyObject *self, PyObject *args);
PyObject *dde_py_mms(PyObject *self, PyObject *args);
PyObject *dde_py_dkernel(PyObject *self, PyObject *args);
/* dde_py_orbit.c */
PyObject *dde_py_orbit_assemble(PyObject *self, PyObject *args);
/* dde_py_settle.c */
PyObject *dde_py_settle(PyObject *self, PyObject *args);
/* dde_py_lyapunov.c */
PyObject *dde_py_lyapunov(PyObject *self, PyObject *args);

#endif /* DDE_PY_COMMON_H */
