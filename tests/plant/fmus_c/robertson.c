/* Robertson's chemical kinetics, Model Exchange (FMI 2.0, or 3.0 with -DFMI3): a stiff test FMU (issue 22),
 * written by hand, not by the project's compiler.
 *   der(y1) = -k1 y1 + k3 y2 y3,  der(y2) = k1 y1 - k3 y2 y3 - k2 y2^2,  der(y3) = k2 y2^2,
 *   k1 = 0.04, k2 = 3e7, k3 = 1e4, y(0) = (1, 0, 0); y1 + y2 + y3 = 1 is conserved.
 * y2 peaks at 3.65e-5 and falls to 1.6e-9 at 1e5 s: its nominal value is 1e-5, so that an importer that
 * scales the absolute tolerance by the nominals (fmpy's CVode: atol = rtol * nominal) controls it to
 * the relative tolerance asked for. No events. */
#define MODEL_GUID "{4e8a2c61-0b7d-4f93-a5e2-c19d6b3f8a07}"
#define NR 9
#define NI 0
#define NB 0
#define NX 3
#define NZ 0
enum { Y1, Y2, Y3, DER_Y1, DER_Y2, DER_Y3, K1, K2, K3 };
static const unsigned STATE_VR[NX] = {Y1, Y2, Y3};
static const unsigned DER_VR[NX] = {DER_Y1, DER_Y2, DER_Y3};
#define MODEL_NOMINALS
static const double STATE_NOMINAL[NX] = {1.0, 1e-5, 1.0};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[Y1] = 1.0; m->r[Y2] = 0.0; m->r[Y3] = 0.0;
    m->r[K1] = 0.04; m->r[K2] = 3e7; m->r[K3] = 1e4;
}

static int model_compute(Model *m) {
    const double *r = m->r;
    const double a_to_b = r[K1] * r[Y1], b_b_to_c = r[K2] * r[Y2] * r[Y2], b_c_to_a = r[K3] * r[Y2] * r[Y3];
    m->r[DER_Y1] = -a_to_b + b_c_to_a;
    m->r[DER_Y2] = a_to_b - b_b_to_c - b_c_to_a;
    m->r[DER_Y3] = b_b_to_c;
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
