/* A small FMI 2.0 Model Exchange frame for the adapter's test FMUs (written for the tests, not
 * generated). A model file defines the sizes, the start values and four functions, then includes
 * this file:
 *
 *   #define NR 6   number of Real variables   (value references 0 .. NR-1, stored in m->r)
 *   #define NI 1   number of Integer/Enumeration variables (value references 0 .. NI-1, in m->i)
 *   #define NB 1   number of Boolean variables (value references 0 .. NB-1, in m->b)
 *   #define NX 2   continuous states: m->r[STATE_VR[k]], derivative m->r[DER_VR[k]]
 *   #define NZ 1   event indicators
 *   static void model_start(Model *m);                      start values
 *   static int  model_compute(Model *m);                    derivatives and outputs from time, states,
 *                                                           inputs; 0 = ok, else fmi2Error
 *   static void model_indicators(Model *m, double *z);
 *   static void model_event(Model *m, Event *e);            one event-iteration step (the model's
 *                                                           discrete equations at an event)
 *
 * The frame enforces the FMI 2 rule the adapter must respect: Integer and Boolean inputs (discrete)
 * may be set only in initialization or event mode, not in continuous-time mode (fmi2Error). */
#ifndef FMI2_ME_FRAME_H
#define FMI2_ME_FRAME_H

#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_EVENT, MODE_CONTINUOUS, MODE_TERMINATED } Mode;

typedef struct {
    double time;
    double r[NR > 0 ? NR : 1];
    int i[NI > 0 ? NI : 1];
    int b[NB > 0 ? NB : 1];
    Mode mode;
    int next_time_defined;
    double next_time;
    const fmi2CallbackFunctions *cb;
} Model;

typedef struct {
    int new_discrete_states_needed;
    int terminate;
    int states_changed;
} Event;

#endif
