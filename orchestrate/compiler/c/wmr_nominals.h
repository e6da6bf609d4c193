/* ---- wmr-cosim fmu_writer: the declared nominal values of the continuous states ---- */
/* Appended by orchestrate/compiler/fmu_writer.py (casadi_patches.py) to CasADi's patched FMI 3 wrapper
   of every model, after two generated lines:
     #define WMR_NOMINAL_N  <number of continuous states, N_X>
     #define WMR_NOMINALS   {<nominal of state 0>, ...}   (in the wrapper's state order, x_vr;
                                                          1 where the model declares no nominal)
   CasADi 3.8.2's fmi3GetNominalsOfContinuousStates returns 1 for every state ("Not implemented");
   it is renamed out of the way and this one returns the Modelica `nominal` attributes, which the
   modelDescription.xml also carries. An importer's integrator (fmpy's CVode, the project's cvode and
   the Co-Simulation layers' Dormand-Prince, wmr_dopri5.h) takes each state's absolute tolerance as
   rtol * nominal. The FMI 2 Model Exchange layer (me2_layer.c) forwards fmi2GetNominalsOfContinuousStates
   here. The nominals are constants: fmi3UpdateDiscreteStates never reports them changed. */
#ifndef WMR_NOMINALS_H
#define WMR_NOMINALS_H
#ifndef WMR_FMU_BUILD /* read on its own: the stand-ins of wmr_standalone.h */
#include "wmr_standalone.h"
#endif

#include <stddef.h>

static const fmi3Float64 wmr_nominals[WMR_NOMINAL_N > 0 ? WMR_NOMINAL_N : 1] = WMR_NOMINALS;

/* FMI 3.0, section 3.2.3: nContinuousStates must be the number of continuous states. */
FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                          size_t nContinuousStates) {
  size_t i;
  (void)instance;
  if (nContinuousStates != (size_t)WMR_NOMINAL_N) return fmi3Error;
  for (i = 0; i < nContinuousStates; ++i) nominals[i] = wmr_nominals[i];
  return fmi3OK;
}

#endif
