/* Van der Pol oscillator with mu = 1000, Model Exchange (FMI 2.0, or 3.0 with -DFMI3): a stiff test FMU
 * (issue 22), written by hand, not by the project's compiler.
 *   der(x1) = x2,  der(x2) = mu (1 - x1^2) x2 - omega0^2 x1,  x(0) = (2, 0).
 * A relaxation oscillation of period about (3 - 2 ln 2) mu = 1614 s: slow phases where the Jacobian's
 * fast eigenvalue is about -mu (x1^2 - 1) (down to -3000 1/s), jumps near t = 807, 1614, 2421 s
 * where |x2| peaks near 1334. No events. */
#define MODEL_GUID "{b1d5c0e2-6a3f-4c8e-9d27-5f0a1e3b7c41}"
#define NR 6
#define NI 0
#define NB 0
#define NX 2
#define NZ 0
enum { X1, X2, DER_X1, DER_X2, MU, OMEGA0 };
static const unsigned STATE_VR[NX] = {X1, X2};
static const unsigned DER_VR[NX] = {DER_X1, DER_X2};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[X1] = 2.0; m->r[X2] = 0.0; m->r[MU] = 1000.0; m->r[OMEGA0] = 1.0;
}

static int model_compute(Model *m) {
    const double *r = m->r;
    m->r[DER_X1] = r[X2];
    m->r[DER_X2] = r[MU] * (1.0 - r[X1] * r[X1]) * r[X2] - r[OMEGA0] * r[OMEGA0] * r[X1];
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
