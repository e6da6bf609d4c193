/* The Dixon-Jiang-Dawson (2000) kinematic regulator and the unicycle, for the benchmark's C loops.
 *
 * The regulator is the project's own C kernel, dixon_eval() of
 * orchestrate/controllers/dixon/c/dixon_kernel.c (a line-by-line transcription of
 * orchestrate/controllers/dixon/ (law.py, radius.py, regulator.py) that the tests hold to DixonRegulator bit for bit);
 * bench_cosim.py compiles and links that file, with -I orchestrate/controllers/dixon/c for its
 * header dixon_kernel.h. This header only adapts it to the loops: (5)-(7) transform, (13)-(16)
 * law, (17) delta_d with the delta_min floor, (38) back to (v, omega), (30) V, and the exact phase
 * advance over a step.
 * Units: x, y [m], theta, phi [rad], t, h [s], v [m/s], omega [rad/s].
 */
#ifndef WMR_BENCH_DIXON_H
#define WMR_BENCH_DIXON_H

#include <math.h>

#include "dixon_kernel.h" /* dixon_eval, its parameter vector (P_*), output slots (O_*), status bits (S_*) */

typedef struct {
  double p[P_N]; /* k, alpha1, ln alpha0^2, ln delta_min^2, x_d, y_d, theta_d, 2 alpha1, ln 2 alpha1 */
  double phase0;
} dixon_t;

#define DIXON_NSIG 9 /* v, omega, w, z1, z2, zd1, zd2, delta_d, V */

static inline void dixon_init(dixon_t* c, const double* gains /* k, alpha0, alpha1, delta_min, phase0 */,
                              const double* setpoint) {
  c->p[0] = gains[0];
  c->p[1] = gains[2];
  c->p[2] = 2.0 * log(gains[1]);
  c->p[3] = gains[3] > 0 ? 2.0 * log(gains[3]) : -INFINITY;
  c->p[4] = setpoint[0];
  c->p[5] = setpoint[1];
  c->p[6] = setpoint[2];
  c->p[7] = 2.0 * gains[2];
  c->p[8] = log(2.0 * gains[2]);
  c->phase0 = gains[4];
}

static inline int dx_eval(const dixon_t* c, double t, const double* pose, double phi, double h, double* o) {
  int st = dixon_eval(c->p, t, pose[0], pose[1], pose[2], phi, h, o);
  if (st & S_MEAS)
    for (int j = 0; j < O_N; ++j) o[j] = NAN; /* a non-finite pose: the row check stops the loop */
  return st;
}

/* DixonRegulator.signals and .advance in one kernel call: out[0..8] = v, omega, w, z1, z2, zd1,
   zd2, delta_d, V at t; returns phi(t + h) with the pose held over [t, t + h]. */
static inline double dixon_step(const dixon_t* c, double t, const double* pose, double phi, double h, double* out) {
  double o[O_N];
  int st = dx_eval(c, t, pose, phi, h, o);
  for (int j = 0; j < DIXON_NSIG; ++j) out[j] = o[j];
  return (st & S_W_ZERO) ? phi : phi + o[O_DPHI];
}

/* DixonRegulator.signals (out[0..8]) and .derivative (returned: phi' (15)-(16) [rad/s]). */
static inline double dixon_signals_rate(const dixon_t* c, double t, const double* pose, double phi, double* out) {
  double o[O_N];
  dx_eval(c, t, pose, phi, -1.0, o); /* h < 0: no step increment */
  for (int j = 0; j < DIXON_NSIG; ++j) out[j] = o[j];
  return o[O_PHIDOT];
}

/* Unicycle (1)-(4): [x', y', theta'] = [v cos theta, v sin theta, omega]. */
static inline void unicycle(const double* x, const double* u, double* dx) {
  dx[0] = u[0] * cos(x[2]);
  dx[1] = u[0] * sin(x[2]);
  dx[2] = u[1];
}

#endif
