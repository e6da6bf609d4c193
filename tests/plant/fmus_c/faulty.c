/* A unicycle FMU (FMI 2.0, Model Exchange and Co-Simulation in one binary) that misbehaves inside an
 * FMI call on request: the test FMU of issue 26 (a stuck or crashing FMU). Written for the tests, not
 * generated, and standalone (it does not use me_frame.h: it also has the Co-Simulation functions).
 *
 *   der(x) = v cos(theta), der(y) = v sin(theta), der(theta) = omega;  outputs x, y, theta; inputs v, omega.
 *   doStep integrates exactly over the step (v, omega held).
 *
 * Parameters (start values): fault = 0 none, 1 loop forever, 2 abort(), 3 segmentation fault,
 * 4 exit(0), 5 exit(3); where = 1 fmi2DoStep, 2 fmi2GetDerivatives, 3 fmi2GetReal, 4 fmi2SetReal,
 * 5 fmi2ExitInitializationMode, 6 fmi2SetTime; t_fault [s] = the time from which the fault happens
 * (communication point of doStep, the FMU's time otherwise; ExitInitializationMode: always). Before
 * it loops forever it creates the file named by the environment variable WMR_FAULTY_STUCK, if set.
 * If the environment variable WMR_FAULTY_GO names a file, the fault waits (the calls behave) until
 * that file exists: a test chooses the moment.
 *
 * Value references: Reals 0 x, 1 y, 2 theta, 3 v, 4 omega, 5 der(x), 6 der(y), 7 der(theta),
 * 8 t_fault; Integers 0 fault, 1 where. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define GUID "{6a1f4c2e-26f0-4b8e-9d3a-fa0175c0ffee}"
#define NR 9
#define NI 2

enum { X, Y, THETA, V, OMEGA, DX, DY, DTHETA, T_FAULT };
enum { FAULT, WHERE };
enum { W_DO_STEP = 1, W_GET_DERIVATIVES, W_GET_REAL, W_SET_REAL, W_EXIT_INIT, W_SET_TIME };

typedef struct {
    double time;
    double r[NR];
    int i[NI];
    int cs;
} Model;

#define M ((Model *)c)

/* Whether the test lets the fault happen: WMR_FAULTY_GO unset, or the file it names exists. */
static int go_given(void)
{
    const char *go = getenv("WMR_FAULTY_GO");
    return go == NULL || access(go, F_OK) == 0;
}

/* The fault chosen by the parameters, if it is due for function `where` at time t. */
static void maybe_fail(Model *m, int where, double t)
{
    if (m->i[WHERE] != where || m->i[FAULT] == 0 || (where != W_EXIT_INIT && t < m->r[T_FAULT])) return;
    if (!go_given()) return;
    switch (m->i[FAULT]) {
    case 1: {
        const char *mark = getenv("WMR_FAULTY_STUCK");     /* the tests wait for this file */
        FILE *f = mark ? fopen(mark, "w") : NULL;
        if (f) fclose(f);
        volatile int spin = 1;
        while (spin) {
        }
        break;
    }
    case 2:
        abort();
    case 3: {
        volatile int *volatile p = NULL;
        *p = 42;
        break;
    }
    case 4:
        exit(0);
    case 5:
        exit(3);
    default:
        break;
    }
}

static void compute(Model *m)
{
    m->r[DX] = m->r[V] * cos(m->r[THETA]);
    m->r[DY] = m->r[V] * sin(m->r[THETA]);
    m->r[DTHETA] = m->r[OMEGA];
}

static void start(Model *m)
{
    memset(m->r, 0, sizeof m->r);
    m->r[T_FAULT] = 0.3;
    m->i[FAULT] = 0;
    m->i[WHERE] = W_DO_STEP;
    m->time = 0.0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)name; (void)res; (void)cb; (void)vis; (void)log;
    if (strcmp(guid, GUID) != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cs = type == fmi2CoSimulation;
    start(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    M->time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    maybe_fail(M, W_EXIT_INIT, M->time);
    compute(M);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { start(M); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    maybe_fail(M, W_GET_REAL, M->time);
    compute(M);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NR) return fmi2Error;
        v[k] = M->r[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    maybe_fail(M, W_SET_REAL, M->time);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NR) return fmi2Error;
        M->r[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NI) return fmi2Error;
        v[k] = M->i[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= NI) return fmi2Error;
        M->i[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}

/* -- not provided ------------------------------------------------------------------------------ */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

/* -- Model Exchange ---------------------------------------------------------------------------- */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    memset(info, 0, sizeof *info);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *stop) {
    (void)c; (void)noSet;
    *enter = fmi2False;
    *stop = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    maybe_fail(M, W_SET_TIME, t);
    M->time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (nx != 3) return fmi2Error;
    memcpy(&M->r[X], x, 3 * sizeof(double));
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    if (nx != 3) return fmi2Error;
    maybe_fail(M, W_GET_DERIVATIVES, M->time);
    compute(M);
    memcpy(dx, &M->r[DX], 3 * sizeof(double));
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)c; (void)z; return nz ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (nx != 3) return fmi2Error;
    memcpy(x, &M->r[X], 3 * sizeof(double));
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    for (size_t k = 0; k < nx; k++) x[k] = 1.0;
    return fmi2OK;
}

/* -- Co-Simulation ----------------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    (void)noPrior;
    maybe_fail(M, W_DO_STEP, t);
    double th0 = M->r[THETA], v = M->r[V], w = M->r[OMEGA], th1 = th0 + w * h;
    if (fabs(w) > 1e-12) {
        M->r[X] += v / w * (sin(th1) - sin(th0));
        M->r[Y] -= v / w * (cos(th1) - cos(th0));
    } else {
        M->r[X] += v * h * cos(th0);
        M->r[Y] += v * h * sin(th0);
    }
    M->r[THETA] = th1;
    M->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)s; *v = M->time; return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; *v = fmi2False; return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
