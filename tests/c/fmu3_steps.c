/* Runs an FMI 3.0 Co-Simulation library for a number of fixed steps and prints chosen Float64
 * outputs after every step, with 17 significant digits: fmu_steps.c for the FMI 3.0 builds. Built
 * natively and for Windows from this one file, so the same run of an FMU's x86_64-linux and
 * x86_64-windows binaries (the latter under wine) can be compared number for number
 * (tests/test_fmi3_builds.py). The items are read by the host layer's parser (fmi2_host.h).
 *
 * usage: fmu3_steps <library> <resource path> <instantiation token> <steps> <step size> [item]...
 *   r<vr>=<value>  set the Float64 <vr> in Initialization Mode (a parameter or an input)
 *   i<vr>=<value>  set the Int32 <vr> in Initialization Mode
 *   o<vr>          print the Float64 <vr> after every step
 * Prints one line per step: the step's end time, then the outputs in the order given. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_host.h"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes" /* the standard's preemption callbacks */
#endif
#include "fmi3FunctionTypes.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

typedef struct {
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3SetInt32TYPE *SetInt32;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3DoStepTYPE *DoStep;
    fmi3TerminateTYPE *Terminate;
    fmi3FreeInstanceTYPE *FreeInstance;
} Fmi3;

/* The address of a function of the library, copied into `slot` (ISO C converts neither dlsym's
 * object pointer nor a FARPROC to a function pointer; memcpy of the representation does). */
static int find(void *library, const char *name, void *slot, size_t size)
{
#ifdef _WIN32
    FARPROC symbol = GetProcAddress((HMODULE)library, name);
#else
    void *symbol = dlsym(library, name);
#endif
    if (!symbol) {
        fprintf(stderr, "fmu3_steps: the library has no %s\n", name);
        return -1;
    }
    memcpy(slot, &symbol, size);
    return 0;
}

#define FIND(name) find(library, "fmi3" #name, &fmi->name, sizeof fmi->name)

static int load(Fmi3 *fmi, const char *path)
{
#ifdef _WIN32
    void *library = (void *)LoadLibraryA(path);
#else
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
    if (!library) {
        fprintf(stderr, "fmu3_steps: cannot load %s\n", path);
        return -1;
    }
    return FIND(InstantiateCoSimulation) || FIND(EnterInitializationMode) || FIND(ExitInitializationMode) ||
           FIND(SetFloat64) || FIND(SetInt32) || FIND(GetFloat64) || FIND(DoStep) || FIND(Terminate) ||
           FIND(FreeInstance);
}

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, category, message);
}

/* The settings of items in Initialization Mode, r as Float64 and i as Int32. */
static int apply(const Fmi3 *fmi, fmi3Instance c, const HostItems *items)
{
    for (size_t k = 0; k < items->n_setting; k++) {
        const HostSetting *s = &items->setting[k];
        fmi3ValueReference vr = s->vr;
        fmi3Status status;
        if (s->kind == 'r') {
            status = fmi->SetFloat64(c, &vr, 1, &s->value, 1);
        } else {
            fmi3Int32 value = (fmi3Int32)s->value;
            status = fmi->SetInt32(c, &vr, 1, &value, 1);
        }
        if (status > fmi3Warning) return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr,
                "usage: %s <library> <resource path> <token> <steps> <step size> [rVR=V iVR=V oVR]...\n",
                argv[0]);
        return 1;
    }
    static HostItems items;
    static Fmi3 fmi;
    const long steps = atol(argv[4]);
    const double h = atof(argv[5]);
    if (host_read_items(argc - 6, argv + 6, "rio", &items)) return 1;
    if (load(&fmi, argv[1])) return 2;
    fmi3Instance c = fmi.InstantiateCoSimulation("fmu3_steps", argv[3], argv[2], fmi3False, fmi3False,
                                                 fmi3False, fmi3False, NULL, 0, NULL, log_message, NULL);
    if (!c) return 3;
    if (fmi.EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) > fmi3Warning ||
        apply(&fmi, c, &items) || fmi.ExitInitializationMode(c) > fmi3Warning)
        return 4;
    double out[HOST_MAX_ITEMS];
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    for (long k = 0; k < steps; k++) {
        /* the communication point as t0 + k h, as the FMUs count time */
        if (fmi.DoStep(c, (double)k * h, h, fmi3True, &event, &terminate, &early, &last) ||
            fmi.GetFloat64(c, items.output_vr, items.n_output, out, items.n_output))
            return 5;
        printf("%.17g", (double)(k + 1) * h);
        for (size_t j = 0; j < items.n_output; j++) printf(" %.17g", out[j]);
        printf("\n");
    }
    fmi.Terminate(c);
    fmi.FreeInstance(c);
    return 0;
}
