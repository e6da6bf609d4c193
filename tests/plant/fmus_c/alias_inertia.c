/* A rotating inertia with viscous damping driven by a torque, Model Exchange (FMI 2.0, or 3.0 with
 * -DFMI3), whose variables are known under several names (test FMU of issue 22): in FMI 3 through
 * <Alias> elements (one of them with its own displayUnit), in FMI 2 as variables sharing a value
 * reference. The C side knows nothing of the aliases: they are all in the model description.
 *   J der(w) = tau - d w,  der(phi) = w,  L = J w (angular momentum).
 * Analytic, for a constant tau from phi(0) = phi0, w(0) = 0:
 *   w(t) = tau/d (1 - exp(-d t / J)),  phi(t) = phi0 + tau/d (t - J/d (1 - exp(-d t / J))). */
#include <math.h>
#define MODEL_GUID "{6a1f7c2e-41b3-4d8a-9e65-0c7d2b3f4a10}"
#define NR 8
#define NI 1
#define NB 1
#define NX 2
#define NZ 0
enum { PHI, W, DER_PHI, DER_W, TAU, J, D, L };
static const unsigned STATE_VR[NX] = {PHI, W};
static const unsigned DER_VR[NX] = {DER_PHI, DER_W};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[PHI] = 0.0; m->r[W] = 0.0; m->r[TAU] = 0.0; m->r[J] = 1.0; m->r[D] = 0.5;
}

static int model_compute(Model *m) {
    if (m->r[J] <= 0.0) return 1;
    m->r[DER_PHI] = m->r[W];
    m->r[DER_W] = (m->r[TAU] - m->r[D] * m->r[W]) / m->r[J];
    m->r[L] = m->r[J] * m->r[W];
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
