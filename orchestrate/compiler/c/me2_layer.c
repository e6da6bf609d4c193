/* ---- wmr-cosim me2_wrap: FMI 2.0 Model Exchange interface ---- */
/* Appended to CasADi's patched FMI 3 wrapper (FMI 3 functions prefixed, hidden) by
   orchestrate/compiler/me2_wrap.py: an FMI 2.0 Model Exchange FMU of the same model. */
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#define FMI3_FUNCTION_PREFIX wmr_me_
#include "wmr_standalone.h"
#endif

#include "wmr_fmi2_common.h"

/* Called by fmi2Instantiate (wmr_fmi2_common.h): nothing to keep, the ME FMU does not log. */
void wmr_fmi2_instantiated(fmi2Component c, fmi2String instanceName, const fmi2CallbackFunctions* functions,
                           fmi2Boolean loggingOn) {
  (void)c; (void)instanceName; (void)functions; (void)loggingOn;
}

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) {
  return wmr_status2(fmi3EnterEventMode((fmi3Instance)c));
}
FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* eventInfo) {
  fmi3Boolean needed = fmi3False, terminate = fmi3False, nominals = fmi3False, values = fmi3False,
              timeDefined = fmi3False;
  fmi3Float64 nextTime = 0.0;
  fmi3Status status = fmi3UpdateDiscreteStates((fmi3Instance)c, &needed, &terminate, &nominals, &values,
                                               &timeDefined, &nextTime);
  if (!eventInfo) return fmi2Error;
  eventInfo->newDiscreteStatesNeeded = needed ? fmi2True : fmi2False;
  eventInfo->terminateSimulation = terminate ? fmi2True : fmi2False;
  eventInfo->nominalsOfContinuousStatesChanged = nominals ? fmi2True : fmi2False;
  eventInfo->valuesOfContinuousStatesChanged = values ? fmi2True : fmi2False;
  eventInfo->nextEventTimeDefined = timeDefined ? fmi2True : fmi2False;
  eventInfo->nextEventTime = timeDefined ? nextTime : 0.0;
  return wmr_status2(status);
}
FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
  return wmr_status2(fmi3EnterContinuousTimeMode((fmi3Instance)c));
}
FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) {
  fmi3Boolean event = fmi3False, terminate = fmi3False;
  fmi3Status status = fmi3CompletedIntegratorStep((fmi3Instance)c, noSetFMUStatePriorToCurrentPoint ? fmi3True : fmi3False,
                                                  &event, &terminate);
  if (enterEventMode) *enterEventMode = event ? fmi2True : fmi2False;
  if (terminateSimulation) *terminateSimulation = terminate ? fmi2True : fmi2False;
  return wmr_status2(status);
}
FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
  return wmr_status2(fmi3SetTime((fmi3Instance)c, time));
}
/* The four FMI 2 calls that pass one array of the N_X continuous states (their values, derivatives or
   nominals): another length is fmi2Error, else the FMI 3 call of the same array. */
#define WMR_STATE_ARRAY_CALL(fmi2_name, array_type, fmi3_name)                       \
  FMI2_Export fmi2Status fmi2_name(fmi2Component c, array_type values[], size_t nx) { \
    if (nx != N_X) return fmi2Error;                                                  \
    return wmr_status2(fmi3_name((fmi3Instance)c, values, nx));                       \
  }
WMR_STATE_ARRAY_CALL(fmi2SetContinuousStates, const fmi2Real, fmi3SetContinuousStates)
WMR_STATE_ARRAY_CALL(fmi2GetContinuousStates, fmi2Real, fmi3GetContinuousStates)
WMR_STATE_ARRAY_CALL(fmi2GetDerivatives, fmi2Real, fmi3GetContinuousStateDerivatives)
WMR_STATE_ARRAY_CALL(fmi2GetNominalsOfContinuousStates, fmi2Real, fmi3GetNominalsOfContinuousStates)
#undef WMR_STATE_ARRAY_CALL
FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
  return wmr_status2(fmi3GetEventIndicators((fmi3Instance)c, eventIndicators, ni));
}
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
#if WMR_DIRECTIONAL
  return wmr_status2(fmi3GetDirectionalDerivative((fmi3Instance)c, (const fmi3ValueReference*)vUnknown_ref, nUnknown,
                                                  (const fmi3ValueReference*)vKnown_ref, nKnown, dvKnown, nKnown,
                                                  dvUnknown, nUnknown));
#else
  (void)c; (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
  return fmi2Error;  /* providesDirectionalDerivative="false" */
#endif
}
