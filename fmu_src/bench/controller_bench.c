/* Replays recorded controller inputs through DPTCController's fmi2 functions, loaded with
 * dlopen, so that callgrind (--toggle-collect=fmi2DoStep) counts the instructions of one control
 * period without an interpreter around it. Driven by srm_cosim.bench_controller.
 *
 * usage: controller_bench <DPTCController.so> <resources URI> <GUID> <inputs file> <method> <n_alloc>
 * The inputs file starts with the value references of the six Real inputs (i[1..3], theta,
 * omega, T_ref_in) and of the Integers method, n_alloc and control_mode, then one line of the six
 * input values per period. Prints the number of periods run. */
#include <stdio.h>
#include <stdlib.h>

#include "bench_dl.h"
#include "fmi2Functions.h"

#define N_INPUTS 6
#define N_SETTINGS 3
#define PERIOD 1e-4 /* s, the controller's sample time */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

/* The value references at the head of the inputs file; 0 if they are all there. */
static int read_references(FILE *f, fmi2ValueReference *inputs, fmi2ValueReference *settings)
{
    for (int k = 0; k < N_INPUTS; k++)
        if (fscanf(f, "%u", &inputs[k]) != 1) return -1;
    for (int k = 0; k < N_SETTINGS; k++)
        if (fscanf(f, "%u", &settings[k]) != 1) return -1;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: %s <lib.so> <resources URI> <GUID> <inputs file> <method> <n_alloc>\n",
                argv[0]);
        return 1;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    BENCH_LOAD(lib, Instantiate);
    BENCH_LOAD(lib, SetupExperiment);
    BENCH_LOAD(lib, EnterInitializationMode);
    BENCH_LOAD(lib, ExitInitializationMode);
    BENCH_LOAD(lib, SetInteger);
    BENCH_LOAD(lib, SetReal);
    BENCH_LOAD(lib, DoStep);
    BENCH_LOAD(lib, FreeInstance);
    const fmi2CallbackFunctions callbacks = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c =
        Instantiate("bench", fmi2CoSimulation, argv[3], argv[2], &callbacks, fmi2False, fmi2False);
    if (!c) return 3;
    FILE *f = fopen(argv[4], "r");
    fmi2ValueReference inputs[N_INPUTS], settings[N_SETTINGS];
    if (!f || read_references(f, inputs, settings)) return 4;
    const fmi2Integer values[N_SETTINGS] = {atoi(argv[5]), atoi(argv[6]), 1}; /* control_mode 1: torque */
    if (SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || EnterInitializationMode(c) ||
        SetInteger(c, settings, N_SETTINGS, values) || ExitInitializationMode(c))
        return 5;
    double v[N_INPUTS];
    long periods = 0;
    while (fscanf(f, "%lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) == N_INPUTS) {
        if (SetReal(c, inputs, N_INPUTS, v) || DoStep(c, periods * PERIOD, PERIOD, fmi2True)) return 6;
        periods++;
    }
    fclose(f);
    printf("%ld\n", periods);
    FreeInstance(c);
    return 0;
}
