/* An FMU state carried from one process to another: `save` runs an FMU, serializes its state to
 * a file (fmi2GetFMUstate + fmi2SerializeFMUstate) and goes on stepping; `load`, in a fresh
 * process, initializes an instance the same way, restores the file (fmi2DeSerializeFMUstate +
 * fmi2SetFMUstate) and steps on from there. Both print the outputs of the steps after the state
 * in C99 hex floats (%a: every bit), so the two continuations compare as text
 * (tests/test_state_processes.py).
 *
 * usage: state_xproc save|load <library> <resources URI> <GUID> <state file> <steps before>
 *                    <steps after> <step size> [item]...
 *   r<vr>=<value>  i<vr>=<value>  s<vr>=<text>   set in initialization mode
 *   u<vr>=<lo>:<hi>   an input set before step k to a value in [lo, hi] that depends on k only
 *   o<vr>             a Real output printed after every step after the state
 * Exit status 0; 4 if the FMU refuses the state (its messages are on stderr); 2, 3, 5 on other
 * failures. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_host.h"

/* A value in [0, 1) from the step number and the input's position alone (splitmix64), so the
 * loading process computes the inputs of step k without replaying the steps before it. */
static double input_at(long k, size_t j)
{
    uint64_t z = (uint64_t)k * 0x9E3779B97F4A7C15ull + (uint64_t)(j + 1) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

/* The inputs of step k, each in its [lo, hi] (input_at). */
static void inputs_at(const HostItems *items, long k, double *in)
{
    for (size_t j = 0; j < items->n_input; j++)
        in[j] = items->input_lo[j] + (items->input_hi[j] - items->input_lo[j]) * input_at(k, j);
}

int main(int argc, char **argv)
{
    if (argc < 9 || (strcmp(argv[1], "save") != 0 && strcmp(argv[1], "load") != 0)) {
        fprintf(
            stderr,
            "usage: %s save|load <library> <resources URI> <GUID> <state file> <steps before> <steps after> "
            "<step size> [item]...\n",
            argv[0]);
        return 2;
    }
    const int saving = strcmp(argv[1], "save") == 0;
    const char *state_file = argv[5];
    const long before = atol(argv[6]), after = atol(argv[7]);
    const double h = atof(argv[8]);
    static HostItems items;
    static HostFmi2 fmi;
    if (host_read_items(argc - 9, argv + 9, "risuo", &items)) return 2;
    if (host_load(&fmi, argv[2])) return 2;
    fmi2Component c = host_instantiate(&fmi, saving ? "saver" : "loader", argv[4], argv[3]);
    if (!c) return 3;
    if (host_initialize(&fmi, c, 0.0, fmi2False, 0.0, &items) != fmi2OK) return 3;
    double in[HOST_MAX_ITEMS], out[HOST_MAX_ITEMS];
    long k = 0;
    fmi2FMUstate state = NULL;
    if (saving) {
        for (; k < before; k++) {
            inputs_at(&items, k, in);
            if (fmi.SetReal(c, items.input_vr, items.n_input, in) > fmi2Warning ||
                fmi.DoStep(c, (double)k * h, h, fmi2True))
                return 5;
        }
        size_t size = 0;
        if (fmi.GetFMUstate(c, &state) || fmi.SerializedFMUstateSize(c, state, &size)) return 5;
        fmi2Byte *bytes = malloc(size);
        FILE *f = fopen(state_file, "wb");
        if (!bytes || !f || fmi.SerializeFMUstate(c, state, bytes, size) || fwrite(bytes, 1, size, f) != size)
            return 5;
        fclose(f);
        free(bytes);
    } else {
        FILE *f = fopen(state_file, "rb");
        static fmi2Byte bytes[1 << 20];
        size_t size = f ? fread(bytes, 1, sizeof bytes, f) : 0;
        if (!f) return 5;
        fclose(f);
        if (fmi.DeSerializeFMUstate(c, bytes, size, &state) || fmi.SetFMUstate(c, state)) {
            fmi.FreeInstance(c);
            return 4;
        }
        k = before;
    }
    fmi.FreeFMUstate(c, &state);
    for (long end = before + after; k < end; k++) {
        inputs_at(&items, k, in);
        if (fmi.SetReal(c, items.input_vr, items.n_input, in) > fmi2Warning ||
            fmi.DoStep(c, (double)k * h, h, fmi2True) || fmi.GetReal(c, items.output_vr, items.n_output, out))
            return 5;
        printf("%ld", k + 1);
        for (size_t j = 0; j < items.n_output; j++) printf(" %a", out[j]);
        printf("\n");
    }
    fmi.FreeInstance(c);
    host_unload(&fmi);
    return 0;
}
