/* Bouncing ball, Model Exchange (FMI 2.0, or 3.0 with -DFMI3) with one state event (test FMU of issue 13).
 *   der(h) = v, der(v) = -g; event indicator z = h; at h <= 0 falling: v := -e v, bounces += 1.
 * Analytic: from h0 at rest the k-th impact is at t_1 = sqrt(2 h0 / g),
 * t_{k+1} = t_k + 2 e^k v_1 / g with v_1 = g t_1.  terminateSimulation after max_bounces impacts;
 * the derivatives return fmi2Error after fail_time (to test that the adapter checks that status). */
#include <float.h>
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
#define NR 8
#define NI 2
#define NB 1
#define NX 2
#define NZ 1
enum { H, V, DER_H, DER_V, G, E, FAIL_TIME, H_COPY };
enum { BOUNCES, MAX_BOUNCES };
enum { FALLING };
static const unsigned STATE_VR[NX] = {H, V};
static const unsigned DER_VR[NX] = {DER_H, DER_V};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[H] = 1.0; m->r[V] = 0.0; m->r[G] = 9.81; m->r[E] = 0.8; m->r[FAIL_TIME] = 1e30;
    m->i[BOUNCES] = 0; m->i[MAX_BOUNCES] = 1000000;
}

static int model_compute(Model *m) {
    if (m->time > m->r[FAIL_TIME]) return 1;
    m->r[DER_H] = m->r[V];
    m->r[DER_V] = -m->r[G];
    m->r[H_COPY] = m->r[H];       /* FMI 3: read as Float32 (h_f32) */
    m->b[FALLING] = m->r[V] < 0;
    return 0;
}

static void model_indicators(Model *m, double *z) { z[0] = m->r[H]; }

static void model_event(Model *m, Event *e) {
    if (m->r[H] <= 0 && m->r[V] < 0) {
        m->r[H] = DBL_MIN;          /* just above the floor: the indicator is positive again */
        m->r[V] = -m->r[E] * m->r[V];
        m->i[BOUNCES] += 1;
        e->states_changed = 1;
        if (m->i[BOUNCES] >= m->i[MAX_BOUNCES]) e->terminate = 1;
    }
}

#include "me_frame.c"
