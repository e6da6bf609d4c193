r"""The Dixon regulator of :mod:`.dixon` with its per-step arithmetic in a small compiled C kernel.

    ctrl = CompiledDixonRegulator(DixonGains(), setpoint=(0.0, 0.0, 0.0), sample_time=1e-3)

Same block protocol, attributes and numbers as :class:`~.dixon.DixonRegulator` (the C below
is a line-by-line transcription of its formulas: the log-space ``delta_d``, the closed-form
phase increment of ``_step_terms``, the same libm functions and the same order of operations,
compiled with ``-ffp-contract=off`` so no fused multiply-add changes a rounding); the tests
check agreement to 1e-12 and in practice it is bit for bit. Only the hot path is compiled:
``signals``, ``derivative``, ``advance``. Everything else (``command_derivative``, validation,
``repr``) is inherited from the Python class.

One compiled call per sampled step. The sampled master calls ``signals(t, pose, phi)`` and then
``advance(t, h, pose, phi)`` with the same ``t`` and pose. The phase increment over ``[t, t+h]``
does not depend on ``phi``, so ``signals`` evaluates, in the same C call, the 9 signals, ``phi'``
and the increment for the step ``h`` of the previous ``advance`` call (or ``sample_time``);
``advance`` and ``derivative`` then only compare the key ``(t, pose[, h])`` in C and return the
cached value (a cache miss -- the first step without ``sample_time``, another ``h``, another
pose -- evaluates the kernel again, so any call order gives the Python class's numbers).

Backends. ``"extension"`` (default when ``Python.h`` exists): the kernel plus a small CPython
wrapper (``METH_FASTCALL``; float64 arrays read and ``out`` written through the buffer protocol,
other sequences element by element; the returned phase made with the NumPy C API), about
0.25 us for ``signals`` and 0.2 us for ``advance``. ``"ctypes"``: the bare kernel through one
ctypes call with a single pointer argument (inputs, parameters and outputs in one buffer);
ctypes' own ~1 us per call makes it only ~1.4x faster than the Python class -- a fallback
for interpreters without development headers.

The library is compiled by :mod:`orchestrate.native_build` (gcc -O2, no FMA) at first use (well under a second) into
``$XDG_CACHE_HOME/wmr-cosim`` (default ``~/.cache/wmr-cosim``), the file name keyed by a hash of
the C source, the flags and (extension) the interpreter and NumPy version; written as a
temporary file and renamed atomically; if that folder cannot be created or written,
``<tempdir>/wmr-cosim-<uid>``, then a fresh temporary folder. Without gcc (or if it fails) the
constructor raises :class:`KernelBuildError` with one line naming gcc.

Errors match the Python class: :class:`~.dixon.MeasurementError` for a non-finite pose,
``ZeroDivisionError`` / ``OverflowError`` where the Python arithmetic raises them (only with
``delta_min = 0`` at very large ``t``), ``ValueError`` for ``h < 0``.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import threading
from ctypes import c_double, c_int, c_void_p
from pathlib import Path
from typing import Sequence

import numpy as np

from orchestrate.native_build import NativeBuildError, library_path, load_extension, python_extension_flags, python_include
from orchestrate.controllers.dixon.regulator import DixonRegulator, MeasurementError, _ln_floor_sq
from orchestrate.controllers.dixon.gains import DixonGains

__all__ = ["CompiledDixonRegulator", "KernelBuildError", "kernel_path"]

C_SOURCE = r"""
/* Dixon-Jiang-Dawson regulator kernel for wmr-cosim (generated from orchestrate/controllers/dixon_compiled.py).
   A transcription of orchestrate/controllers/dixon.py; keep the order of operations. */
#include <math.h>

enum { P_K, P_A1, P_LNA0SQ, P_LNM, P_XD, P_YD, P_THD, P_TWOA1, P_LNTWOA1, P_N };
enum { O_PHIDOT = 9, O_DPHI = 10, O_N = 16 };
enum { S_MEAS = 1, S_ZERODIV = 2, S_OVF_DERIV = 4, S_OVF_STEP = 8, S_NO_STEP = 16, S_W_ZERO = 32 };

static double logaddexp_(double a, double b)
{
    if (a < b) { double tmp = a; a = b; b = tmp; }
    if (b == -INFINITY) return a;
    return a + log1p(exp(b - a));
}

static double ln_expm1_(double x)   /* ln(exp(x) - 1), x >= 0 */
{
    if (x > 20.0) return x + log1p(-exp(-x));
    if (x > 0.0) return log(expm1(x));
    return -INFINITY;
}

static double ln_log1p_ratio_(double lq)   /* ln(ln(1 + q)/q), lq = ln q */
{
    if (lq < -20.0) {
        double q = exp(lq);
        return q * (-0.5 + q * (5.0 / 24.0));
    }
    double l1p = lq > 0.0 ? lq + log1p(exp(-lq)) : log1p(exp(lq));
    return log(l1p) - lq;
}

/* _step_terms: *d_ln = ln(dd(t+h)^2/dd(t)^2), returns ln int_t^{t+h} ds/dd^2 */
static double step_terms_(double ln_dd2, double h, const double *p, double *d_ln)
{
    double two_a1 = p[P_TWOA1], ln_m = p[P_LNM];
    double x = two_a1 * h;
    double lx = ln_expm1_(x);
    if (lx == -INFINITY) { *d_ln = 0.0; return -INFINITY; }
    double lq = ln_m - ln_dd2 + lx;
    if (lq == -INFINITY) { *d_ln = -x; return lx - p[P_LNTWOA1] - ln_dd2; }
    double l1p = lq > 0.0 ? lq + log1p(exp(-lq)) : log1p(exp(lq));
    double ln_int;
    if (lq > 0.0) ln_int = log(l1p) - p[P_LNTWOA1] - ln_m;
    else ln_int = lx - p[P_LNTWOA1] - ln_dd2 + ln_log1p_ratio_(lq);
    *d_ln = l1p - x;
    return ln_int;
}

/* Python's math.exp raises OverflowError on a finite argument whose exp is not finite */
static double exp_chk_(double a, int *status, int flag)
{
    double r = exp(a);
    if (isinf(r) && isfinite(a)) *status |= flag;
    return r;
}

/* o[0..8] = signals (v, omega, w, z1, z2, zd1, zd2, delta_d, V), o[9] = phi', o[10] = Delta phi over
   [t, t+h] (only when h >= 0). Returns a bit set of S_* flags. */
int dixon_eval(const double *p, double t, double xm, double ym, double th, double phi, double h, double *o)
{
    int status = 0;
    if (!(isfinite(xm) && isfinite(ym) && isfinite(th))) return S_MEAS;
    double k = p[P_K];
    double ex = xm - p[P_XD], ey = ym - p[P_YD];
    double et = th - p[P_THD];
    double c = cos(th), s = sin(th);
    double z2 = ex * c + ey * s;
    double lat = ex * s - ey * c;
    double w = 2.0 * lat - et * z2;
    double ln_a = p[P_LNA0SQ] - 2.0 * p[P_A1] * t;
    double ln_dd2 = logaddexp_(ln_a, p[P_LNM]);
    double dd = exp(0.5 * ln_dd2);
    double rho = -p[P_A1] * exp(ln_a - ln_dd2);
    double cp = cos(phi), sp = sin(phi);
    if (dd == 0.0) status |= S_ZERODIV;
    double kw_dd = k * w / dd;
    double om_dd = (k + rho) * dd + kw_dd * w;
    double u1 = -kw_dd * sp + om_dd * cp - k * et;
    double u2 = kw_dd * cp + om_dd * sp - k * z2;
    double zd1 = dd * cp, zd2 = dd * sp;
    o[0] = u2 + u1 * lat;
    o[1] = u1;
    o[2] = w;
    o[3] = et;
    o[4] = z2;
    o[5] = zd1;
    o[6] = zd2;
    o[7] = dd;
    double zt1 = zd1 - et, zt2 = zd2 - z2;
    o[8] = 0.5 * (w * w + zt1 * zt1 + zt2 * zt2);
    /* derivative(): phi' = w (k + rho) + k w (1 + w^2) / dd^2 */
    o[O_PHIDOT] = w * (k + rho) + k * w * (1.0 + w * w) * exp_chk_(-ln_dd2, &status, S_OVF_DERIV);
    /* advance(): Delta phi with the pose held */
    if (!(h >= 0.0)) { o[O_DPHI] = NAN; return status | S_NO_STEP; }
    if (w == 0.0) { o[O_DPHI] = 0.0; return status | S_W_ZERO; }
    double d_ln;
    double ln_int = step_terms_(ln_dd2, h, p, &d_ln);
    o[O_DPHI] = w * (k * h + 0.5 * d_ln) + k * w * (1.0 + w * w) * exp_chk_(ln_int, &status, S_OVF_STEP);
    return status;
}

/* the same with everything in one buffer: b = [params (9) | t, x, y, theta, phi, h | outputs (16)] (one
   pointer argument is the cheapest ctypes call) */
int dixon_eval_buf(double *b)
{
    return dixon_eval(b, b[P_N], b[P_N + 1], b[P_N + 2], b[P_N + 3], b[P_N + 4], b[P_N + 5], b + P_N + 6);
}
"""

EXT_SOURCE = r"""
/* CPython wrapper of dixon_eval (METH_FASTCALL): the master's per-step calls without ctypes' ~1.3 us. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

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
    double t, m[3], phi;
    if (n != 5) { PyErr_SetString(PyExc_TypeError, "signals(ctx, t, measured, xc, out)"); return NULL; }
    ctx_t *c = get_ctx(args[0]);
    if (c == NULL || as_double(args[1], &t) < 0 || read_n(args[2], 3, m) < 0) return NULL;
    if (!(isfinite(m[0]) && isfinite(m[1]) && isfinite(m[2]))) { c->kvalid = 0; meas_raise(args[1], m); return NULL; }
    if (read_n(args[3], 1, &phi) < 0) return NULL;
    int st = eval_(c, t, m, phi, c->h);
    if (st & S_ZERODIV) { PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero"); return NULL; }
    if (write_9(args[4], c->o) < 0) return NULL;
    Py_INCREF(args[4]);
    return args[4];
}

/* derivative(ctx, t, measured) -> [phi'] */
static PyObject *k_derivative(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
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
    if (st & S_OVF_DERIV) { PyErr_SetString(PyExc_OverflowError, "math range error"); return NULL; }
    return array1(c->o[O_PHIDOT]);
}

/* advance(ctx, t, h, measured, xc) -> [phi(t + h)] */
static PyObject *k_advance(PyObject *self, PyObject *const *args, Py_ssize_t n)
{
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

static struct PyModuleDef moddef = {PyModuleDef_HEAD_INIT, "_wmr_dixon_kernel", NULL, -1, methods};

PyMODINIT_FUNC PyInit__wmr_dixon_kernel(void)
{
    import_array();
    return PyModule_Create(&moddef);
}
"""

_EXT_NAME = "_wmr_dixon_kernel"
_WHAT = "the compiled Dixon controller"
_S_MEAS, _S_ZERODIV, _S_OVF_DERIV, _S_OVF_STEP, _S_NO_STEP, _S_W_ZERO = 1, 2, 4, 8, 16, 32
_P_N, _O_N = 9, 16
_NAN = math.nan
_BACKENDS = ("auto", "extension", "ctypes")


class KernelBuildError(NativeBuildError):
    """The C kernel could not be compiled or loaded (no gcc, compiler error, unloadable library)."""


def kernel_path(kind: str = "extension") -> Path:
    """Path of the compiled kernel library, ``kind`` = ``"extension"`` (CPython module) or ``"ctypes"``
    (compiled now if not cached yet)."""
    if kind == "extension":
        extra, tag = python_extension_flags()
        return library_path(C_SOURCE + EXT_SOURCE, "dixon_kernel_extension", extra=extra, tag=tag,
                            what=_WHAT, error=KernelBuildError)
    return library_path(C_SOURCE, "dixon_kernel_ctypes", what=_WHAT, error=KernelBuildError)


_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _load(kind: str):
    """The extension module or the ctypes ``dixon_eval`` (built and loaded once per process)."""
    with _lock:
        if kind not in _loaded:
            path = kernel_path(kind)
            if kind == "extension":
                mod = load_extension(_EXT_NAME, path, what=_WHAT, error=KernelBuildError)
                mod.set_measurement_error(MeasurementError)
                _loaded[kind] = mod
            else:
                try:
                    fn = ctypes.CDLL(str(path)).dixon_eval_buf
                except OSError as exc:
                    raise KernelBuildError(f"cannot load {_WHAT} {path}: {str(exc).splitlines()[0]}") from None
                fn.argtypes = [c_void_p]
                fn.restype = c_int
                _loaded[kind] = fn
        return _loaded[kind]


def _resolve_backend(backend: str) -> str:
    if backend not in _BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(_BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "extension" if python_include() is not None else "ctypes"
    if backend == "extension" and python_include() is None:
        raise KernelBuildError("cannot build the compiled Dixon controller as a CPython extension: "
                               "Python.h not found (install the Python development headers, or use backend='ctypes')")
    return backend


class CompiledDixonRegulator(DixonRegulator):
    """:class:`~.dixon.DixonRegulator` with ``signals``/``derivative``/``advance`` in compiled C.

    ``sample_time`` (optional) is the step ``h`` the sampled master will pass to ``advance``;
    without it the first ``advance`` call evaluates the kernel once more and teaches the block ``h``.
    ``backend``: ``"extension"`` (a CPython extension module, ~0.1 us per call), ``"ctypes"``
    (a plain shared library through ctypes, ~3x slower per call; needs no Python headers) or ``"auto"`` (the
    extension when ``Python.h`` is available).
    """

    def __init__(self, gains: DixonGains | None = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 sample_time: float | None = None, backend: str = "auto"):
        super().__init__(gains, setpoint)
        if sample_time is not None:
            sample_time = float(sample_time)
            if not (math.isfinite(sample_time) and sample_time > 0):
                raise ValueError(f"sample_time must be a positive number of seconds, got {sample_time!r}")
        self.sample_time = sample_time
        self._backend_request = backend
        self.backend = _resolve_backend(backend)
        if backend == "auto" and self.backend == "extension":
            try:
                _load("extension")
            except KernelBuildError:   # e.g. headers that do not compile: the ctypes library may still build
                if shutil.which("gcc") is None:
                    raise
                self.backend = "ctypes"
        two_a1 = 2.0 * self._a1
        params = (self._k, self._a1, self._ln_a0sq, _ln_floor_sq(self.gains), self._xd, self._yd, self._thd,
                  two_a1, math.log(two_a1))
        self._params = params
        h0 = _NAN if sample_time is None else sample_time
        if self.backend == "extension":
            mod = _load("extension")
            self._ctx = mod.new_ctx(*params, h0)
            self._c_signals, self._c_derivative, self._c_advance = mod.signals, mod.derivative, mod.advance
        else:
            self._fn = _load("ctypes")
            self._cbuf = (c_double * (_P_N + 6 + _O_N))(*params)  # params | inputs | outputs
            self._addr = ctypes.addressof(self._cbuf)
            self._row = np.frombuffer(self._cbuf, dtype=float, count=9, offset=8 * (_P_N + 6))  # signals
            self._h = h0   # step of the increment computed in signals()
            self._kt, self._km, self._kh, self._kst = _NAN, None, _NAN, 0  # key (t, pose, h) and status of _cbuf
            self.signals, self.derivative, self.advance = self._ct_signals, self._ct_derivative, self._ct_advance

    def __repr__(self) -> str:
        st = "" if self.sample_time is None else f", sample_time={self.sample_time!r}"
        return f"CompiledDixonRegulator({self.gains!r}, setpoint={self.setpoint!r}{st})"

    def kernel_parameters(self) -> tuple[float, ...]:
        """The 9 numbers ``dixon_eval`` reads (k, alpha1, ln alpha0^2, ln delta_min^2, setpoint,
        2 alpha1, ln 2 alpha1): what :mod:`orchestrate.cosim.native_loop` hands its C loop."""
        return self._params

    def __reduce__(self):  # capsules and ctypes objects do not pickle: rebuild (process pools, sweeps)
        return (type(self), (self.gains, self.setpoint, self.sample_time, self._backend_request))

    # -- block interface (extension backend) ---------------------------------------------
    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` (``len(signal_names)``) with the signal row at ``t``; ``out[:2]`` are ``(v, omega)``."""
        return self._c_signals(self._ctx, t, measured, xc, np.empty(9) if out is None else out)

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` with ``phi' = k w / delta_d^2 + w Omega_1`` (15)-(16) [rad/s]."""
        return self._c_derivative(self._ctx, t, measured)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]``, integrating ``phi'`` exactly over ``[t, t + h]`` with the pose (so ``w``) held."""
        return self._c_advance(self._ctx, t, h, measured, xc)

    # -- ctypes backend --------------------------------------------------------------------
    def _ct_eval(self, t, m, phi, h) -> int:
        b = self._cbuf
        b[9], b[10], b[11], b[12], b[13], b[14] = t, m[0], m[1], m[2], phi, h
        st = self._fn(self._addr)
        self._kt, self._km, self._kh, self._kst = t, m, (_NAN if st & _S_NO_STEP else h), st
        if st & _S_MEAS:
            self._km = None
            self._error(t, m)  # raises MeasurementError with the Python class's message
        return st

    @staticmethod
    def _pose(measured) -> list:
        try:
            return measured.tolist()[:3]
        except AttributeError:
            return [float(measured[0]), float(measured[1]), float(measured[2])]

    def _ct_signals(self, t, measured, xc, out=None):
        m = self._pose(measured)
        if self._ct_eval(t, m, float(xc[0]), self._h) & _S_ZERODIV:
            raise ZeroDivisionError("float division by zero")
        if out is None:
            return self._row.copy()
        out[:9] = self._row
        return out

    def _ct_derivative(self, t, measured, xc):
        m = self._pose(measured)
        st = self._kst if (t == self._kt and m == self._km) else self._ct_eval(t, m, 0.0, _NAN)
        if st & _S_OVF_DERIV:
            raise OverflowError("math range error")
        return np.array((self._cbuf[_P_N + 6 + 9],))

    def _ct_advance(self, t, h, measured, xc):
        if not h >= 0.0:
            raise ValueError(f"advance needs a step h >= 0, got {h!r}")
        m = self._pose(measured)
        if t == self._kt and h == self._kh and m == self._km:
            st = self._kst
        else:
            st = self._ct_eval(t, m, 0.0, h)
            self._h = h
        if st & _S_W_ZERO:
            return np.array((float(xc[0]),))
        if st & _S_OVF_STEP:
            raise OverflowError("math range error")
        return np.array((float(xc[0]) + self._cbuf[_P_N + 6 + 10],))
