/* Dixon-Jiang-Dawson regulator kernel for wmr-cosim (buffer layout in dixon_kernel.h).
   A transcription of orchestrate/controllers/dixon/ (law.py, radius.py, regulator.py); keep the order of operations
   (compiled with -ffp-contract=off -fno-fast-math: no fused multiply-add changes a rounding). */
#include <math.h>

#include "dixon_kernel.h"

static double logaddexp_(double a, double b)
{
    if (a < b) { double tmp = a; a = b; b = tmp; }
    if (b == -INFINITY) return a;
    return a + log1p(exp(b - a));
}

static double ln_expm1_(double x)   /* ln(exp(x) - 1), x >= 0 */
{
    if (x > 20.0) return x + log1p(-exp(-x));
    if (x > 0.0) return log(expm1(x));
    return -INFINITY;
}

static double ln_log1p_ratio_(double lq)   /* ln(ln(1 + q)/q), lq = ln q */
{
    if (lq < -20.0) {
        double q = exp(lq);
        return q * (-0.5 + q * (5.0 / 24.0));
    }
    double l1p = lq > 0.0 ? lq + log1p(exp(-lq)) : log1p(exp(lq));
    return log(l1p) - lq;
}

/* step_terms (radius.py): *d_ln = ln(dd(t+h)^2/dd(t)^2), returns ln int_t^{t+h} ds/dd^2 */
static double step_terms_(double ln_dd2, double h, const double *p, double *d_ln)
{
    double two_a1 = p[P_TWOA1], ln_m = p[P_LNM];
    double x = two_a1 * h;
    double lx = ln_expm1_(x);
    if (lx == -INFINITY) { *d_ln = 0.0; return -INFINITY; }
    double lq = ln_m - ln_dd2 + lx;
    if (lq == -INFINITY) { *d_ln = -x; return lx - p[P_LNTWOA1] - ln_dd2; }
    double l1p = lq > 0.0 ? lq + log1p(exp(-lq)) : log1p(exp(lq));
    double ln_int;
    if (lq > 0.0) ln_int = log(l1p) - p[P_LNTWOA1] - ln_m;
    else ln_int = lx - p[P_LNTWOA1] - ln_dd2 + ln_log1p_ratio_(lq);
    *d_ln = l1p - x;
    return ln_int;
}

/* Python's math.exp raises OverflowError on a finite argument whose exp is not finite */
static double exp_chk_(double a, int *status, int flag)
{
    double r = exp(a);
    if (isinf(r) && isfinite(a)) *status |= flag;
    return r;
}

/* see dixon_kernel.h */
int dixon_eval(const double *p, double t, double xm, double ym, double th, double phi, double h, double *o)
{
    int status = 0;
    if (!(isfinite(xm) && isfinite(ym) && isfinite(th))) return S_MEAS;
    double k = p[P_K];
    double ex = xm - p[P_XD], ey = ym - p[P_YD];
    double et = th - p[P_THD];
    double c = cos(th), s = sin(th);
    double z2 = ex * c + ey * s;
    double lat = ex * s - ey * c;
    double w = 2.0 * lat - et * z2;
    double ln_a = p[P_LNA0SQ] - 2.0 * p[P_A1] * t;
    double ln_dd2 = logaddexp_(ln_a, p[P_LNM]);
    double dd = exp(0.5 * ln_dd2);
    double rho = -p[P_A1] * exp(ln_a - ln_dd2);
    double zd1 = dd * cos(phi), zd2 = dd * sin(phi);
    /* law_gains (14), (16): g = k w / dd^2, Omega_1 = k + rho + g w (math.exp raises on overflow) */
    double g = k * w * exp_chk_(-ln_dd2, &status, S_OVF_INV);
    double om1 = k + rho + g * w;
    /* law_inputs (13)-(14): u = g J z_d + Omega_1 z_d - k z */
    double u1 = -g * zd2 + om1 * zd1 - k * et;
    double u2 = g * zd1 + om1 * zd2 - k * z2;
    o[0] = u2 + u1 * lat;
    o[1] = u1;
    o[2] = w;
    o[3] = et;
    o[4] = z2;
    o[5] = zd1;
    o[6] = zd2;
    o[7] = dd;
    double zt1 = zd1 - et, zt2 = zd2 - z2;
    o[8] = 0.5 * (w * w + zt1 * zt1 + zt2 * zt2);
    /* derivative(), phase_rate (15): phi' = g + w Omega_1 */
    o[O_PHIDOT] = g + w * om1;
    /* advance(): Delta phi with the pose held */
    if (!(h >= 0.0)) { o[O_DPHI] = NAN; return status | S_NO_STEP; }
    if (w == 0.0) { o[O_DPHI] = 0.0; return status | S_W_ZERO; }
    double d_ln;
    double ln_int = step_terms_(ln_dd2, h, p, &d_ln);
    o[O_DPHI] = w * (k * h + 0.5 * d_ln) + k * w * (1.0 + w * w) * exp_chk_(ln_int, &status, S_OVF_STEP);
    return status;
}

/* dixon_eval with everything in one buffer (see dixon_kernel.h) */
int dixon_eval_buf(double *b)
{
    return dixon_eval(b, b[P_N], b[P_N + 1], b[P_N + 2], b[P_N + 3], b[P_N + 4], b[P_N + 5], b + P_N + 6);
}
