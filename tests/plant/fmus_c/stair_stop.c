/* A stair that ends the simulation at an event, Model Exchange (FMI 2.0, or 3.0 with -DFMI3; test FMU
 * of issue 22, in the manner of the Reference FMUs' Stair):
 *   counter = 1 at t = 0 and counter += 1 at the time events t = 1, 2, ... (nextEventTime = counter);
 *   in the event iteration at t = 9 s counter becomes 10 and terminateSimulation is set;
 *   der(s) = counter.
 * Analytic: counter(t) = floor(t) + 1, s(t) = n (n + 1) / 2 + (n + 1) (t - n) with n = floor(t);
 * after the event at t = 9 s: counter = 10, s = 45. */
#define MODEL_GUID "{b41d6e93-8a2f-4c57-9e10-3d5f7a9c1e28}"
#define NR 2
#define NI 1
#define NB 1
#define NX 1
#define NZ 0
#define LAST_COUNT 10
enum { S, DER_S };
enum { COUNTER };
static const unsigned STATE_VR[NX] = {S};
static const unsigned DER_VR[NX] = {DER_S};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[S] = 0.0; m->i[COUNTER] = 1;
    m->next_time_defined = 1; m->next_time = 1.0;
}

static int model_compute(Model *m) {
    m->r[DER_S] = m->i[COUNTER];
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }

static void model_event(Model *m, Event *e) {
    if (m->time >= m->next_time - 1e-12 && m->i[COUNTER] < LAST_COUNT) {
        m->i[COUNTER] += 1;
        m->next_time = m->i[COUNTER];
    }
    if (m->i[COUNTER] >= LAST_COUNT) {
        e->terminate = 1;
        m->next_time_defined = 0;
    }
}

#include "me_frame.c"
