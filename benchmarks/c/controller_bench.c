/* Replays recorded controller inputs through DPTCController's fmi2 functions, loaded with the host
 * layer's loader (fmu_src/host/fmi2_host.h), so that callgrind (--toggle-collect=fmi2DoStep)
 * counts the instructions of one control period without an interpreter around it. Driven by
 * benchmarks.controller.
 *
 * usage: controller_bench <DPTCController.so> <resources URI> <GUID> <inputs file> <method> <n_alloc>
 * The inputs file starts with the value references of the six Real inputs (i[1..3], theta,
 * omega, T_ref_in) and of the Integers method, n_alloc and control_mode, then one line of the six
 * input values per period. Prints the number of periods run. */
#include <stdio.h>
#include <stdlib.h>

#include "fmi2_host.h"

#define N_INPUTS 6
#define N_SETTINGS 3
#define PERIOD 1e-4 /* s, the controller's sample time */

/* The value references at the head of the inputs file, the Integer settings given their values
 * (method, n_alloc, control_mode); 0 if they are all there. */
static int read_references(FILE *f, fmi2ValueReference *inputs, HostItems *items, const double *values)
{
    for (int k = 0; k < N_INPUTS; k++)
        if (fscanf(f, "%u", &inputs[k]) != 1) return -1;
    for (int k = 0; k < N_SETTINGS; k++) {
        HostSetting *s = &items->setting[items->n_setting++];
        *s = (HostSetting){'i', 0, values[k], NULL};
        if (fscanf(f, "%u", &s->vr) != 1) return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: %s <lib.so> <resources URI> <GUID> <inputs file> <method> <n_alloc>\n",
                argv[0]);
        return 1;
    }
    static HostFmi2 fmi;
    if (host_load(&fmi, argv[1])) return 2;
    fmi2Component c = host_instantiate(&fmi, "bench", argv[3], argv[2]);
    if (!c) return 3;
    FILE *f = fopen(argv[4], "r");
    fmi2ValueReference inputs[N_INPUTS];
    static HostItems items;
    const double values[N_SETTINGS] = {atoi(argv[5]), atoi(argv[6]), 1}; /* control_mode 1: torque */
    if (!f || read_references(f, inputs, &items, values)) return 4;
    if (host_initialize(&fmi, c, 0.0, fmi2False, 0.0, &items) != fmi2OK) return 5;
    double v[N_INPUTS];
    long periods = 0;
    while (fscanf(f, "%lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) == N_INPUTS) {
        if (fmi.SetReal(c, inputs, N_INPUTS, v) || fmi.DoStep(c, periods * PERIOD, PERIOD, fmi2True))
            return 6;
        periods++;
    }
    fclose(f);
    printf("%ld\n", periods);
    fmi.FreeInstance(c);
    host_unload(&fmi);
    return 0;
}
