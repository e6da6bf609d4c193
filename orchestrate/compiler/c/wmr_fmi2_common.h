/* ---- wmr-cosim cosim_wrap: FMI 2.0 common interface over the (prefixed) FMI 3 ME ---- */
/* Included once by the FMI 2 layers (cs2_layer.c, me2_layer.c): the FMI 2.0 functions common to
   Co-Simulation and Model Exchange; needs WMR_TOKEN and WMR_FMI2_TYPE (fmi2CoSimulation or
   fmi2ModelExchange) and the FMI 3 functions compiled with FMI3_FUNCTION_PREFIX. */
#ifndef WMR_FMI2_COMMON_H
#define WMR_FMI2_COMMON_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#define FMI3_FUNCTION_PREFIX wmr_me_
#include "wmr_standalone.h"
#endif
#include <string.h>
#include "fmi2Functions.h"

static fmi2Status wmr_status2(fmi3Status s) {
  switch (s) {
    case fmi3OK: return fmi2OK;
    case fmi3Warning: return fmi2Warning;
    case fmi3Discard: return fmi2Discard;
    case fmi3Error: return fmi2Error;
    default: return fmi2Fatal;
  }
}
FMI2_Export const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char* fmi2GetVersion(void) { return fmi2Version; }
FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
  (void)c; (void)loggingOn; (void)nCategories; (void)categories;
  return fmi2OK;
}
/* Defined by each layer: what it keeps of the importer's callbacks at instantiation. */
void wmr_fmi2_instantiated(fmi2Component c, fmi2String instanceName, const fmi2CallbackFunctions* functions,
                           fmi2Boolean loggingOn);
FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions* functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
  fmi2Component c;
  if (fmuType != WMR_FMI2_TYPE) return NULL;
  if (!fmuGUID || strcmp(fmuGUID, WMR_TOKEN) != 0) return NULL;
  c = (fmi2Component)fmi3InstantiateModelExchange(instanceName, fmuGUID, fmuResourceLocation,
                                                  visible, loggingOn, NULL, NULL);
  wmr_fmi2_instantiated(c, instanceName, functions, loggingOn);
  return c;
}
FMI2_Export void fmi2FreeInstance(fmi2Component c) { fmi3FreeInstance((fmi3Instance)c); }
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined,
                                           fmi2Real stopTime) {
  return wmr_status2(fmi3EnterInitializationMode((fmi3Instance)c, toleranceDefined, tolerance, startTime,
                                                 stopTimeDefined, stopTime));
}
FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  return wmr_status2(fmi3ExitInitializationMode((fmi3Instance)c));
}
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { return wmr_status2(fmi3Terminate((fmi3Instance)c)); }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { return wmr_status2(fmi3Reset((fmi3Instance)c)); }
FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
  return wmr_status2(fmi3GetFloat64((fmi3Instance)c, (const fmi3ValueReference*)vr, nvr, value, nvr));
}
FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
  return wmr_status2(fmi3SetFloat64((fmi3Instance)c, (const fmi3ValueReference*)vr, nvr, value, nvr));
}
/* The model has Real variables only. */
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
  (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) {
  (void)c; (void)s; (void)n; return fmi2Error;
}
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
  (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) {
  (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}

#endif
