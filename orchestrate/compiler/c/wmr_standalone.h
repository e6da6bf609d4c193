/* Stand-ins for reading a wmr-cosim FMU layer on its own (an editor, tests/architecture/test_c_sources.py).
 *
 * In an FMU build (orchestrate/compiler/cosim_wrap.py, me2_wrap.py) a layer -- cs3_layer.c,
 * cs2_layer.c or me2_layer.c with the headers it includes -- is appended to CasADi's patched FMI 3
 * wrapper in one C file, after a generated head of #defines: WMR_FMU_BUILD, WMR_TOKEN (the FMU's
 * instantiation token), WMR_CS_TOLERANCE (the Co-Simulation FMUs' default tolerance, their
 * DefaultExperiment's), WMR_FMI2_TYPE, WMR_DIRECTIONAL and, for FMI 2, FMI3_FUNCTION_PREFIX (and, for
 * a model with events, the WMR_EV_* lines of fmu_writer.py). The wrapper includes fmi3Functions.h and
 * defines N_X (the number of continuous states); for the Co-Simulation layers cosim_wrap.py renames a
 * few of its functions (wmr_casadi_*) and adds the integrator's state (wmr_cs_memory.h) to its
 * instance. Without WMR_FMU_BUILD the layers include this header instead: the values below are
 * PLACEHOLDERS, never compiled into an FMU.
 */
#ifndef WMR_STANDALONE_H
#define WMR_STANDALONE_H

#ifdef WMR_FMU_BUILD
#error "wmr_standalone.h holds placeholders for reading a layer on its own, not for an FMU build"
#endif

#define WMR_TOKEN "{00000000-0000-0000-0000-000000000000}" /* placeholder: the instantiation token */
#define WMR_CS_TOLERANCE 1e-8                               /* placeholder: the default tolerance */
#define WMR_FMI2_TYPE fmi2CoSimulation                      /* placeholder: or fmi2ModelExchange */
#ifndef WMR_DIRECTIONAL
#define WMR_DIRECTIONAL 1 /* placeholder: 1 if the ME3 FMU provides directional derivatives */
#endif

#include "fmi3Functions.h" /* CasADi's wrapper includes it (FMI 2 layers: with FMI3_FUNCTION_PREFIX) */
#define N_X 3              /* placeholder: CasADi's wrapper defines the number of continuous states */

/* Events (wmr_events.h, wmr_dopri5_events.h): fmu_writer.py generates these for a model with events. */
#define WMR_EV_NZ 2             /* placeholder: number of event indicators */
#define WMR_EV_ND 3             /* placeholder: modes + discrete values held between events */
#define WMR_EV_NM 2             /* placeholder: how many of them are modes */
#define WMR_EV_Z_VR {10, 11}    /* placeholder: value references of the event indicators */
#define WMR_EV_D_VR {12, 13, 14} /* placeholder: of the held values */
#define WMR_EV_NEXT_VR {15, 16, 17} /* placeholder: of their updates */
/* The nominal values (wmr_nominals.h): fmu_writer.py generates these for every model. */
#define WMR_NOMINAL_N 3               /* placeholder: N_X */
#define WMR_NOMINALS {1.0, 1e-5, 1.0} /* placeholder: the states' nominal values */
/* CasADi's fmi3ExitInitializationMode, renamed by fmu_writer.py for a model with events */
fmi3Status wmr_casadi_ExitInitializationMode(fmi3Instance instance);
/* CasADi's functions that cosim_wrap.py renames in a Co-Simulation build (wmr_dopri5.h wraps them) */
fmi3Instance wmr_casadi_InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage);
fmi3Status wmr_casadi_Reset(fmi3Instance instance);
fmi3Status wmr_casadi_EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime);

#endif
