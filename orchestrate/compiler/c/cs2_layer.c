/* ---- wmr-cosim cosim_wrap: FMI 2.0 Co-Simulation interface ---- */
/* Appended to CasADi's patched FMI 3 wrapper (FMI 3 functions prefixed, hidden) by
   orchestrate/compiler/cosim_wrap.py: an FMI 2.0 Co-Simulation FMU whose doStep integrates with the
   error-controlled Dormand-Prince 5(4) of wmr_dopri5.h. */
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#define FMI3_FUNCTION_PREFIX wmr_me_
#include "wmr_standalone.h"
#endif

#include "wmr_dopri5.h"
#include "wmr_fmi2_common.h"

/* The importer's fmi2CallbackLogger, kept in wmr_cs_memory (the message passed as a "%s" argument). */
static void wmr_cs2_log(const wmr_cs_memory* cs, fmi3Status status, const char* category, const char* message) {
  fmi2CallbackLogger logger = (fmi2CallbackLogger)cs->callback;
  if (logger) logger((fmi2ComponentEnvironment)cs->environment, cs->name, wmr_status2(status), category, "%s", message);
}
/* Called by fmi2Instantiate (wmr_fmi2_common.h): keep the logger (FMI 2 lets the struct go). */
void wmr_fmi2_instantiated(fmi2Component c, fmi2String instanceName, const fmi2CallbackFunctions* functions,
                           fmi2Boolean loggingOn) {
  if (c && functions)
    wmr_cs_set_logger((fmi3Instance)c, instanceName, loggingOn, wmr_cs2_log, (void (*)(void))functions->logger,
                      functions->componentEnvironment);
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
  (void)c; (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
  return fmi2Error;  /* providesDirectionalDerivative="false" */
}
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
  (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
  (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  (void)noSetFMUStatePriorToCurrentPoint;
  return wmr_status2(wmr_cs_advance((fmi3Instance)c, currentCommunicationPoint, communicationStepSize));
}
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
