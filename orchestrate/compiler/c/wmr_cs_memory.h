/* ---- wmr-cosim cosim_wrap: the Co-Simulation integrator's state, a field of CasADi's instance ---- */
/* orchestrate/compiler/cosim_wrap.py includes this header in CasADi's patched FMI 3 wrapper just
   before its instance struct (casadi_fmi_memory, after N_X is defined) and adds a field
   `wmr_cs_memory wmr_cs;` to it: so each instance carries its own tolerance, step size, counters and
   the importer's logger, allocated once with the instance (no allocation per step, no global state).
   wmr_dopri5.h reads and writes it. */
#ifndef WMR_CS_MEMORY_H
#define WMR_CS_MEMORY_H
#ifndef WMR_FMU_BUILD /* read on its own: stand-ins for the FMU build's head and CasADi's wrapper */
#include "wmr_standalone.h"
#endif

#define WMR_NX_ALLOC (N_X > 0 ? N_X : 1)
#define WMR_CS_NAME_LEN 64

struct wmr_cs_memory_s;
/* Passes one message to the importer's logger (the FMI 3 or FMI 2 callback, by the layer). */
typedef void (*wmr_cs_log_fn)(const struct wmr_cs_memory_s* cs, fmi3Status status, const char* category,
                              const char* message);

/* Counters of the integration: of one doStep, or since the initialization. */
typedef struct {
  long steps;       /* accepted steps */
  long rejected;    /* rejected steps (error estimate above the tolerance, or not finite) */
  long evaluations; /* derivative evaluations asked for (the trials of the event location too; the first
                       of a doStep, cached when nothing changed since the last, counted) */
  long events;      /* located events (the event iteration ran) */
} wmr_cs_counts;

typedef struct wmr_cs_memory_s {
  int initialized;             /* fmi3EnterInitializationMode (fmi2SetupExperiment) ran */
  double rtol;                 /* relative tolerance: the one passed at initialization, else WMR_CS_TOLERANCE */
  double atol[WMR_NX_ALLOC];   /* absolute tolerance per state: rtol * |nominal| */
  double h;                    /* the step the controller proposes for the next step [s]; 0: none yet */
  double facold;               /* the PI controller's previous error norm (>= 1e-4) */
  int rejected;                /* the last step was rejected (the next may not grow) */
  double t;                    /* the time the instance was left at (NAN: unknown) */
  wmr_cs_counts step_counts;   /* of the last doStep */
  wmr_cs_counts total_counts;  /* since the initialization */
  wmr_cs_log_fn log;           /* the layer's adapter to the importer's logger; 0: none */
  void (*callback)(void);      /* the importer's logger (cast back by log) */
  void* environment;           /* its instance environment */
  int logging_on;              /* loggingOn at instantiation: info messages too (errors always) */
  char name[WMR_CS_NAME_LEN];  /* the instance name (FMI 2 loggers take it) */
} wmr_cs_memory;

#endif
