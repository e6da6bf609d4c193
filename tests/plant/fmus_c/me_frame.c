/* The FMI functions of the frame (me_frame.h): FMI 3.0 when compiled with -DFMI3, else FMI 2.0,
 * over the model side below, shared by both (included after the model's own functions). */
#include "me_frame.h"

/* -- the model side of the FMI functions, shared by both frames (0 = ok, else an error status) -- */
/* Values may be computed only once the model is initialized. */
static int frame_compute(Model *m) {
    return (m->mode == MODE_CONTINUOUS || m->mode == MODE_EVENT) ? model_compute(m) : 0;
}

/* One event-iteration step: the model's discrete equations between two evaluations. */
static int frame_update(Model *m, Event *e) {
    if (model_compute(m)) return 1;
    model_event(m, e);
    return model_compute(m);
}

/* State vector in and out; nx = 0 is refused (like some exporters: "Invalid argument nx = 0"):
 * a model without states must not be asked for them (the defect of issue 13). */
static int frame_set_states(Model *m, const double *x, size_t nx) {
    if (nx != NX || nx == 0) return 1;
    for (size_t k = 0; k < nx; k++) m->r[STATE_VR[k]] = x[k];
    return 0;
}

static int frame_get_states(Model *m, double *x, size_t nx) {
    if (nx != NX || nx == 0) return 1;
    for (size_t k = 0; k < nx; k++) x[k] = m->r[STATE_VR[k]];
    return 0;
}

static int frame_get_derivatives(Model *m, double *dx, size_t nx) {
    if (nx != NX || nx == 0 || model_compute(m)) return 1;
    for (size_t k = 0; k < nx; k++) dx[k] = m->r[DER_VR[k]];
    return 0;
}

static int frame_get_indicators(Model *m, double *z, size_t nz) {
    if (nz != NZ || model_compute(m)) return 1;
    if (nz) model_indicators(m, z);
    return 0;
}

/* Whether a Real/Float64 write to ``vr`` is allowed now: a discrete one (DISCRETE_REAL_VR) not in
 * continuous-time mode (FMI 2.0.4 section 3.2.3, FMI 3.0 section 3.2.1). 0 = allowed. */
static int frame_real_refused(const Model *m, unsigned vr) {
#ifdef NRD
    for (size_t k = 0; k < NRD; k++)
        if (DISCRETE_REAL_VR[k] == vr) return m->mode == MODE_CONTINUOUS;
#else
    (void)m; (void)vr;
#endif
    return 0;
}

/* The elements value reference ``vr`` of a Float64/Float32 variable covers in m->r: a scalar ``vr < NR``
 * is m->r[vr], an array of REAL_ARRAYS its span (FMI 3). 0 = found, else an unknown reference. */
static int frame_real_span(unsigned vr, size_t *first, size_t *size) {
#ifdef NRA
    for (size_t k = 0; k < NRA; k++) {
        if (REAL_ARRAYS[k].vr == vr) {
            *first = REAL_ARRAYS[k].first;
            *size = REAL_ARRAYS[k].size;
            return 0;
        }
    }
#endif
    if (vr >= NR) return 1;
    *first = vr;
    *size = 1;
    return 0;
}

/* Copy ``text`` into String variable ``k`` (0 = ok; too long, or an unknown ``k``, is an error). */
static int frame_set_string(Model *m, size_t k, const char *text) {
    size_t ns = NS;
    if (k >= ns || text == NULL || strlen(text) >= FRAME_STRLEN) return 1;
    strcpy(m->s[k], text);
    return 0;
}

/* Whether a value reference (less the type's offset) indexes an array of n: a function, not an inline
 * comparison, so that a model without Integers or Booleans (n = 0) compiles without -Wtype-limits. */
static int frame_in_range(unsigned index, unsigned n) { return index < n; }

/* Nominal value of state k: the model's STATE_NOMINAL[k] when it defines MODEL_NOMINALS, else 1. */
static double frame_nominal(size_t k) {
#ifdef MODEL_NOMINALS
    return k < NX ? STATE_NOMINAL[k] : 1.0;
#else
    (void)k;
    return 1.0;
#endif
}

/* Whether completedIntegratorStep asks for event mode (a step event of the model, if it has one). */
static int frame_step_event(Model *m) {
#ifdef MODEL_STEP_EVENT
    return MODEL_STEP_EVENT(m) != 0;
#else
    (void)m;
    return 0;
#endif
}

#ifdef FMI3
#include "fmi3_me_frame.c"
#else
#include "fmi2_me_frame.c"
#endif
