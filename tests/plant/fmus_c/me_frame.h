/* A small Model Exchange frame for the adapter's test FMUs (written for the tests, not generated),
 * FMI 2.0 (fmi2_me_frame.c) or, compiled with -DFMI3, FMI 3.0 (fmi3_me_frame.c). A model file
 * defines the sizes, the start values and four functions, then includes this file:
 *
 *   #define NR 6   number of Real variables   (index 0 .. NR-1 in m->r)
 *   #define NI 1   number of Integer/Enumeration variables (index 0 .. NI-1 in m->i)
 *   #define NB 1   number of Boolean variables (index 0 .. NB-1 in m->b)
 *
 * FMI 2 value references are the indices (unique per type); FMI 3 ones are unique across types:
 * Reals (Float64, or Float32 read from the same double) k, Integers (Int32, enumerations as Int64)
 * 100 + k, Booleans 200 + k.
 *   #define NX 2   continuous states: m->r[STATE_VR[k]], derivative m->r[DER_VR[k]]
 *   #define NZ 1   event indicators
 *   static void model_start(Model *m);                      start values
 *   static int  model_compute(Model *m);                    derivatives and outputs from time, states,
 *                                                           inputs; 0 = ok, else fmi2Error
 *   static void model_indicators(Model *m, double *z);
 *   static void model_event(Model *m, Event *e);            one event-iteration step (the model's
 *                                                           discrete equations at an event)
 * and optionally
 *   #define MODEL_NOMINALS  with  static const double STATE_NOMINAL[NX]   nominal values of the states
 *                                                           (default 1; fmpy's CVode scales atol by them)
 *   #define MODEL_STEP_EVENT f  with  static int f(Model *m)   a step event (completedIntegratorStep)
 *
 * Optional, before including this file:
 *   #define NS 2     String variables: m->s[k] (at most FRAME_STRLEN - 1 characters), FMI 3 value
 *                    reference 300 + k, FMI 2 String value reference k
 *   #define NBIN 1   Binary variables (FMI 3 only): m->bin[k], m->bin_len[k] bytes (at most
 *                    FRAME_BINLEN), value reference 400 + k
 *   #define NRA 3    FMI 3 array variables of type Float64/Float32, listed in
 *                    static const Span REAL_ARRAYS[NRA] = {{vr, first, size}, ...};
 *                    value reference vr reads and writes m->r[first .. first + size) (row-major, the
 *                    order FMI 3.0 serializes arrays in); array value references must not be below NR.
 *
 *   #define NRD 1    Real/Float64 variables of variability discrete, listed in
 *                    static const unsigned DISCRETE_REAL_VR[NRD] = {vr, ...};
 *
 * The frame enforces the rule the adapter must respect: Integer, Boolean, String and Binary inputs
 * and the DISCRETE_REAL_VR (discrete) may be set only in initialization or event mode, not in
 * continuous-time mode (an error status). */
#ifndef ME_FRAME_H
#define ME_FRAME_H

#include <stdlib.h>
#include <string.h>
#ifdef FMI3
#include "fmi3Functions.h"
#else
#include "fmi2Functions.h"
#endif

#ifndef NS
#define NS 0
#endif
#ifndef NBIN
#define NBIN 0
#endif
#define FRAME_STRLEN 64
#define FRAME_BINLEN 32

/* An FMI 3 array variable: value reference, index of its first element in m->r, number of elements. */
typedef struct {
    unsigned vr;
    unsigned first;
    unsigned size;
} Span;

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_EVENT, MODE_CONTINUOUS, MODE_TERMINATED } Mode;

typedef struct {
    double time;
    double r[NR > 0 ? NR : 1];
    int i[NI > 0 ? NI : 1];
    int b[NB > 0 ? NB : 1];
    char s[NS > 0 ? NS : 1][FRAME_STRLEN];
    unsigned char bin[NBIN > 0 ? NBIN : 1][FRAME_BINLEN];
    size_t bin_len[NBIN > 0 ? NBIN : 1];
    Mode mode;
    int next_time_defined;
    double next_time;
    const void *cb;
} Model;

typedef struct {
    int new_discrete_states_needed;
    int terminate;
    int states_changed;
} Event;

#endif
