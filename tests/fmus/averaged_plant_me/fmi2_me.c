/* AveragedPlantME (test FMU): the FMI 2.0 Model Exchange API over the plant of averaged_plant.c.
 * Standalone: the shared layer fmu_src/common/fmi2_cs.c is Co-Simulation only; this file keeps its
 * conventions (call-sequence masks, the generated variable table, errors naming the variable).
 * Held mechanics (speed_mode 1): the speed state is omega_set itself, in the outputs, in
 * fmi2GetContinuousStates and in der(theta); its derivative is 0 and a value the integrator sets
 * for it is not used. */
#include "fmi2Functions.h"
#include "averaged_plant.h"
#include "fmu_util.h"
#include "model_vars.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SLOTS(n) ((n) > 0 ? (n) : 1)

/* Call-sequence states of FMI 2.0 ME (section 3.2.3), as bits so a mask can list the legal ones. */
typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INITIALIZATION = 1 << 1,
    ST_EVENT = 1 << 2,
    ST_CONTINUOUS = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5
} CallState;

#define ANY_STATE (ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define RUNNING (ST_EVENT | ST_CONTINUOUS)
#define READ_STATES (ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)

typedef struct {
    char *instance_name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    int category_on[N_LOG_CATEGORIES];
    CallState call_state;
    double time;
    double r[SLOTS(N_REAL)];
    int ints[SLOTS(N_INTEGER)];
    int fresh; /* outputs and derivatives in r[] follow the current states and inputs */
} Instance;

/* The states in the order of the state vector, and their derivatives. */
static const int STATE_SLOT[PLANT_STATES] = {V_psi_1, V_psi_2, V_psi_3, V_theta, V_omega};
static const int DERIVATIVE_SLOT[PLANT_STATES] = {V_der_psi_1, V_der_psi_2, V_der_psi_3, V_der_theta,
                                                  V_der_omega};
static const int DUTY_SLOT[PLANT_PHASES] = {V_duty_1, V_duty_2, V_duty_3};
static const int CURRENT_SLOT[PLANT_PHASES] = {V_i_1, V_i_2, V_i_3};
/* typical magnitudes (Wb, rad, rad/s), which scale the integrator's absolute tolerances */
static const double NOMINAL[PLANT_STATES] = {1.0, 1.0, 1.0, 1.0, 100.0};

/* ---------------------------------------------------------------- logging and call sequence */

static void log_message(Instance *c, fmi2Status status, int category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static void log_message(Instance *c, fmi2Status status, int category, const char *fmt, ...)
{
    if (!c || !c->logger) return;
    const int is_error = status == fmi2Error || status == fmi2Fatal;
    if (!is_error && (!c->logging_on || !c->category_on[category])) return;
    char text[1024], escaped[2048];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    fmu_escape_percent(text, escaped, sizeof escaped);
    c->logger(c->env, c->instance_name ? c->instance_name : "?", status, LOG_CATEGORY_NAMES[category],
              escaped);
}

static const char *state_name(CallState s)
{
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INITIALIZATION: return "initialization mode";
    case ST_EVENT: return "event mode";
    case ST_CONTINUOUS: return "continuous-time mode";
    case ST_TERMINATED: return "terminated";
    default: return "error";
    }
}

static int allowed(Instance *c, const char *function, int mask)
{
    if (!c) return 0;
    if (c->call_state & mask) return 1;
    log_message(c, fmi2Error, LOG_logStatusError, "%s: illegal call sequence (the FMU is in state %s)",
                function, state_name(c->call_state));
    return 0;
}

/* Opens every function that takes an instance: `c`, `function` (the name) and the state check. */
#define BEGIN_FUNCTION(name, mask)        \
    Instance *const c = comp;             \
    static const char function[] = #name; \
    if (!allowed(c, function, (mask))) return fmi2Error

static fmi2Status fail(Instance *c)
{
    c->call_state = ST_ERROR;
    return fmi2Error;
}

static int arrays_ok(Instance *c, const char *function, size_t n, const void *a, const void *b)
{
    if (n == 0 || (a && b)) return 1;
    log_message(c, fmi2Error, LOG_logStatusError, "%s: %zu values announced, but an array is NULL", function,
                n);
    return 0;
}

/* ---------------------------------------------------------------- the model */

static int held(const Instance *c) { return c->ints[VI_speed_mode] == 1; }

/* Before the end of initialization the calculated states follow their parameters. */
static void initial_states(Instance *c)
{
    c->r[V_theta] = c->r[V_theta_0];
    c->r[V_omega] = held(c) ? c->r[V_omega_set] : c->r[V_omega_0];
    c->fresh = 0;
}

static void update(Instance *c)
{
    if (c->call_state & (ST_INSTANTIATED | ST_INITIALIZATION)) initial_states(c);
    if (c->fresh) return;
    PlantInputs in = {{0.0},     c->r[V_T_load], c->r[V_omega_set], c->r[V_U_dc],
                      c->r[V_R], c->r[V_J],      c->r[V_B],         held(c)};
    double x[PLANT_STATES], dx[PLANT_STATES], guess[PLANT_PHASES];
    for (int p = 0; p < PLANT_PHASES; p++) {
        in.duty[p] = c->r[DUTY_SLOT[p]];
        guess[p] = c->r[CURRENT_SLOT[p]];
    }
    for (int k = 0; k < PLANT_STATES; k++) x[k] = c->r[STATE_SLOT[k]];
    PlantOutputs out;
    plant_evaluate(&in, x, guess, &out, dx);
    for (int p = 0; p < PLANT_PHASES; p++) c->r[CURRENT_SLOT[p]] = out.current[p];
    c->r[V_T_e] = out.torque;
    c->r[V_omega] = out.omega;
    for (int k = 0; k < PLANT_STATES; k++) c->r[DERIVATIVE_SLOT[k]] = dx[k];
    c->fresh = 1;
}

static fmi2Status check_parameters(Instance *c, const char *function)
{
    const char *why = NULL;
    if (!(c->r[V_J] > 0.0))
        why = "J must be positive";
    else if (!(c->r[V_R] >= 0.0))
        why = "R must not be negative";
    else if (!(c->r[V_B] >= 0.0))
        why = "B must not be negative";
    else if (c->ints[VI_speed_mode] != 0 && c->ints[VI_speed_mode] != 1)
        why = "speed_mode must be 0 (free) or 1 (held at omega_set)";
    if (!why) return fmi2OK;
    log_message(c, fmi2Error, LOG_logStatusError, "%s: %s", function, why);
    return fail(c);
}

/* ---------------------------------------------------------------- instantiation */

static void apply_start_values(Instance *c)
{
    for (int k = 0; k < N_REAL; k++) c->r[k] = REAL_VARS[k].real_start;
    for (int k = 0; k < N_INTEGER; k++) c->ints[k] = INTEGER_VARS[k].int_start;
    c->time = 0.0;
    c->call_state = ST_INSTANTIATED;
    c->fresh = 0;
}

static void free_instance(Instance *c)
{
    if (!c) return;
    free(c->instance_name);
    free(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation; /* no resources */
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* nobody to tell why */
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->instance_name = fmu_strdup(instanceName && *instanceName ? instanceName : "?");
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = 1;
    const char *why = NULL;
    if (!c->instance_name)
        why = "out of memory";
    else if (!instanceName || !*instanceName)
        why = "instanceName must be a non-empty string";
    else if (fmuType != fmi2ModelExchange)
        why = MODEL_IDENTIFIER_STRING " supports Model Exchange only";
    else if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0)
        why = "wrong GUID, expected " MODEL_GUID;
    if (why) {
        log_message(c, fmi2Error, LOG_logStatusError, "fmi2Instantiate: %s", why);
        free_instance(c);
        return NULL;
    }
    apply_start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { free_instance((Instance *)comp); }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[])
{
    BEGIN_FUNCTION(fmi2SetDebugLogging, ANY_STATE);
    if (!arrays_ok(c, function, n, categories, categories)) return fmi2Error;
    c->logging_on = loggingOn ? 1 : 0;
    for (int k = 0; k < N_LOG_CATEGORIES; k++) c->category_on[k] = n == 0;
    for (size_t j = 0; j < n; j++) {
        int found = 0;
        for (int k = 0; k < N_LOG_CATEGORIES; k++) {
            if (categories[j] && strcmp(categories[j], LOG_CATEGORY_NAMES[k]) == 0)
                c->category_on[k] = found = 1;
        }
        if (!found) {
            log_message(c, fmi2Error, LOG_logStatusError, "%s: unknown log category '%s'", function,
                        categories[j] ? categories[j] : "(null)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN_FUNCTION(fmi2SetupExperiment, ST_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        log_message(c, fmi2Error, LOG_logStatusError,
                    "%s: startTime must be finite and stopTime >= startTime (got %g, %g)", function,
                    startTime, stopTime);
        return fail(c);
    }
    c->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2EnterInitializationMode, ST_INSTANTIATED);
    c->call_state = ST_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2ExitInitializationMode, ST_INITIALIZATION);
    if (check_parameters(c, function) != fmi2OK) return fmi2Error;
    initial_states(c);
    update(c);
    c->call_state = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2Terminate, RUNNING | ST_ERROR);
    /* some importers terminate after an error: tolerated, the state stays "error" */
    if (c->call_state != ST_ERROR) c->call_state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2Reset, ANY_STATE);
    apply_start_values(c);
    return fmi2OK;
}

/* ---------------------------------------------------------------- variable access */

static int is_state_slot(int slot)
{
    for (int k = 0; k < PLANT_STATES; k++)
        if (STATE_SLOT[k] == slot) return 1;
    return 0;
}

/* Whether the Real in `slot` may be set now (FMI 2.0 ME table of section 3.2.3): inputs until
 * terminated; parameters and the flux states (initial exact) before the end of initialization. */
static int settable(const Instance *c, const VarInfo *v, int slot)
{
    const int before_start = (c->call_state & (ST_INSTANTIATED | ST_INITIALIZATION)) != 0;
    switch (v->causality) {
    case CAUS_INPUT: return (c->call_state & (ST_INSTANTIATED | ST_INITIALIZATION | RUNNING)) != 0;
    case CAUS_PARAMETER: return before_start;
    case CAUS_LOCAL: return before_start && is_state_slot(slot);
    default: return 0;
    }
}

static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean", "String"};

/* An unknown value reference, like every fault of a variable access, puts the instance in the error
 * state (FMI 2.0 section 2.1.3). */
static fmi2Status unknown_reference(Instance *c, const char *function, int type, fmi2ValueReference vr)
{
    log_message(c, fmi2Error, LOG_logStatusError, "%s: no %s variable has value reference %u", function,
                TYPE_NAME[type], vr);
    return fail(c);
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2GetReal, ANY_STATE);
    if (!arrays_ok(c, function, nvr, vr, value)) return fail(c);
    update(c);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] - REAL_VR_BASE >= (unsigned)N_REAL) return unknown_reference(c, function, 0, vr[k]);
        value[k] = c->r[vr[k] - REAL_VR_BASE];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN_FUNCTION(fmi2SetReal, ST_INSTANTIATED | ST_INITIALIZATION | RUNNING);
    if (!arrays_ok(c, function, nvr, vr, value)) return fail(c);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] - REAL_VR_BASE >= (unsigned)N_REAL) return unknown_reference(c, function, 0, vr[k]);
        const int slot = (int)(vr[k] - REAL_VR_BASE);
        const VarInfo *v = &REAL_VARS[slot];
        if (!settable(c, v, slot)) {
            log_message(c, fmi2Error, LOG_logStatusError, "%s: variable '%s' cannot be set in %s", function,
                        v->name, state_name(c->call_state));
            return fail(c);
        }
        if (!isfinite(value[k])) {
            log_message(c, fmi2Error, LOG_logStatusError, "%s: '%s' must be a finite number, got %g",
                        function, v->name, value[k]);
            return fail(c);
        }
        c->r[slot] = value[k];
    }
    c->fresh = 0;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    BEGIN_FUNCTION(fmi2GetInteger, ANY_STATE);
    if (!arrays_ok(c, function, nvr, vr, value)) return fail(c);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] - INTEGER_VR_BASE >= (unsigned)N_INTEGER) return unknown_reference(c, function, 1, vr[k]);
        value[k] = c->ints[vr[k] - INTEGER_VR_BASE];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    BEGIN_FUNCTION(fmi2SetInteger, ST_INSTANTIATED | ST_INITIALIZATION | RUNNING);
    if (!arrays_ok(c, function, nvr, vr, value)) return fail(c);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] - INTEGER_VR_BASE >= (unsigned)N_INTEGER) return unknown_reference(c, function, 1, vr[k]);
        const int slot = (int)(vr[k] - INTEGER_VR_BASE);
        if (!(c->call_state & (ST_INSTANTIATED | ST_INITIALIZATION))) { /* the only Integer is a parameter */
            log_message(c, fmi2Error, LOG_logStatusError, "%s: variable '%s' cannot be set in %s", function,
                        INTEGER_VARS[slot].name, state_name(c->call_state));
            return fail(c);
        }
        c->ints[slot] = value[k];
    }
    c->fresh = 0;
    return fmi2OK;
}

/* The model has no Boolean and no String variables: any value reference is unknown. */
static fmi2Status no_variables(Instance *c, const char *function, int type, const fmi2ValueReference vr[],
                               size_t nvr, const void *value)
{
    if (!arrays_ok(c, function, nvr, vr, value)) return fail(c);
    return nvr == 0 ? fmi2OK : unknown_reference(c, function, type, vr[0]);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    BEGIN_FUNCTION(fmi2GetBoolean, ANY_STATE);
    return no_variables(c, function, 2, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    BEGIN_FUNCTION(fmi2SetBoolean, ST_INSTANTIATED | ST_INITIALIZATION | RUNNING);
    return no_variables(c, function, 2, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN_FUNCTION(fmi2GetString, ANY_STATE);
    return no_variables(c, function, 3, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN_FUNCTION(fmi2SetString, ST_INSTANTIATED | ST_INITIALIZATION | RUNNING);
    return no_variables(c, function, 3, vr, nvr, value);
}

/* ---------------------------------------------------------------- Model Exchange */

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2EnterEventMode, RUNNING);
    c->call_state = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    BEGIN_FUNCTION(fmi2NewDiscreteStates, ST_EVENT);
    if (!arrays_ok(c, function, 1, info, info)) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    /* held: an event may have brought a new omega_set, the value of the speed state */
    info->valuesOfContinuousStatesChanged = held(c) ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    BEGIN_FUNCTION(fmi2EnterContinuousTimeMode, ST_EVENT);
    c->call_state = ST_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    BEGIN_FUNCTION(fmi2CompletedIntegratorStep, ST_CONTINUOUS);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!arrays_ok(c, function, 1, enterEventMode, terminateSimulation)) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    BEGIN_FUNCTION(fmi2SetTime, RUNNING);
    if (!isfinite(time)) {
        log_message(c, fmi2Error, LOG_logStatusError, "%s: the time must be finite, got %g", function, time);
        return fail(c);
    }
    c->time = time; /* the model is autonomous: nothing depends on it */
    return fmi2OK;
}

static int count_ok(Instance *c, const char *function, size_t n, size_t expected, const char *what)
{
    if (n == expected) return 1;
    log_message(c, fmi2Error, LOG_logStatusError, "%s: %zu %s, the model has %zu", function, n, what,
                expected);
    return 0;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    BEGIN_FUNCTION(fmi2SetContinuousStates, RUNNING);
    if (!count_ok(c, function, nx, PLANT_STATES, "states") || !arrays_ok(c, function, nx, x, x))
        return fail(c);
    for (int k = 0; k < PLANT_STATES; k++) {
        if (!isfinite(x[k])) {
            log_message(c, fmi2Error, LOG_logStatusError, "%s: state '%s' must be a finite number, got %g",
                        function, REAL_VARS[STATE_SLOT[k]].name, x[k]);
            return fail(c);
        }
    }
    for (int k = 0; k < PLANT_STATES; k++)
        c->r[STATE_SLOT[k]] = x[k]; /* held: update() puts omega_set back */
    c->fresh = 0;
    return fmi2OK;
}

/* Copies PLANT_STATES values of the given slots out, after update(). */
static fmi2Status get_vector(Instance *c, const char *function, const int slots[], fmi2Real out[], size_t n)
{
    if (!count_ok(c, function, n, PLANT_STATES, "values asked for") || !arrays_ok(c, function, n, out, out))
        return fail(c);
    update(c);
    for (int k = 0; k < PLANT_STATES; k++) out[k] = c->r[slots[k]];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    BEGIN_FUNCTION(fmi2GetContinuousStates, READ_STATES);
    return get_vector(c, function, STATE_SLOT, x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx)
{
    BEGIN_FUNCTION(fmi2GetDerivatives, READ_STATES);
    return get_vector(c, function, DERIVATIVE_SLOT, derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni)
{
    BEGIN_FUNCTION(fmi2GetEventIndicators, READ_STATES);
    (void)eventIndicators;
    return count_ok(c, function, ni, 0, "event indicators") ? fmi2OK : fail(c);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    BEGIN_FUNCTION(fmi2GetNominalsOfContinuousStates, ANY_STATE);
    if (!count_ok(c, function, nx, PLANT_STATES, "nominals asked for") ||
        !arrays_ok(c, function, nx, x_nominal, x_nominal))
        return fail(c);
    for (int k = 0; k < PLANT_STATES; k++) x_nominal[k] = NOMINAL[k];
    return fmi2OK;
}

/* ---------------------------------------------------------------- not supported */

static fmi2Status unsupported(Instance *c, const char *function, const char *why)
{
    log_message(c, fmi2Error, LOG_logStatusError, "%s: not supported (%s)", function, why);
    return fmi2Error;
}

#define NO_STATE "canGetAndSetFMUstate is false"

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2GetFMUstate, ANY_STATE);
    (void)state;
    return unsupported(c, function, NO_STATE);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    BEGIN_FUNCTION(fmi2SetFMUstate, ANY_STATE);
    (void)state;
    return unsupported(c, function, NO_STATE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2FreeFMUstate, ANY_STATE);
    (void)state;
    return unsupported(c, function, NO_STATE);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    BEGIN_FUNCTION(fmi2SerializedFMUstateSize, ANY_STATE);
    (void)state;
    (void)size;
    return unsupported(c, function, "canSerializeFMUstate is false");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    BEGIN_FUNCTION(fmi2SerializeFMUstate, ANY_STATE);
    (void)state;
    (void)bytes;
    (void)size;
    return unsupported(c, function, "canSerializeFMUstate is false");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN_FUNCTION(fmi2DeSerializeFMUstate, ANY_STATE);
    (void)serializedState;
    (void)size;
    (void)state;
    return unsupported(c, function, "canSerializeFMUstate is false");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    BEGIN_FUNCTION(fmi2GetDirectionalDerivative, ANY_STATE);
    (void)unknown;
    (void)nu;
    (void)known;
    (void)nk;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, function, "providesDirectionalDerivative is false");
}
