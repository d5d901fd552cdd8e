/* The binary of the drive FMU (srm-cosim export-fmu): every FMI 2.0 Co-Simulation function,
 * forwarded to fmu_manipulation_toolbox's container runtime stored beside it
 * (<modelIdentifier>_container.<ext>). The runtime's logger messages pass through the shim,
 * which forwards each to the importer unchanged except the three start-up notes the runtime
 * logs on every fmi2Instantiate with a status they do not have (RUNTIME_NOTES): those reach the
 * importer only with debug logging on, as fmi2OK notes (docs/interop.md). Per-instance data only. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_host.h"
#include "fmu_util.h"
#include "shim_runtime.h"

/* What fmu_manipulation_toolbox 2.0's container runtime logs on every fmi2Instantiate whatever
 * the importer asked, with category "Error": its version (fmi2Warning), its solver's start
 * (fmi2Error, though nothing failed and fmi2Instantiate returns the instance) and its stepping
 * mode (fmi2Warning, one of three). Matched whole: any other text, an error of an embedded FMU
 * included, is forwarded as the runtime gave it. */
static const char *const RUNTIME_NOTES[] = {
    "FMUContainer 'V2.0'",
    "Solver configure....",
    "Container use SEQUENTIAL mode.",
    "Container use PARALLEL mode with MONO thread.",
    "Container use PARALLEL mode with MULTI thread",
};
/* the categories the container declares: its notes go out as information, the shim's own
 * messages as errors */
static const char INFO_CATEGORY[] = "Info";
static const char ERROR_CATEGORY[] = "Error";

/* One instance: the runtime's library and functions, the importer's callbacks, the callbacks the
 * runtime was given (their environment is this instance), the runtime's own instance, and
 * whether the importer asked for the runtime's notes (debug logging on, category Info or all). */
typedef struct {
    HostFmi2 runtime;
    fmi2CallbackFunctions importer;
    fmi2CallbackFunctions inner;
    fmi2Component component;
    int notes_on;
} ShimInstance;

/* ------------------------------------------------------------------------------ messages */

/* The message `format` with its arguments, in a new heap string (NULL if out of memory). */
static char *format_message(const char *format, va_list args)
{
    char small[512];
    va_list again;
    va_copy(again, args);
    int n = vsnprintf(small, sizeof small, format, args);
    char *text = NULL;
    if (n >= 0) text = malloc((size_t)n + 1);
    if (text && (size_t)n < sizeof small)
        memcpy(text, small, (size_t)n + 1);
    else if (text)
        vsnprintf(text, (size_t)n + 1, format, again);
    va_end(again);
    return text;
}

/* Passes the finished text to the importer's logger as its format string ('%' escaped, so an
 * importer that formats it prints the text as it is, one that does not gets no stray '%'). */
static void forward_text(const ShimInstance *s, fmi2String instance, fmi2Status status, fmi2String category,
                         const char *text)
{
    size_t room = 2 * strlen(text) + 1;
    char *escaped = malloc(room);
    if (!escaped) return;
    fmu_escape_percent(text, escaped, room);
    s->importer.logger(s->importer.componentEnvironment, instance, status, category, escaped);
    free(escaped);
}

static int is_runtime_note(const char *text)
{
    for (size_t k = 0; k < sizeof RUNTIME_NOTES / sizeof RUNTIME_NOTES[0]; k++)
        if (strcmp(text, RUNTIME_NOTES[k]) == 0) return 1;
    return 0;
}

/* The logger the runtime gets: its environment is the instance. */
static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    const ShimInstance *s = env;
    if (!s || !s->importer.logger || !message) return;
    va_list args;
    va_start(args, message);
    char *text = format_message(message, args);
    va_end(args);
    if (text && !is_runtime_note(text))
        forward_text(s, instance, status, category, text);
    else if (text && s->notes_on)
        forward_text(s, instance, fmi2OK, INFO_CATEGORY, text);
    free(text);
}

/* The step-finished callback the runtime gets, when the importer gave one. */
static void shim_step_finished(fmi2ComponentEnvironment env, fmi2Status status)
{
    const ShimInstance *s = env;
    if (s && s->importer.stepFinished) s->importer.stepFinished(s->importer.componentEnvironment, status);
}

/* One line of the shim's own through the importer's logger, at error level. */
static void shim_error(const fmi2CallbackFunctions *functions, fmi2String instance, const char *format, ...)
{
    if (!functions->logger) return;
    char text[1536], escaped[3 * sizeof text];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    fmu_escape_percent(text, escaped, sizeof escaped);
    functions->logger(functions->componentEnvironment, instance ? instance : "?", fmi2Error, ERROR_CATEGORY,
                      escaped);
}

/* --------------------------------------------------------------------------- life cycle */

/* Opens the runtime and looks up every function the shim forwards: 0, or -1 after one line
 * through the importer's logger naming the file and what is missing. */
static int load_runtime(ShimInstance *s, const fmi2CallbackFunctions *functions, fmi2String instance)
{
    char path[4096], why[1024];
    s->runtime.library = shim_open_runtime(path, sizeof path, why, sizeof why);
    if (!s->runtime.library) {
        shim_error(functions, instance, "cannot load the container runtime %s: %s",
                   path[0] ? path : "(beside the shim)", why);
        return -1;
    }
    const char *missing = NULL;
#define SHIM_RESOLVE(name)                                                                              \
    if (!missing &&                                                                                     \
        shim_find_function(s->runtime.library, "fmi2" #name, &s->runtime.name, sizeof s->runtime.name)) \
        missing = "fmi2" #name;
    HOST_FMI2_FUNCTIONS(SHIM_RESOLVE)
#undef SHIM_RESOLVE
    if (missing) {
        shim_error(functions, instance, "the container runtime %s has no function %s", path, missing);
        shim_close_runtime(s->runtime.library);
        return -1;
    }
    return 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!functions) return NULL; /* no logger to say why: the runtime would refuse it too */
    ShimInstance *s = calloc(1, sizeof *s);
    if (!s) {
        shim_error(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    if (load_runtime(s, functions, instanceName) != 0) {
        free(s);
        return NULL;
    }
    /* fmi2CallbackFunctions has const members: both copies are written whole, once */
    const fmi2CallbackFunctions inner = {functions->logger ? shim_logger : NULL, functions->allocateMemory,
                                         functions->freeMemory,
                                         functions->stepFinished ? shim_step_finished : NULL, s};
    memcpy((void *)&s->importer, functions, sizeof *functions);
    memcpy((void *)&s->inner, &inner, sizeof inner);
    s->notes_on = loggingOn != fmi2False; /* the notes come during the runtime's fmi2Instantiate */
    s->component = s->runtime.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->inner,
                                          visible, loggingOn);
    if (!s->component) { /* the runtime has said why */
        shim_close_runtime(s->runtime.library);
        free(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    ShimInstance *s = c;
    if (!s) return;
    s->runtime.FreeInstance(s->component); /* it may still log: s lives until it returns */
    shim_close_runtime(s->runtime.library);
    free(s);
}

/* ------------------------------------------------------------------------------ forwarding */

/* Opens a forwarding function: `s`, the instance, or fmi2Error for a NULL one. */
#define UNWRAP(c)              \
    ShimInstance *const s = c; \
    if (!s) return fmi2Error

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    UNWRAP(c);
    int info = nCategories == 0;
    for (size_t k = 0; k < nCategories && categories; k++)
        if (categories[k] && strcmp(categories[k], INFO_CATEGORY) == 0) info = 1;
    s->notes_on = loggingOn != fmi2False && info;
    return s->runtime.SetDebugLogging(s->component, loggingOn, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    UNWRAP(c);
    return s->runtime.SetupExperiment(s->component, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                      stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    UNWRAP(c);
    return s->runtime.EnterInitializationMode(s->component);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    UNWRAP(c);
    return s->runtime.ExitInitializationMode(s->component);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    UNWRAP(c);
    return s->runtime.Terminate(s->component);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    UNWRAP(c);
    return s->runtime.Reset(s->component);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    UNWRAP(c);
    return s->runtime.GetReal(s->component, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    UNWRAP(c);
    return s->runtime.GetInteger(s->component, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    UNWRAP(c);
    return s->runtime.GetBoolean(s->component, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    UNWRAP(c);
    return s->runtime.GetString(s->component, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    UNWRAP(c);
    return s->runtime.SetReal(s->component, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    UNWRAP(c);
    return s->runtime.SetInteger(s->component, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    UNWRAP(c);
    return s->runtime.SetBoolean(s->component, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    UNWRAP(c);
    return s->runtime.SetString(s->component, vr, nvr, value);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    UNWRAP(c);
    return s->runtime.GetFMUstate(s->component, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    UNWRAP(c);
    return s->runtime.SetFMUstate(s->component, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    UNWRAP(c);
    return s->runtime.FreeFMUstate(s->component, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    UNWRAP(c);
    return s->runtime.SerializedFMUstateSize(s->component, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    UNWRAP(c);
    return s->runtime.SerializeFMUstate(s->component, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    UNWRAP(c);
    return s->runtime.DeSerializeFMUstate(s->component, serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    UNWRAP(c);
    return s->runtime.GetDirectionalDerivative(s->component, vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                               dvKnown, dvUnknown);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    UNWRAP(c);
    return s->runtime.SetRealInputDerivatives(s->component, vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    UNWRAP(c);
    return s->runtime.GetRealOutputDerivatives(s->component, vr, nvr, order, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    UNWRAP(c);
    return s->runtime.DoStep(s->component, currentCommunicationPoint, communicationStepSize,
                             noSetFMUStatePriorToCurrentPoint);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    UNWRAP(c);
    return s->runtime.CancelStep(s->component);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value)
{
    UNWRAP(c);
    return s->runtime.GetStatus(s->component, kind, value);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    UNWRAP(c);
    return s->runtime.GetRealStatus(s->component, kind, value);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value)
{
    UNWRAP(c);
    return s->runtime.GetIntegerStatus(s->component, kind, value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    UNWRAP(c);
    return s->runtime.GetBooleanStatus(s->component, kind, value);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value)
{
    UNWRAP(c);
    return s->runtime.GetStringStatus(s->component, kind, value);
}
