/* A model without continuous states with discrete inputs, Model Exchange (FMI 2.0, or 3.0 with -DFMI3) (test FMU of
 * issue 13).  Inputs: n_in (Integer), on (Boolean), k (Real).  Outputs:
 *   doubled = 2 n_in,  flag = on,  mode = 2 if on else 1 (an enumeration),
 *   y = k n_in + (on ? sin(time) : 0).
 * The frame refuses Integer/Boolean writes in continuous-time mode. */
#include <math.h>
#define MODEL_GUID "{5f1e2c3a-7b8d-4e9f-a0b1-c2d3e4f5a6b7}"
#define NR 2
#define NI 3
#define NB 2
#define NX 0
#define NZ 0
enum { K, Y };
enum { N_IN, DOUBLED, MODE };
enum { ON, FLAG };
static const unsigned STATE_VR[1] = {0};
static const unsigned DER_VR[1] = {0};
#include "me_frame.h"

static void model_start(Model *m) { m->r[K] = 1.0; m->i[N_IN] = 0; m->b[ON] = 0; }

static int model_compute(Model *m) {
    m->i[DOUBLED] = 2 * m->i[N_IN];
    m->b[FLAG] = m->b[ON];
    m->i[MODE] = m->b[ON] ? 2 : 1;
    m->r[Y] = m->r[K] * m->i[N_IN] + (m->b[ON] ? sin(m->time) : 0.0);
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
