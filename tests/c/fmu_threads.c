/* Two instances of one FMU stepped in two threads of one process, against the same two runs made
 * one after the other: the outputs must be identical bit for bit. Built with -fsanitize=thread
 * and run on FMUs built with it too (tests/test_threads.py), so a data race between the
 * instances (shared mutable state in the FMU) is a ThreadSanitizer report as well.
 *
 * usage: fmu_threads <library> <resources URI> <GUID> <steps> <step size> [item]...
 *   r<vr>=<value>      set the Real <vr> in initialization mode
 *   i<vr>=<value>      set the Integer <vr> in initialization mode
 *   u<vr>=<lo>:<hi>    an input set before every step to a pseudo-random value in [lo, hi]
 *                      (a sequence of its own for each run's seed)
 *   o<vr>              a Real output read after every step
 * Exit status 0 if the threaded runs equal the sequential ones, 1 if not, 2+ on a failure. */
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_dl.h"

#define MAX_ITEMS 32

typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
    fmi2TerminateTYPE *Terminate;
    fmi2FreeInstanceTYPE *FreeInstance;
} Api;

typedef struct {
    const Api *api;
    const char *uri, *guid;
    long steps;
    double h;
    fmi2ValueReference real_vr[MAX_ITEMS], int_vr[MAX_ITEMS], in_vr[MAX_ITEMS], out_vr[MAX_ITEMS];
    double real[MAX_ITEMS], in_lo[MAX_ITEMS], in_hi[MAX_ITEMS];
    int integer[MAX_ITEMS];
    size_t n_real, n_int, n_in, n_out;
} Plan;

typedef struct {
    const Plan *plan;
    uint64_t seed;
    double *out; /* steps x n_out */
    int status;  /* 0: ran every step */
    pthread_barrier_t *start;
} Run;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

static double next_uniform(uint64_t *x) /* xorshift64*: the run's own input sequence */
{
    *x ^= *x >> 12;
    *x ^= *x << 25;
    *x ^= *x >> 27;
    return (double)((*x * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static void *run(void *arg)
{
    Run *r = arg;
    const Plan *p = r->plan;
    const Api *a = p->api;
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    if (r->start) pthread_barrier_wait(r->start);
    r->status = 3;
    fmi2Component c =
        a->Instantiate("thread", fmi2CoSimulation, p->guid, p->uri, &callbacks, fmi2False, fmi2False);
    if (!c) return NULL;
    r->status = 4;
    if (a->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || a->EnterInitializationMode(c) ||
        a->SetReal(c, p->real_vr, p->n_real, p->real) || a->SetInteger(c, p->int_vr, p->n_int, p->integer) ||
        a->ExitInitializationMode(c)) {
        a->FreeInstance(c);
        return NULL;
    }
    uint64_t x = r->seed * 0x9E3779B97F4A7C15ull + 1;
    double in[MAX_ITEMS];
    r->status = 5;
    for (long k = 0; k < p->steps; k++) {
        for (size_t j = 0; j < p->n_in; j++)
            in[j] = p->in_lo[j] + (p->in_hi[j] - p->in_lo[j]) * next_uniform(&x);
        if (a->SetReal(c, p->in_vr, p->n_in, in) > fmi2Warning ||
            a->DoStep(c, (double)k * p->h, p->h, fmi2True) ||
            a->GetReal(c, p->out_vr, p->n_out, r->out + (size_t)k * p->n_out)) {
            a->FreeInstance(c);
            return NULL;
        }
    }
    a->Terminate(c);
    a->FreeInstance(c);
    r->status = 0;
    return NULL;
}

static int read_plan(int argc, char **argv, Plan *p)
{
    for (int k = 0; k < argc; k++) {
        const char *s = argv[k];
        unsigned vr;
        double v, lo, hi;
        int n = 0;
        if (p->n_real == MAX_ITEMS || p->n_int == MAX_ITEMS || p->n_in == MAX_ITEMS || p->n_out == MAX_ITEMS)
            return -1;
        if (sscanf(s, "r%u=%lf%n", &vr, &v, &n) == 2 && s[n] == '\0') {
            p->real_vr[p->n_real] = vr;
            p->real[p->n_real++] = v;
        } else if (sscanf(s, "i%u=%lf%n", &vr, &v, &n) == 2 && s[n] == '\0') {
            p->int_vr[p->n_int] = vr;
            p->integer[p->n_int++] = (int)v;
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

static int load_api(void *lib, Api *api)
{
    BENCH_LOAD(lib, Instantiate);
    BENCH_LOAD(lib, SetupExperiment);
    BENCH_LOAD(lib, EnterInitializationMode);
    BENCH_LOAD(lib, ExitInitializationMode);
    BENCH_LOAD(lib, SetReal);
    BENCH_LOAD(lib, SetInteger);
    BENCH_LOAD(lib, GetReal);
    BENCH_LOAD(lib, DoStep);
    BENCH_LOAD(lib, Terminate);
    BENCH_LOAD(lib, FreeInstance);
    Api loaded = {Instantiate,
                  SetupExperiment,
                  EnterInitializationMode,
                  ExitInitializationMode,
                  SetReal,
                  SetInteger,
                  GetReal,
                  DoStep,
                  Terminate,
                  FreeInstance};
    *api = loaded;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s <library> <resources URI> <GUID> <steps> <step size> [item]...\n",
                argv[0]);
        return 2;
    }
    static Plan plan;
    static Api api;
    plan.api = &api;
    plan.uri = argv[2];
    plan.guid = argv[3];
    plan.steps = atol(argv[4]);
    plan.h = atof(argv[5]);
    if (plan.steps < 1 || !(plan.h > 0.0) || read_plan(argc - 6, argv + 6, &plan) || plan.n_out == 0)
        return 2;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", argv[1], dlerror());
        return 2;
    }
    if (load_api(lib, &api)) return 2;
    const size_t n = (size_t)plan.steps * plan.n_out;
    double *buf = calloc(4 * n, sizeof(double));
    if (!buf) return 2;
    Run seq[2] = {{&plan, 1, buf, 1, NULL}, {&plan, 2, buf + n, 1, NULL}};
    pthread_barrier_t start;
    pthread_barrier_init(&start, NULL, 2);
    Run par[2] = {{&plan, 1, buf + 2 * n, 1, &start}, {&plan, 2, buf + 3 * n, 1, &start}};
    run(&seq[0]);
    run(&seq[1]);
    pthread_t threads[2];
    for (int k = 0; k < 2; k++)
        if (pthread_create(&threads[k], NULL, run, &par[k])) return 2;
    for (int k = 0; k < 2; k++) pthread_join(threads[k], NULL);
    pthread_barrier_destroy(&start);
    int rc = 0;
    for (int k = 0; k < 2; k++) {
        if (seq[k].status || par[k].status) {
            fprintf(stderr, "run %d failed (sequential %d, threaded %d)\n", k + 1, seq[k].status,
                    par[k].status);
            rc = 3;
        } else if (memcmp(seq[k].out, par[k].out, n * sizeof(double)) != 0) {
            fprintf(stderr, "run %d: the threaded outputs differ from the sequential ones\n", k + 1);
            rc = rc ? rc : 1;
        }
    }
    /* the two seeds drive the instances differently, so a mix-up between them would show */
    int runs_differ = plan.n_in == 0 || memcmp(seq[0].out, seq[1].out, n * sizeof(double)) != 0;
    printf("%ld steps x %zu outputs, 2 instances in 2 threads: %s; the two runs %s\n", plan.steps, plan.n_out,
           rc ? "MISMATCH" : "identical to the sequential runs", runs_differ ? "differ" : "are equal");
    free(buf);
    dlclose(lib);
    return rc ? rc : (runs_differ ? 0 : 1);
}
