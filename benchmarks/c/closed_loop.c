/* Pure C closed loops of the unicycle and the Dixon regulator: the physical limit (line (e)).
 *
 * cl_sampled    : what orchestrate.master.simulate(mode="sampled", integrator="rk4") does on
 *                 the kinematic ME plant: at t_i = i h record the row (time, pose, 9 controller
 *                 signals), hold (v, omega) over [t_i, t_i + h), one classical RK4 step of the
 *                 unicycle, advance the phase exactly (DixonRegulator.advance).
 * cl_continuous : the continuous closed loop (controller inside the right-hand side, phase a
 *                 state) with one RK4 step of h per row: what the Modelica closed-loop FMU
 *                 KinematicClosedLoop computes (the reference of (f); the CS FMU's own
 *                 error-controlled integrator agrees with it to its tolerance).
 *
 * Both fill data[(n + 1) * 13] (columns as the master's result) and return the best of
 * `reps` runs in microseconds per step (timed with CLOCK_MONOTONIC), or -1 on a non-finite row.
 */
#include <time.h>

#include "dixon.h"

#define NCOL 13

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int row_finite(const double* row) {
  int j;
  for (j = 0; j < NCOL; ++j)
    if (!isfinite(row[j])) return 0;
  return 1;
}

static int run_sampled(const dixon_t* c, const double* pose0, double h, long n, double* data) {
  double x[3] = {pose0[0], pose0[1], pose0[2]}, xt[3], k1[3], k2[3], k3[3], k4[3], u[2];
  double phi = c->phase0, phi_next, t, *row;
  long i;
  int j;
  for (i = 0;; ++i) {
    t = (double)i * h;
    row = data + i * NCOL;
    row[0] = t;
    row[1] = x[0]; row[2] = x[1]; row[3] = x[2]; /* outputs = states for this plant */
    phi_next = dixon_step(c, t, x, phi, h, row + 4); /* the advance with the pose of t held */
    if (!row_finite(row)) return -1;
    u[0] = row[4];
    u[1] = row[5];
    if (i == n) return 0;
    /* the master's numpy RK4: xt = k (h/2) + x, ..., x + ((k1 + 2 (k2 + k3)) + k4) (h/6) */
    unicycle(x, u, k1);
    for (j = 0; j < 3; ++j) xt[j] = k1[j] * (0.5 * h) + x[j];
    unicycle(xt, u, k2);
    for (j = 0; j < 3; ++j) xt[j] = k2[j] * (0.5 * h) + x[j];
    unicycle(xt, u, k3);
    for (j = 0; j < 3; ++j) xt[j] = k3[j] * h + x[j];
    unicycle(xt, u, k4);
    for (j = 0; j < 3; ++j) x[j] = x[j] + (k1[j] + (k2[j] + k3[j]) * 2.0 + k4[j]) * (h / 6.0);
    phi = phi_next;
    for (j = 0; j < 3; ++j)
      if (!isfinite(x[j])) return -1;
  }
}

static void cl_rhs(const dixon_t* c, double t, const double* s, double* ds) {
  double sig[DIXON_NSIG];
  ds[3] = dixon_signals_rate(c, t, s, s[3], sig);
  unicycle(s, sig, ds);
}

static int run_continuous(const dixon_t* c, const double* pose0, double h, long n, double* data) {
  double s[4] = {pose0[0], pose0[1], pose0[2], c->phase0}, st[4], k1[4], k2[4], k3[4], k4[4], t, *row;
  long i;
  int j;
  for (i = 0;; ++i) {
    t = (double)i * h;
    row = data + i * NCOL;
    row[0] = t;
    row[1] = s[0]; row[2] = s[1]; row[3] = s[2];
    dixon_signals_rate(c, t, s, s[3], row + 4);
    if (!row_finite(row)) return -1;
    if (i == n) return 0;
    /* classical RK4 (the CS FMUs integrated this way before their error-controlled integrator) */
    cl_rhs(c, t, s, k1);
    for (j = 0; j < 4; ++j) st[j] = s[j] + 0.5 * h * k1[j];
    cl_rhs(c, t + 0.5 * h, st, k2);
    for (j = 0; j < 4; ++j) st[j] = s[j] + 0.5 * h * k2[j];
    cl_rhs(c, t + 0.5 * h, st, k3);
    for (j = 0; j < 4; ++j) st[j] = s[j] + h * k3[j];
    cl_rhs(c, t + h, st, k4);
    for (j = 0; j < 4; ++j) s[j] = s[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
  }
}

typedef int (*loop_fn)(const dixon_t*, const double*, double, long, double*);

static double best_of(loop_fn fn, const double* gains, const double* setpoint, const double* pose0, double h,
                      long n, int reps, double* data) {
  dixon_t c;
  double best = 1e300, t0, us;
  int r;
  dixon_init(&c, gains, setpoint);
  for (r = 0; r < reps; ++r) {
    t0 = now_us();
    if (fn(&c, pose0, h, n, data) != 0) return -1.0;
    us = (now_us() - t0) / (double)n;
    if (us < best) best = us;
  }
  return best;
}

double cl_sampled(const double* gains, const double* setpoint, const double* pose0, double h, long n, int reps,
                  double* data) {
  return best_of(run_sampled, gains, setpoint, pose0, h, n, reps, data);
}

double cl_continuous(const double* gains, const double* setpoint, const double* pose0, double h, long n,
                     int reps, double* data) {
  return best_of(run_continuous, gains, setpoint, pose0, h, n, reps, data);
}
