/* ---- wmr-cosim cosim_wrap: fixed-step RK4 over the FMI 3 ME functions above ---- */
/* Included once by the Co-Simulation layers (cs3_layer.c, cs2_layer.c), which come after CasADi's
   patched FMI 3 wrapper in the FMU's C file. */
#ifndef WMR_RK4_H
#define WMR_RK4_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#endif
#include <math.h>
#define WMR_NX_ALLOC (N_X > 0 ? N_X : 1)

/* Number of RK4 sub-steps for a communication step H (see rk4_substeps in orchestrate/compiler/cosim_wrap.py). */
static long wmr_cs_substeps(double H, double h) {
  double ratio = H / h;
  double nearest = (double)(long)(ratio + 0.5);
  if (nearest >= 1.0 && fabs(ratio - nearest) <= 1e-9 * ratio) return (long)nearest;
  nearest = ceil(ratio);
  return nearest < 1.0 ? 1 : (long)nearest;
}

#define WMR_EVAL(TT, XX, KK) \
  if (fmi3SetTime(inst, (TT)) > fmi3Warning || \
      fmi3SetContinuousStates(inst, (XX), N_X) > fmi3Warning || \
      fmi3GetContinuousStateDerivatives(inst, (KK), N_X) > fmi3Warning) return fmi3Error

/* One classical RK4 step of size h from (t, x) to out (out may be x); inputs and discrete values held. */
static fmi3Status wmr_rk4_step(fmi3Instance inst, double t, double h, const double* x, double* out) {
  double xt[WMR_NX_ALLOC], k1[WMR_NX_ALLOC], k2[WMR_NX_ALLOC], k3[WMR_NX_ALLOC], k4[WMR_NX_ALLOC];
  size_t j;
  WMR_EVAL(t, x, k1);
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + 0.5 * h * k1[j];
  WMR_EVAL(t + 0.5 * h, xt, k2);
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + 0.5 * h * k2[j];
  WMR_EVAL(t + 0.5 * h, xt, k3);
  for (j = 0; j < N_X; ++j) xt[j] = x[j] + h * k3[j];
  WMR_EVAL(t + h, xt, k4);
  for (j = 0; j < N_X; ++j) out[j] = x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
  for (j = 0; j < N_X; ++j) if (!isfinite(out[j])) return fmi3Error;
  return fmi3OK;
}

#ifdef WMR_EVENTS
#include "wmr_rk4_events.h"
#endif

/* Advance the states from t0 to t0 + H, inputs held; leaves the model at (t0 + H, x). */
static fmi3Status wmr_cs_advance(fmi3Instance inst, double t0, double H) {
  double x[WMR_NX_ALLOC];
  double hs;
  long n, i;
  if (!(H >= 0.0) || !isfinite(H) || !isfinite(t0)) return fmi3Error;
  if (H == 0.0) return fmi3SetTime(inst, t0);
  n = wmr_cs_substeps(H, WMR_CS_STEP);
  hs = H / (double)n;
  if (fmi3GetContinuousStates(inst, x, N_X) > fmi3Warning) return fmi3Error;
#ifdef WMR_EVENTS
  (void)i;
  (void)hs;
  if (wmr_cs_advance_events(inst, t0, H, n, x) != fmi3OK) return fmi3Error;
#else
  for (i = 0; i < n; ++i)
    if (wmr_rk4_step(inst, t0 + (double)i * hs, hs, x, x) != fmi3OK) return fmi3Error;
#endif
  if (fmi3SetTime(inst, t0 + H) > fmi3Warning) return fmi3Error;
  if (fmi3SetContinuousStates(inst, x, N_X) > fmi3Warning) return fmi3Error;
  return fmi3OK;
}

#endif
