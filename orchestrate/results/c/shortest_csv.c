/* result.csv rows as Python writes them, at C speed.
 *
 * format_rows(data) -> bytes: every row of a C-contiguous 2-D float64 array as one CSV line,
 * each value exactly as Python's repr(float) writes it, comma-separated, "\r\n" after each row
 * (what csv.writer writes for [repr(float(v)) for v in row]).
 *
 * repr(float) prints the shortest decimal digit string that reads back to the same double, the
 * one nearest to it (David Gay's dtoa, mode 0). The digits here come from Ryu (Ulf Adams, "Ryu:
 * fast float-to-string conversion", PLDI 2018), which finds the same string: the shortest in the
 * rounding interval (bounds included when the mantissa is even, as round-half-even reading
 * accepts them), the nearest of those. The layout follows CPython's format_float_short for
 * repr: positional when the decimal point position decpt satisfies -4 < decpt <= 16 ("0.001",
 * "123.0"), else d.ddde[+-]XX with at least two exponent digits ("1e-05", "1.5e+16");
 * "0.0"/"-0.0", "nan", "inf"/"-inf". tests/results/test_csvfile.py checks it byte for byte
 * against repr on millions of values (random bit patterns, every binade, boundary cases).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "ryu_tables.h"

#define MANTISSA_BITS 52
#define EXPONENT_BITS 11
#define BIAS 1023
#define POW5_INV_BITCOUNT 125
#define POW5_BITCOUNT 125

typedef __uint128_t u128;

static const char DIGIT_PAIRS[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

static inline uint32_t pow5bits(int32_t e) { return (uint32_t)(((e * 1217359) >> 19) + 1); }
static inline uint32_t log10_pow2(int32_t e) { return (uint32_t)((e * 78913) >> 18); }
static inline uint32_t log10_pow5(int32_t e) { return (uint32_t)((e * 732923) >> 20); }

static inline uint32_t pow5_factor(uint64_t v)
{
    uint32_t n = 0;
    for (;;) {
        uint64_t q = v / 5;
        if (v - 5 * q != 0) return n;
        v = q;
        n++;
    }
}

static inline bool multiple_of_pow5(uint64_t v, uint32_t p) { return pow5_factor(v) >= p; }
static inline bool multiple_of_pow2(uint64_t v, uint32_t p) { return (v & ((1ull << p) - 1)) == 0; }

static inline uint64_t mul_shift(uint64_t m, const uint64_t *mul, int32_t j)
{
    u128 b0 = (u128)m * mul[0];
    u128 b2 = (u128)m * mul[1];
    return (uint64_t)(((b0 >> 64) + b2) >> (j - 64));
}

/* shortest decimal of the finite, nonzero double with these bits: *digits * 10^*exp10 */
static void shortest(uint64_t mant, uint32_t bexp, uint64_t *digits, int32_t *exp10)
{
    int32_t e2;
    uint64_t m2;
    if (bexp == 0) {
        e2 = 1 - BIAS - MANTISSA_BITS - 2;
        m2 = mant;
    } else {
        e2 = (int32_t)bexp - BIAS - MANTISSA_BITS - 2;
        m2 = (1ull << MANTISSA_BITS) | mant;
    }
    const bool accept = (m2 & 1) == 0;
    const uint64_t mv = 4 * m2;
    const uint32_t mm_shift = mant != 0 || bexp <= 1;
    uint64_t vr, vp, vm;
    int32_t e10;
    bool vm_tz = false, vr_tz = false;
    if (e2 >= 0) {
        const uint32_t q = log10_pow2(e2) - (e2 > 3);
        e10 = (int32_t)q;
        const int32_t k = POW5_INV_BITCOUNT + (int32_t)pow5bits((int32_t)q) - 1;
        const int32_t i = -e2 + (int32_t)q + k;
        vr = mul_shift(4 * m2, RYU_POW5_INV_SPLIT[q], i);
        vp = mul_shift(4 * m2 + 2, RYU_POW5_INV_SPLIT[q], i);
        vm = mul_shift(4 * m2 - 1 - mm_shift, RYU_POW5_INV_SPLIT[q], i);
        if (q <= 21) {
            if (mv % 5 == 0) vr_tz = multiple_of_pow5(mv, q);
            else if (accept) vm_tz = multiple_of_pow5(mv - 1 - mm_shift, q);
            else vp -= multiple_of_pow5(mv + 2, q);
        }
    } else {
        const uint32_t q = log10_pow5(-e2) - (-e2 > 1);
        e10 = (int32_t)q + e2;
        const int32_t i = -e2 - (int32_t)q;
        const int32_t k = (int32_t)pow5bits(i) - POW5_BITCOUNT;
        const int32_t j = (int32_t)q - k;
        vr = mul_shift(4 * m2, RYU_POW5_SPLIT[i], j);
        vp = mul_shift(4 * m2 + 2, RYU_POW5_SPLIT[i], j);
        vm = mul_shift(4 * m2 - 1 - mm_shift, RYU_POW5_SPLIT[i], j);
        if (q <= 1) {
            vr_tz = true;
            if (accept) vm_tz = mm_shift == 1;
            else --vp;
        } else if (q < 63) {
            vr_tz = multiple_of_pow2(mv, q);
        }
    }
    int32_t removed = 0;
    uint8_t last = 0;
    uint64_t out;
    if (vm_tz || vr_tz) {
        for (;;) {
            uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10) break;
            uint32_t vm_mod = (uint32_t)(vm - 10 * vm10);
            uint64_t vr10 = vr / 10;
            uint32_t vr_mod = (uint32_t)(vr - 10 * vr10);
            vm_tz &= vm_mod == 0;
            vr_tz &= last == 0;
            last = (uint8_t)vr_mod;
            vr = vr10; vp = vp10; vm = vm10;
            ++removed;
        }
        if (vm_tz) {
            for (;;) {
                uint64_t vm10 = vm / 10;
                uint32_t vm_mod = (uint32_t)(vm - 10 * vm10);
                if (vm_mod != 0) break;
                uint64_t vp10 = vp / 10, vr10 = vr / 10;
                uint32_t vr_mod = (uint32_t)(vr - 10 * vr10);
                vr_tz &= last == 0;
                last = (uint8_t)vr_mod;
                vr = vr10; vp = vp10; vm = vm10;
                ++removed;
            }
        }
        if (vr_tz && last == 5 && vr % 2 == 0) last = 4;   /* exactly halfway: round to even */
        out = vr + ((vr == vm && (!accept || !vm_tz)) || last >= 5);
    } else {
        bool up = false;
        uint64_t vp100 = vp / 100, vm100 = vm / 100;
        if (vp100 > vm100) {
            uint64_t vr100 = vr / 100;
            uint32_t vr_mod = (uint32_t)(vr - 100 * vr100);
            up = vr_mod >= 50;
            vr = vr100; vp = vp100; vm = vm100;
            removed += 2;
        }
        for (;;) {
            uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10) break;
            uint64_t vr10 = vr / 10;
            uint32_t vr_mod = (uint32_t)(vr - 10 * vr10);
            up = vr_mod >= 5;
            vr = vr10; vp = vp10; vm = vm10;
            ++removed;
        }
        out = vr + (vr == vm || up);
    }
    *digits = out;
    *exp10 = e10 + removed;
}

/* repr(float(v)) into p (at most 25 bytes); returns the end */
static char *put_repr(char *p, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    const bool neg = bits >> 63;
    const uint64_t mant = bits & ((1ull << MANTISSA_BITS) - 1);
    const uint32_t bexp = (uint32_t)((bits >> MANTISSA_BITS) & ((1u << EXPONENT_BITS) - 1));
    if (bexp == (1u << EXPONENT_BITS) - 1) {
        if (mant) { memcpy(p, "nan", 3); return p + 3; }
        if (neg) *p++ = '-';
        memcpy(p, "inf", 3);
        return p + 3;
    }
    if (neg) *p++ = '-';
    if (bexp == 0 && mant == 0) { memcpy(p, "0.0", 3); return p + 3; }
    uint64_t d;
    int32_t e;
    shortest(mant, bexp, &d, &e);
    char buf[20];
    int n = 0;
    while (d >= 100) {                  /* two digits per division */
        const uint32_t c = (uint32_t)(d % 100);
        d /= 100;
        buf[18 - n] = DIGIT_PAIRS[2 * c];
        buf[19 - n] = DIGIT_PAIRS[2 * c + 1];
        n += 2;
    }
    if (d >= 10) { buf[18 - n] = DIGIT_PAIRS[2 * d]; buf[19 - n] = DIGIT_PAIRS[2 * d + 1]; n += 2; }
    else if (d) { buf[19 - n] = (char)('0' + d); n++; }
    const char *dig = buf + 20 - n;
    const int decpt = e + n;
    if (decpt > -4 && decpt <= 16) {
        if (decpt <= 0) {
            *p++ = '0'; *p++ = '.';
            for (int i = 0; i < -decpt; i++) *p++ = '0';
            for (int i = 0; i < n; i++) *p++ = dig[i];
        } else if (decpt >= n) {
            for (int i = 0; i < n; i++) *p++ = dig[i];
            for (int i = 0; i < decpt - n; i++) *p++ = '0';
            *p++ = '.'; *p++ = '0';
        } else {
            for (int i = 0; i < decpt; i++) *p++ = dig[i];
            *p++ = '.';
            for (int i = decpt; i < n; i++) *p++ = dig[i];
        }
        return p;
    }
    *p++ = dig[0];
    if (n > 1) {
        *p++ = '.';
        for (int i = 1; i < n; i++) *p++ = dig[i];
    }
    int x = decpt - 1;
    *p++ = 'e';
    *p++ = x < 0 ? '-' : '+';
    if (x < 0) x = -x;
    if (x >= 100) { *p++ = (char)('0' + x / 100); x %= 100; *p++ = (char)('0' + x / 10); *p++ = (char)('0' + x % 10); }
    else { *p++ = (char)('0' + x / 10); *p++ = (char)('0' + x % 10); }
    return p;
}

static PyObject *format_rows(PyObject *self, PyObject *arg)
{
    (void)self;
    Py_buffer v;
    if (PyObject_GetBuffer(arg, &v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (v.ndim != 2 || v.itemsize != 8 || strcmp(v.format, "d") != 0) {
        PyBuffer_Release(&v);
        PyErr_SetString(PyExc_ValueError, "format_rows: a C-contiguous 2-D float64 array is needed");
        return NULL;
    }
    const Py_ssize_t rows = v.shape[0], cols = v.shape[1];
    const double *x = (const double *)v.buf;
    /* 25 bytes per value ("-1.2345678901234567e-308" is 24) plus a separator, 2 per line end */
    PyObject *out = PyBytes_FromStringAndSize(NULL, rows * (cols * 26 + 2));
    if (out == NULL) { PyBuffer_Release(&v); return NULL; }
    char *start = PyBytes_AS_STRING(out), *p = start;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < rows; i++) {
        for (Py_ssize_t j = 0; j < cols; j++) {
            if (j) *p++ = ',';
            p = put_repr(p, x[i * cols + j]);
        }
        *p++ = '\r'; *p++ = '\n';
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&v);
    if (_PyBytes_Resize(&out, p - start) < 0) return NULL;
    return out;
}

static PyMethodDef methods[] = {
    {"format_rows", format_rows, METH_O, "CSV lines of a 2-D float64 array, values as repr(float)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_wmr_shortest_csv", NULL, -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__wmr_shortest_csv(void) { return PyModule_Create(&module); }
