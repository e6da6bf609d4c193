/* Full-wave diode bridge rectifier, Model Exchange (FMI 2.0, or 3.0 with -DFMI3): a stiff test FMU with state
 * events (issue 22), written by hand from the circuit's node equations, not by the project's compiler.
 * Node voltages to ground (the source's return): the AC input node (v_in, capacitance C_in to ground, fed
 * by V sin(2 pi f t) through R_s), the negative rail (v_neg, capacitance C_p and the bleeder R_g to
 * ground), the positive rail v_neg + v_load; the smoothing capacitor C and the load R_L between the rails.
 * Diodes (anode -> cathode) D1 in -> pos, D2 ground -> pos, D3 neg -> in, D4 neg -> ground, each piecewise
 * linear:
 *   i = G_off V_knee + (v - V_knee) / R_on  while on,   i = G_off v  while off,
 *   C_in der(v_in) = i_s - i1 + i3,   C der(v_load) = i1 + i2 - v_load / R_L,
 *   C_p der(v_neg) = i1 + i2 - i3 - i4 - v_neg / R_g,   i_s = (V sin(2 pi f t) - v_in) / R_s.
 * Event indicator of diode k: v_k - V_knee + v_hyst while on, v_k - V_knee - v_hyst while off; at an event
 * a diode turns off when its indicator is <= 0 and on when it is >= 0 (a hysteresis of v_hyst = 1 nV on
 * either side of the knee, so a switched diode's indicator starts 2 v_hyst inside its new side and rounding
 * cannot toggle it back). Stiff: time constants R_on C_p = 1e-10 s, R_s C_in = 1e-9 s, R_g C_p = 1e-5 s
 * against R_L C = 0.1 s. */
#include <math.h>
#define MODEL_GUID "{9a3f6d18-2c5e-4b07-8e41-d7b0c26a9f53}"
#define NR 23
#define NI 0
#define NB 4
#define NX 3
#define NZ 4
/* Z1 .. Z1 + 3: the event indicators (as variables, FMI 3 <EventIndicator>) */
enum { V_IN, V_LOAD, V_NEG, DER_V_IN, DER_V_LOAD, DER_V_NEG, I_SOURCE,
       AMPLITUDE, FREQ, R_S, C_IN, V_KNEE, R_ON, G_OFF, C_LOAD, R_LOAD, C_P, V_HYST, Z1, R_G = Z1 + 4 };
static const unsigned STATE_VR[NX] = {V_IN, V_LOAD, V_NEG};
static const unsigned DER_VR[NX] = {DER_V_IN, DER_V_LOAD, DER_V_NEG};
#include "me_frame.h"

static void diode_voltages(const Model *m, double v[4]) {
    const double v_pos = m->r[V_NEG] + m->r[V_LOAD];
    v[0] = m->r[V_IN] - v_pos;
    v[1] = -v_pos;
    v[2] = m->r[V_NEG] - m->r[V_IN];
    v[3] = m->r[V_NEG];
}

static void model_indicators(Model *m, double *z) {
    double v[4];
    diode_voltages(m, v);
    for (int k = 0; k < 4; k++) z[k] = v[k] - m->r[V_KNEE] + (m->b[k] ? m->r[V_HYST] : -m->r[V_HYST]);
}

static void model_start(Model *m) {
    m->r[V_IN] = 0.0; m->r[V_LOAD] = 0.0; m->r[V_NEG] = 0.0;
    m->r[AMPLITUDE] = 10.0; m->r[FREQ] = 50.0; m->r[R_S] = 0.1; m->r[C_IN] = 1e-8;
    m->r[V_KNEE] = 0.7; m->r[R_ON] = 0.01; m->r[G_OFF] = 1e-6;
    m->r[C_LOAD] = 1e-3; m->r[R_LOAD] = 100.0; m->r[C_P] = 1e-8; m->r[R_G] = 1000.0; m->r[V_HYST] = 1e-9;
    for (int k = 0; k < 4; k++) m->b[k] = 0;     /* everything discharged: every diode blocks */
}

static int model_compute(Model *m) {
    double v[4], i[4];
    const double *r = m->r;
    diode_voltages(m, v);
    for (int k = 0; k < 4; k++)
        i[k] = m->b[k] ? r[G_OFF] * r[V_KNEE] + (v[k] - r[V_KNEE]) / r[R_ON] : r[G_OFF] * v[k];
    const double v_source = r[AMPLITUDE] * sin(2.0 * M_PI * r[FREQ] * m->time);
    m->r[I_SOURCE] = (v_source - r[V_IN]) / r[R_S];
    m->r[DER_V_IN] = (m->r[I_SOURCE] - i[0] + i[2]) / r[C_IN];
    m->r[DER_V_LOAD] = (i[0] + i[1] - r[V_LOAD] / r[R_LOAD]) / r[C_LOAD];
    m->r[DER_V_NEG] = (i[0] + i[1] - i[2] - i[3] - r[V_NEG] / r[R_G]) / r[C_P];
    model_indicators(m, &m->r[Z1]);
    return 0;
}

/* The modes from the indicators: off when an on diode's indicator is <= 0, on when an off diode's is >= 0.
 * The indicators depend on the states only, so one pass settles the event iteration. */
static void model_event(Model *m, Event *e) {
    double z[4];
    (void)e;
    model_indicators(m, z);
    for (int k = 0; k < 4; k++) m->b[k] = m->b[k] ? z[k] > 0.0 : z[k] >= 0.0;
}

#include "me_frame.c"
