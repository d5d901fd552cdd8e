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

#include "bench_dl.h"

#define MAX_ITEMS 32

typedef struct {
    fmi2ValueReference real_vr[MAX_ITEMS], int_vr[MAX_ITEMS], str_vr[MAX_ITEMS], in_vr[MAX_ITEMS],
        out_vr[MAX_ITEMS];
    double real[MAX_ITEMS], in_lo[MAX_ITEMS], in_hi[MAX_ITEMS], in[MAX_ITEMS], out[MAX_ITEMS];
    int integer[MAX_ITEMS];
    const char *str[MAX_ITEMS];
    size_t n_real, n_int, n_str, n_in, n_out;
} Plan;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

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

static int read_plan(int argc, char **argv, Plan *p)
{
    for (int k = 0; k < argc; k++) {
        char *s = argv[k];
        unsigned vr;
        double v, lo, hi;
        int n = 0;
        if (p->n_real == MAX_ITEMS || p->n_int == MAX_ITEMS || p->n_str == MAX_ITEMS ||
            p->n_in == MAX_ITEMS || p->n_out == MAX_ITEMS)
            return -1;
        if (sscanf(s, "r%u=%lf%n", &vr, &v, &n) == 2 && s[n] == '\0') {
            p->real_vr[p->n_real] = vr;
            p->real[p->n_real++] = v;
        } else if (sscanf(s, "i%u=%lf%n", &vr, &v, &n) == 2 && s[n] == '\0') {
            p->int_vr[p->n_int] = vr;
            p->integer[p->n_int++] = (int)v;
        } else if (sscanf(s, "s%u=%n", &vr, &n) == 1 && n > 0) {
            p->str_vr[p->n_str] = vr;
            p->str[p->n_str++] = s + n;
        } else if (sscanf(s, "u%u=%lf:%lf%n", &vr, &lo, &hi, &n) == 3 && s[n] == '\0') {
            p->in_vr[p->n_in] = vr;
            p->in_lo[p->n_in] = lo;
            p->in_hi[p->n_in++] = hi;
        } else if (sscanf(s, "o%u%n", &vr, &n) == 1 && s[n] == '\0') {
            p->out_vr[p->n_out++] = vr;
        } else {
            fprintf(stderr, "cannot read %s\n", s);
            return -1;
        }
    }
    return 0;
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
    static Plan p;
    if (read_plan(argc - 9, argv + 9, &p)) return 2;
    void *lib = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", argv[2], dlerror());
        return 2;
    }
    BENCH_LOAD(lib, Instantiate);
    BENCH_LOAD(lib, SetupExperiment);
    BENCH_LOAD(lib, EnterInitializationMode);
    BENCH_LOAD(lib, ExitInitializationMode);
    BENCH_LOAD(lib, SetReal);
    BENCH_LOAD(lib, SetInteger);
    BENCH_LOAD(lib, SetString);
    BENCH_LOAD(lib, GetReal);
    BENCH_LOAD(lib, DoStep);
    BENCH_LOAD(lib, GetFMUstate);
    BENCH_LOAD(lib, SetFMUstate);
    BENCH_LOAD(lib, FreeFMUstate);
    BENCH_LOAD(lib, SerializedFMUstateSize);
    BENCH_LOAD(lib, SerializeFMUstate);
    BENCH_LOAD(lib, DeSerializeFMUstate);
    BENCH_LOAD(lib, FreeInstance);
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = Instantiate(saving ? "saver" : "loader", fmi2CoSimulation, argv[4], argv[3], &callbacks,
                                  fmi2False, fmi2False);
    if (!c) return 3;
    if (SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || EnterInitializationMode(c) ||
        SetReal(c, p.real_vr, p.n_real, p.real) || SetInteger(c, p.int_vr, p.n_int, p.integer) ||
        SetString(c, p.str_vr, p.n_str, p.str) || ExitInitializationMode(c))
        return 3;
    long k = 0;
    fmi2FMUstate state = NULL;
    if (saving) {
        for (; k < before; k++) {
            for (size_t j = 0; j < p.n_in; j++)
                p.in[j] = p.in_lo[j] + (p.in_hi[j] - p.in_lo[j]) * input_at(k, j);
            if (SetReal(c, p.in_vr, p.n_in, p.in) > fmi2Warning || DoStep(c, (double)k * h, h, fmi2True))
                return 5;
        }
        size_t size = 0;
        if (GetFMUstate(c, &state) || SerializedFMUstateSize(c, state, &size)) return 5;
        fmi2Byte *bytes = malloc(size);
        FILE *f = fopen(state_file, "wb");
        if (!bytes || !f || SerializeFMUstate(c, state, bytes, size) || fwrite(bytes, 1, size, f) != size)
            return 5;
        fclose(f);
        free(bytes);
    } else {
        FILE *f = fopen(state_file, "rb");
        static fmi2Byte bytes[1 << 20];
        size_t size = f ? fread(bytes, 1, sizeof bytes, f) : 0;
        if (!f) return 5;
        fclose(f);
        if (DeSerializeFMUstate(c, bytes, size, &state) || SetFMUstate(c, state)) {
            FreeInstance(c);
            return 4;
        }
        k = before;
    }
    FreeFMUstate(c, &state);
    for (long end = before + after; k < end; k++) {
        for (size_t j = 0; j < p.n_in; j++) p.in[j] = p.in_lo[j] + (p.in_hi[j] - p.in_lo[j]) * input_at(k, j);
        if (SetReal(c, p.in_vr, p.n_in, p.in) > fmi2Warning || DoStep(c, (double)k * h, h, fmi2True) ||
            GetReal(c, p.out_vr, p.n_out, p.out))
            return 5;
        printf("%ld", k + 1);
        for (size_t j = 0; j < p.n_out; j++) printf(" %a", p.out[j]);
        printf("\n");
    }
    FreeInstance(c);
    dlclose(lib);
    return 0;
}
