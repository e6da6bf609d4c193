/* ---- wmr-cosim cosim_wrap: state events located inside the Dormand-Prince steps ---- */
/* Included by wmr_dopri5.h when the model has events (WMR_EVENTS, defined in the head wmr_events.h
   comes with). The event iteration runs at the start of each doStep (inputs and parameters set since
   the last one); each step [t, t + h] is taken with the modes and discrete values held and accepted
   by the error control as any other. When a state event is due at its end (wmr_cs_state_pending: some
   relation or discrete value disagrees with the held one, the time events masked), the first such time
   is located by bisection on
   (t, t + h], each trial point a fresh Dormand-Prince step from t with the same held values (its
   first stage reused: 6 evaluations per trial), until the bracket is WMR_EV_TOL of the step wide.
   The state is advanced to the bracket's right end (where the event is due), the event iteration
   runs there (wmr_ev_iterate) and the integration restarts from that point: a new first stage with
   the new modes, the initial step (at most what the controller proposed). The trials are real steps
   rather than the dense output so that the state the event iteration sees is the one whose relations
   decided the bracket. A time event (a sample instant) inside the doStep cuts the step to end on it;
   its event iteration and the restart are the same (wmr_cs_after_event). At most WMR_EV_MAX_EVENTS
   events per doStep: more is an error (chattering). */
#ifndef WMR_DOPRI5_EVENTS_H
#define WMR_DOPRI5_EVENTS_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#include "wmr_events.h"
#include "wmr_dopri5.h"
#endif

#define WMR_EV_TOL 1e-12        /* width of the bracket of a located event, relative to the step */
#define WMR_EV_MAX_EVENTS 1000  /* events in one doStep before giving up (chattering) */
/* The snap (wmr_ev_snap): a sample instant T within snap = min(WMR_EV_TSNAP (|T| + H), WMR_EV_TSNAP_STEP H)
   of a communication point of a doStep of size H is taken to be at that point: the importer's time,
   built by its own arithmetic (t0 + i h, or sums of steps: rounding of a few units in the last place of
   |T|, 2.2e-16 |T| each), and the model's start + n interval may differ in their last bits. At most a
   fraction of the step, so that the points before and after are never taken for it (1e-8 |T| alone
   reaches a step of 1 ms at |T| = 1e5 s).
   The model takes T as due from T - e, e = TIME_EVENT_TOLERANCE (|T| + interval) (event_lowering.py),
   an interval this layer does not know; nothing here needs the snap and e ordered. A step's end is
   checked for state events with the time events masked (wmr_cs_state_pending), so a sample is never
   taken for a state event: it fires at the event iteration of a doStep's start (snapped, or due by
   the model's e) or at its instant inside a doStep, where the step was cut to end. (A check at
   T - snap instead, as this layer had, is right only while snap > e: 1e-8 (|T| + H) > 1e-9 (|T| +
   interval), interval < 9 |T| + 10 H; beyond, the sample showed as a state event located at T - e,
   in the doStep before its point, with that doStep's inputs: tests/compiler/test_time_events_snap.py.)
   The resolution of the time events is then e: a doStep shorter than e (|T| = 1e6 s: e = 1 ms) cannot
   tell an instant from the point before it. */
#define WMR_EV_TSNAP 1e-8
#define WMR_EV_TSNAP_STEP 1e-2

/* The snap of a sample instant tn onto a communication point of a doStep of size H (see WMR_EV_TSNAP). */
static double wmr_ev_snap(double tn, double H) {
  return fmin(WMR_EV_TSNAP * (fabs(tn) + H), WMR_EV_TSNAP_STEP * H);
}

/* *pending = 1 when a state event is due at the instance's current point: wmr_ev_pending with the
   time events masked (their switch WMR_EV_ON_VR off, which makes every sample's relation false, as
   their held modes are between events; the switch set back on after). */
static fmi3Status wmr_cs_state_pending(fmi3Instance instance, int* pending) {
#if WMR_EV_NT
  const fmi3ValueReference on_vr = WMR_EV_ON_VR;
  const double off = 0.0, on = 1.0;
  if (fmi3SetFloat64(instance, &on_vr, 1, &off, 1) > fmi3Warning) return fmi3Error;
  if (wmr_ev_pending(instance, pending) != fmi3OK) return fmi3Error;
  return fmi3SetFloat64(instance, &on_vr, 1, &on, 1) > fmi3Warning ? fmi3Error : fmi3OK;
#else
  return wmr_ev_pending(instance, pending);
#endif
}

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
        wmr_cs_state_pending(instance, &pending) != fmi3OK)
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

/* The events after an accepted step of size hh from (r->t, r->x) to (t_new, xn) (the instance left there
   by the step's last stage), hnew the step the controller proposes after it; at_tev: the step ends on the
   time event r->tn. *handled = 1 when they moved the integration on (a restart after an event), else 0:
   the caller accepts the step as any other. A state event in the step comes first: it is located and the
   time event, now ahead, taken by a step of its own. An instant just after the doStep's end (within the
   snap) is left due, the next doStep fires it; the instance stays at (t_end, xn), so the outputs read
   there are those of the communication point (it was moved on to the instant, which put a
   time-dependent output up to the snap ahead of the point). */
static fmi3Status wmr_cs_step_events(fmi3Instance instance, wmr_cs_memory* cs, wmr_dp_run* r, double* xn,
                                     double hh, double t_new, double hnew, int at_tev, int* handled) {
  int pending;
  *handled = 1;
  if (wmr_cs_state_pending(instance, &pending) != fmi3OK) return fmi3Error;
  if (pending) {
    if (wmr_cs_locate_event(instance, cs, r->t, hh, r->x, r->k, xn, &t_new) != fmi3OK) return fmi3Error;
    return wmr_cs_after_event(instance, cs, r, t_new, xn, hnew); /* the state event */
  }
  if (at_tev) return wmr_cs_after_event(instance, cs, r, r->tn, xn, hnew); /* the time event */
  *handled = 0;
  return fmi3OK;
}

#endif
