/* ---- wmr-cosim cosim_wrap: Dormand-Prince 5(4) with error control over the FMI 3 ME functions ---- */
/* Included once by the Co-Simulation layers (cs3_layer.c, cs2_layer.c), which come after CasADi's
   patched FMI 3 wrapper in the FMU's C file.

   doStep(t0, H) advances the states from t0 to t0 + H with the inputs, parameters (and, between
   events, the modes and discrete values) held, by the explicit Runge-Kutta pair of Dormand and
   Prince (1980) -- 5th order propagated, 4th order embedded, 7 stages, the last at the new point
   (first same as last: 6 evaluations per step) -- with the step-size control of Hairer, Norsett &
   Wanner, Solving ODEs I, section II.4 (their DOPRI5: safety 0.9, ratio in [0.2, 10], PI control
   with beta = 0.04, no growth right after a rejection; the initial step of their HINIT).

   Error norm: the largest over the states of |err_i| / (atol_i + rtol max(|x_i|, |x_new_i|)), with
   atol_i = rtol |nominal_i| (the FMI convention; the project's FMUs have nominal 1), rtol the tolerance
   passed to fmi3EnterInitializationMode / fmi2SetupExperiment, else WMR_CS_TOLERANCE (the FMU's
   DefaultExperiment tolerance). A step is accepted when the norm is <= 1; a step whose estimate is
   not finite (an overflow in a trial) is rejected and shrunk fivefold.

   The step the controller proposes carries over from one doStep to the next (in wmr_cs_memory); a
   doStep whose inputs changed re-evaluates the first stage and otherwise goes on with that step (an
   input jump that excites a fast transient shows in the error estimate and shrinks it). The last
   step of a doStep is cut (or stretched by up to 1 %) to end exactly at t0 + H; being cut does not
   shrink the proposal carried over. The first stage of a doStep is the evaluation cached at its start
   when nothing was set since the last one (a model without inputs: 6 evaluations per step). At most WMR_CS_MAX_STEPS steps (accepted or rejected) per doStep:
   then fmi3Error with a logged message, as for a step below the resolution of the time, derivatives
   that are not finite at an accepted point, or an invalid tolerance. The instance is left at
   (t0 + H, x) as evaluated by the last stage, so the outputs read next need no evaluation. */
#ifndef WMR_DOPRI5_H
#define WMR_DOPRI5_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#endif
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "wmr_cs_memory.h"

#define WMR_CS_MAX_STEPS 100000L /* steps (accepted + rejected) in one doStep before giving up */
#define WMR_DP_SAFE 0.9          /* safety factor of the step-size controller */
#define WMR_DP_FACMIN 0.2        /* smallest ratio of a new step to the last one */
#define WMR_DP_FACMAX 10.0       /* largest ratio */
#define WMR_DP_BETA 0.04         /* PI control: exponent of the previous error */
#define WMR_DP_STRETCH 1.01      /* a last step up to 1 % longer than proposed lands on t0 + H */

#ifdef WMR_FMU_BUILD
static wmr_cs_memory* wmr_cs_mem(fmi3Instance instance) { return &((casadi_fmi_memory*)instance)->wmr_cs; }
#else
wmr_cs_memory* wmr_cs_mem(fmi3Instance instance); /* placeholder: the field of CasADi's instance */
#endif

/* A message to the importer's logger: errors always, the others when loggingOn. No allocation. */
__attribute__((format(printf, 4, 5)))
static void wmr_cs_log(fmi3Instance instance, fmi3Status status, const char* category, const char* format, ...) {
  const wmr_cs_memory* cs = wmr_cs_mem(instance);
  char message[512];
  va_list args;
  if (!cs->log || !cs->callback || (status < fmi3Warning && !cs->logging_on)) return;
  va_start(args, format);
  vsnprintf(message, sizeof message, format, args);
  va_end(args);
  cs->log(cs, status, category, message);
}

/* ---- instantiation and initialization ---- */

/* The state of a fresh instance: no tolerance yet, no logger. */
static void wmr_cs_clear(wmr_cs_memory* cs) {
  memset(cs, 0, sizeof *cs);
  cs->t = NAN;
}

/* Called by the layers when the importer instantiated the FMU: its logger and instance name. */
static void wmr_cs_set_logger(fmi3Instance instance, const char* name, int logging_on, wmr_cs_log_fn log,
                              void (*callback)(void), void* environment) {
  wmr_cs_memory* cs = wmr_cs_mem(instance);
  cs->log = log;
  cs->callback = callback;
  cs->environment = environment;
  cs->logging_on = logging_on;
  if (name) {
    strncpy(cs->name, name, WMR_CS_NAME_LEN - 1);
    cs->name[WMR_CS_NAME_LEN - 1] = '\0';
  }
}

/* CasADi's instantiation (renamed by cosim_wrap.py) with the integrator's state cleared. */
FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage) {
  fmi3Instance instance = wmr_casadi_InstantiateModelExchange(instanceName, instantiationToken, resourcePath,
                                                              visible, loggingOn, instanceEnvironment, logMessage);
  if (instance) wmr_cs_clear(wmr_cs_mem(instance));
  return instance;
}

/* CasADi's reset (renamed): the instance needs a new initialization (its logger stays). */
FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
  fmi3Status status = wmr_casadi_Reset(instance);
  wmr_cs_mem(instance)->initialized = 0;
  return status;
}

/* The tolerance of the run (FMI 2: fmi2SetupExperiment calls this), then CasADi's own (renamed). */
FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  wmr_cs_memory* cs = wmr_cs_mem(instance);
  double nominal[WMR_NX_ALLOC];
  fmi3Status status;
  size_t j;
  cs->initialized = 0;
  if (toleranceDefined && !(tolerance > 0.0 && isfinite(tolerance))) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "the tolerance must be a positive finite number, not %g", tolerance);
    return fmi3Error;
  }
  cs->rtol = toleranceDefined ? tolerance : WMR_CS_TOLERANCE;
  if (fmi3GetNominalsOfContinuousStates(instance, nominal, N_X) > fmi3Warning) return fmi3Error;
  for (j = 0; j < N_X; ++j)
    cs->atol[j] = cs->rtol * (nominal[j] > 0.0 && isfinite(nominal[j]) ? nominal[j] : 1.0);
  cs->h = 0.0;
  cs->facold = 1e-4;
  cs->rejected = 0;
  cs->t = startTime;
  memset(&cs->total_counts, 0, sizeof cs->total_counts);
  status = wmr_casadi_EnterInitializationMode(instance, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                              stopTime);
  cs->initialized = status <= fmi3Warning;
  return status;
}

/* ---- the integrator ---- */

/* k = f(t, x): the derivatives with the inputs, parameters and held values as set; the instance is
   left at (t, x), evaluated (its outputs and event indicators read without a new evaluation). */
static fmi3Status wmr_dp_f(fmi3Instance instance, wmr_cs_memory* cs, double t, const double* x, double* k) {
  ++cs->step_counts.evaluations;
  if (fmi3SetTime(instance, t) > fmi3Warning || fmi3SetContinuousStates(instance, x, N_X) > fmi3Warning ||
      fmi3GetContinuousStateDerivatives(instance, k, N_X) > fmi3Warning)
    return fmi3Error;
  return fmi3OK;
}

/* The error norm (see the top): a NaN anywhere gives NaN. */
static double wmr_dp_norm(const wmr_cs_memory* cs, const double* e, const double* x0, const double* x1) {
  double worst = 0.0, r;
  size_t j;
  for (j = 0; j < N_X; ++j) {
    r = fabs(e[j]) / (cs->atol[j] + cs->rtol * fmax(fabs(x0[j]), fabs(x1[j])));
    if (isnan(r)) return r;
    if (r > worst) worst = r;
  }
  return worst;
}

/* One Dormand-Prince step of size h from (t, x) with k[0] = f(t, x): the 5th-order state at t_new
   (= t + h, given so that a last step ends exactly there) into xn, the stages into k[1..6] (k[6] =
   f(t_new, xn), the next step's first stage) and the error norm of the embedded 4th-order one. */
static fmi3Status wmr_dp_step(fmi3Instance instance, wmr_cs_memory* cs, double t, double h, double t_new,
                              const double* x, double k[7][WMR_NX_ALLOC], double* xn, double* err) {
  static const double a21 = 1.0 / 5.0;
  static const double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
  static const double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
  static const double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0, a53 = 64448.0 / 6561.0,
                      a54 = -212.0 / 729.0;
  static const double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0, a63 = 46732.0 / 5247.0, a64 = 49.0 / 176.0,
                      a65 = -5103.0 / 18656.0;
  static const double b1 = 35.0 / 384.0, b3 = 500.0 / 1113.0, b4 = 125.0 / 192.0, b5 = -2187.0 / 6784.0,
                      b6 = 11.0 / 84.0;
  /* b - b_hat (5th minus 4th order weights) */
  static const double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0, e5 = -17253.0 / 339200.0,
                      e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;
  double xt[WMR_NX_ALLOC], e[WMR_NX_ALLOC];
  size_t j;
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + h * a21 * k[0][j];
  if (wmr_dp_f(instance, cs, t + 0.2 * h, xt, k[1]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + h * (a31 * k[0][j] + a32 * k[1][j]);
  if (wmr_dp_f(instance, cs, t + 0.3 * h, xt, k[2]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + h * (a41 * k[0][j] + a42 * k[1][j] + a43 * k[2][j]);
  if (wmr_dp_f(instance, cs, t + 0.8 * h, xt, k[3]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + h * (a51 * k[0][j] + a52 * k[1][j] + a53 * k[2][j] + a54 * k[3][j]);
  if (wmr_dp_f(instance, cs, t + (8.0 / 9.0) * h, xt, k[4]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j)
    xt[j] = x[j] + h * (a61 * k[0][j] + a62 * k[1][j] + a63 * k[2][j] + a64 * k[3][j] + a65 * k[4][j]);
  if (wmr_dp_f(instance, cs, t_new, xt, k[5]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j)
    xn[j] = x[j] + h * (b1 * k[0][j] + b3 * k[2][j] + b4 * k[3][j] + b5 * k[4][j] + b6 * k[5][j]);
  if (wmr_dp_f(instance, cs, t_new, xn, k[6]) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j)
    e[j] = h * (e1 * k[0][j] + e3 * k[2][j] + e4 * k[3][j] + e5 * k[4][j] + e6 * k[5][j] + e7 * k[6][j]);
  *err = wmr_dp_norm(cs, e, x, xn);
  return fmi3OK;
}

/* The initial step from (t, x) with f0 = f(t, x), at most hmax (Hairer, Norsett & Wanner's HINIT,
   with this file's norm): one evaluation. */
static fmi3Status wmr_dp_initial_step(fmi3Instance instance, wmr_cs_memory* cs, double t, double hmax,
                                      const double* x, const double* f0, double* h_out) {
  double x1[WMR_NX_ALLOC], f1[WMR_NX_ALLOC], sc, d0 = 0.0, d1 = 0.0, d2 = 0.0, h, h1;
  size_t j;
  for (j = 0; j < N_X; ++j) {
    sc = cs->atol[j] + cs->rtol * fabs(x[j]);
    d0 = fmax(d0, fabs(x[j]) / sc);
    d1 = fmax(d1, fabs(f0[j]) / sc);
  }
  h = (d0 <= 1e-10 || d1 <= 1e-10) ? 1e-6 : 0.01 * d0 / d1;
  h = fmin(h, hmax);
  for (j = 0; j < N_X; ++j) x1[j] = x[j] + h * f0[j];
  if (wmr_dp_f(instance, cs, t + h, x1, f1) != fmi3OK) return fmi3Error;
  for (j = 0; j < N_X; ++j) d2 = fmax(d2, fabs(f1[j] - f0[j]) / (cs->atol[j] + cs->rtol * fabs(x[j])));
  d2 /= h;
  d2 = fmax(d2, d1);
  h1 = d2 <= 1e-15 ? fmax(1e-6, h * 1e-3) : pow(0.01 / d2, 0.2);
  h = fmin(fmin(100.0 * h, h1), hmax);
  if (!(h > 0.0)) return fmi3Error;
  *h_out = h;
  return fmi3OK;
}

/* The step after an accepted one of size h with error norm err (PI control). */
static double wmr_dp_after_accepted(wmr_cs_memory* cs, double h, double err) {
  double fac11 = pow(err, 0.2 - 0.75 * WMR_DP_BETA);
  double fac = fac11 / pow(cs->facold, WMR_DP_BETA);
  double hnew;
  fac = fmax(1.0 / WMR_DP_FACMAX, fmin(1.0 / WMR_DP_FACMIN, fac / WMR_DP_SAFE));
  hnew = h / fac;
  if (cs->rejected) hnew = fmin(hnew, h);
  cs->facold = fmax(err, 1e-4);
  cs->rejected = 0;
  return hnew;
}

/* The step after a rejected one of size h with error norm err (> 1 or not finite). */
static double wmr_dp_after_rejected(wmr_cs_memory* cs, double h, double err) {
  cs->rejected = 1;
  if (!isfinite(err)) return WMR_DP_FACMIN * h;
  return h / fmin(1.0 / WMR_DP_FACMIN, pow(err, 0.2 - 0.75 * WMR_DP_BETA) / WMR_DP_SAFE);
}

static int wmr_dp_finite(const double* v) {
  size_t j;
  for (j = 0; j < N_X; ++j)
    if (!isfinite(v[j])) return 0;
  return 1;
}

static void wmr_cs_count(wmr_cs_memory* cs) {
  cs->total_counts.steps += cs->step_counts.steps;
  cs->total_counts.rejected += cs->step_counts.rejected;
  cs->total_counts.evaluations += cs->step_counts.evaluations;
  cs->total_counts.events += cs->step_counts.events;
}

/* One doStep's integration: the interval, the current point and what the loop carries from step to step. */
typedef struct {
  double t0, H, t_end;        /* the doStep: from t0 by H to t_end = t0 + H */
  double t;                   /* the current point */
  double h;                   /* the step the controller proposes from it */
  double tn;                  /* the next time event (INFINITY: none) */
  double x[WMR_NX_ALLOC];     /* the states at t */
  double k[7][WMR_NX_ALLOC];  /* the stages of the last step; k[0] = f(t, x), the next step's first */
} wmr_dp_run;

#ifdef WMR_EVENTS
#include "wmr_dopri5_events.h"
#endif

/* The start of a doStep: the first stage at (t0, x) with the inputs set since the last step (and, with
   events, the event iteration there). The instance is at (t0, x) -- the last doStep left it so -- and
   its cached evaluation is used unless something was set since. */
static fmi3Status wmr_cs_start(fmi3Instance instance, wmr_cs_memory* cs, wmr_dp_run* r) {
  if (fmi3GetContinuousStates(instance, r->x, N_X) > fmi3Warning) return fmi3Error;
  if (cs->t != r->t0 && fmi3SetTime(instance, r->t0) > fmi3Warning) return fmi3Error;
  cs->t = NAN; /* until the step succeeds */
  r->tn = INFINITY;
#ifdef WMR_EVENTS
  if (wmr_cs_start_events(instance, r) != fmi3OK) return fmi3Error;
#endif
  ++cs->step_counts.evaluations;
  if (fmi3GetContinuousStateDerivatives(instance, r->k[0], N_X) > fmi3Warning) return fmi3Error;
  if (!wmr_dp_finite(r->x) || !wmr_dp_finite(r->k[0])) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "the states or their derivatives are not finite at t = %.17g (inputs or parameters?)", r->t0);
    return fmi3Error;
  }
  r->t = r->t0;
  r->h = cs->h;
  if (!(r->h > 0.0) && wmr_dp_initial_step(instance, cs, r->t, r->H, r->x, r->k[0], &r->h) != fmi3OK)
    return fmi3Error;
  return fmi3OK;
}

/* The end of a doStep at t_end: the states checked, the step proposed for the next kept, the counts logged. */
static fmi3Status wmr_cs_finish(fmi3Instance instance, wmr_cs_memory* cs, const wmr_dp_run* r) {
  if (!wmr_dp_finite(r->x)) {
    wmr_cs_log(instance, fmi3Error, "logStatusError", "the states are not finite at t = %.17g", r->t_end);
    return fmi3Error;
  }
  cs->h = r->h;
  cs->t = r->t_end;
  wmr_cs_count(cs);
  wmr_cs_log(instance, fmi3OK, "logStatusInfo",
             "doStep from t = %.17g by %g s: %ld steps, %ld rejected, %ld evaluations, %ld events, next step %g s "
             "(since initialization: %ld steps, %ld rejected, %ld evaluations, %ld events; tolerance %g)",
             r->t0, r->H, cs->step_counts.steps, cs->step_counts.rejected, cs->step_counts.evaluations,
             cs->step_counts.events, cs->h, cs->total_counts.steps, cs->total_counts.rejected,
             cs->total_counts.evaluations, cs->total_counts.events, cs->rtol);
  return fmi3OK;
}

/* fmi3Error, logged, after WMR_CS_MAX_STEPS attempts, or when a step hh from r->t that is not the last of
   the doStep is below the resolution of the time. */
static fmi3Status wmr_cs_check_step(fmi3Instance instance, const wmr_cs_memory* cs, const wmr_dp_run* r,
                                    double hh, int last, long attempts) {
  if (attempts > WMR_CS_MAX_STEPS) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "more than %ld steps in doStep from t = %.17g by %g s (at t = %.17g, step %g s, tolerance %g): "
               "the states change too fast for this communication step (a stiff or diverging model, or "
               "inputs too large?); take shorter communication steps or a looser tolerance",
               WMR_CS_MAX_STEPS, r->t0, r->H, r->t, r->h, cs->rtol);
    return fmi3Error;
  }
  if (!last && !(hh > 10.0 * DBL_EPSILON * fmax(fabs(r->t), fabs(r->t_end)))) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "the step fell to %g s at t = %.17g, below the resolution of the time (tolerance %g)", hh, r->t,
               cs->rtol);
    return fmi3Error;
  }
  return fmi3OK;
}

/* Advance the states from t0 to t0 + H, inputs held; leaves the model at (t0 + H, x). */
static fmi3Status wmr_cs_advance(fmi3Instance instance, double t0, double H) {
  wmr_cs_memory* cs = wmr_cs_mem(instance);
  wmr_dp_run r;
  double xn[WMR_NX_ALLOC], t_new, hh, hnew, err;
  long attempts = 0;
  int last;
  size_t j;
#ifdef WMR_EVENTS
  int at_tev, handled;
#endif
  memset(&cs->step_counts, 0, sizeof cs->step_counts);
  if (!cs->initialized) {
    wmr_cs_log(instance, fmi3Error, "logStatusError", "doStep before the instance was initialized");
    return fmi3Error;
  }
  if (!(H >= 0.0) || !isfinite(H) || !isfinite(t0)) {
    wmr_cs_log(instance, fmi3Error, "logStatusError",
               "doStep needs a finite time and a finite step >= 0, not t = %g, step %g", t0, H);
    return fmi3Error;
  }
  r.t0 = t0;
  r.H = H;
  r.t_end = t0 + H;
  if (H == 0.0 || r.t_end == t0) {
    cs->t = t0;
    return fmi3SetTime(instance, t0);
  }
  if (wmr_cs_start(instance, cs, &r) != fmi3OK) return fmi3Error;
  while (r.t < r.t_end) {
    last = r.t + WMR_DP_STRETCH * r.h >= r.t_end;
    hh = last ? r.t_end - r.t : r.h;
    t_new = last ? r.t_end : r.t + hh;
#ifdef WMR_EVENTS
    at_tev = wmr_cs_time_event_ahead(&r, &hh, &t_new, &last);
#endif
    if (wmr_cs_check_step(instance, cs, &r, hh, last, ++attempts) != fmi3OK) return fmi3Error;
    if (wmr_dp_step(instance, cs, r.t, hh, t_new, r.x, r.k, xn, &err) != fmi3OK) return fmi3Error;
    if (!(err <= 1.0)) {
      r.h = wmr_dp_after_rejected(cs, hh, err);
      ++cs->step_counts.rejected;
      continue;
    }
    ++cs->step_counts.steps;
    hnew = wmr_dp_after_accepted(cs, hh, err);
#ifdef WMR_EVENTS
    if (wmr_cs_step_events(instance, cs, &r, xn, hh, t_new, hnew, at_tev, &handled) != fmi3OK)
      return fmi3Error;
    if (handled) continue;
#endif
    r.t = t_new;
    for (j = 0; j < N_X; ++j) {
      r.x[j] = xn[j];
      r.k[0][j] = r.k[6][j];
    }
    r.h = last ? fmax(hnew, r.h) : hnew;
  }
  return wmr_cs_finish(instance, cs, &r);
}

#endif
