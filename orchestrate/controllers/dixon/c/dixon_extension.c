/* CPython wrapper of dixon_eval (METH_FASTCALL): the master's per-step calls without ctypes' ~1.3 us.
   The module _wmr_dixon_kernel of orchestrate/controllers/dixon/compiled.py (linked with dixon_kernel.c). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include "dixon_kernel.h"

#define CTX_NAME "wmr_dixon_ctx"
typedef struct {
    double p[P_N];
    double o[O_N];
    double kt, kx, ky, kth, kh;   /* (t, pose, h) of o[] */
    int kst, kvalid;
    double h;                     /* step of the increment computed by signals() (NaN: not known yet) */
} ctx_t;

static PyObject *meas_error = NULL;   /* orchestrate.controllers.dixon.regulator.MeasurementError */

static void ctx_free(PyObject *cap) { PyMem_Free(PyCapsule_GetPointer(cap, CTX_NAME)); }

static ctx_t *get_ctx(PyObject *cap) { return (ctx_t *)PyCapsule_GetPointer(cap, CTX_NAME); }

static int is_f8(const Py_buffer *v) { return v->itemsize == 8 && v->format && strcmp(v->format, "d") == 0; }

/* first n entries of a sequence as doubles: float64 buffers directly, anything else like float(obj[i]) */
static int read_n(PyObject *obj, int n, double *d)
{
    Py_buffer v;
    if (PyObject_CheckBuffer(obj)) {
        if (PyObject_GetBuffer(obj, &v, PyBUF_STRIDES | PyBUF_FORMAT) == 0) {
            if (v.ndim == 1 && v.shape[0] >= n && is_f8(&v)) {
                const char *b = (const char *)v.buf;
                for (int i = 0; i < n; i++) d[i] = *(const double *)(b + i * v.strides[0]);
                PyBuffer_Release(&v);
                return 0;
            }
            PyBuffer_Release(&v);
        } else PyErr_Clear();
    }
    for (int i = 0; i < n; i++) {
        PyObject *item = PySequence_GetItem(obj, i);
        if (item == NULL) return -1;
        d[i] = PyFloat_AsDouble(item);
        Py_DECREF(item);
        if (d[i] == -1.0 && PyErr_Occurred()) return -1;
    }
    return 0;
}

static int write_9(PyObject *out, const double *o)
{
    Py_buffer v;
    if (PyObject_CheckBuffer(out)) {
        if (PyObject_GetBuffer(out, &v, PyBUF_STRIDES | PyBUF_FORMAT | PyBUF_WRITABLE) == 0) {
            if (v.ndim == 1 && v.shape[0] >= 9 && is_f8(&v)) {
                char *b = (char *)v.buf;
                for (int i = 0; i < 9; i++) *(double *)(b + i * v.strides[0]) = o[i];
                PyBuffer_Release(&v);
                return 0;
            }
            PyBuffer_Release(&v);
        } else PyErr_Clear();
    }
    for (int i = 0; i < 9; i++) {
        PyObject *f = PyFloat_FromDouble(o[i]);
        if (f == NULL) return -1;
        int r = PySequence_SetItem(out, i, f);
        Py_DECREF(f);
        if (r < 0) return -1;
    }
    return 0;
}

static PyObject *array1(double v)   /* a new float64 array [v] */
{
    npy_intp one = 1;
    PyObject *a = PyArray_SimpleNew(1, &one, NPY_DOUBLE);
    if (a != NULL) *(double *)PyArray_DATA((PyArrayObject *)a) = v;
    return a;
}

static int as_double(PyObject *obj, double *d)
{
    *d = PyFloat_AsDouble(obj);
    return (*d == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static void meas_raise(PyObject *tobj, const double *m)
{
    PyObject *x = PyFloat_FromDouble(m[0]), *y = PyFloat_FromDouble(m[1]), *th = PyFloat_FromDouble(m[2]);
    if (x && y && th)
        PyErr_Format(meas_error ? meas_error : PyExc_ValueError,
                     "measured pose is not finite at t=%R: (x, y, theta) = (%R, %R, %R)", tobj, x, y, th);
    Py_XDECREF(x); Py_XDECREF(y); Py_XDECREF(th);
}

static int eval_(ctx_t *c, double t, const double *m, double phi, double h)
{
    int st = dixon_eval(c->p, t, m[0], m[1], m[2], phi, h, c->o);
    c->kt = t; c->kx = m[0]; c->ky = m[1]; c->kth = m[2];
    c->kh = (st & S_NO_STEP) ? NAN : h;
    c->kst = st;
    c->kvalid = !(st & S_MEAS);
    return st;
}

static int key_is(const ctx_t *c, double t, const double *m)
{
    return c->kvalid && t == c->kt && m[0] == c->kx && m[1] == c->ky && m[2] == c->kth;
}

/* new_ctx(k, a1, ln_a0sq, ln_m, xd, yd, thd, two_a1, ln_two_a1, h) -> capsule */
static PyObject *k_new_ctx(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
    (void)self;
    if (n != P_N + 1) { PyErr_SetString(PyExc_TypeError, "new_ctx takes 10 numbers"); return NULL; }
    ctx_t *c = PyMem_Calloc(1, sizeof(ctx_t));
    if (c == NULL) return PyErr_NoMemory();
    for (int i = 0; i < P_N; i++)
        if (as_double(args[i], &c->p[i]) < 0) { PyMem_Free(c); return NULL; }
    if (as_double(args[P_N], &c->h) < 0) { PyMem_Free(c); return NULL; }
    c->kvalid = 0;
    PyObject *cap = PyCapsule_New(c, CTX_NAME, ctx_free);
    if (cap == NULL) PyMem_Free(c);
    return cap;
}

/* signals(ctx, t, measured, xc, out) -> out */
static PyObject *k_signals(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
    (void)self;
    double t, m[3], phi;
    if (n != 5) { PyErr_SetString(PyExc_TypeError, "signals(ctx, t, measured, xc, out)"); return NULL; }
    ctx_t *c = get_ctx(args[0]);
    if (c == NULL || as_double(args[1], &t) < 0 || read_n(args[2], 3, m) < 0) return NULL;
    if (!(isfinite(m[0]) && isfinite(m[1]) && isfinite(m[2]))) { c->kvalid = 0; meas_raise(args[1], m); return NULL; }
    if (read_n(args[3], 1, &phi) < 0) return NULL;
    int st = eval_(c, t, m, phi, c->h);
    if (st & S_OVF_INV) { PyErr_SetString(PyExc_OverflowError, "math range error"); return NULL; }
    if (write_9(args[4], c->o) < 0) return NULL;
    Py_INCREF(args[4]);
    return args[4];
}

/* derivative(ctx, t, measured) -> [phi'] */
static PyObject *k_derivative(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
    (void)self;
    double t, m[3];
    if (n != 3) { PyErr_SetString(PyExc_TypeError, "derivative(ctx, t, measured)"); return NULL; }
    ctx_t *c = get_ctx(args[0]);
    if (c == NULL || as_double(args[1], &t) < 0 || read_n(args[2], 3, m) < 0) return NULL;
    int st;
    if (key_is(c, t, m)) st = c->kst;
    else {
        st = eval_(c, t, m, 0.0, NAN);
        if (st & S_MEAS) { meas_raise(args[1], m); return NULL; }
    }
    if (st & S_OVF_INV) { PyErr_SetString(PyExc_OverflowError, "math range error"); return NULL; }
    return array1(c->o[O_PHIDOT]);
}

/* advance(ctx, t, h, measured, xc) -> [phi(t + h)] */
static PyObject *k_advance(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
    (void)self;
    double t, h, m[3], phi;
    if (n != 5) { PyErr_SetString(PyExc_TypeError, "advance(ctx, t, h, measured, xc)"); return NULL; }
    ctx_t *c = get_ctx(args[0]);
    if (c == NULL || as_double(args[1], &t) < 0 || as_double(args[2], &h) < 0) return NULL;
    if (!(h >= 0.0)) { PyErr_Format(PyExc_ValueError, "advance needs a step h >= 0, got %R", args[2]); return NULL; }
    if (read_n(args[3], 3, m) < 0) return NULL;
    int st;
    if (key_is(c, t, m) && h == c->kh) st = c->kst;
    else {
        st = eval_(c, t, m, 0.0, h);
        if (st & S_MEAS) { meas_raise(args[1], m); return NULL; }
        c->h = h;
    }
    if (read_n(args[4], 1, &phi) < 0) return NULL;
    if (st & S_W_ZERO) return array1(phi);
    if (st & S_OVF_STEP) { PyErr_SetString(PyExc_OverflowError, "math range error"); return NULL; }
    return array1(phi + c->o[O_DPHI]);
}

static PyObject *k_set_measurement_error(PyObject *self, PyObject *cls)
{
    (void)self;
    Py_XINCREF(cls);
    Py_XSETREF(meas_error, cls);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"new_ctx", (PyCFunction)(void (*)(void))k_new_ctx, METH_FASTCALL, NULL},
    {"signals", (PyCFunction)(void (*)(void))k_signals, METH_FASTCALL, NULL},
    {"derivative", (PyCFunction)(void (*)(void))k_derivative, METH_FASTCALL, NULL},
    {"advance", (PyCFunction)(void (*)(void))k_advance, METH_FASTCALL, NULL},
    {"set_measurement_error", k_set_measurement_error, METH_O, NULL},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moddef = {PyModuleDef_HEAD_INIT, "_wmr_dixon_kernel", NULL, -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__wmr_dixon_kernel(void)
{
    import_array();
    return PyModule_Create(&moddef);
}
