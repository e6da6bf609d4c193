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
