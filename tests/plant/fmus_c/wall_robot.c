/* A kinematic robot with a state event, Model Exchange (FMI 2.0, or 3.0 with -DFMI3; test FMU of
 * issue 13): the unicycle of Dixon, Jiang & Dawson (2000), eqs. (1)-(4),
 *   der(x) = v cos(theta), der(y) = v sin(theta), der(theta) = omega,
 * with an event indicator z = x - wall that counts the crossings of the line x = wall (an Integer
 * output) without changing the motion: under a controller it must follow the project's own
 * Kinematic plant, and the master must locate and handle the crossings on the way. */
#include <math.h>
#define MODEL_GUID "{3b7e5d2a-9c41-4f0e-8a6d-1e2f3a4b5c6d}"
#define NR 9
#define NI 1
#define NB 1
#define NX 3
#define NZ 1
enum { X, Y, THETA, DER_X, DER_Y, DER_THETA, V, OMEGA, WALL };
enum { CROSSINGS };
enum { RIGHT_OF_WALL };
static const unsigned STATE_VR[NX] = {X, Y, THETA};
static const unsigned DER_VR[NX] = {DER_X, DER_Y, DER_THETA};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[X] = 0.0; m->r[Y] = 0.0; m->r[THETA] = 0.0; m->r[V] = 0.0; m->r[OMEGA] = 0.0; m->r[WALL] = -0.5;
    m->i[CROSSINGS] = 0;
    m->b[RIGHT_OF_WALL] = m->r[X] > m->r[WALL];
}

static int model_compute(Model *m) {
    m->r[DER_X] = m->r[V] * cos(m->r[THETA]);
    m->r[DER_Y] = m->r[V] * sin(m->r[THETA]);
    m->r[DER_THETA] = m->r[OMEGA];
    return 0;
}

static void model_indicators(Model *m, double *z) { z[0] = m->r[X] - m->r[WALL]; }

static void model_event(Model *m, Event *e) {
    (void)e;
    int right = m->r[X] > m->r[WALL];
    if (m->mode == MODE_EVENT && right != m->b[RIGHT_OF_WALL]) {
        m->b[RIGHT_OF_WALL] = right;
        if (m->time > 0) m->i[CROSSINGS] += 1;     /* the initial side is not a crossing */
    }
}

#include "me_frame.c"
