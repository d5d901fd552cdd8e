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

#include "fmi2_host.h"

typedef struct {
    const HostFmi2 *fmi;
    const char *uri, *guid;
    long steps;
    double h;
    HostItems items;
} Plan;

typedef struct {
    const Plan *plan;
    uint64_t seed;
    double *out; /* steps x n_output */
    int status;  /* 0: ran every step */
    pthread_barrier_t *start;
} Run;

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
    const HostItems *items = &p->items;
    const HostFmi2 *fmi = p->fmi;
    if (r->start) pthread_barrier_wait(r->start);
    r->status = 3;
    fmi2Component c = host_instantiate(fmi, "thread", p->guid, p->uri);
    if (!c) return NULL;
    r->status = 4;
    if (host_initialize(fmi, c, 0.0, fmi2False, 0.0, items) != fmi2OK) {
        fmi->FreeInstance(c);
        return NULL;
    }
    uint64_t x = r->seed * 0x9E3779B97F4A7C15ull + 1;
    double in[HOST_MAX_ITEMS];
    r->status = 5;
    for (long k = 0; k < p->steps; k++) {
        for (size_t j = 0; j < items->n_input; j++)
            in[j] = items->input_lo[j] + (items->input_hi[j] - items->input_lo[j]) * next_uniform(&x);
        if (fmi->SetReal(c, items->input_vr, items->n_input, in) > fmi2Warning ||
            fmi->DoStep(c, (double)k * p->h, p->h, fmi2True) ||
            fmi->GetReal(c, items->output_vr, items->n_output, r->out + (size_t)k * items->n_output)) {
            fmi->FreeInstance(c);
            return NULL;
        }
    }
    fmi->Terminate(c);
    fmi->FreeInstance(c);
    r->status = 0;
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s <library> <resources URI> <GUID> <steps> <step size> [item]...\n",
                argv[0]);
        return 2;
    }
    static Plan plan;
    static HostFmi2 fmi;
    plan.fmi = &fmi;
    plan.uri = argv[2];
    plan.guid = argv[3];
    plan.steps = atol(argv[4]);
    plan.h = atof(argv[5]);
    if (plan.steps < 1 || !(plan.h > 0.0) || host_read_items(argc - 6, argv + 6, "riuo", &plan.items) ||
        plan.items.n_output == 0)
        return 2;
    if (host_load(&fmi, argv[1])) return 2;
    const size_t n = (size_t)plan.steps * plan.items.n_output;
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
    int runs_differ = plan.items.n_input == 0 || memcmp(seq[0].out, seq[1].out, n * sizeof(double)) != 0;
    printf("%ld steps x %zu outputs, 2 instances in 2 threads: %s; the two runs %s\n", plan.steps,
           plan.items.n_output, rc ? "MISMATCH" : "identical to the sequential runs",
           runs_differ ? "differ" : "are equal");
    free(buf);
    host_unload(&fmi);
    return rc ? rc : (runs_differ ? 0 : 1);
}
