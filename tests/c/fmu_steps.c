/* Runs any FMI 2.0 Co-Simulation library for a number of fixed steps and prints chosen Real
 * outputs after every step, with 17 significant digits (every double exactly). Built natively
 * and for Windows from this one file and the host layer (fmu_src/host/fmi2_host.h, whose loader
 * is LoadLibrary there), so the same run of an FMU's linux64 and win64 binaries (the latter under
 * wine) can be compared number for number (tests/test_binaries.py).
 *
 * usage: fmu_steps <library> <resources URI> <GUID> <steps> <step size> [item]...
 *   r<vr>=<value>  set the Real <vr> in initialization mode (a parameter or an input)
 *   i<vr>=<value>  set the Integer <vr> in initialization mode
 *   o<vr>          print the Real <vr> after every step
 * Prints one line per step: the step's end time, then the outputs in the order given. */
#include <stdio.h>
#include <stdlib.h>

#include "fmi2_host.h"

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr,
                "usage: %s <library> <resources URI> <GUID> <steps> <step size> [rVR=V iVR=V oVR]...\n",
                argv[0]);
        return 1;
    }
    static HostItems items;
    static HostFmi2 fmi;
    const long steps = atol(argv[4]);
    const double h = atof(argv[5]);
    if (host_read_items(argc - 6, argv + 6, "rio", &items)) return 1;
    if (host_load(&fmi, argv[1])) return 2;
    fmi2Component c = host_instantiate(&fmi, "fmu_steps", argv[3], argv[2]);
    if (!c) return 3;
    if (host_initialize(&fmi, c, 0.0, fmi2False, 0.0, &items) != fmi2OK) return 4;
    double out[HOST_MAX_ITEMS];
    for (long k = 0; k < steps; k++) {
        /* the communication point as t0 + k h, as the FMUs count time */
        if (fmi.DoStep(c, (double)k * h, h, fmi2True) || fmi.GetReal(c, items.output_vr, items.n_output, out))
            return 5;
        printf("%.17g", (double)(k + 1) * h);
        for (size_t j = 0; j < items.n_output; j++) printf(" %.17g", out[j]);
        printf("\n");
    }
    fmi.Terminate(c);
    fmi.FreeInstance(c);
    host_unload(&fmi);
    return 0;
}
