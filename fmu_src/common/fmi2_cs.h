/* The shared FMI 2.0 Co-Simulation layer: one implementation of the fmi2 API for every FMU of
 * the project. A model supplies model_vars.h (generated from its model description),
 * model_config.h (its ModelState and ModelResources types, and which optional hooks it has) and
 * the model_* hooks below. */
#ifndef FMI2_CS_H
#define FMI2_CS_H

#include <stddef.h>
#include "fmi2Functions.h"
#include "model_vars.h"
#include "model_config.h"

/* Call-sequence states (FMI 2.0 section 4.2.4), as bits so a mask can list the legal ones.
 * Named "call state", not "phase": a phase here is a motor phase. */
typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INITIALIZATION = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4
} FmuCallState;

#define SLOTS(n) ((n) > 0 ? (n) : 1)

/* Everything an FMU state snapshot holds: plain data, copied with memcpy. */
typedef struct {
    FmuCallState call_state; /* first, where a serialized state's payload begins */
    double time;
    double start_time;
    double r[SLOTS(N_REAL)];
    int i[SLOTS(N_INTEGER)];
    int b[SLOTS(N_BOOLEAN)];
    ModelState model;
} FmuSnapshot;

typedef struct FmuInstance {
    char *instance_name;
    char *resource_dir; /* local path ending in '/', or NULL */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    int category_on[N_LOG_CATEGORIES];
    FmuSnapshot s;
    char *str[SLOTS(N_STRING)]; /* String variables (parameters), heap copies */
    ModelResources res;         /* loaded data; not part of a snapshot */
} FmuInstance;

/* Logs through the importer's logger. Errors are always passed on; other messages only when
 * logging is on and the category is enabled. The text is formatted here, '%' escaped. */
void fmu_log(FmuInstance *c, fmi2Status status, int category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Model hooks. Each returns fmi2OK, or logs why and returns an error. Every model implements
 * these three: */
void model_initial_outputs(FmuInstance *c);           /* outputs from parameters, in init mode */
fmi2Status model_exit_initialization(FmuInstance *c); /* check parameters, load data, init state */
fmi2Status model_do_step(FmuInstance *c, double t, double h);

/* Optional hooks: a model that needs one defines its feature macro in model_config.h, e.g.
 * `#define MODEL_HAS_FILTER_REAL 1`, and fmi2_cs.c compiles the default noted here for the others.
 * A compile-time choice, not weak symbols, so mingw and Mach-O builds behave alike; a hook
 * implemented without its macro fails to link (two definitions). */
/* MODEL_HAS_INSTANTIATE: start values are set; load defaults. Default: nothing to do. */
fmi2Status model_instantiate(FmuInstance *c);
/* MODEL_HAS_FILTER_REAL: check or change a Real before it is stored, e.g. saturate an input.
 * Default: every finite value is taken as it is. */
fmi2Status model_filter_real(FmuInstance *c, int slot, double *value);
/* MODEL_HAS_FREE_RESOURCES: at reset and free, release model data. Default: nothing to release. */
void model_free_resources(FmuInstance *c);
/* MODEL_HAS_RESET_RESOURCES: at fmi2Reset, release what initialization loaded and keep what
 * instantiation did. Default: nothing to release. */
void model_reset_resources(FmuInstance *c);
/* MODEL_HAS_CHECK_SNAPSHOT: a restored state (in c->s) fits this instance. Default: it always does. */
fmi2Status model_check_snapshot(FmuInstance *c);

#endif
