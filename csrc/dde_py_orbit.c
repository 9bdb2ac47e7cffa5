/*
 * dde_py_orbit.c -- CPython glue of the periodic-orbit collocation core
 * (dde_orbit.c): one entry point, orbit_assemble, listed in the module's
 * method table (dde_pymodule.c).
 *
 * Bad input and memory failure become Python exceptions here (ValueError
 * naming the argument); a kernel failure during assembly is returned as a
 * status so the caller can end a branch with a reason.  The GIL is released
 * around the assembly.
 */
#include "dde_py_common.h"

#include <string.h>

#include "dde_orbit.h"

static PyObject *orbit_bytes(const void *x, Py_ssize_t nbytes)
{
    if (nbytes <= 0 || x == NULL)
        return PyBytes_FromStringAndSize("", 0);
    return PyBytes_FromStringAndSize((const char *)x, nbytes);
}

/* orbit_assemble(name, p, mesh, degree, y, period, ivary, jacobian)
 *   -> (status, res, dres_dP, dres_dpar or None, rows int32, cols int64, vals)  (bytes) */
PyObject *dde_py_orbit_assemble(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    PyObject *op, *omesh, *oy;
    int d, ivary, want_jac;
    double P;
    if (!PyArg_ParseTuple(args, "sOOiOdip", &name, &op, &omesh, &d, &oy, &P, &ivary, &want_jac))
        return NULL;
    const dde_model *m = dde_py_model_or_raise(name);
    if (m == NULL)
        return NULL;
    if (!m->autonomous) {
        PyErr_Format(PyExc_ValueError, "model %s is not autonomous: periodic orbits need f(u, ud; p)", name);
        return NULL;
    }
    if (d < 1 || d > DDE_ORBIT_MAX_DEGREE) {
        PyErr_Format(PyExc_ValueError, "degree must be in 1..%d, got %d", DDE_ORBIT_MAX_DEGREE, d);
        return NULL;
    }
    if (ivary < -1 || ivary >= m->np) {
        PyErr_Format(PyExc_ValueError, "ivary must be -1 or a parameter index < %d, got %d", m->np, ivary);
        return NULL;
    }
    if (!(P > 0.0) || !Py_IS_FINITE(P)) {
        PyErr_Format(PyExc_ValueError, "period must be a finite number > 0, got %g", P);
        return NULL;
    }
    Py_buffer bp, bm, by;
    if (dde_py_get_doubles(op, &bp, m->np, "params") != 0)
        return NULL;
    if (dde_py_get_doubles(omesh, &bm, -1, "mesh") != 0) {
        PyBuffer_Release(&bp);
        return NULL;
    }
    int L = (int)(bm.len / (Py_ssize_t)sizeof(double)) - 1;
    if (L < 1 || dde_orbit_check_mesh(L, (const double *)bm.buf) != 0) {
        PyBuffer_Release(&bp); PyBuffer_Release(&bm);
        PyErr_SetString(PyExc_ValueError, "mesh must increase strictly from 0 to 1 (at least 2 points)");
        return NULL;
    }
    Py_ssize_t N = (Py_ssize_t)L * d * m->n;
    if (dde_py_get_doubles(oy, &by, N, "profile") != 0) {
        PyBuffer_Release(&bp); PyBuffer_Release(&bm);
        return NULL;
    }
    long cap = want_jac ? dde_orbit_nnz(m, L, d) : 0;
    double *res = PyMem_Malloc((size_t)N * sizeof(double));
    double *dP = PyMem_Malloc((size_t)N * sizeof(double));
    double *dpar = ivary >= 0 ? PyMem_Malloc((size_t)N * sizeof(double)) : NULL;
    int *rows = cap ? PyMem_Malloc((size_t)cap * sizeof(int)) : NULL;
    long *cols = cap ? PyMem_Malloc((size_t)cap * sizeof(long)) : NULL;
    double *vals = cap ? PyMem_Malloc((size_t)cap * sizeof(double)) : NULL;
    PyObject *out = NULL;
    if (res == NULL || dP == NULL || (ivary >= 0 && dpar == NULL)
        || (cap && (rows == NULL || cols == NULL || vals == NULL))) {
        PyErr_NoMemory();
        goto done;
    }
    if (ivary >= 0 && m->jac_p == NULL) {
        PyErr_Format(PyExc_ValueError, "model %s was compiled without the jac_p kernel: rebuild it", name);
        goto done;
    }
    long nnz = 0;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = dde_orbit_assemble(m, (const double *)bp.buf, L, d, (const double *)bm.buf,
                            (const double *)by.buf, P, ivary, res, dP, dpar,
                            rows, cols, vals, &nnz);
    Py_END_ALLOW_THREADS
    if (rc == DDE_ORBIT_EARG) {
        PyErr_SetString(PyExc_ValueError, "bad arguments to the collocation (delays must be >= 0)");
        goto done;
    }
    if (rc == DDE_ORBIT_ENOMEM) {
        PyErr_NoMemory();
        goto done;
    }
    out = Py_BuildValue("(iNNNNNN)", rc, orbit_bytes(res, N * (Py_ssize_t)sizeof(double)),
                        orbit_bytes(dP, N * (Py_ssize_t)sizeof(double)),
                        dpar ? orbit_bytes(dpar, N * (Py_ssize_t)sizeof(double)) : Py_NewRef(Py_None),
                        orbit_bytes(rows, (Py_ssize_t)nnz * (Py_ssize_t)sizeof(int)),
                        orbit_bytes(cols, (Py_ssize_t)nnz * (Py_ssize_t)sizeof(long)),
                        orbit_bytes(vals, (Py_ssize_t)nnz * (Py_ssize_t)sizeof(double)));
done:
    PyMem_Free(res); PyMem_Free(dP); PyMem_Free(dpar);
    PyMem_Free(rows); PyMem_Free(cols); PyMem_Free(vals);
    PyBuffer_Release(&bp); PyBuffer_Release(&bm); PyBuffer_Release(&by);
    return out;
}
