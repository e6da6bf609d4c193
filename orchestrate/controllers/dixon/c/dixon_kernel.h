/* Dixon-Jiang-Dawson regulator kernel for wmr-cosim: the layout of dixon_eval's buffers.
 *
 * dixon_kernel.c is a transcription of orchestrate/controllers/dixon/ (law.py, radius.py, regulator.py; tests hold it to
 * DixonRegulator bit for bit). Its users: dixon_extension.c (the CPython module of
 * orchestrate/controllers/dixon/compiled.py), orchestrate/cosim/c/native_loop.c and the benchmarks'
 * C loops (benchmarks/c/dixon.h).
 */
#ifndef WMR_DIXON_KERNEL_H
#define WMR_DIXON_KERNEL_H

/* p[]: k, alpha1, ln alpha0^2, ln delta_min^2, x_d, y_d, theta_d, 2 alpha1, ln 2 alpha1 */
enum { P_K, P_A1, P_LNA0SQ, P_LNM, P_XD, P_YD, P_THD, P_TWOA1, P_LNTWOA1, P_N };
/* o[]: 0..8 the signals (v, omega, w, z1, z2, zd1, zd2, delta_d, V), then phi' and Delta phi */
enum { O_PHIDOT = 9, O_DPHI = 10, O_N = 16 };
/* the status bits dixon_eval returns: S_OVF_INV, 1/delta_d^2 overflows (signals and phi', where the
   Python law's math.exp raises OverflowError); S_OVF_STEP, the phase increment's integral overflows
   (bit 2 is no longer used: the one scaling of (14)-(16) divides by nothing) */
enum { S_MEAS = 1, S_OVF_INV = 4, S_OVF_STEP = 8, S_NO_STEP = 16, S_W_ZERO = 32 };

/* o[0..8] = signals (v, omega, w, z1, z2, zd1, zd2, delta_d, V), o[9] = phi', o[10] = Delta phi over
   [t, t+h] (only when h >= 0). Returns a bit set of S_* flags. */
int dixon_eval(const double *p, double t, double xm, double ym, double th, double phi, double h, double *o);

/* the same with everything in one buffer: b = [params (9) | t, x, y, theta, phi, h | outputs (16)] (one
   pointer argument is the cheapest ctypes call) */
int dixon_eval_buf(double *b);

#endif
