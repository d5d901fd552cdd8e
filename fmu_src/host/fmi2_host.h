/* The host side of FMI 2.0 Co-Simulation, once for every C program that loads an FMU's shared
 * library: the bench drivers (benchmarks/c/), the test drivers (tests/c/). What is here:
 *
 * - the function table: HostFmi2, every fmi2 function of the standard, with the types of
 *   fmi2FunctionTypes.h;
 * - the loader: host_load opens the library (dlopen, or LoadLibrary on Windows) and fills the
 *   table, host_unload closes it;
 * - the logger: host_logger, one line on stderr per message; HOST_CALLBACKS carries it;
 * - the item parser: host_read_item reads the drivers' command-line items
 *   (r<vr>=<value> i<vr>=<value> b<vr>=<0|1> s<vr>=<text> u<vr>=<lo>:<hi> o<vr>),
 *   host_apply_settings sets the settings among them;
 * - host_instantiate and host_initialize: instantiation and initialization mode as every driver
 *   does them.
 *
 * No global mutable state: the table and the items belong to the caller. The stepping kernel
 * (srm_kernel.h) is the other host library of this folder. */
#ifndef FMI2_HOST_H
#define FMI2_HOST_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"

/* Every function of the FMI 2.0 Co-Simulation interface (the common ones, then the
 * Co-Simulation ones): X(name) for fmi2<name>, of type fmi2<name>TYPE. */
#define HOST_FMI2_FUNCTIONS(X)  \
    X(GetTypesPlatform)         \
    X(GetVersion)               \
    X(SetDebugLogging)          \
    X(Instantiate)              \
    X(FreeInstance)             \
    X(SetupExperiment)          \
    X(EnterInitializationMode)  \
    X(ExitInitializationMode)   \
    X(Terminate)                \
    X(Reset)                    \
    X(GetReal)                  \
    X(GetInteger)               \
    X(GetBoolean)               \
    X(GetString)                \
    X(SetReal)                  \
    X(SetInteger)               \
    X(SetBoolean)               \
    X(SetString)                \
    X(GetFMUstate)              \
    X(SetFMUstate)              \
    X(FreeFMUstate)             \
    X(SerializedFMUstateSize)   \
    X(SerializeFMUstate)        \
    X(DeSerializeFMUstate)      \
    X(GetDirectionalDerivative) \
    X(SetRealInputDerivatives)  \
    X(GetRealOutputDerivatives) \
    X(DoStep)                   \
    X(CancelStep)               \
    X(GetStatus)                \
    X(GetRealStatus)            \
    X(GetIntegerStatus)         \
    X(GetBooleanStatus)         \
    X(GetStringStatus)

#define HOST_FMI2_MEMBER(name) fmi2##name##TYPE *name;

/* One loaded FMU library: its handle and its functions, table->DoStep(c, t, h, fmi2True). */
typedef struct {
    void *library;
    HOST_FMI2_FUNCTIONS(HOST_FMI2_MEMBER)
} HostFmi2;

/* Opens the shared library at `path` and looks up every function of the table: 0, or -1 with the
 * library closed and the reason on stderr ("cannot load <path>: ..." or "<path> has no
 * fmi2<name>"). */
int host_load(HostFmi2 *fmi, const char *path);

/* Closes the library of a table host_load filled; the table is cleared. */
void host_unload(HostFmi2 *fmi);

/* The fmi2CallbackLogger of every driver: "[<instance> <status> <category>] <message>" on
 * stderr, the message being a format string for the arguments after it, as FMI 2.0 has it. */
void host_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                 fmi2String message, ...);

/* host_logger, calloc and free, no step-finished callback, no environment. */
extern const fmi2CallbackFunctions HOST_CALLBACKS;

/* fmi2Instantiate as a Co-Simulation slave, with HOST_CALLBACKS, not visible, logging off. */
fmi2Component host_instantiate(const HostFmi2 *fmi, fmi2String name, fmi2String guid, fmi2String resources);

/* ---------------------------------------------------------------------------------- items */

#define HOST_MAX_ITEMS 512 /* of each kind: settings, inputs, outputs */

/* A value set in initialization mode: r (Real), i (Integer), b (Boolean) or s (String). */
typedef struct {
    char kind;
    fmi2ValueReference vr;
    double value;     /* r, i, b (i and b converted from it) */
    const char *text; /* s: points into the item it was read from */
} HostSetting;

/* What a driver's items ask for: the settings in the order given, the inputs it draws anew
 * before every step (u<vr>=<lo>:<hi>), the Real outputs it reads after every step (o<vr>). */
typedef struct {
    HostSetting setting[HOST_MAX_ITEMS];
    size_t n_setting;
    fmi2ValueReference input_vr[HOST_MAX_ITEMS];
    double input_lo[HOST_MAX_ITEMS], input_hi[HOST_MAX_ITEMS];
    size_t n_input;
    fmi2ValueReference output_vr[HOST_MAX_ITEMS];
    size_t n_output;
} HostItems;

/* Reads one item of a kind among `kinds` (letters of "ribsuo") into items: 0, or -1 with
 * "cannot read <item>" on stderr (another kind, a malformed one, or one too many). The text of
 * an s item is not copied: `item` must live as long as items. */
int host_read_item(const char *item, const char *kinds, HostItems *items);

/* host_read_item over argv[0 .. argc-1]: 0 if every one is read. */
int host_read_items(int argc, char **argv, const char *kinds, HostItems *items);

/* Sets the settings of items one by one in the order given: the worst status, stopping at the
 * first above fmi2Warning. */
fmi2Status host_apply_settings(const HostFmi2 *fmi, fmi2Component c, const HostItems *items);

/* fmi2SetupExperiment (no tolerance; start, and stop if stop_defined), fmi2EnterInitializationMode,
 * the settings of items (NULL: none), fmi2ExitInitializationMode: the worst status, stopping at the
 * first above fmi2Warning. */
fmi2Status host_initialize(const HostFmi2 *fmi, fmi2Component c, double start, fmi2Boolean stop_defined,
                           double stop, const HostItems *items);

#endif
