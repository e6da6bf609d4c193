/* Time-event stair with a step event, Model Exchange (FMI 2.0, or 3.0 with -DFMI3) (test FMU of issue 13).
 *   level jumps by one at every whole second (time events, nextEventTime = level + 1),
 *   y = 0.5 level, der(s) = y, odd = level is odd;
 *   latched becomes true at the first completed integrator step with s >= 1 (a step event).
 * Analytic: s(t) = 0.5 (n (n - 1) / 2 + n (t - n)) with n = floor(t); s = 1 at t = 2.5. */
#define MODEL_GUID "{0d8c2d7e-5b0a-4a57-9d1e-3f6f0c1a5a11}"
#define NR 3
#define NI 1
#define NB 2
#define NX 1
#define NZ 0
enum { S, DER_S, Y };
enum { LEVEL };
enum { ODD, LATCHED };
static const unsigned STATE_VR[NX] = {S};
static const unsigned DER_VR[NX] = {DER_S};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[S] = 0.0; m->i[LEVEL] = 0; m->b[LATCHED] = 0;
    m->next_time_defined = 1; m->next_time = 1.0;
}

static int model_compute(Model *m) {
    m->r[Y] = 0.5 * m->i[LEVEL];
    m->r[DER_S] = m->r[Y];
    m->b[ODD] = m->i[LEVEL] % 2 != 0;
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }

static void model_event(Model *m, Event *e) {
    (void)e;
    if (m->time >= m->next_time - 1e-12) {
        m->i[LEVEL] += 1;
        m->next_time = m->i[LEVEL] + 1.0;
    }
    if (!m->b[LATCHED] && m->r[S] >= 1.0) m->b[LATCHED] = 1;
}

static int stair_step_event(Model *m) { return !m->b[LATCHED] && m->r[S] >= 1.0; }
#define MODEL_STEP_EVENT stair_step_event

#include "me_frame.c"
