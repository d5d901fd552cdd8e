/* The shared FMI 2.0 Co-Simulation layer: one implementation of the fmi2 API for every FMU of
 * the project. A model supplies model_vars.h (generated from its model description),
 * model_config.h (its ModelState and ModelResources types) and the model_* hooks below. */
#ifndef FMI2_CS_H
#define FMI2_CS_H

#include <stddef.h>
#include "fmi2Functions.h"
#include "model_vars.h"
#include "model_config.h"

/* Call-sequence states (FMI 2.0 section 4.2.4), as bits so a mask can list the legal ones. */
typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INITIALIZATION = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4
} FmuPhase;

#define SLOTS(n) ((n) > 0 ? (n) : 1)

/* Everything an FMU state snapshot holds: plain data, copied with memcpy. */
typedef struct {
    FmuPhase phase;
    double time;
    double start_time;
    double r[SLOTS(N_REAL)];
    int i[SLOTS(N_INTEGER)];
    int b[SLOTS(N_BOOLEAN)];
    ModelState model;
} FmuSnapshot;

typedef struct FmuInstance {
    char *instance_name;
    char *resource_dir;                 /* local path ending in '/', or NULL */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    int category_on[N_LOG_CATEGORIES];
    FmuSnapshot s;
    char *str[SLOTS(N_STRING)];         /* String variables (parameters), heap copies */
    ModelResources res;                 /* loaded data; not part of a snapshot */
} FmuInstance;

/* Logs through the importer's logger. Errors are always passed on; other messages only when
 * logging is on and the category is enabled. The text is formatted here, '%' escaped. */
void fmu_log(FmuInstance *c, fmi2Status status, int category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Model hooks, implemented once per FMU. Each returns fmi2OK, or logs why and returns an error. */
fmi2Status model_instantiate(FmuInstance *c);          /* start values are set; load defaults */
fmi2Status model_filter_real(FmuInstance *c, int slot, double *value); /* e.g. saturate an input */
void model_initial_outputs(FmuInstance *c);            /* outputs from parameters, in init mode */
fmi2Status model_exit_initialization(FmuInstance *c);  /* check parameters, load data, init state */
fmi2Status model_do_step(FmuInstance *c, double t, double h);
void model_free_resources(FmuInstance *c);             /* at reset and free: release model data */
fmi2Status model_check_snapshot(FmuInstance *c);       /* a restored state (in c->s) fits this instance */

#endif
