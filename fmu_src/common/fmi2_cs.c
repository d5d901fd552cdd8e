/* The FMI 2.0 Co-Simulation API, written once for every FMU of the project (see fmi2_cs.h).
 * It owns the call sequence, variable access by the generated tables, logging, FMU state and
 * the communication-point bookkeeping; the physics lives behind the model_* hooks. */
#include "fmi2_cs.h"
#include "build_fingerprint.h" /* BUILD_FINGERPRINT, written by build_fmu.py */
#include "fmu_util.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SNAPSHOT_MAGIC 0x53524D53u /* "SRMS" */
#define SNAPSHOT_VERSION 2u        /* bump when FmuSnapshot's layout changes (2: the fingerprint) */

/* ---------------------------------------------------------------- call-sequence masks */

/* The call-sequence states in which each fmi2 function may be called (FMI 2.0 section 4.2.4, the
 * Co-Simulation state machine); BEGIN_FUNCTION(f) below takes the name and MASK_f from one token.
 * Functions that only read or answer "not supported" are legal in every state. */
#define ANY_STATE (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
#define SET_MASK (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE)

#define MASK_fmi2SetDebugLogging ANY_STATE
#define MASK_fmi2SetupExperiment ST_INSTANTIATED
#define MASK_fmi2EnterInitializationMode ST_INSTANTIATED
#define MASK_fmi2ExitInitializationMode ST_INITIALIZATION
#define MASK_fmi2Terminate (ST_STEP_COMPLETE | ST_ERROR) /* after an error: tolerated, see there */
#define MASK_fmi2Reset ANY_STATE
#define MASK_fmi2GetReal ANY_STATE
#define MASK_fmi2GetInteger ANY_STATE
#define MASK_fmi2GetBoolean ANY_STATE
#define MASK_fmi2GetString ANY_STATE
#define MASK_fmi2SetReal SET_MASK /* which variable may be set when: resolve() */
#define MASK_fmi2SetInteger SET_MASK
#define MASK_fmi2SetBoolean SET_MASK
#define MASK_fmi2SetString SET_MASK
#define MASK_fmi2DoStep ST_STEP_COMPLETE
#define MASK_fmi2CancelStep 0 /* stepInProgress only: our steps complete synchronously */
#define MASK_fmi2SetRealInputDerivatives ANY_STATE
#define MASK_fmi2GetRealOutputDerivatives ANY_STATE
#define MASK_fmi2GetDirectionalDerivative ANY_STATE
#define STATUS_MASK (ST_STEP_COMPLETE | ST_TERMINATED) /* and stepInProgress, stepFailed: never ours */
#define MASK_fmi2GetStatus STATUS_MASK
#define MASK_fmi2GetRealStatus STATUS_MASK
#define MASK_fmi2GetIntegerStatus STATUS_MASK
#define MASK_fmi2GetBooleanStatus STATUS_MASK
#define MASK_fmi2GetStringStatus STATUS_MASK
#define MASK_fmi2GetFMUstate ANY_STATE
#define MASK_fmi2SetFMUstate ANY_STATE
#define MASK_fmi2FreeFMUstate ANY_STATE
#define MASK_fmi2SerializedFMUstateSize ANY_STATE
#define MASK_fmi2SerializeFMUstate ANY_STATE
#define MASK_fmi2DeSerializeFMUstate ANY_STATE

/* Opens every fmi2 function that takes an instance (parameter `comp`): declares `c` and
 * `function` (the name, for messages) and rejects a NULL instance or a call in a state outside
 * MASK_<name>, with a message. */
#define BEGIN_FUNCTION(name)              \
    FmuInstance *const c = comp;          \
    static const char function[] = #name; \
    if (!allowed(c, function, MASK_##name)) return fmi2Error

/* ---------------------------------------------------------------- logging and call sequence */

void fmu_log(FmuInstance *c, fmi2Status status, int category, const char *fmt, ...)
{
    if (!c || !c->logger) return;
    int is_error = status == fmi2Error || status == fmi2Fatal;
    if (!is_error &&
        (!c->logging_on || category < 0 || category >= N_LOG_CATEGORIES || !c->category_on[category]))
        return;
    char text[1024], escaped[2048];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    fmu_escape_percent(text, escaped, sizeof escaped);
    const char *name =
        (category >= 0 && category < N_LOG_CATEGORIES) ? LOG_CATEGORY_NAMES[category] : "logStatusError";
    c->logger(c->env, c->instance_name ? c->instance_name : "?", status, name, escaped);
}

static int error_category(void)
{
    for (int k = 0; k < N_LOG_CATEGORIES; k++)
        if (strcmp(LOG_CATEGORY_NAMES[k], "logStatusError") == 0) return k;
    return 0;
}

/* Rejects a call in a state the standard does not allow, with a message; NULL is rejected too. */
static int allowed(FmuInstance *c, const char *function, int mask)
{
    if (!c) return 0;
    if (c->s.call_state & mask) return 1;
    fmu_log(c, fmi2Error, error_category(), "%s: illegal call sequence (the FMU is in state %s)", function,
            c->s.call_state == ST_INSTANTIATED     ? "instantiated"
            : c->s.call_state == ST_INITIALIZATION ? "initialization mode"
            : c->s.call_state == ST_STEP_COMPLETE  ? "step complete"
            : c->s.call_state == ST_TERMINATED     ? "terminated"
                                                   : "error");
    return 0;
}

static fmi2Status fail(FmuInstance *c, fmi2Status status)
{
    if (status == fmi2Error || status == fmi2Fatal) c->s.call_state = ST_ERROR;
    return status;
}

/* ---------------------------------------------------------------- default model hooks */

/* The optional hooks (fmi2_cs.h) of a model whose model_config.h does not claim them. */
#ifndef MODEL_HAS_INSTANTIATE
fmi2Status model_instantiate(FmuInstance *c)
{
    (void)c;
    return fmi2OK;
}
#endif

#ifndef MODEL_HAS_FILTER_REAL
fmi2Status model_filter_real(FmuInstance *c, int slot, double *value)
{
    (void)c;
    (void)slot;
    (void)value;
    return fmi2OK;
}
#endif

#ifndef MODEL_HAS_FREE_RESOURCES
void model_free_resources(FmuInstance *c) { (void)c; }
#endif

#ifndef MODEL_HAS_RESET_RESOURCES
void model_reset_resources(FmuInstance *c) { (void)c; }
#endif

#ifndef MODEL_HAS_CHECK_SNAPSHOT
fmi2Status model_check_snapshot(FmuInstance *c)
{
    (void)c;
    return fmi2OK;
}
#endif

/* ---------------------------------------------------------------- instantiation */

static void apply_start_values(FmuInstance *c)
{
    for (int k = 0; k < N_REAL; k++) c->s.r[k] = REAL_VARS[k].real_start;
    for (int k = 0; k < N_INTEGER; k++) c->s.i[k] = INTEGER_VARS[k].int_start;
    for (int k = 0; k < N_BOOLEAN; k++) c->s.b[k] = BOOLEAN_VARS[k].int_start;
    for (int k = 0; k < N_STRING; k++) {
        free(c->str[k]);
        c->str[k] = fmu_strdup(STRING_VARS[k].string_start);
    }
    c->s.time = 0.0;
    c->s.start_time = 0.0;
    c->s.call_state = ST_INSTANTIATED;
}

static void free_instance(FmuInstance *c)
{
    if (!c) return;
    model_free_resources(c);
    for (int k = 0; k < N_STRING; k++) free(c->str[k]);
    free(c->instance_name);
    free(c->resource_dir);
    free(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* nobody to tell why */
    FmuInstance *c = calloc(1, sizeof *c);
    if (!c) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                          "fmi2Instantiate: out of memory");
        return NULL;
    }
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->instance_name = fmu_strdup(instanceName && *instanceName ? instanceName : "?");
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = 1;
    int cat = error_category();
    if (!instanceName || !*instanceName) {
        fmu_log(c, fmi2Error, cat, "fmi2Instantiate: instanceName must be a non-empty string");
        free_instance(c);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        fmu_log(c, fmi2Error, cat, "fmi2Instantiate: %s supports Co-Simulation only (fmuType %d)",
                MODEL_IDENTIFIER_STRING, (int)fmuType);
        free_instance(c);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fmu_log(c, fmi2Error, cat, "fmi2Instantiate: wrong GUID '%s', expected '%s'",
                fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        free_instance(c);
        return NULL;
    }
    if (fmuResourceLocation && *fmuResourceLocation) {
        c->resource_dir = fmu_uri_to_path(fmuResourceLocation);
        if (!c->resource_dir)
            fmu_log(c, fmi2Warning, LOG_logStatusWarning,
                    "fmi2Instantiate: resource location '%s' is not a local file URI", fmuResourceLocation);
    }
    apply_start_values(c);
    if (model_instantiate(c) != fmi2OK) {
        free_instance(c);
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { free_instance((FmuInstance *)comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[])
{
    BEGIN_FUNCTION(fmi2SetDebugLogging);
    if (n > 0 && !categories) {
        fmu_log(c, fmi2Error, error_category(), "%s: %zu categories announced, but the array is NULL",
                function, n);
        return fmi2Error;
    }
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = n == 0;
    for (size_t j = 0; j < n; j++) {
        int found = 0;
        for (int k = 0; k < N_LOG_CATEGORIES; k++) {
            if (categories[j] && strcmp(categories[j], LOG_CATEGORY_NAMES[k]) == 0) {
                c->category_on[k] = 1;
                found = 1;
            }
        }
        if (!found) {
            fmu_log(c, fmi2Error, error_category(), "%s: unknown log category '%s'", function,
                    categories[j] ? categories[j] : "(null)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN_FUNCTION(fmi2SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: startTime must be finite and stopTime >= startTime (got %g, %g)", function, startTime,
                stopTime);
        return fail(c, fmi2Error);
    }
    c->s.start_time = startTime;
    c->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2EnterInitializationMode);
    c->s.call_state = ST_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2ExitInitializationMode);
    fmi2Status status = model_exit_initialization(c);
    if (status > fmi2Warning) return fail(c, status);
    c->s.call_state = ST_STEP_COMPLETE;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2Terminate);
    /* Some importers terminate after an error: tolerate it, the state stays "error". */
    if (c->s.call_state == ST_ERROR) return fmi2OK;
    c->s.call_state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2Reset);
    /* the state fmi2Instantiate leaves: start values, no model state; what instantiation loaded
     * (the shipped machine data) is kept, as nothing a reset undoes changes it */
    memset(&c->s.model, 0, sizeof c->s.model);
    apply_start_values(c);
    model_reset_resources(c);
    return fmi2OK;
}

/* ---------------------------------------------------------------- variable access */

typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING } VarType;

static const VarInfo *var_info(VarType type, fmi2ValueReference vr, int *slot)
{
    static const unsigned base[] = {REAL_VR_BASE, INTEGER_VR_BASE, BOOLEAN_VR_BASE, STRING_VR_BASE};
    static const int count[] = {N_REAL, N_INTEGER, N_BOOLEAN, N_STRING};
    if (vr < base[type] || vr - base[type] >= (unsigned)count[type]) return NULL;
    *slot = (int)(vr - base[type]);
    switch (type) {
    case T_REAL: return &REAL_VARS[*slot];
    case T_INTEGER: return &INTEGER_VARS[*slot];
    case T_BOOLEAN: return &BOOLEAN_VARS[*slot];
    default: return &STRING_VARS[*slot];
    }
}

static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean", "String"};

/* nvr > 0 with a NULL array is a caller error worth a message; like every other fault of a
 * variable access it puts the instance in the error state (FMI 2.0 section 2.1.3). */
static int arrays_ok(FmuInstance *c, const char *function, size_t nvr, const void *vr, const void *value)
{
    if (nvr == 0 || (vr && value)) return 1;
    fmu_log(c, fmi2Error, error_category(), "%s: %zu values announced, but the %s array is NULL", function,
            nvr, vr ? "value" : "value reference");
    fail(c, fmi2Error);
    return 0;
}

/* A NULL out or in pointer of a function that changes nothing: a message, the state stays. */
static int pointer_ok(FmuInstance *c, const char *function, const void *pointer, const char *what)
{
    if (pointer) return 1;
    fmu_log(c, fmi2Error, error_category(), "%s: the argument '%s' is NULL", function, what);
    return 0;
}

/* Resolves one value reference for reading or writing; logs and returns NULL if not allowed. */
static const VarInfo *resolve(FmuInstance *c, const char *function, VarType type, fmi2ValueReference vr,
                              int writing, int *slot)
{
    const VarInfo *v = var_info(type, vr, slot);
    if (!v) {
        fmu_log(c, fmi2Error, error_category(), "%s: no %s variable has value reference %u", function,
                TYPE_NAME[type], vr);
        return NULL;
    }
    if (!writing) return v;
    int ok;
    switch (v->causality) {
    case CAUS_INPUT: ok = 1; break;
    case CAUS_PARAMETER:
        ok = (c->s.call_state & (ST_INSTANTIATED | ST_INITIALIZATION)) ||
             (v->variability == VAR_TUNABLE && c->s.call_state == ST_STEP_COMPLETE);
        break;
    default: ok = 0;
    }
    if (!ok) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: variable '%s' cannot be set now (causality %s, variability %s, FMU %s)", function,
                v->name,
                v->causality == CAUS_OUTPUT      ? "output"
                : v->causality == CAUS_PARAMETER ? "parameter"
                                                 : "local",
                v->variability == VAR_TUNABLE ? "tunable"
                : v->variability == VAR_FIXED ? "fixed"
                                              : "other",
                c->s.call_state == ST_STEP_COMPLETE ? "initialized" : "not in a settable state");
        return NULL;
    }
    return v;
}

static void refresh_initial_outputs(FmuInstance *c)
{
    if (c->s.call_state == ST_INITIALIZATION || c->s.call_state == ST_INSTANTIATED) model_initial_outputs(c);
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2GetReal);
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    refresh_initial_outputs(c);
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        if (!resolve(c, function, T_REAL, vr[k], 0, &slot)) return fail(c, fmi2Error);
        value[k] = c->s.r[slot];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2SetReal);
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        const VarInfo *v = resolve(c, function, T_REAL, vr[k], 1, &slot);
        if (!v) return fail(c, fmi2Error);
        if (!isfinite(value[k])) {
            fmu_log(c, fmi2Error, error_category(), "%s: '%s' must be a finite number, got %g", function,
                    v->name, value[k]);
            return fail(c, fmi2Error);
        }
        double x = value[k];
        fmi2Status s = model_filter_real(c, slot, &x);
        if (s > fmi2Warning) return fail(c, s);
        if (s > status) status = s;
        c->s.r[slot] = x;
    }
    return status;
}

/* Integer and Boolean access share one path; the caller has checked the call sequence. */
static fmi2Status get_ints(FmuInstance *c, const char *function, VarType type, const fmi2ValueReference vr[],
                           size_t nvr, int value[])
{
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        if (!resolve(c, function, type, vr[k], 0, &slot)) return fail(c, fmi2Error);
        value[k] = type == T_INTEGER ? c->s.i[slot] : c->s.b[slot];
    }
    return fmi2OK;
}

static fmi2Status set_ints(FmuInstance *c, const char *function, VarType type, const fmi2ValueReference vr[],
                           size_t nvr, const int value[])
{
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        if (!resolve(c, function, type, vr[k], 1, &slot)) return fail(c, fmi2Error);
        if (type == T_INTEGER)
            c->s.i[slot] = value[k];
        else
            c->s.b[slot] = value[k] ? 1 : 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    BEGIN_FUNCTION(fmi2GetInteger);
    return get_ints(c, function, T_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    BEGIN_FUNCTION(fmi2SetInteger);
    return set_ints(c, function, T_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    BEGIN_FUNCTION(fmi2GetBoolean);
    return get_ints(c, function, T_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    BEGIN_FUNCTION(fmi2SetBoolean);
    return set_ints(c, function, T_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN_FUNCTION(fmi2GetString);
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        if (!resolve(c, function, T_STRING, vr[k], 0, &slot)) return fail(c, fmi2Error);
        value[k] = c->str[slot] ? c->str[slot] : "";
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN_FUNCTION(fmi2SetString);
    if (!arrays_ok(c, function, nvr, vr, value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        int slot;
        if (!resolve(c, function, T_STRING, vr[k], 1, &slot)) return fail(c, fmi2Error);
        char *copy = fmu_strdup(value[k] ? value[k] : "");
        if (!copy) return fail(c, fmi2Error);
        free(c->str[slot]);
        c->str[slot] = copy;
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN_FUNCTION(fmi2DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    double t = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: the communication point must be finite and the step size positive (t=%g, h=%g)",
                function, t, h);
        return fail(c, fmi2Error);
    }
    if (!(t + h > t)) { /* below the clock's resolution at t: time would not advance */
        fmu_log(c, fmi2Error, error_category(),
                "%s: the step size %g is too small to advance the time %.17g (below its resolution)",
                function, h, t);
        return fail(c, fmi2Error);
    }
    /* The master's time and ours may differ by rounding only: the tolerance scales with the
     * step and the clock, never an absolute constant. */
    double tol = 1e-6 * h + 16.0 * 2.220446049250313e-16 * fabs(c->s.time);
    if (fabs(t - c->s.time) > tol) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: communication point %.17g does not match the FMU time %.17g", function, t, c->s.time);
        return fail(c, fmi2Error);
    }
    fmi2Status status = model_do_step(c, t, h);
    if (status > fmi2Warning) return fail(c, status);
    c->s.time = t + h;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2CancelStep);
    fmu_log(c, fmi2Error, error_category(), "%s: steps complete synchronously", function);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2SetRealInputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    fmu_log(c, fmi2Error, error_category(), "%s: not supported (canInterpolateInputs is false)", function);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2GetRealOutputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    fmu_log(c, fmi2Error, error_category(), "%s: not supported (maxOutputDerivativeOrder is 0)", function);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    BEGIN_FUNCTION(fmi2GetDirectionalDerivative);
    (void)unknown;
    (void)nu;
    (void)known;
    (void)nk;
    (void)dvKnown;
    (void)dvUnknown;
    fmu_log(c, fmi2Error, error_category(), "%s: not supported", function);
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN_FUNCTION(fmi2GetStatus);
    if (!pointer_ok(c, function, value, "value")) return fmi2Error;
    if (s == fmi2DoStepStatus) {
        *value = c->s.call_state == ST_ERROR ? fmi2Error : fmi2OK;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN_FUNCTION(fmi2GetRealStatus);
    if (!pointer_ok(c, function, value, "value")) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = c->s.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN_FUNCTION(fmi2GetIntegerStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN_FUNCTION(fmi2GetBooleanStatus);
    if (!pointer_ok(c, function, value, "value")) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN_FUNCTION(fmi2GetStringStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2GetFMUstate);
    if (!pointer_ok(c, function, state, "FMUstate")) return fmi2Error;
    FmuSnapshot *snap = *state ? (FmuSnapshot *)*state : malloc(sizeof *snap);
    if (!snap) return fmi2Error;
    memcpy(snap, &c->s, sizeof *snap);
    *state = snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    BEGIN_FUNCTION(fmi2SetFMUstate);
    if (!state) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is NULL", function);
        return fmi2Error;
    }
    const FmuSnapshot *snap = state;
    const int legal = ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR;
    if ((snap->call_state & legal) == 0 || (snap->call_state & (snap->call_state - 1)) != 0 ||
        !isfinite(snap->time) || !isfinite(snap->start_time)) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is corrupt (call-sequence state %d, time %g)",
                function, (int)snap->call_state, snap->time);
        return fmi2Error;
    }
    /* Inputs and parameters are finite whenever fmi2SetReal stored them; a state with a NaN or an
     * infinity there was not made by this FMU. */
    for (int k = 0; k < N_REAL; k++) {
        const int kind = REAL_VARS[k].causality;
        if ((kind == CAUS_INPUT || kind == CAUS_PARAMETER) && !isfinite(snap->r[k])) {
            fmu_log(c, fmi2Error, error_category(), "%s: the state is corrupt ('%s' = %g, must be finite)",
                    function, REAL_VARS[k].name, snap->r[k]);
            return fmi2Error;
        }
    }
    /* The model checks the restored values against this instance (parameters, loaded tables);
     * if they do not fit, the instance is left as it was. */
    FmuSnapshot *backup = malloc(sizeof *backup);
    if (!backup) return fmi2Error;
    memcpy(backup, &c->s, sizeof *backup);
    memcpy(&c->s, snap, sizeof c->s);
    if (model_check_snapshot(c) != fmi2OK) {
        memcpy(&c->s, backup, sizeof c->s);
        free(backup);
        return fmi2Error;
    }
    free(backup);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2FreeFMUstate);
    if (!pointer_ok(c, function, state, "FMUstate")) return fmi2Error;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

/* Serialized layout: magic, version, GUID length, payload size (the header), GUID bytes, payload:
 * the snapshot, then the build's fingerprint (BUILD_FINGERPRINT: a hash of the sources and flags
 * it was compiled from, FINGERPRINT_LENGTH hex digits), so a state from another build is refused
 * by name. The fingerprint closes the payload, so the header's words and the payload's opening
 * (the call-sequence state) stay where importers' tools read them. */
#define FINGERPRINT_LENGTH ((int)(sizeof BUILD_FINGERPRINT - 1))
#define PAYLOAD_SIZE (sizeof(FmuSnapshot) + (size_t)FINGERPRINT_LENGTH)
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint32_t guid_length;
    uint32_t payload_size;
} SnapshotHeader;

static size_t serialized_size(void) { return sizeof(SnapshotHeader) + strlen(MODEL_GUID) + PAYLOAD_SIZE; }

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    BEGIN_FUNCTION(fmi2SerializedFMUstateSize);
    (void)state;
    if (!pointer_ok(c, function, size, "size")) return fmi2Error;
    *size = serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    BEGIN_FUNCTION(fmi2SerializeFMUstate);
    if (!state || !bytes || size < serialized_size()) {
        fmu_log(c, fmi2Error, error_category(), "%s: buffer of %zu bytes, %zu needed", function, size,
                serialized_size());
        return fmi2Error;
    }
    SnapshotHeader h = {SNAPSHOT_MAGIC, SNAPSHOT_VERSION, (uint32_t)strlen(MODEL_GUID),
                        (uint32_t)PAYLOAD_SIZE};
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, MODEL_GUID, h.guid_length);
    memcpy(bytes + sizeof h + h.guid_length, state, sizeof(FmuSnapshot));
    memcpy(bytes + sizeof h + h.guid_length + sizeof(FmuSnapshot), BUILD_FINGERPRINT, FINGERPRINT_LENGTH);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2DeSerializeFMUstate);
    if (!pointer_ok(c, function, state, "FMUstate")) return fmi2Error;
    SnapshotHeader h;
    const char *why = NULL;
    const fmi2Byte *other_build = NULL; /* the fingerprint of a state from another build */
    if (!serializedState || size < sizeof h) {
        why = "shorter than its header";
    } else {
        memcpy(&h, serializedState, sizeof h);
        if (h.magic != SNAPSHOT_MAGIC)
            why = "not an FMU state of this project (bad magic number)";
        else if (h.version != SNAPSHOT_VERSION)
            why = "of another format version";
        else if (h.guid_length != strlen(MODEL_GUID) || size < sizeof h + h.guid_length ||
                 memcmp(serializedState + sizeof h, MODEL_GUID, h.guid_length) != 0)
            why = "from another FMU (GUID differs)";
        else if (h.payload_size != PAYLOAD_SIZE || size != serialized_size())
            why = "truncated or of another size";
        else if (memcmp(serializedState + size - FINGERPRINT_LENGTH, BUILD_FINGERPRINT, FINGERPRINT_LENGTH) !=
                 0)
            other_build = serializedState + size - FINGERPRINT_LENGTH;
    }
    if (other_build) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is from build %.*s, this FMU is build %s",
                function, FINGERPRINT_LENGTH, (const char *)other_build, BUILD_FINGERPRINT);
        return fmi2Error;
    }
    if (why) {
        fmu_log(c, fmi2Error, error_category(), "%s: the %zu-byte state is %s", function, size, why);
        return fmi2Error;
    }
    FmuSnapshot *snap = *state ? (FmuSnapshot *)*state : malloc(sizeof *snap);
    if (!snap) return fmi2Error;
    memcpy(snap, serializedState + sizeof h + h.guid_length, sizeof *snap);
    *state = snap;
    return fmi2OK;
}
