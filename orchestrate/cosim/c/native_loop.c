/* wmr-cosim native sampled loop: the module _wmr_native_loop of orchestrate/cosim/native_loop.py
   (linked with the Dixon kernel, orchestrate/controllers/dixon/c/dixon_kernel.c). A transcription of
   orchestrate/cosim/master.py's _run_sampled_cs / _run_sampled_me and orchestrate/plant/adapter.py;
   keep the order of the FMI calls and of the arithmetic. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "dixon_kernel.h"

#define MAXV 64
#define CTX_NAME "wmr_native_loop"

typedef int (*set_real3_t)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*set_real2_t)(void *, const uint32_t *, size_t, const double *);
typedef int (*get_real3_t)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*get_real2_t)(void *, const uint32_t *, size_t, double *);
typedef int (*do_step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*do_step2_t)(void *, double, double, int);
typedef int (*set_time_t)(void *, double);
typedef int (*set_x_t)(void *, const double *, size_t);
typedef int (*get_dx_t)(void *, double *, size_t);
typedef int (*completed3_t)(void *, bool, bool *, bool *);
typedef int (*completed2_t)(void *, int, int *, int *);

/* result codes (returned to Python with a detail and an FMI status) */
enum { RC_OK = 0, RC_FMI = 1, RC_ROW = 2, RC_MEAS = 3, RC_CTRL = 4, RC_STATE = 5, RC_TERMINATE = 6,
       RC_STEP_EVENT = 7 };
/* FMI function ids of RC_FMI */
enum { F_SET_IN = 0, F_GET_OUT = 1, F_DO_STEP = 2, F_SET_TIME = 3, F_SET_X = 4, F_GET_DX = 5, F_COMPLETED = 6 };
/* The live slots (int64): rows complete, and 1 + the id of the FMI function being called (0: none).
   They point into the loop context, or into memory the caller shares with another process
   (orchestrate/cosim/isolated.py), which reads them after a crash or a hang inside the FMU. */
enum { LIVE_ROWS = 0, LIVE_CALL = 1, LIVE_N = 2 };

typedef struct {
    int me, v3, needs_completed, has_ctrl;
    void *comp;
    void *set_in, *get_out, *do_step, *set_time, *set_x, *get_dx, *completed;
    int nin, nout, nx, ncol, in_si, out_si, out_from_x;
    uint32_t in_vr[MAXV], out_vr[MAXV];
    double in_scale[MAXV], out_scale[MAXV];
    int out_x_idx[MAXV];
    double in_buf[MAXV], out_buf[MAXV], x_buf[MAXV], dx_buf[MAXV];
    double x[MAXV], k1[MAXV], k2[MAXV], k3[MAXV], k4[MAXV], xt[MAXV];
    double u[MAXV];            /* role-ordered SI inputs (held: the last commands, or fixed) */
    double t_loaded;
    /* controller */
    double p[P_N], o[O_N], phi;
    int meas_idx[3], cmd_perm[MAXV], st;
    double h;
    int detail, fmi_status;
    volatile int64_t *live;     /* LIVE_N slots: own_live, or the caller's */
    int64_t own_live[LIVE_N];
} loop_t;

static void ctx_free(PyObject *cap) { PyMem_Free(PyCapsule_GetPointer(cap, CTX_NAME)); }

#define FAIL_FMI(fid, s) do { L->detail = (fid); L->fmi_status = (s); return RC_FMI; } while (0)
/* the value of the FMI call `expr` to function `fid`, the live call slot naming it meanwhile */
#define FMI(fid, expr) (L->live[LIVE_CALL] = (fid) + 1, fmi_done(L, (expr)))
static inline int fmi_done(loop_t *L, int s) { L->live[LIVE_CALL] = 0; return s; }

static int set_inputs(loop_t *L)
{
    if (L->nin == 0) return RC_OK;
    for (int j = 0; j < L->nin; j++) L->in_buf[j] = L->in_si ? L->u[j] : L->u[j] / L->in_scale[j];
    int s = FMI(F_SET_IN, L->v3 ? ((set_real3_t)L->set_in)(L->comp, L->in_vr, L->nin, L->in_buf, L->nin)
                                : ((set_real2_t)L->set_in)(L->comp, L->in_vr, L->nin, L->in_buf));
    if (s > 1) FAIL_FMI(F_SET_IN, s);
    return RC_OK;
}

static int get_outputs(loop_t *L, double *y)
{
    int s = FMI(F_GET_OUT, L->v3 ? ((get_real3_t)L->get_out)(L->comp, L->out_vr, L->nout, L->out_buf, L->nout)
                                 : ((get_real2_t)L->get_out)(L->comp, L->out_vr, L->nout, L->out_buf));
    if (s > 1) FAIL_FMI(F_GET_OUT, s);
    for (int j = 0; j < L->nout; j++) y[j] = L->out_si ? L->out_buf[j] : L->out_buf[j] * L->out_scale[j];
    return RC_OK;
}

static int load_time_and_states(loop_t *L, double t, const double *x)
{
    if (t != L->t_loaded) {
        int s = FMI(F_SET_TIME, ((set_time_t)L->set_time)(L->comp, t));
        if (s > 1) FAIL_FMI(F_SET_TIME, s);
        L->t_loaded = t;
    }
    memcpy(L->x_buf, x, sizeof(double) * L->nx);
    int s = FMI(F_SET_X, ((set_x_t)L->set_x)(L->comp, L->x_buf, L->nx));
    if (s > 1) FAIL_FMI(F_SET_X, s);
    return RC_OK;
}

static int derivatives(loop_t *L, double t, const double *x, double *k)
{
    int r = load_time_and_states(L, t, x);
    if (r) return r;
    int s = FMI(F_GET_DX, ((get_dx_t)L->get_dx)(L->comp, L->dx_buf, L->nx));
    if (s > 1) FAIL_FMI(F_GET_DX, s);
    memcpy(k, L->dx_buf, sizeof(double) * L->nx);
    return RC_OK;
}

static int me_outputs(loop_t *L, double t, double *y)   /* Plant.outputs_at */
{
    if (L->out_from_x) {
        for (int j = 0; j < L->nout; j++) y[j] = L->x[L->out_x_idx[j]];
        if (!L->out_si) for (int j = 0; j < L->nout; j++) y[j] *= L->out_scale[j];
        return RC_OK;
    }
    int r = load_time_and_states(L, t, L->x);
    if (r || (r = set_inputs(L))) return r;
    return get_outputs(L, y);
}

/* the controller half of the record row (master._record): signals at t into sig, commands into u */
static int control(loop_t *L, double t, const double *y, double *sig)
{
    double m0 = y[L->meas_idx[0]], m1 = y[L->meas_idx[1]], m2 = y[L->meas_idx[2]];
    if (!(isfinite(m0) && isfinite(m1) && isfinite(m2))) return RC_MEAS;
    L->st = dixon_eval(L->p, t, m0, m1, m2, L->phi, L->h, L->o);
    if (L->st & S_OVF_INV) { L->detail = S_OVF_INV; return RC_CTRL; }
    for (int j = 0; j < 9; j++) sig[j] = L->o[j];
    return RC_OK;
}

static int advance(loop_t *L)   /* DixonRegulator.advance with the pose of the last control() */
{
    if (!L->has_ctrl || (L->st & S_W_ZERO)) return RC_OK;
    if (L->st & S_OVF_STEP) { L->detail = S_OVF_STEP; return RC_CTRL; }
    L->phi = L->phi + L->o[O_DPHI];
    return RC_OK;
}

static int row_finite(const double *row, int n)
{
    for (int j = 0; j < n; j++) if (!isfinite(row[j])) return 0;
    return 1;
}

static int rk4(loop_t *L, double t)
{
    int nx = L->nx, r;
    double h = L->h, hh = 0.5 * h;
    if ((r = derivatives(L, t, L->x, L->k1))) return r;
    for (int j = 0; j < nx; j++) L->xt[j] = L->k1[j] * hh + L->x[j];
    if ((r = derivatives(L, t + 0.5 * h, L->xt, L->k2))) return r;
    for (int j = 0; j < nx; j++) L->xt[j] = L->k2[j] * hh + L->x[j];
    if ((r = derivatives(L, t + 0.5 * h, L->xt, L->k3))) return r;
    for (int j = 0; j < nx; j++) L->xt[j] = L->k3[j] * h + L->x[j];
    if ((r = derivatives(L, t + h, L->xt, L->k4))) return r;
    double h6 = h / 6.0;
    for (int j = 0; j < nx; j++) {
        double a = (L->k2[j] + L->k3[j]) * 2.0;
        L->x[j] = L->x[j] + (((L->k1[j] + a) + L->k4[j]) * h6);
    }
    return RC_OK;
}

/* rows i0 .. i1-1 (i1 <= n_steps + 1) into data[i - base]; *rows = rows complete when it returns */
static int run_rows(loop_t *L, double *data, long i0, long i1, long n_steps, long base, long *rows)
{
    int r, ncol = L->ncol, nout = L->nout;
    double h = L->h;
    for (long i = i0; i < i1; i++) {
        double t = i * h;
        double *row = data + (i - base) * ncol, *y = row + 1, *sig = row + 1 + nout;
        r = L->me ? me_outputs(L, t, y) : get_outputs(L, y);
        if (r) return r;
        row[0] = t;
        if (L->has_ctrl) {
            if ((r = control(L, t, y, sig))) return r;
            for (int j = 0; j < L->nin; j++) L->u[j] = sig[L->cmd_perm[j]];
        }
        if (!row_finite(row, ncol)) return RC_ROW;
        *rows = i + 1;
        __atomic_store_n(&L->live[LIVE_ROWS], (int64_t)(i + 1), __ATOMIC_RELEASE);   /* after the row's stores */
        if (i == n_steps) return RC_OK;
        if ((r = set_inputs(L))) return r;
        if (L->me) {
            if ((r = rk4(L, t))) return r;
            if (L->needs_completed) {
                if ((r = load_time_and_states(L, t + h, L->x))) return r;
                int s, enter, stop;
                if (L->v3) {
                    bool ee = false, term = false;
                    s = FMI(F_COMPLETED, ((completed3_t)L->completed)(L->comp, true, &ee, &term));
                    enter = ee; stop = term;
                } else {
                    int ee = 0, term = 0;
                    s = FMI(F_COMPLETED, ((completed2_t)L->completed)(L->comp, 1, &ee, &term));
                    enter = ee; stop = term;
                }
                if (s > 1) FAIL_FMI(F_COMPLETED, s);
                /* the step's rows are kept; events are the Python loop's (orchestrate.plant.events) */
                if (stop) return RC_TERMINATE;
                if (enter) return RC_STEP_EVENT;
            }
            if ((r = advance(L))) return r;
            if (!row_finite(L->x, L->nx)) return RC_STATE;
        } else {
            int s;
            if (L->v3) {
                bool eh = false, term = false, early = false;
                double last = 0.0;
                s = FMI(F_DO_STEP, ((do_step3_t)L->do_step)(L->comp, t, h, true, &eh, &term, &early, &last));
                if (s > 1) FAIL_FMI(F_DO_STEP, s);
                if (term) return RC_TERMINATE;
            } else {
                s = FMI(F_DO_STEP, ((do_step2_t)L->do_step)(L->comp, t, h, 1));
                if (s > 1) FAIL_FMI(F_DO_STEP, s);
            }
            if ((r = advance(L))) return r;
        }
    }
    return RC_OK;
}

/* ---- Python interface ----------------------------------------------------------------------- */

/* the n numbers of a sequence into d (doubles) or l (integers), whichever is not NULL */
static int fill(PyObject *seq, double *d, long *l, int n, const char *what)
{
    PyObject *f = PySequence_Fast(seq, what);
    if (f == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(f) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %d numbers", what, n);
        Py_DECREF(f);
        return -1;
    }
    for (int i = 0; i < n; i++) {
        PyObject *item = PySequence_Fast_GET_ITEM(f, i);
        if (d) d[i] = PyFloat_AsDouble(item); else l[i] = PyLong_AsLong(item);
        if (PyErr_Occurred()) { Py_DECREF(f); return -1; }
    }
    Py_DECREF(f);
    return 0;
}
#define fill_doubles(seq, d, n, what) fill(seq, d, NULL, n, what)
#define fill_ints(seq, l, n, what) fill(seq, NULL, l, n, what)

/* new_loop(me, v3, comp, fns(7), in_vr, out_vr, in_scale, out_scale, out_x_idx|None, needs_completed,
            x0, u0, ctrl|None, h, ncol[, live]); ctrl = (params(9), phi0, meas_idx(3), cmd_perm(nin));
   live: the address of LIVE_N int64 slots the loop keeps up to date (0 or absent: its own) */
static PyObject *k_new_loop(PyObject *self, PyObject *args)
{
    (void)self;
    int me, v3, needs_completed, ncol;
    unsigned long long comp;
    PyObject *fns, *in_vr, *out_vr, *in_scale, *out_scale, *out_x_idx, *x0, *u0, *ctrl;
    double h;
    unsigned long long live = 0;
    if (!PyArg_ParseTuple(args, "iiKOOOOOOiOOOdi|K", &me, &v3, &comp, &fns, &in_vr, &out_vr, &in_scale, &out_scale,
                          &out_x_idx, &needs_completed, &x0, &u0, &ctrl, &h, &ncol, &live))
        return NULL;
    Py_ssize_t nin = PySequence_Size(in_vr), nout = PySequence_Size(out_vr), nx = PySequence_Size(x0);
    if (nin < 0 || nout < 0 || nx < 0) return NULL;
    if (nin > MAXV || nout > MAXV || nx > MAXV) {
        PyErr_Format(PyExc_ValueError, "native loop: at most %d inputs, outputs and states", MAXV);
        return NULL;
    }
    loop_t *L = PyMem_Calloc(1, sizeof(loop_t));
    if (L == NULL) return PyErr_NoMemory();
    long tmp[MAXV + 8];
    L->me = me; L->v3 = v3; L->needs_completed = needs_completed; L->comp = (void *)(uintptr_t)comp;
    L->nin = (int)nin; L->nout = (int)nout; L->nx = (int)nx; L->ncol = ncol; L->h = h;
    L->t_loaded = NAN;
    L->live = live ? (volatile int64_t *)(uintptr_t)live : L->own_live;
    PyObject *ff = PySequence_Fast(fns, "fns");
    if (ff == NULL || PySequence_Fast_GET_SIZE(ff) != 7) {
        Py_XDECREF(ff);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "fns: expected 7 addresses");
        goto fail;
    }
    void **slots[7] = {&L->set_in, &L->get_out, &L->do_step, &L->set_time, &L->set_x, &L->get_dx, &L->completed};
    for (int i = 0; i < 7; i++) {
        *slots[i] = PyLong_AsVoidPtr(PySequence_Fast_GET_ITEM(ff, i));
        if (PyErr_Occurred()) { Py_DECREF(ff); goto fail; }
    }
    Py_DECREF(ff);
    if (fill_ints(in_vr, tmp, L->nin, "in_vr") < 0) goto fail;
    for (int i = 0; i < L->nin; i++) L->in_vr[i] = (uint32_t)tmp[i];
    if (fill_ints(out_vr, tmp, L->nout, "out_vr") < 0) goto fail;
    for (int i = 0; i < L->nout; i++) L->out_vr[i] = (uint32_t)tmp[i];
    if (fill_doubles(in_scale, L->in_scale, L->nin, "in_scale") < 0) goto fail;
    if (fill_doubles(out_scale, L->out_scale, L->nout, "out_scale") < 0) goto fail;
    L->in_si = 1; for (int i = 0; i < L->nin; i++) if (L->in_scale[i] != 1.0) L->in_si = 0;
    L->out_si = 1; for (int i = 0; i < L->nout; i++) if (L->out_scale[i] != 1.0) L->out_si = 0;
    if (out_x_idx != Py_None) {
        if (fill_ints(out_x_idx, tmp, L->nout, "out_x_idx") < 0) goto fail;
        for (int i = 0; i < L->nout; i++) L->out_x_idx[i] = (int)tmp[i];
        L->out_from_x = 1;
    }
    if (fill_doubles(x0, L->x, L->nx, "x0") < 0) goto fail;
    if (fill_doubles(u0, L->u, L->nin, "u0") < 0) goto fail;
    if (ctrl != Py_None) {
        PyObject *params, *meas, *perm;
        if (!PyArg_ParseTuple(ctrl, "OdOO", &params, &L->phi, &meas, &perm)) goto fail;
        if (fill_doubles(params, L->p, P_N, "params") < 0) goto fail;
        if (fill_ints(meas, tmp, 3, "meas_idx") < 0) goto fail;
        for (int i = 0; i < 3; i++) L->meas_idx[i] = (int)tmp[i];
        if (fill_ints(perm, tmp, L->nin, "cmd_perm") < 0) goto fail;
        for (int i = 0; i < L->nin; i++) L->cmd_perm[i] = (int)tmp[i];
        L->has_ctrl = 1;
    }
    if (ncol != 1 + L->nout + (L->has_ctrl ? 9 : 0)) {
        PyErr_Format(PyExc_ValueError, "native loop: %d record columns for %d outputs", ncol, L->nout);
        goto fail;
    }
    PyObject *cap = PyCapsule_New(L, CTX_NAME, ctx_free);
    if (cap == NULL) PyMem_Free(L);
    return cap;
fail:
    PyMem_Free(L);
    return NULL;
}

/* run(ctx, data, i0, i1, n_steps[, base]) -> (rows complete, code, detail, fmi status, phi);
   data holds record rows base .. base + len(data) - 1 (base = 0: the whole record) */
static PyObject *k_run(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *cap, *arr;
    long i0, i1, n_steps, base = 0;
    if (!PyArg_ParseTuple(args, "OOlll|l", &cap, &arr, &i0, &i1, &n_steps, &base)) return NULL;
    loop_t *L = PyCapsule_GetPointer(cap, CTX_NAME);
    if (L == NULL) return NULL;
    Py_buffer v;
    if (PyObject_GetBuffer(arr, &v, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE | PyBUF_FORMAT) < 0) return NULL;
    if (v.ndim != 2 || v.itemsize != 8 || strcmp(v.format, "d") != 0 || v.shape[1] != L->ncol
        || base < 0 || i0 < base || i1 - base > v.shape[0] || i1 > n_steps + 1 || i0 > i1) {
        PyBuffer_Release(&v);
        PyErr_SetString(PyExc_ValueError, "run: data must be a C-contiguous float64 array (rows, ncol) "
                        "holding record rows base .. i1 - 1");
        return NULL;
    }
    long rows = i0;
    int code;
    L->detail = 0; L->fmi_status = 0;
    Py_BEGIN_ALLOW_THREADS
    code = run_rows(L, (double *)v.buf, i0, i1, n_steps, base, &rows);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&v);
    return Py_BuildValue("liiid", rows, code, L->detail, L->fmi_status, L->phi);
}

static PyMethodDef methods[] = {
    {"new_loop", k_new_loop, METH_VARARGS, NULL},
    {"run", k_run, METH_VARARGS, NULL},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moddef = {PyModuleDef_HEAD_INIT, "_wmr_native_loop", NULL, -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__wmr_native_loop(void) { return PyModule_Create(&moddef); }
