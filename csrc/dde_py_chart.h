/*
 * dde_py_chart.h -- glue entry points of the chart functions, listed in the
 * method table of dde_pymodule.c.
 */
#ifndef DDE_PY_CHART_H
#define DDE_PY_CHART_H

#include <Python.h>

PyObject *dde_py_hopf_line(PyObject *self, PyObject *args);
PyObject *dde_py_hopf_chart(PyObject *self, PyObject *args);
PyObject *dde_py_chart_label(PyObject *self, PyObject *args);

#endif /* DDE_PY_CHART_H */
