/* The FMI 3.0 Model Exchange functions over a model file's definitions (see me_frame.h). Included at
 * the end of the model file (through me_frame.c, compiled with -DFMI3). Value references: Reals k,
 * Integers 100 + k, Booleans 200 + k, Strings 300 + k, Binaries 400 + k, Float64/Float32 arrays those
 * of REAL_ARRAYS (each covering several elements of m->r: nValues counts elements). Float32 variables
 * read and write the same doubles as Float64 (rounded to float), enumerations are Int64 over the
 * integers. */
#include <stdbool.h>

#define M ((Model *)instance)
#define VR_INT 100
#define VR_BOOL 200
#define VR_STRING 300
#define VR_BINARY 400

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                          fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback cb) {
    (void)name; (void)res; (void)vis; (void)log; (void)env;
    if (strcmp(token, MODEL_GUID) != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = (const void *)cb;
    m->mode = MODE_INSTANTIATED;
    model_start(m);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    M->time = t0;
    M->mode = MODE_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    M->mode = MODE_EVENT;
    return model_compute(M) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { M->mode = MODE_EVENT; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { M->mode = MODE_TERMINATED; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { M->mode = MODE_INSTANTIATED; model_start(M); return fmi3OK; }

/* -- values ------------------------------------------------------------------------------------- */
#define GET(NAME, T, ARR, LO, N)                                                                      \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T v[], size_t nv) { \
        if (nv != n || frame_compute(M)) return fmi3Error;                                            \
        for (size_t k = 0; k < n; k++) {                                                              \
            if (!frame_in_range(vr[k] - (LO), (N))) return fmi3Error;  /* below LO wraps */           \
            v[k] = (T)M->ARR[vr[k] - (LO)];                                                           \
        }                                                                                             \
        return fmi3OK;                                                                                \
    }
/* Float64/Float32: scalars and arrays, nValues elements in all (row-major within an array). */
#define GET_REAL(NAME, T)                                                                             \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T v[], size_t nv) { \
        size_t j = 0, first, size;                                                                    \
        if (frame_compute(M)) return fmi3Error;                                                       \
        for (size_t k = 0; k < n; k++) {                                                              \
            if (frame_real_span(vr[k], &first, &size) || j + size > nv) return fmi3Error;             \
            for (size_t e = 0; e < size; e++) v[j++] = (T)M->r[first + e];                            \
        }                                                                                             \
        return j == nv ? fmi3OK : fmi3Error;                                                          \
    }
GET_REAL(fmi3GetFloat64, fmi3Float64)
GET_REAL(fmi3GetFloat32, fmi3Float32)
GET(fmi3GetInt32, fmi3Int32, i, VR_INT, NI)
GET(fmi3GetInt64, fmi3Int64, i, VR_INT, NI)
GET(fmi3GetBoolean, fmi3Boolean, b, VR_BOOL, NB)

/* Discrete (Int32, Int64, Boolean) inputs: not in continuous-time mode (FMI 3.0, section 3.2.1). */
#define SET(NAME, T, ARR, LO, N, CAST, DISCRETE)                                                             \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T v[], size_t nv) { \
        if (nv != n || ((DISCRETE) && M->mode == MODE_CONTINUOUS)) return fmi3Error;                         \
        for (size_t k = 0; k < n; k++) {                                                                     \
            if (!frame_in_range(vr[k] - (LO), (N))) return fmi3Error;  /* below LO wraps */                  \
            M->ARR[vr[k] - (LO)] = (CAST)v[k];                                                               \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }
#define SET_REAL(NAME, T)                                                                                    \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T v[], size_t nv) { \
        size_t j = 0, first, size;                                                                           \
        for (size_t k = 0; k < n; k++) {                                                                     \
            if (frame_real_span(vr[k], &first, &size) || j + size > nv || frame_real_refused(M, vr[k]))      \
                return fmi3Error;                                                                            \
            for (size_t e = 0; e < size; e++) M->r[first + e] = (double)v[j++];                              \
        }                                                                                                    \
        return j == nv ? fmi3OK : fmi3Error;                                                                 \
    }
SET_REAL(fmi3SetFloat64, fmi3Float64)
SET_REAL(fmi3SetFloat32, fmi3Float32)
SET(fmi3SetInt32, fmi3Int32, i, VR_INT, NI, int, 1)
SET(fmi3SetInt64, fmi3Int64, i, VR_INT, NI, int, 1)
SET(fmi3SetBoolean, fmi3Boolean, b, VR_BOOL, NB, int, 1)

/* Strings and binaries (discrete: not in continuous-time mode). fmi3GetString hands out the model's
 * own buffers, valid until the next call that changes them (FMI 3.0, section 2.2.6.1). */
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    size_t ns = NS;
    if (nv != n || frame_compute(M)) return fmi3Error;
    for (size_t k = 0; k < n; k++) {
        if ((fmi3ValueReference)(vr[k] - VR_STRING) >= ns) return fmi3Error;
        v[k] = M->s[vr[k] - VR_STRING];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                         size_t nv) {
    if (nv != n || M->mode == MODE_CONTINUOUS) return fmi3Error;
    for (size_t k = 0; k < n; k++)
        if (frame_set_string(M, (fmi3ValueReference)(vr[k] - VR_STRING), v[k])) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary v[], size_t nv) {
    size_t nbin = NBIN;
    if (nv != n || frame_compute(M)) return fmi3Error;
    for (size_t k = 0; k < n; k++) {
        size_t j = (fmi3ValueReference)(vr[k] - VR_BINARY);
        if (j >= nbin) return fmi3Error;
        sizes[k] = M->bin_len[j];
        v[k] = M->bin[j];
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    size_t nbin = NBIN;
    if (nv != n || M->mode == MODE_CONTINUOUS) return fmi3Error;
    for (size_t k = 0; k < n; k++) {
        size_t j = (fmi3ValueReference)(vr[k] - VR_BINARY);
        if (j >= nbin || sizes[k] > FRAME_BINLEN || (sizes[k] && v[k] == NULL)) return fmi3Error;
        if (sizes[k]) memcpy(M->bin[j], v[k], sizes[k]);
        M->bin_len[j] = sizes[k];
    }
    return fmi3OK;
}

/* -- Model Exchange ----------------------------------------------------------------------------- */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *need, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals, fmi3Boolean *values, fmi3Boolean *timeDefined,
                                    fmi3Float64 *nextTime) {
    Event e = {0, 0, 0};
    if (frame_update(M, &e)) return fmi3Error;
    *need = e.new_discrete_states_needed != 0;
    *terminate = e.terminate != 0;
    *nominals = false;
    *values = e.states_changed != 0;
    *timeDefined = M->next_time_defined != 0;
    *nextTime = M->next_time;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { M->mode = MODE_CONTINUOUS; return fmi3OK; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSet, fmi3Boolean *enter,
                                       fmi3Boolean *terminate) {
    (void)noSet;
    *enter = frame_step_event(M) != 0;
    *terminate = false;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { M->time = t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    return frame_set_states(M, x, nx) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    return frame_get_derivatives(M, dx, nx) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    return frame_get_indicators(M, z, nz) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    return frame_get_states(M, x, nx) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 xn[], size_t nx) {
    (void)instance;
    for (size_t k = 0; k < nx; k++) xn[k] = frame_nominal(k);
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nz) { (void)instance; *nz = NZ; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nx) { (void)instance; *nx = NX; return fmi3OK; }

/* -- not provided: every other function of fmi3Functions.h returns fmi3Error ---------------------- */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String c[]) { return fmi3OK; }
fmi3Instance fmi3InstantiateCoSimulation(fmi3String a, fmi3String b, fmi3String c, fmi3Boolean d, fmi3Boolean e,
                                         fmi3Boolean f, fmi3Boolean g, const fmi3ValueReference h[], size_t i,
                                         fmi3InstanceEnvironment j, fmi3LogMessageCallback k,
                                         fmi3IntermediateUpdateCallback l) { return NULL; }
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String a, fmi3String b, fmi3String c, fmi3Boolean d,
                                               fmi3Boolean e, fmi3InstanceEnvironment f, fmi3LogMessageCallback g,
                                               fmi3ClockUpdateCallback h, fmi3LockPreemptionCallback i,
                                               fmi3UnlockPreemptionCallback j) { return NULL; }
#define UNSUPPORTED_GET(NAME, T) \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T v[], size_t nv) { return fmi3Error; }
#define UNSUPPORTED_SET(NAME, T) \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T v[], size_t nv) { return fmi3Error; }
UNSUPPORTED_GET(fmi3GetInt8, fmi3Int8) UNSUPPORTED_GET(fmi3GetUInt8, fmi3UInt8)
UNSUPPORTED_GET(fmi3GetInt16, fmi3Int16) UNSUPPORTED_GET(fmi3GetUInt16, fmi3UInt16)
UNSUPPORTED_GET(fmi3GetUInt32, fmi3UInt32) UNSUPPORTED_GET(fmi3GetUInt64, fmi3UInt64)
UNSUPPORTED_SET(fmi3SetInt8, fmi3Int8) UNSUPPORTED_SET(fmi3SetUInt8, fmi3UInt8)
UNSUPPORTED_SET(fmi3SetInt16, fmi3Int16) UNSUPPORTED_SET(fmi3SetUInt16, fmi3UInt16)
UNSUPPORTED_SET(fmi3SetUInt32, fmi3UInt32) UNSUPPORTED_SET(fmi3SetUInt64, fmi3UInt64)
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) { return fmi3Error; }
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) { return fmi3Error; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) { return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference d, size_t a[], fmi3ValueReference b[],
                                       size_t c[], fmi3DependencyKind k[], size_t n) { return fmi3Error; }
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) { return fmi3Error; }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *n) { return fmi3Error; }
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n) { return fmi3Error; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t n, fmi3FMUState *s) { return fmi3Error; }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                        fmi3Float64 o[], size_t no) { return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
                                    fmi3Float64 o[], size_t no) { return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],
                                  fmi3IntervalQualifier q[]) { return fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                   fmi3UInt64 r[], fmi3IntervalQualifier q[]) { return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) { return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 i[]) { return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 c[], const fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 s[]) { return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 c[], const fmi3UInt64 r[]) { return fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return fmi3Error; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 o[], fmi3Float64 v[], size_t nv) { return fmi3Error; }
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean ns, fmi3Boolean *e,
                      fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last) { return fmi3Error; }
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference c, fmi3Float64 t) { return fmi3Error; }
#pragma GCC diagnostic pop
