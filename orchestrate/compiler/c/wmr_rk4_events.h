/* ---- wmr-cosim cosim_wrap: the fixed-step RK4 with state events located inside each sub-step ---- */
/* Included by wmr_rk4.h when the model has events (WMR_EVENTS, defined in the head wmr_events.h
   comes with). Each RK4 sub-step [ta, te] is taken with the modes and discrete values held; when
   an event is due at its end (wmr_ev_pending: some relation or discrete value disagrees with the
   held one), the first such time is located by bisection on (ta, te], each trial point a fresh RK4
   step from ta (the same held modes), to WMR_EV_TOL of the sub-step. The state is advanced to the
   right end of the bracket (where the event is due), the event iteration runs (wmr_ev_iterate) and
   the rest of the sub-step is taken from there. */
#ifndef WMR_RK4_EVENTS_H
#define WMR_RK4_EVENTS_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#include "wmr_events.h"
#include "wmr_rk4.h"
#endif
#include <math.h>

#define WMR_EV_TOL 1e-12     /* width of the bracket of a located event, relative to the sub-step */
#define WMR_EV_MAX_EVENTS 1000 /* events in one sub-step before giving up (chattering) */

/* The state at t (set into the instance) and whether an event is due there. */
static fmi3Status wmr_ev_due_at(fmi3Instance inst, double t, const double* x, int* pending) {
  if (fmi3SetTime(inst, t) > fmi3Warning || fmi3SetContinuousStates(inst, x, N_X) > fmi3Warning) return fmi3Error;
  return wmr_ev_pending(inst, pending);
}

static fmi3Status wmr_cs_advance_events(fmi3Instance inst, double t0, double H, long n, double* x) {
  double xb[WMR_NX_ALLOC], ta, te, lo, hi, mid, hs = H / (double)n;
  long i, events = 0;
  int pending;
  size_t j;
  if (fmi3SetTime(inst, t0) > fmi3Warning || wmr_ev_iterate(inst) != fmi3OK) return fmi3Error; /* inputs set */
  for (i = 0; i < n; ++i) {
    ta = t0 + (double)i * hs;
    te = ta + hs;
    for (;;) {
      if (wmr_rk4_step(inst, ta, te - ta, x, xb) != fmi3OK || wmr_ev_due_at(inst, te, xb, &pending) != fmi3OK)
        return fmi3Error;
      if (!pending) break;
      lo = ta;
      hi = te;
      while (hi - lo > WMR_EV_TOL * hs) {
        mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        if (wmr_rk4_step(inst, ta, mid - ta, x, xb) != fmi3OK || wmr_ev_due_at(inst, mid, xb, &pending) != fmi3OK)
          return fmi3Error;
        if (pending) hi = mid; else lo = mid;
      }
      if (wmr_rk4_step(inst, ta, hi - ta, x, xb) != fmi3OK || wmr_ev_due_at(inst, hi, xb, &pending) != fmi3OK)
        return fmi3Error;
      if (wmr_ev_iterate(inst) != fmi3OK || ++events > WMR_EV_MAX_EVENTS) return fmi3Error;
      for (j = 0; j < N_X; ++j) x[j] = xb[j];
      ta = hi;
      if (ta >= te) break;
    }
    if (ta < te)
      for (j = 0; j < N_X; ++j) x[j] = xb[j];
  }
  return fmi3OK;
}

#endif
