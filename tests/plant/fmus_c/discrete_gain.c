/* A discrete Float64/Real input, Model Exchange (FMI 2.0, or 3.0 with -DFMI3) (test FMU of issue 26).
 * Input: g (Real, variability discrete).  Output: y = g as latched at the last event.
 * FMI 2.0.4 section 3.2.3 and FMI 3.0 section 3.2.1: a discrete input may change only in
 * initialization or event mode: the frame refuses a write of g in continuous-time mode (NRD), and
 * the model takes g only in those modes (a latch). */
#define MODEL_GUID "{0c4a7e21-93d5-4b8f-a6e2-5d1f0b9c3e74}"
#define NR 3
#define NI 0
#define NB 0
#define NX 0
#define NZ 0
#define NRD 1
enum { G, Y, G_HELD };
static const unsigned DISCRETE_REAL_VR[NRD] = {G};
static const unsigned STATE_VR[1] = {0};
static const unsigned DER_VR[1] = {0};
#include "me_frame.h"

static void model_start(Model *m) { m->r[G] = 1.0; m->r[G_HELD] = 1.0; }

static int model_compute(Model *m) {
    if (m->mode != MODE_CONTINUOUS) m->r[G_HELD] = m->r[G];
    m->r[Y] = m->r[G_HELD];
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
