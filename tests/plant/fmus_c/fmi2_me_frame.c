/* The FMI 2.0 functions over a model file's definitions (see me_frame.h). Included at the end of
 * the model file (through me_frame.c), so the model's static functions and sizes are visible here. */

#define M ((Model *)c)

static const char *frame_types = "default";

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; (void)frame_types; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)name; (void)res; (void)vis; (void)log;
    if (type != fmi2ModelExchange || strcmp(guid, MODEL_GUID) != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = cb;
    m->mode = MODE_INSTANTIATED;
    model_start(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    M->time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { M->mode = MODE_INIT; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    M->mode = MODE_EVENT;
    return model_compute(M) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { M->mode = MODE_TERMINATED; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { M->mode = MODE_INSTANTIATED; model_start(M); return fmi2OK; }

/* -- values ------------------------------------------------------------------------------------ */
#define GET(NAME, T, ARR, N)                                                                       \
    fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) {              \
        if (frame_compute(M)) return fmi2Error;                                                    \
        for (size_t k = 0; k < n; k++) {                                                           \
            if (!frame_in_range(vr[k], (N))) return fmi2Error;                                     \
            v[k] = M->ARR[vr[k]];                                                                  \
        }                                                                                          \
        return fmi2OK;                                                                             \
    }
/* Reals through frame_real_span (scalars only in FMI 2: value reference k is m->r[k]). */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    size_t first, size;
    if (frame_compute(M)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (frame_real_span(vr[k], &first, &size) || size != 1) return fmi2Error;
        v[k] = M->r[first];
    }
    return fmi2OK;
}
GET(fmi2GetInteger, fmi2Integer, i, NI)
GET(fmi2GetBoolean, fmi2Boolean, b, NB)

/* Discrete (Integer, Boolean) inputs: not in continuous-time mode (FMI 2.0.4, section 3.2.3). */
#define SET(NAME, T, ARR, N, DISCRETE)                                                             \
    fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) {        \
        if ((DISCRETE) && M->mode == MODE_CONTINUOUS) return fmi2Error;                            \
        for (size_t k = 0; k < n; k++) {                                                           \
            if (!frame_in_range(vr[k], (N))) return fmi2Error;                                     \
            M->ARR[vr[k]] = v[k];                                                                  \
        }                                                                                          \
        return fmi2OK;                                                                             \
    }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    size_t first, size;
    for (size_t k = 0; k < n; k++) {
        if (frame_real_span(vr[k], &first, &size) || size != 1 || frame_real_refused(M, vr[k])) return fmi2Error;
        M->r[first] = v[k];
    }
    return fmi2OK;
}
SET(fmi2SetInteger, fmi2Integer, i, NI, 1)
SET(fmi2SetBoolean, fmi2Boolean, b, NB, 1)

/* Strings (discrete: not in continuous-time mode); fmi2GetString hands out the model's own buffers. */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    size_t ns = NS;
    if (frame_compute(M)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= ns) return fmi2Error;
        v[k] = M->s[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    if (M->mode == MODE_CONTINUOUS) return fmi2Error;
    for (size_t k = 0; k < n; k++)
        if (frame_set_string(M, vr[k], v[k])) return fmi2Error;
    return fmi2OK;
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
fmi2Status fmi2EnterEventMode(fmi2Component c) { M->mode = MODE_EVENT; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Event e = {0, 0, 0};
    if (frame_update(M, &e)) return fmi2Error;
    info->newDiscreteStatesNeeded = e.new_discrete_states_needed ? fmi2True : fmi2False;
    info->terminateSimulation = e.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = e.states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = M->next_time_defined ? fmi2True : fmi2False;
    info->nextEventTime = M->next_time;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { M->mode = MODE_CONTINUOUS; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *term) {
    (void)noSet;
    *enter = frame_step_event(M) ? fmi2True : fmi2False;
    *term = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { M->time = t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    return frame_set_states(M, x, nx) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    return frame_get_derivatives(M, dx, nx) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    return frame_get_indicators(M, z, nz) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return frame_get_states(M, x, nx) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real xn[], size_t nx) {
    (void)c;
    for (size_t k = 0; k < nx; k++) xn[k] = frame_nominal(k);
    return fmi2OK;
}

/* -- Co-Simulation (this is a Model Exchange FMU) --------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean ns) {
    (void)c; (void)t; (void)h; (void)ns; return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Error;
}
