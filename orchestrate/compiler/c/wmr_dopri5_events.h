/* ---- wmr-cosim cosim_wrap: state events located inside the Dormand-Prince steps ---- */
/* Included by wmr_dopri5.h when the model has events (WMR_EVENTS, defined in the head wmr_events.h
   comes with). The event iteration runs at the start of each doStep (inputs and parameters set since
   the last one); each step [t, t + h] is taken with the modes and discrete values held and accepted
   by the error control as any other. When an event is due at its end (wmr_ev_pending: some relation
   or discrete value disagrees with the held one), the first such time is located by bisection on
   (t, t + h], each trial point a fresh Dormand-Prince step from t with the same held values (its
   first stage reused: 6 evaluations per trial), until the bracket is WMR_EV_TOL of the step wide.
   The state is advanced to the bracket's right end (where the event is due), the event iteration
   runs there (wmr_ev_iterate) and the integration restarts from that point: a new first stage with
   the new modes, the initial step (at most what the controller proposed). The trials are real steps
   rather than the dense output so that the state the event iteration sees is the one whose relations
   decided the bracket. At most WMR_EV_MAX_EVENTS events per doStep: more is an error (chattering). */
#ifndef WMR_DOPRI5_EVENTS_H
#define WMR_DOPRI5_EVENTS_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#include "wmr_events.h"
#include "wmr_dopri5.h"
#endif

#define WMR_EV_TOL 1e-12        /* width of the bracket of a located event, relative to the step */
#define WMR_EV_MAX_EVENTS 1000  /* events in one doStep before giving up (chattering) */
/* A sample instant within WMR_EV_TSNAP (|instant| + step) of a communication point is taken to be at that
   point: the importer's time, built by its own arithmetic (t0 + i h, or sums of steps), and the
   model's start + n interval may differ in their last bits. At least the slack with which the model
   takes an instant as due (event_lowering.py: TIME_EVENT_TOLERANCE (|instant| + interval)), so a
   communication point at which a sample is due is never mistaken for one before it. */
#define WMR_EV_TSNAP 1e-8

/* An event is due at the end *te of the accepted step of size h from (t, x) (first stage k[0]),
   whose state there is xe. Locate the first such time, leave in (*te, xe) the state there after the
   event iteration and in k[0] the derivatives there (the instance left at that point, evaluated). */
static fmi3Status wmr_cs_locate_event(fmi3Instance instance, wmr_cs_memory* cs, double t, double h, const double* x,
                                      double k[7][WMR_NX_ALLOC], double* xe, double* te) {
  double xm[WMR_NX_ALLOC], lo = t, hi = *te, mid, err;
  int pending;
  size_t j;
  while (hi - lo > WMR_EV_TOL * h) {
    mid = lo + 0.5 * (hi - lo);
    if (mid <= lo || mid >= hi) break;
    if (wmr_dp_step(instance, cs, t, mid - t, mid, x, k, xm, &err) != fmi3OK ||
        wmr_ev_pending(instance, &pending) != fmi3OK)
      return fmi3Error;
    if (pending) {
      hi = mid;
      for (j = 0; j < N_X; ++j) xe[j] = xm[j];
    } else {
      lo = mid;
    }
  }
  if (fmi3SetTime(instance, hi) > fmi3Warning || fmi3SetContinuousStates(instance, xe, N_X) > fmi3Warning)
    return fmi3Error;
  if (wmr_ev_iterate(instance) != fmi3OK) {
    wmr_cs_log(instance, fmi3Error, "logStatusError", "the event iteration at t = %.17g found no fixed point", hi);
    return fmi3Error;
  }
  *te = hi;
  return wmr_dp_f(instance, cs, hi, xe, k[0]);
}

#endif
