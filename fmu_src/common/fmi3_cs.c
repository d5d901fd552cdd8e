/* The FMI 3.0 Co-Simulation API on the same model hooks as fmi2_cs.c (see fmi2_cs.h): the call
 * sequence, scalar variable access by the generated tables, logging, FMU state and the
 * communication points, written once for every FMU's FMI 3.0 build. Every variable is a scalar
 * with its FMI 2.0 value reference (Real = Float64, Integer = Int32, Boolean, String), plus the
 * independent variable `time`. What the FMUs do not have (Event Mode, clocks, early return,
 * intermediate update, Model Exchange, Scheduled Execution, derivatives) answers fmi3Error with
 * the reason. */
#include "fmi2_cs.h" /* the instance, the call states and the model hooks the cores are written on */
#include "build_fingerprint.h" /* BUILD_FINGERPRINT, written by build_fmu.py */
#include "fmu_util.h"

/* the standard header declares its preemption callbacks without prototypes */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SNAPSHOT_MAGIC 0x33524D53u /* "SRM3": an FMI 3.0 build's state */
#define SNAPSHOT_VERSION 2u        /* bump when FmuSnapshot's layout changes (2: the fingerprint) */
#define TIME_VR 4000u              /* the independent variable: gen_fmi3_description.TIME_VR */

/* An FMI 3.0 instance is the shared instance plus the FMI 3.0 callbacks; the model hooks get
 * &base, and fmu_log (written here for this layer) finds the rest from it. */
typedef struct {
    FmuInstance base; /* first, so a pointer to it is a pointer to the whole */
    fmi3LogMessageCallback log_message;
    fmi3InstanceEnvironment environment;
} Fmi3Instance;

/* ---------------------------------------------------------------- call-sequence masks */

/* The states in which each function may be called (FMI 3.0 section 4.2, Co-Simulation without
 * Event Mode: Instantiated, Initialization Mode, Step Mode (ST_STEP_COMPLETE), Terminated). */
#define ANY_STATE (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
#define SET_MASK (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE)
#define MASK_fmi3SetDebugLogging ANY_STATE
#define MASK_fmi3EnterInitializationMode ST_INSTANTIATED
#define MASK_fmi3ExitInitializationMode ST_INITIALIZATION
#define MASK_fmi3Terminate (ST_STEP_COMPLETE | ST_ERROR) /* after an error: tolerated */
#define MASK_fmi3Reset ANY_STATE
#define MASK_GET ANY_STATE
#define MASK_SET SET_MASK /* which variable may be set when: resolve() */
#define MASK_fmi3DoStep ST_STEP_COMPLETE
#define MASK_STATE ANY_STATE
#define MASK_UNSUPPORTED ANY_STATE /* answered with the reason, whatever the state */

/* Opens every function that takes an instance: declares `c` (the shared instance) and `function`
 * (the name, for messages) and rejects a NULL instance or a call outside MASK_<mask>. */
#define BEGIN_FUNCTION(name, mask)                                              \
    FmuInstance *const c = instance ? &((Fmi3Instance *)instance)->base : NULL; \
    static const char function[] = #name;                                       \
    if (!allowed(c, function, MASK_##mask)) return fmi3Error

/* ---------------------------------------------------------------- logging and call sequence */

/* The model cores name the FMI 2.0 function they report from; the FMI 3.0 build names its own. */
static const char *const RENAMED[][2] = {
    {"fmi2Instantiate", "fmi3InstantiateCoSimulation"},
    {"fmi2ExitInitializationMode", "fmi3ExitInitializationMode"},
    {"fmi2DoStep", "fmi3DoStep"},
    {"fmi2SetFMUstate", "fmi3SetFMUState"},
    {"fmi2SetReal", "fmi3SetFloat64"},
};

static const char *fmi3_text(const char *text, char *buffer, size_t size)
{
    for (size_t k = 0; k < sizeof RENAMED / sizeof RENAMED[0]; k++) {
        size_t n = strlen(RENAMED[k][0]);
        if (strncmp(text, RENAMED[k][0], n) == 0 && !isalnum((unsigned char)text[n])) {
            snprintf(buffer, size, "%s%s", RENAMED[k][1], text + n);
            return buffer;
        }
    }
    return text;
}

void fmu_log(FmuInstance *c, fmi2Status status, int category, const char *fmt, ...)
{
    const Fmi3Instance *f = (const Fmi3Instance *)c;
    if (!f || !f->log_message) return;
    int is_error = status == fmi2Error || status == fmi2Fatal;
    if (!is_error &&
        (!c->logging_on || category < 0 || category >= N_LOG_CATEGORIES || !c->category_on[category]))
        return;
    char text[1024], renamed[1100];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    const char *name =
        (category >= 0 && category < N_LOG_CATEGORIES) ? LOG_CATEGORY_NAMES[category] : "logStatusError";
    /* FMI 3.0 passes the message as it is: no format string, nothing to escape */
    f->log_message(f->environment, (fmi3Status)status, name, fmi3_text(text, renamed, sizeof renamed));
}

static int error_category(void)
{
    for (int k = 0; k < N_LOG_CATEGORIES; k++)
        if (strcmp(LOG_CATEGORY_NAMES[k], "logStatusError") == 0) return k;
    return 0;
}

static const char *state_name(FmuCallState s)
{
    return s == ST_INSTANTIATED     ? "instantiated"
           : s == ST_INITIALIZATION ? "Initialization Mode"
           : s == ST_STEP_COMPLETE  ? "Step Mode"
           : s == ST_TERMINATED     ? "terminated"
                                    : "error";
}

static int allowed(FmuInstance *c, const char *function, int mask)
{
    if (!c) return 0;
    if (c->s.call_state & mask) return 1;
    fmu_log(c, fmi2Error, error_category(), "%s: illegal call sequence (the FMU is in state %s)", function,
            state_name(c->s.call_state));
    return 0;
}

static fmi3Status fail(FmuInstance *c, fmi3Status status)
{
    if (status == fmi3Error || status == fmi3Fatal) c->s.call_state = ST_ERROR;
    return status;
}

static fmi3Status unsupported(FmuInstance *c, const char *function, const char *why)
{
    fmu_log(c, fmi2Error, error_category(), "%s: not supported (%s)", function, why);
    return fmi3Error;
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

static void free_instance(Fmi3Instance *f)
{
    if (!f) return;
    FmuInstance *c = &f->base;
    model_free_resources(c);
    for (int k = 0; k < N_STRING; k++) free(c->str[k]);
    free(c->instance_name);
    free(c->resource_dir);
    free(f);
}

/* FMI 3.0 passes the resources folder as a native path (with its trailing separator); a file URI
 * is taken too. The result ends in a separator, as fmu_path_join expects. */
static char *resource_folder(const char *path)
{
    if (strncmp(path, "file:", 5) == 0) return fmu_uri_to_path(path);
    size_t n = strlen(path);
    int ends = path[n - 1] == '/' || path[n - 1] == '\\';
    char *folder = malloc(n + 2);
    if (!folder) return NULL;
    memcpy(folder, path, n);
    folder[n] = '/';
    folder[n + (ends ? 0 : 1)] = '\0';
    return folder;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

/* Logs through a logger that has no instance yet (the instantiate functions' refusals). */
static void log_refusal(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, const char *text)
{
    if (log) log(env, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible;
    (void)earlyReturnAllowed; /* our steps never return early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate is false */
    Fmi3Instance *f = calloc(1, sizeof *f);
    if (!f) {
        log_refusal(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    FmuInstance *c = &f->base;
    f->log_message = logMessage;
    f->environment = instanceEnvironment;
    c->instance_name = fmu_strdup(instanceName && *instanceName ? instanceName : "?");
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = 1;
    int cat = error_category();
    const char *why = NULL;
    if (!instanceName || !*instanceName) why = "instanceName must be a non-empty string";
    if (!why && (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0)) {
        fmu_log(c, fmi2Error, cat,
                "fmi3InstantiateCoSimulation: wrong instantiationToken '%s', expected '%s'",
                instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
        free_instance(f);
        return NULL;
    }
    if (!why && eventModeUsed)
        why = "eventModeUsed = true, but this FMU has no Event Mode (hasEventMode is false): instantiate it "
              "with "
              "eventModeUsed = false";
    if (!why && nRequiredIntermediateVariables > 0)
        why = "intermediate variables were required, but this FMU provides no intermediate update";
    if (why) {
        fmu_log(c, fmi2Error, cat, "fmi3InstantiateCoSimulation: %s", why);
        free_instance(f);
        return NULL;
    }
    if (resourcePath && *resourcePath) {
        c->resource_dir = resource_folder(resourcePath);
        if (!c->resource_dir)
            fmu_log(c, fmi2Warning, LOG_logStatusWarning,
                    "fmi3InstantiateCoSimulation: resource path '%s' is not a local folder", resourcePath);
    }
    apply_start_values(c);
    if (model_instantiate(c) != fmi2OK) {
        free_instance(f);
        return NULL;
    }
    return f;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    log_refusal(logMessage, instanceEnvironment,
                "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER_STRING " supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_refusal(logMessage, instanceEnvironment,
                "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER_STRING " supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free_instance((Fmi3Instance *)instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN_FUNCTION(fmi3SetDebugLogging, fmi3SetDebugLogging);
    if (nCategories > 0 && !categories) {
        fmu_log(c, fmi2Error, error_category(), "%s: %zu categories announced, but the array is NULL",
                function, nCategories);
        return fmi3Error;
    }
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = nCategories == 0;
    for (size_t j = 0; j < nCategories; j++) {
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
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN_FUNCTION(fmi3EnterInitializationMode, fmi3EnterInitializationMode);
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: startTime must be finite and stopTime >= startTime (got %g, %g)", function, startTime,
                stopTime);
        return fail(c, fmi3Error);
    }
    c->s.start_time = startTime;
    c->s.time = startTime;
    c->s.call_state = ST_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    BEGIN_FUNCTION(fmi3ExitInitializationMode, fmi3ExitInitializationMode);
    fmi3Status status = (fmi3Status)model_exit_initialization(c);
    if (status > fmi3Warning) return fail(c, status);
    c->s.call_state = ST_STEP_COMPLETE; /* Step Mode: no Event Mode without eventModeUsed */
    return status;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    BEGIN_FUNCTION(fmi3EnterEventMode, UNSUPPORTED);
    return unsupported(c, function, "hasEventMode is false");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN_FUNCTION(fmi3Terminate, fmi3Terminate);
    if (c->s.call_state == ST_ERROR) return fmi3OK; /* some importers terminate after an error */
    c->s.call_state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN_FUNCTION(fmi3Reset, fmi3Reset);
    /* back to Instantiated with the start values; what instantiation loaded is kept */
    memset(&c->s.model, 0, sizeof c->s.model);
    apply_start_values(c);
    model_reset_resources(c);
    return fmi3OK;
}

/* ---------------------------------------------------------------- variable access */

typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING } VarType;

static const char *const TYPE_NAME[] = {"Float64", "Int32", "Boolean", "String"};

static const VarInfo *var_info(VarType type, fmi3ValueReference vr, int *slot)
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

/* The arrays a Get or Set is given: non-NULL when announced, and one value per value reference
 * (every variable is a scalar). A fault puts the instance in the error state. */
static int arrays_ok(FmuInstance *c, const char *function, size_t nvr, const void *vr, size_t nValues,
                     const void *values)
{
    if (nvr > 0 && (!vr || !values)) {
        fmu_log(c, fmi2Error, error_category(), "%s: %zu values announced, but the %s array is NULL",
                function, nvr, vr ? "value" : "value reference");
    } else if (nValues != nvr) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: %zu values for %zu value references (every variable of this FMU is a scalar)", function,
                nValues, nvr);
    } else {
        return 1;
    }
    fail(c, fmi3Error);
    return 0;
}

static int pointer_ok(FmuInstance *c, const char *function, const void *pointer, const char *what)
{
    if (pointer) return 1;
    fmu_log(c, fmi2Error, error_category(), "%s: the argument '%s' is NULL", function, what);
    return 0;
}

/* Resolves one value reference for reading or writing; logs and returns NULL if not allowed. */
static const VarInfo *resolve(FmuInstance *c, const char *function, VarType type, fmi3ValueReference vr,
                              int writing, int *slot)
{
    const VarInfo *v = var_info(type, vr, slot);
    if (!v) {
        fmu_log(c, fmi2Error, error_category(), "%s: no %s variable has value reference %u%s", function,
                TYPE_NAME[type], vr,
                vr == TIME_VR && writing ? " that can be set (time is independent)" : "");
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
                "%s: variable '%s' cannot be set now (causality %s, variability %s, %s)", function, v->name,
                v->causality == CAUS_OUTPUT      ? "output"
                : v->causality == CAUS_PARAMETER ? "parameter"
                                                 : "local",
                v->variability == VAR_TUNABLE ? "tunable"
                : v->variability == VAR_FIXED ? "fixed"
                                              : "other",
                state_name(c->s.call_state));
        return NULL;
    }
    return v;
}

static void refresh_initial_outputs(FmuInstance *c)
{
    if (c->s.call_state == ST_INITIALIZATION || c->s.call_state == ST_INSTANTIATED) model_initial_outputs(c);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetFloat64, GET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    refresh_initial_outputs(c);
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (valueReferences[k] == TIME_VR) {
            values[k] = c->s.time;
            continue;
        }
        if (!resolve(c, function, T_REAL, valueReferences[k], 0, &slot)) return fail(c, fmi3Error);
        values[k] = c->s.r[slot];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3SetFloat64, SET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    fmi3Status status = fmi3OK;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        const VarInfo *v = resolve(c, function, T_REAL, valueReferences[k], 1, &slot);
        if (!v) return fail(c, fmi3Error);
        if (!isfinite(values[k])) {
            fmu_log(c, fmi2Error, error_category(), "%s: '%s' must be a finite number, got %g", function,
                    v->name, values[k]);
            return fail(c, fmi3Error);
        }
        double x = values[k];
        fmi3Status s = (fmi3Status)model_filter_real(c, slot, &x);
        if (s > fmi3Warning) return fail(c, s);
        if (s > status) status = s;
        c->s.r[slot] = x;
    }
    return status;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetInt32, GET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_INTEGER, valueReferences[k], 0, &slot)) return fail(c, fmi3Error);
        values[k] = c->s.i[slot];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3SetInt32, SET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_INTEGER, valueReferences[k], 1, &slot)) return fail(c, fmi3Error);
        c->s.i[slot] = values[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetBoolean, GET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_BOOLEAN, valueReferences[k], 0, &slot)) return fail(c, fmi3Error);
        values[k] = c->s.b[slot] != 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3SetBoolean, SET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_BOOLEAN, valueReferences[k], 1, &slot)) return fail(c, fmi3Error);
        c->s.b[slot] = values[k] ? 1 : 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3String values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetString, GET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_STRING, valueReferences[k], 0, &slot)) return fail(c, fmi3Error);
        values[k] = c->str[slot] ? c->str[slot] : "";
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3String values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3SetString, SET);
    if (!arrays_ok(c, function, nValueReferences, valueReferences, nValues, values)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        int slot;
        if (!resolve(c, function, T_STRING, valueReferences[k], 1, &slot)) return fail(c, fmi3Error);
        char *copy = fmu_strdup(values[k] ? values[k] : "");
        if (!copy) return fail(c, fmi3Error);
        free(c->str[slot]);
        c->str[slot] = copy;
    }
    return fmi3OK;
}

/* The types this FMU has no variable of: nothing to get or set; a value reference is a fault. */
static fmi3Status no_variables(FmuInstance *c, const char *function, const char *type,
                               const fmi3ValueReference valueReferences[], size_t nValueReferences)
{
    if (nValueReferences == 0) return fmi3OK;
    fmu_log(c, fmi2Error, error_category(), "%s: no %s variable has value reference %u (this FMU has none)",
            function, type, valueReferences ? valueReferences[0] : 0u);
    return fail(c, fmi3Error);
}

#define NO_VARIABLES(name, mask, type, value_type)                                     \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                    size_t nValueReferences, value_type values[], size_t nValues)      \
    {                                                                                  \
        BEGIN_FUNCTION(name, mask);                                                    \
        (void)values;                                                                  \
        (void)nValues;                                                                 \
        return no_variables(c, function, type, valueReferences, nValueReferences);     \
    }
NO_VARIABLES(fmi3GetFloat32, GET, "Float32", fmi3Float32)
NO_VARIABLES(fmi3GetInt8, GET, "Int8", fmi3Int8)
NO_VARIABLES(fmi3GetUInt8, GET, "UInt8", fmi3UInt8)
NO_VARIABLES(fmi3GetInt16, GET, "Int16", fmi3Int16)
NO_VARIABLES(fmi3GetUInt16, GET, "UInt16", fmi3UInt16)
NO_VARIABLES(fmi3GetUInt32, GET, "UInt32", fmi3UInt32)
NO_VARIABLES(fmi3GetInt64, GET, "Int64", fmi3Int64)
NO_VARIABLES(fmi3GetUInt64, GET, "UInt64", fmi3UInt64)
NO_VARIABLES(fmi3SetFloat32, SET, "Float32", const fmi3Float32)
NO_VARIABLES(fmi3SetInt8, SET, "Int8", const fmi3Int8)
NO_VARIABLES(fmi3SetUInt8, SET, "UInt8", const fmi3UInt8)
NO_VARIABLES(fmi3SetInt16, SET, "Int16", const fmi3Int16)
NO_VARIABLES(fmi3SetUInt16, SET, "UInt16", const fmi3UInt16)
NO_VARIABLES(fmi3SetUInt32, SET, "UInt32", const fmi3UInt32)
NO_VARIABLES(fmi3SetInt64, SET, "Int64", const fmi3Int64)
NO_VARIABLES(fmi3SetUInt64, SET, "UInt64", const fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetBinary, GET);
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(c, function, "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                         size_t nValues)
{
    BEGIN_FUNCTION(fmi3SetBinary, SET);
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(c, function, "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    BEGIN_FUNCTION(fmi3GetClock, GET);
    (void)values;
    return no_variables(c, function, "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    BEGIN_FUNCTION(fmi3SetClock, SET);
    (void)values;
    return no_variables(c, function, "Clock", valueReferences, nValueReferences);
}

/* ---------------------------------------------------------------- stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    BEGIN_FUNCTION(fmi3DoStep, fmi3DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!pointer_ok(c, function, eventHandlingNeeded, "eventHandlingNeeded") ||
        !pointer_ok(c, function, terminateSimulation, "terminateSimulation") ||
        !pointer_ok(c, function, earlyReturn, "earlyReturn") ||
        !pointer_ok(c, function, lastSuccessfulTime, "lastSuccessfulTime"))
        return fail(c, fmi3Error);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->s.time;
    double t = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: the communication point must be finite and the step size positive (t=%g, h=%g)",
                function, t, h);
        return fail(c, fmi3Error);
    }
    if (!(t + h > t)) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: the step size %g is too small to advance the time %.17g (below its resolution)",
                function, h, t);
        return fail(c, fmi3Error);
    }
    /* as in fmi2_cs.c: the tolerance scales with the step and the clock */
    double tol = 1e-6 * h + 16.0 * 2.220446049250313e-16 * fabs(c->s.time);
    if (fabs(t - c->s.time) > tol) {
        fmu_log(c, fmi2Error, error_category(),
                "%s: communication point %.17g does not match the FMU time %.17g", function, t, c->s.time);
        return fail(c, fmi3Error);
    }
    fmi3Status status = (fmi3Status)model_do_step(c, t, h);
    if (status > fmi3Warning) return fail(c, status);
    c->s.time = t + h;
    *lastSuccessfulTime = c->s.time;
    return status;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    BEGIN_FUNCTION(fmi3EnterStepMode, UNSUPPORTED);
    return unsupported(c, function, "no Event Mode: the FMU is in Step Mode after initialization");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    BEGIN_FUNCTION(fmi3GetOutputDerivatives, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(c, function, "maxOutputDerivativeOrder is 0");
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN_FUNCTION(fmi3GetFMUState, STATE);
    if (!pointer_ok(c, function, FMUState, "FMUState")) return fmi3Error;
    FmuSnapshot *snap = *FMUState ? (FmuSnapshot *)*FMUState : malloc(sizeof *snap);
    if (!snap) return fmi3Error;
    memcpy(snap, &c->s, sizeof *snap);
    *FMUState = snap;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    BEGIN_FUNCTION(fmi3SetFMUState, STATE);
    if (!FMUState) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is NULL", function);
        return fmi3Error;
    }
    const FmuSnapshot *snap = FMUState;
    if ((snap->call_state & ANY_STATE) == 0 || (snap->call_state & (snap->call_state - 1)) != 0 ||
        !isfinite(snap->time) || !isfinite(snap->start_time)) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is corrupt (call-sequence state %d, time %g)",
                function, (int)snap->call_state, snap->time);
        return fmi3Error;
    }
    for (int k = 0; k < N_REAL; k++) {
        const int kind = REAL_VARS[k].causality;
        if ((kind == CAUS_INPUT || kind == CAUS_PARAMETER) && !isfinite(snap->r[k])) {
            fmu_log(c, fmi2Error, error_category(), "%s: the state is corrupt ('%s' = %g, must be finite)",
                    function, REAL_VARS[k].name, snap->r[k]);
            return fmi3Error;
        }
    }
    FmuSnapshot *backup = malloc(sizeof *backup);
    if (!backup) return fmi3Error;
    memcpy(backup, &c->s, sizeof *backup);
    memcpy(&c->s, snap, sizeof c->s);
    fmi3Status status = fmi3OK;
    if (model_check_snapshot(c) != fmi2OK) { /* it does not fit: the instance stays as it was */
        memcpy(&c->s, backup, sizeof c->s);
        status = fmi3Error;
    }
    free(backup);
    return status;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN_FUNCTION(fmi3FreeFMUState, STATE);
    if (!pointer_ok(c, function, FMUState, "FMUState")) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

/* Serialized layout, as the FMI 2.0 build's with its own magic: magic, version, token length,
 * payload size, token bytes, payload: the snapshot, then the build's fingerprint. */
#define FINGERPRINT_LENGTH ((int)(sizeof BUILD_FINGERPRINT - 1))
#define PAYLOAD_SIZE (sizeof(FmuSnapshot) + (size_t)FINGERPRINT_LENGTH)
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint32_t token_length;
    uint32_t payload_size;
} SnapshotHeader;

static size_t serialized_size(void) { return sizeof(SnapshotHeader) + strlen(MODEL_GUID) + PAYLOAD_SIZE; }

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN_FUNCTION(fmi3SerializedFMUStateSize, STATE);
    (void)FMUState;
    if (!pointer_ok(c, function, size, "size")) return fmi3Error;
    *size = serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    BEGIN_FUNCTION(fmi3SerializeFMUState, STATE);
    if (!FMUState || !serializedState || size < serialized_size()) {
        fmu_log(c, fmi2Error, error_category(), "%s: buffer of %zu bytes, %zu needed", function, size,
                serialized_size());
        return fmi3Error;
    }
    SnapshotHeader h = {SNAPSHOT_MAGIC, SNAPSHOT_VERSION, (uint32_t)strlen(MODEL_GUID),
                        (uint32_t)PAYLOAD_SIZE};
    memcpy(serializedState, &h, sizeof h);
    memcpy(serializedState + sizeof h, MODEL_GUID, h.token_length);
    memcpy(serializedState + sizeof h + h.token_length, FMUState, sizeof(FmuSnapshot));
    memcpy(serializedState + sizeof h + h.token_length + sizeof(FmuSnapshot), BUILD_FINGERPRINT,
           FINGERPRINT_LENGTH);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    BEGIN_FUNCTION(fmi3DeserializeFMUState, STATE);
    if (!pointer_ok(c, function, FMUState, "FMUState")) return fmi3Error;
    SnapshotHeader h;
    const char *why = NULL;
    const fmi3Byte *other_build = NULL; /* the fingerprint of a state from another build */
    if (!serializedState || size < sizeof h) {
        why = "shorter than its header";
    } else {
        memcpy(&h, serializedState, sizeof h);
        if (h.magic != SNAPSHOT_MAGIC)
            why = "not an FMU state of this project's FMI 3.0 builds (bad magic number)";
        else if (h.version != SNAPSHOT_VERSION)
            why = "of another format version";
        else if (h.token_length != strlen(MODEL_GUID) || size < sizeof h + h.token_length ||
                 memcmp(serializedState + sizeof h, MODEL_GUID, h.token_length) != 0)
            why = "from another FMU (instantiationToken differs)";
        else if (h.payload_size != PAYLOAD_SIZE || size != serialized_size())
            why = "truncated or of another size";
        else if (memcmp(serializedState + size - FINGERPRINT_LENGTH, BUILD_FINGERPRINT, FINGERPRINT_LENGTH) !=
                 0)
            other_build = serializedState + size - FINGERPRINT_LENGTH;
    }
    if (other_build) {
        fmu_log(c, fmi2Error, error_category(), "%s: the state is from build %.*s, this FMU is build %s",
                function, FINGERPRINT_LENGTH, (const char *)other_build, BUILD_FINGERPRINT);
        return fmi3Error;
    }
    if (why) {
        fmu_log(c, fmi2Error, error_category(), "%s: the %zu-byte state is %s", function, size, why);
        return fmi3Error;
    }
    FmuSnapshot *snap = *FMUState ? (FmuSnapshot *)*FMUState : malloc(sizeof *snap);
    if (!snap) return fmi3Error;
    memcpy(snap, serializedState + sizeof h + h.token_length, sizeof *snap);
    *FMUState = snap;
    return fmi3OK;
}

/* ---------------------------------------------------------------- what these FMUs do not have */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    BEGIN_FUNCTION(fmi3GetNumberOfVariableDependencies, UNSUPPORTED);
    (void)valueReference;
    (void)nDependencies;
    return unsupported(c, function, "the dependencies are in ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    BEGIN_FUNCTION(fmi3GetVariableDependencies, UNSUPPORTED);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(c, function, "the dependencies are in ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    BEGIN_FUNCTION(fmi3GetDirectionalDerivative, UNSUPPORTED);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(c, function, "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity)
{
    BEGIN_FUNCTION(fmi3GetAdjointDerivative, UNSUPPORTED);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(c, function, "providesAdjointDerivatives is false");
}

/* The functions of one argument that only say why not. */
#define UNSUPPORTED_FUNCTION(name, why)       \
    fmi3Status name(fmi3Instance instance)    \
    {                                         \
        BEGIN_FUNCTION(name, UNSUPPORTED);    \
        return unsupported(c, function, why); \
    }
UNSUPPORTED_FUNCTION(fmi3EnterConfigurationMode, "the FMU has no structural parameters")
UNSUPPORTED_FUNCTION(fmi3ExitConfigurationMode, "the FMU has no structural parameters")
UNSUPPORTED_FUNCTION(fmi3EvaluateDiscreteStates, "providesEvaluateDiscreteStates is false")
UNSUPPORTED_FUNCTION(fmi3EnterContinuousTimeMode, "Model Exchange: this FMU is Co-Simulation only")

#define NO_CLOCKS "the FMU has no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    BEGIN_FUNCTION(fmi3GetIntervalDecimal, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    BEGIN_FUNCTION(fmi3GetIntervalFraction, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    BEGIN_FUNCTION(fmi3GetShiftDecimal, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    BEGIN_FUNCTION(fmi3GetShiftFraction, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    BEGIN_FUNCTION(fmi3SetIntervalDecimal, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    BEGIN_FUNCTION(fmi3SetIntervalFraction, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    BEGIN_FUNCTION(fmi3SetShiftDecimal, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    BEGIN_FUNCTION(fmi3SetShiftFraction, UNSUPPORTED);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(c, function, NO_CLOCKS);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    BEGIN_FUNCTION(fmi3UpdateDiscreteStates, UNSUPPORTED);
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return unsupported(c, function, "hasEventMode is false");
}

#define NO_ME "Model Exchange: this FMU is Co-Simulation only"

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    BEGIN_FUNCTION(fmi3CompletedIntegratorStep, UNSUPPORTED);
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return unsupported(c, function, NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    BEGIN_FUNCTION(fmi3SetTime, UNSUPPORTED);
    (void)time;
    return unsupported(c, function, NO_ME);
}

/* The Model Exchange functions on an array of Float64 with its length. */
#define NO_MODEL_EXCHANGE(name, value_type)                               \
    fmi3Status name(fmi3Instance instance, value_type values[], size_t n) \
    {                                                                     \
        BEGIN_FUNCTION(name, UNSUPPORTED);                                \
        (void)values;                                                     \
        (void)n;                                                          \
        return unsupported(c, function, NO_ME);                           \
    }
NO_MODEL_EXCHANGE(fmi3SetContinuousStates, const fmi3Float64)
NO_MODEL_EXCHANGE(fmi3GetContinuousStateDerivatives, fmi3Float64)
NO_MODEL_EXCHANGE(fmi3GetEventIndicators, fmi3Float64)
NO_MODEL_EXCHANGE(fmi3GetContinuousStates, fmi3Float64)
NO_MODEL_EXCHANGE(fmi3GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    BEGIN_FUNCTION(fmi3GetNumberOfEventIndicators, UNSUPPORTED);
    (void)nEventIndicators;
    return unsupported(c, function, NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    BEGIN_FUNCTION(fmi3GetNumberOfContinuousStates, UNSUPPORTED);
    (void)nContinuousStates;
    return unsupported(c, function, NO_ME);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    BEGIN_FUNCTION(fmi3ActivateModelPartition, UNSUPPORTED);
    (void)clockReference;
    (void)activationTime;
    return unsupported(c, function, "Scheduled Execution: this FMU is Co-Simulation only");
}
