/* FMI 3 array variables, Model Exchange (FMI 3.0 only: compile with -DFMI3; test FMU of issue 22).
 *   n = 2 (a structural parameter: the size of x, der(x), k and the first dimension of Y),
 *   u[3] (input, fixed dimension), k[n] (parameter), x[n] (states),
 *   der(x)[i] = -k[i] x[i] + (u[1] + u[2] + u[3]),
 *   Y[n,3] (output) = x[i] u[j],   total = sum of Y.
 * Arrays are stored row-major in m->r (the order FMI 3.0 serializes them in). Analytic, for a constant u with
 * s = u[1] + u[2] + u[3]:  x[i](t) = s/k[i] + (x[i](0) - s/k[i]) exp(-k[i] t). */
#define MODEL_GUID "{9d3b5a71-2c4e-4f6a-8b1d-7e0c9a2f3b45}"
#define NR 16
#define NI 1
#define NB 1
#define NX 2
#define NZ 0
#define N_STATES 2
#define N_U 3
enum { X0 = 0, DX0 = 2, U0 = 4, K0 = 7, Y00 = 9, TOTAL = 15 };
#define NRA 5
#include "me_frame.h"
static const unsigned STATE_VR[NX] = {X0, X0 + 1};
static const unsigned DER_VR[NX] = {DX0, DX0 + 1};
static const Span REAL_ARRAYS[NRA] = {
    {500, X0, N_STATES}, {501, DX0, N_STATES}, {502, U0, N_U}, {503, K0, N_STATES}, {504, Y00, N_STATES * N_U},
};

static void model_start(Model *m) {
    m->r[X0] = 1.0; m->r[X0 + 1] = -1.0;
    m->r[U0] = 1.0; m->r[U0 + 1] = 2.0; m->r[U0 + 2] = 4.0;
    m->r[K0] = 1.0; m->r[K0 + 1] = 2.0;
}

static int model_compute(Model *m) {
    double s = 0.0;
    for (int j = 0; j < N_U; j++) s += m->r[U0 + j];
    m->r[TOTAL] = 0.0;
    for (int i = 0; i < N_STATES; i++) {
        m->r[DX0 + i] = -m->r[K0 + i] * m->r[X0 + i] + s;
        for (int j = 0; j < N_U; j++) {
            m->r[Y00 + N_U * i + j] = m->r[X0 + i] * m->r[U0 + j];
            m->r[TOTAL] += m->r[Y00 + N_U * i + j];
        }
    }
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
