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
 * The frame enforces the rule the adapter must respect: Integer and Boolean inputs (discrete) may be
 * set only in initialization or event mode, not in continuous-time mode (an error status). */
#ifndef ME_FRAME_H
#define ME_FRAME_H

#include <stdlib.h>
#include <string.h>
#ifdef FMI3
#include "fmi3Functions.h"
#else
#include "fmi2Functions.h"
#endif

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_EVENT, MODE_CONTINUOUS, MODE_TERMINATED } Mode;

typedef struct {
    double time;
    double r[NR > 0 ? NR : 1];
    int i[NI > 0 ? NI : 1];
    int b[NB > 0 ? NB : 1];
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
