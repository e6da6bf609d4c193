/* ---- wmr-cosim cosim_wrap: FMI 3.0 Co-Simulation interface ---- */
/* Appended to CasADi's patched FMI 3 wrapper (its Co-Simulation stubs renamed) by
   orchestrate/compiler/cosim_wrap.py: an FMI 3.0 Co-Simulation FMU whose doStep integrates with the
   error-controlled Dormand-Prince 5(4) of wmr_dopri5.h. */
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#endif
#include <string.h>

#include "wmr_dopri5.h"

/* The importer's fmi3LogMessageCallback, kept in wmr_cs_memory. */
static void wmr_cs3_log(const wmr_cs_memory* cs, fmi3Status status, const char* category, const char* message) {
  fmi3LogMessageCallback logMessage = (fmi3LogMessageCallback)cs->callback;
  if (logMessage) logMessage((fmi3InstanceEnvironment)cs->environment, status, category, message);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName,
    fmi3String instantiationToken,
    fmi3String resourcePath,
    fmi3Boolean visible,
    fmi3Boolean loggingOn,
    fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
  fmi3Instance instance;
  (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
  (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
  if (eventModeUsed) return 0;  /* hasEventMode="false" */
  if (!instantiationToken || strcmp(instantiationToken, WMR_TOKEN) != 0) return 0;
  instance = fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible,
                                          loggingOn, instanceEnvironment, logMessage);
  if (instance)
    wmr_cs_set_logger(instance, instanceName, loggingOn, wmr_cs3_log, (void (*)(void))logMessage,
                      instanceEnvironment);
  return instance;
}
FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  (void)instance;
  return fmi3OK;
}
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance,
    fmi3Float64 currentCommunicationPoint,
    fmi3Float64 communicationStepSize,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint,
    fmi3Boolean* eventHandlingNeeded,
    fmi3Boolean* terminateSimulation,
    fmi3Boolean* earlyReturn,
    fmi3Float64* lastSuccessfulTime) {
  fmi3Status status;
  (void)noSetFMUStatePriorToCurrentPoint;
  status = wmr_cs_advance(instance, currentCommunicationPoint, communicationStepSize);
  if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
  if (terminateSimulation) *terminateSimulation = fmi3False;
  if (earlyReturn) *earlyReturn = fmi3False;
  if (lastSuccessfulTime)
    *lastSuccessfulTime = status == fmi3OK ? currentCommunicationPoint + communicationStepSize
                                           : currentCommunicationPoint;
  return status;
}
