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

/* The snap of a sample instant tn onto a communication point of a doStep of size H (see WMR_EV_TSNAP). */
static double wmr_ev_snap(double tn, double H) { return WMR_EV_TSNAP * (fabs(tn) + H); }

/* The event iteration at the instance's current point t, logged when it finds no fixed point. */
static fmi3Status wmr_cs_iterate(fmi3Instance instance, double t) {
  if (wmr_ev_iterate(instance) == fmi3OK) return fmi3OK;
  wmr_cs_log(instance, fmi3Error, "logStatusError", "the event iteration at t = %.17g found no fixed point", t);
  return fmi3Error;
}

/* The start of a doStep: the event iteration at t0 (inputs and parameters set since the last step), a
   sample instant that the rounding of the importer's time puts just after t0 taken as due at t0;
   r->tn the next instant after it. */
static fmi3Status wmr_cs_start_events(fmi3Instance instance, wmr_dp_run* r) {
  double tn;
  int snapped;
  if (wmr_ev_next_time(instance, &tn) != fmi3OK) return fmi3Error;
  snapped = isfinite(tn) && r->t0 < tn && tn - r->t0 <= wmr_ev_snap(tn, r->H);
  if (snapped && fmi3SetTime(instance, tn) > fmi3Warning) return fmi3Error;
  if (wmr_cs_iterate(instance, r->t0) != fmi3OK) return fmi3Error;
  if ((snapped && fmi3SetTime(instance, r->t0) > fmi3Warning) || wmr_ev_next_time(instance, &r->tn) != fmi3OK)
    return fmi3Error;
  return fmi3OK;
}

/* A time event inside the doStep: the step of size *hh to *t_new from r->t is cut to end on its instant
   r->tn (returns 1, *last = 0). One within the snap of the doStep's end is left due (returns 0): the
   next doStep fires it with the inputs set for it. */
static int wmr_cs_time_event_ahead(const wmr_dp_run* r, double* hh, double* t_new, int* last) {
  double snap = isfinite(r->tn) ? wmr_ev_snap(r->tn, r->H) : 0.0; /* tn = INFINITY: no time event */
  if (!(isfinite(r->tn) && r->tn > r->t && r->tn < r->t_end - snap && r->t + WMR_DP_STRETCH * *hh >= r->tn))
    return 0;
  *hh = r->tn - r->t;
  *t_new = r->tn;
  *last = 0;
  return 1;
}

/* An event is due at the end *te of the accepted step of size h from (t, x) (first stage k[0]),
   whose state there is xe. Locate the first such time: leave in (*te, xe) that point (the instance
   set there), before its event iteration. */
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
  *te = hi;
  return fmi3OK;
}

/* The restart after an event (a located state event or a time event) at te with the states xe there,
   the instance set at (te, xe): its event iteration, the integration moved to (te, xe) with the new
   modes and discrete values -- the next instant, a new first stage (the last stage of the step before
   is no longer f there), the initial step (at most hnew, what the controller proposed) and the PI
   controller's memory cleared; at the doStep's end, only the proposal hnew carried over. */
static fmi3Status wmr_cs_after_event(fmi3Instance instance, wmr_cs_memory* cs, wmr_dp_run* r, double te,
                                     const double* xe, double hnew) {
  size_t j;
  if (wmr_cs_iterate(instance, te) != fmi3OK) return fmi3Error;
  if (++cs->step_counts.events > WMR_EV_MAX_EVENTS) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "more than %d events in doStep from t = %.17g by %g s, the last at t = %.17g (a chattering model?)",
               WMR_EV_MAX_EVENTS, r->t0, r->H, te);
    return fmi3Error;
  }
  r->t = te;
  for (j = 0; j < N_X; ++j) r->x[j] = xe[j];
  if (wmr_ev_next_time(instance, &r->tn) != fmi3OK || wmr_dp_f(instance, cs, r->t, r->x, r->k[0]) != fmi3OK)
    return fmi3Error;
  if (!(r->t < r->t_end)) {
    r->h = hnew;
    return fmi3OK;
  }
  if (wmr_dp_initial_step(instance, cs, r->t, r->t_end - r->t, r->x, r->k[0], &r->h) != fmi3OK) return fmi3Error;
  r->h = fmin(r->h, hnew);
  cs->facold = 1e-4;
  return fmi3OK;
}

/* The events after an accepted step of size hh from (r->t, r->x) to (t_new, xn), hnew the step the
   controller proposes after it; at_tev: the step ends on the time event r->tn; last: on the doStep's end.
   *handled = 1 when they moved the integration on (a restart after an event, or an instant at the end
   of the doStep left due), else 0: the caller accepts the step as any other. */
static fmi3Status wmr_cs_step_events(fmi3Instance instance, wmr_cs_memory* cs, wmr_dp_run* r, double* xn,
                                     double hh, double t_new, double hnew, int at_tev, int last, int* handled) {
  double snap = isfinite(r->tn) ? wmr_ev_snap(r->tn, r->H) : 0.0, tb;
  int pending;
  size_t j;
  *handled = 1;
  if (at_tev || (last && isfinite(r->tn) && fabs(r->tn - r->t_end) <= snap)) {
    /* a step that ends on a sample instant: a state event before it is due before the instant's slack */
    tb = t_new < r->tn - snap ? t_new : fmax(r->t, r->tn - snap);
    if (fmi3SetTime(instance, tb) > fmi3Warning || wmr_ev_pending(instance, &pending) != fmi3OK ||
        fmi3SetTime(instance, t_new) > fmi3Warning)
      return fmi3Error;
    if (!pending && at_tev) return wmr_cs_after_event(instance, cs, r, r->tn, xn, hnew); /* the time event */
    if (!pending) { /* the instant at the end of the doStep: left due, its outputs shown there */
      r->t = t_new;
      for (j = 0; j < N_X; ++j) {
        r->x[j] = xn[j];
        r->k[0][j] = r->k[6][j];
      }
      r->h = fmax(hnew, r->h);
      return r->tn > r->t_end && fmi3SetTime(instance, r->tn) > fmi3Warning ? fmi3Error : fmi3OK;
    }
  } else if (wmr_ev_pending(instance, &pending) != fmi3OK) {
    return fmi3Error;
  }
  if (!pending) {
    *handled = 0;
    return fmi3OK;
  }
  if (wmr_cs_locate_event(instance, cs, r->t, hh, r->x, r->k, xn, &t_new) != fmi3OK) return fmi3Error;
  return wmr_cs_after_event(instance, cs, r, t_new, xn, hnew); /* the state event */
}

#endif
