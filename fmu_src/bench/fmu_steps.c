/* Runs any FMI 2.0 Co-Simulation library for a number of fixed steps and prints chosen Real
 * outputs after every step, with 17 significant digits (every double exactly). Built natively
 * and for Windows from this one file, so the same run of an FMU's linux64 and win64 binaries
 * (the latter under wine) can be compared number for number (tests/test_binaries.py).
 *
 * usage: fmu_steps <library> <resources URI> <GUID> <steps> <step size> [setting | output]...
 *   r<vr>=<value>  set the Real <vr> in initialization mode (a parameter or an input)
 *   i<vr>=<value>  set the Integer <vr> in initialization mode
 *   o<vr>          print the Real <vr> after every step
 * Prints one line per step: the step's end time, then the outputs in the order given. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#define MAX_VARIABLES 64

static void *open_library(const char *path)
{
#ifdef _WIN32
    return (void *)LoadLibraryA(path);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

/* Copies the address of `name` into the function pointer at `function` (of `size` bytes); 0 if
 * found. dlsym gives an object pointer and GetProcAddress a FARPROC: ISO C converts neither to
 * another function type, and both platforms give them one representation, so bytes are copied. */
static int find_function(void *library, const char *name, void *function, size_t size)
{
#ifdef _WIN32
    FARPROC symbol = GetProcAddress((HMODULE)library, name);
#else
    void *symbol = dlsym(library, name);
#endif
    if (!symbol || size != sizeof symbol) {
        fprintf(stderr, "missing %s\n", name);
        return -1;
    }
    memcpy(function, &symbol, size);
    return 0;
}

/* Declares `fmi2<name>TYPE *name` and looks it up; returns 2 from main if it is missing. */
#define LOAD(lib, name)            \
    fmi2##name##TYPE *name = NULL; \
    if (find_function(lib, "fmi2" #name, (void *)&name, sizeof name)) return 2

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

typedef struct {
    fmi2ValueReference real_vr[MAX_VARIABLES], int_vr[MAX_VARIABLES], out_vr[MAX_VARIABLES];
    fmi2Real real[MAX_VARIABLES], out[MAX_VARIABLES];
    fmi2Integer integer[MAX_VARIABLES];
    size_t n_real, n_int, n_out;
} Plan;

/* Reads the settings and outputs of argv; 0 if every one parses. */
static int read_plan(int argc, char **argv, Plan *plan)
{
    memset(plan, 0, sizeof *plan);
    for (int k = 0; k < argc; k++) {
        const char *a = argv[k];
        unsigned vr;
        double value;
        int n = 0;
        if (plan->n_real == MAX_VARIABLES || plan->n_int == MAX_VARIABLES || plan->n_out == MAX_VARIABLES)
            return -1;
        if (sscanf(a, "r%u=%lf%n", &vr, &value, &n) == 2 && a[n] == '\0') {
            plan->real_vr[plan->n_real] = vr;
            plan->real[plan->n_real++] = value;
        } else if (sscanf(a, "i%u=%lf%n", &vr, &value, &n) == 2 && a[n] == '\0') {
            plan->int_vr[plan->n_int] = vr;
            plan->integer[plan->n_int++] = (fmi2Integer)value;
        } else if (sscanf(a, "o%u%n", &vr, &n) == 1 && a[n] == '\0') {
            plan->out_vr[plan->n_out++] = vr;
        } else {
            fprintf(stderr, "cannot read %s\n", a);
            return -1;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr,
                "usage: %s <library> <resources URI> <GUID> <steps> <step size> [rVR=V iVR=V oVR]...\n",
                argv[0]);
        return 1;
    }
    static Plan plan;
    const long steps = atol(argv[4]);
    const double h = atof(argv[5]);
    if (read_plan(argc - 6, argv + 6, &plan)) return 1;
    void *lib = open_library(argv[1]);
    if (!lib) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 2;
    }
    LOAD(lib, Instantiate);
    LOAD(lib, SetupExperiment);
    LOAD(lib, EnterInitializationMode);
    LOAD(lib, ExitInitializationMode);
    LOAD(lib, SetReal);
    LOAD(lib, SetInteger);
    LOAD(lib, GetReal);
    LOAD(lib, DoStep);
    LOAD(lib, Terminate);
    LOAD(lib, FreeInstance);
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c =
        Instantiate("fmu_steps", fmi2CoSimulation, argv[3], argv[2], &callbacks, fmi2False, fmi2False);
    if (!c) return 3;
    if (SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || EnterInitializationMode(c) ||
        SetReal(c, plan.real_vr, plan.n_real, plan.real) ||
        SetInteger(c, plan.int_vr, plan.n_int, plan.integer) || ExitInitializationMode(c))
        return 4;
    for (long k = 0; k < steps; k++) {
        /* the communication point as t0 + k h, as the FMUs count time */
        if (DoStep(c, (double)k * h, h, fmi2True) || GetReal(c, plan.out_vr, plan.n_out, plan.out)) return 5;
        printf("%.17g", (double)(k + 1) * h);
        for (size_t j = 0; j < plan.n_out; j++) printf(" %.17g", plan.out[j]);
        printf("\n");
    }
    Terminate(c);
    FreeInstance(c);
    return 0;
}
