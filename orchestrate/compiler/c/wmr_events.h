/* ---- wmr-cosim fmu_writer: events over CasADi's patched FMI 3 wrapper ---- */
/* Appended by orchestrate/compiler/fmu_writer.py to the wrapper of a model with events, after a
   generated head of #defines (WMR_EVENTS, the counts WMR_EV_NZ/ND/NM and the value references
   WMR_EV_Z_VR, WMR_EV_D_VR, WMR_EV_NEXT_VR). CasADi's own event functions are renamed out of the way.

   The model (orchestrate/compiler/ode.py, class Events) holds a vector d = [modes; pre values] as
   hidden tunable parameters (WMR_EV_D_VR); CasADi evaluates, with the other outputs, the event
   indicators z = lhs - rhs of the relations (WMR_EV_Z_VR, local variables listed as EventIndicator)
   and d_next = update(t, x, u, p, d) (WMR_EV_NEXT_VR, hidden outputs). The event iteration
   (wmr_ev_iterate) repeats: if a mode differs from its d_next, set the modes (pre values held);
   else if a pre value differs, set the pre values (pre(v) := v); else stop. It runs in
   fmi3UpdateDiscreteStates (all of it: newDiscreteStatesNeeded is then false), at the end of
   fmi3ExitInitializationMode and, in the Co-Simulation layers, at each located event.
   Time events (sample(start, interval), orchestrate/compiler/time_events.py; the head then defines
   WMR_EV_NT 1, WMR_EV_TNEXT_VR and WMR_EV_ON_VR): CasADi computes the next instant (hidden output
   WMR_EV_TNEXT_VR) from the same expression the condition time >= T compares with, and every sample is
   gated by a held switch (WMR_EV_ON_VR) that fmi3ExitInitializationMode sets to 1 after its iteration:
   no sample fires during the initialization; one due at the start time fires at the first event
   iteration after it (fmi3UpdateDiscreteStates, or the first doStep), with the inputs set by then.
   fmi3UpdateDiscreteStates reports the next instant as nextEventTime. */
#ifndef WMR_EVENTS_H
#define WMR_EVENTS_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#endif

#include <math.h>

#define WMR_EV_MAX_ITER 100 /* passes of one event iteration (frontend/events.py: MAX_EVENT_ITERATIONS) */
#define WMR_EV_NZ_ALLOC (WMR_EV_NZ > 0 ? WMR_EV_NZ : 1)

static const fmi3ValueReference wmr_ev_z_vr[WMR_EV_NZ_ALLOC] = WMR_EV_Z_VR;
static const fmi3ValueReference wmr_ev_d_vr[WMR_EV_ND] = WMR_EV_D_VR;
static const fmi3ValueReference wmr_ev_next_vr[WMR_EV_ND] = WMR_EV_NEXT_VR;
#ifndef WMR_EV_NT
#define WMR_EV_NT 0 /* no time events */
#endif

/* *tn = the next instant of a time event (INFINITY without time events). */
__attribute__((unused)) static fmi3Status wmr_ev_next_time(fmi3Instance inst, double* tn) {
#if WMR_EV_NT
  const fmi3ValueReference vr = WMR_EV_TNEXT_VR;
  return fmi3GetFloat64(inst, &vr, 1, tn, 1) > fmi3Warning ? fmi3Error : fmi3OK;
#else
  (void)inst;
  *tn = INFINITY;
  return fmi3OK;
#endif
}

/* d and d_next = update(d) at the instance's current time, states, inputs and parameters. */
static fmi3Status wmr_ev_read(fmi3Instance inst, double* d, double* next) {
  if (fmi3GetFloat64(inst, wmr_ev_d_vr, WMR_EV_ND, d, WMR_EV_ND) > fmi3Warning) return fmi3Error;
  if (fmi3GetFloat64(inst, wmr_ev_next_vr, WMR_EV_ND, next, WMR_EV_ND) > fmi3Warning) return fmi3Error;
  return fmi3OK;
}

/* *pending = 1 when an event is due: some mode or discrete value differs from its update. */
__attribute__((unused)) static fmi3Status wmr_ev_pending(fmi3Instance inst, int* pending) {
  double d[WMR_EV_ND], next[WMR_EV_ND];
  size_t j;
  if (wmr_ev_read(inst, d, next) != fmi3OK) return fmi3Error;
  *pending = 0;
  for (j = 0; j < WMR_EV_ND; ++j)
    if (next[j] != d[j]) *pending = 1;
  return fmi3OK;
}

/* The event iteration at the current point; fmi3Error if it finds no fixed point. */
static fmi3Status wmr_ev_iterate(fmi3Instance inst) {
  double d[WMR_EV_ND], next[WMR_EV_ND];
  size_t j, first, last;
  int pass, changed;
  for (pass = 0; pass < WMR_EV_MAX_ITER; ++pass) {
    if (wmr_ev_read(inst, d, next) != fmi3OK) return fmi3Error;
    changed = 0;
    for (j = 0; j < WMR_EV_NM; ++j)
      if (next[j] != d[j]) changed = 1;
    first = changed ? 0 : WMR_EV_NM;    /* the modes first, the pre values held */
    last = changed ? WMR_EV_NM : WMR_EV_ND;
    for (j = first; j < last && !changed; ++j)
      if (next[j] != d[j]) changed = 1;
    if (!changed) return fmi3OK;
    if (fmi3SetFloat64(inst, wmr_ev_d_vr + first, last - first, next + first, last - first) > fmi3Warning)
      return fmi3Error;
  }
  return fmi3Error;
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
  (void)instance;
  if (nEventIndicators) *nEventIndicators = WMR_EV_NZ;
  return fmi3OK;
}
FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators) {
  if (nEventIndicators != WMR_EV_NZ) return fmi3Error;
  if (nEventIndicators == 0) return fmi3OK;
  return fmi3GetFloat64(instance, wmr_ev_z_vr, WMR_EV_NZ, eventIndicators, nEventIndicators);
}
FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
  (void)instance;
  return fmi3OK;
}
FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                                fmi3Boolean* terminateSimulation,
                                                fmi3Boolean* nominalsOfContinuousStatesChanged,
                                                fmi3Boolean* valuesOfContinuousStatesChanged,
                                                fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) {
  fmi3Status status = wmr_ev_iterate(instance);
  double tn = INFINITY;
  if (status == fmi3OK && wmr_ev_next_time(instance, &tn) != fmi3OK) status = fmi3Error;
  if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;  /* the whole iteration ran */
  if (terminateSimulation) *terminateSimulation = fmi3False;
  if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
  if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;  /* no reinit */
  if (nextEventTimeDefined) *nextEventTimeDefined = isfinite(tn) ? fmi3True : fmi3False;
  if (nextEventTime) *nextEventTime = isfinite(tn) ? tn : 0.0;
  return status;
}
FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  if (wmr_casadi_ExitInitializationMode(instance) > fmi3Warning) return fmi3Error;
  if (wmr_ev_iterate(instance) != fmi3OK) return fmi3Error;  /* the initial modes and discrete values */
#if WMR_EV_NT
  {  /* time events on from now: a sample due at the start time fires at the next event iteration */
    const fmi3ValueReference on_vr = WMR_EV_ON_VR;
    const double on = 1.0;
    if (fmi3SetFloat64(instance, &on_vr, 1, &on, 1) > fmi3Warning) return fmi3Error;
  }
#endif
  return fmi3OK;
}

#endif
