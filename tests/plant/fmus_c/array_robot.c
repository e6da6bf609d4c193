/* A kinematic robot whose pose and commands are FMI 3 arrays with aliases, Model Exchange (FMI 3.0
 * only: compile with -DFMI3; test FMU of issue 22): the unicycle of Dixon, Jiang & Dawson (2000),
 * eqs. (1)-(4), with q = [x, y, theta] (states, also known as 'chassis.pose') and cmd = [v, omega]
 * (input, also known as 'drive.cmd'):
 *   der(q)[1] = v cos(theta), der(q)[2] = v sin(theta), der(q)[3] = omega.
 * Swapped in through an interface file that maps the roles to array elements and alias names, it
 * must follow the project's own Kinematic plant under the same controller. */
#include <math.h>
#define MODEL_GUID "{c7a2e9f4-1b6d-4e83-a5c0-8f3d2b7e6a91}"
#define NR 8
#define NI 1
#define NB 1
#define NX 3
#define NZ 0
enum { Q0 = 0, DQ0 = 3, CMD0 = 6 };
#define NRA 3
#include "me_frame.h"
static const unsigned STATE_VR[NX] = {Q0, Q0 + 1, Q0 + 2};
static const unsigned DER_VR[NX] = {DQ0, DQ0 + 1, DQ0 + 2};
static const Span REAL_ARRAYS[NRA] = {{500, Q0, 3}, {501, DQ0, 3}, {502, CMD0, 2}};

static void model_start(Model *m) {
    for (int k = 0; k < NR; k++) m->r[k] = 0.0;
}

static int model_compute(Model *m) {
    const double v = m->r[CMD0], omega = m->r[CMD0 + 1], theta = m->r[Q0 + 2];
    m->r[DQ0] = v * cos(theta);
    m->r[DQ0 + 1] = v * sin(theta);
    m->r[DQ0 + 2] = omega;
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
