/* Fault (test FMU): holds u over each step like Probe (y the u it held, clock the step's end
 * time), and at step number fault_step (0-based; -2: in fmi2ExitInitializationMode) misbehaves
 * the way fault_kind says: 1 returns fmi2Error, 2 returns fmi2Fatal, 3 crashes the process with a
 * segmentation fault, 4 hangs (a busy loop that never returns), 5 outputs y = NaN from then on,
 * 6 returns fmi2Discard, 7 floods the logger with fault_amount lines per step from then on
 * (ignoring loggingOn, as a misbehaving FMU does), 8 mallocs and touches fault_amount MB per step
 * from then on (freed at reset and free). For the master's fault tests
 * (tests/test_master_faults.py, tests/test_misbehaving_fmus.py). */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_cs.h"

enum {
    KIND_NONE,
    KIND_ERROR,
    KIND_FATAL,
    KIND_SEGFAULT,
    KIND_HANG,
    KIND_NAN,
    KIND_DISCARD,
    KIND_FLOOD,
    KIND_GROW
};
#define AT_INITIALIZATION (-2)

void model_initial_outputs(FmuInstance *c)
{
    c->s.r[V_y] = c->s.r[V_u];
    c->s.r[V_clock] = c->s.time;
    c->s.i[VI_steps] = 0;
}

void model_free_resources(FmuInstance *c)
{
    while (c->res.grown) {
        FaultBlock *next = c->res.grown->next;
        free(c->res.grown);
        c->res.grown = next;
    }
}

void model_reset_resources(FmuInstance *c) { model_free_resources(c); }

static void hang(void)
{
    volatile unsigned long spins = 0;
    for (;;) spins++; /* volatile: a side effect each turn, so the loop stays */
}

static void flood(FmuInstance *c)
{
    char line[128];
    for (int k = 0; k < c->s.i[VI_fault_amount]; k++) {
        snprintf(line, sizeof line, "step %d: log line %d of a flood", c->s.model.steps, k);
        c->logger(c->env, c->instance_name ? c->instance_name : "?", fmi2OK, "logStatusWarning", line);
    }
}

static fmi2Status grow(FmuInstance *c)
{
    size_t bytes = (size_t)c->s.i[VI_fault_amount] << 20;
    FaultBlock *block = malloc(bytes < sizeof *block ? sizeof *block : bytes);
    if (!block) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2DoStep: step %d: malloc of %d MB failed (out of memory)", c->s.model.steps,
                c->s.i[VI_fault_amount]);
        return fmi2Error;
    }
    memset(block, 1,
           bytes < sizeof *block ? sizeof *block : bytes); /* touched: resident, not only reserved */
    block->next = c->res.grown;
    c->res.grown = block;
    return fmi2OK;
}

/* The fault of fault_kind, where it happens (`where` names the call for the messages). */
static fmi2Status misbehave(FmuInstance *c, const char *where, double t)
{
    switch (c->s.i[VI_fault_kind]) {
    case KIND_ERROR:
        fmu_log(c, fmi2Error, LOG_logStatusError, "%s: step %d at t = %g s fails on purpose (fmi2Error)",
                where, c->s.model.steps, t);
        return fmi2Error;
    case KIND_FATAL:
        fmu_log(c, fmi2Fatal, LOG_logStatusError, "%s: step %d at t = %g s fails on purpose (fmi2Fatal)",
                where, c->s.model.steps, t);
        return fmi2Fatal;
    case KIND_SEGFAULT:
        raise(SIGSEGV);   /* what a wild pointer brings, without undefined behaviour in the source */
        return fmi2Fatal; /* reached only if the signal is ignored */
    case KIND_HANG: hang(); return fmi2Fatal;
    case KIND_DISCARD:
        fmu_log(c, fmi2Warning, LOG_logStatusWarning, "%s: step %d at t = %g s discarded on purpose", where,
                c->s.model.steps, t);
        return fmi2Discard;
    default: return fmi2OK;
    }
}

fmi2Status model_exit_initialization(FmuInstance *c)
{
    if (c->s.i[VI_fault_kind] < KIND_NONE || c->s.i[VI_fault_kind] > KIND_GROW) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2ExitInitializationMode: parameter 'fault_kind' = %d must be 0 (none), 1 (fmi2Error), 2 "
                "(fmi2Fatal), 3 (segmentation fault), 4 (hang), 5 (NaN), 6 (fmi2Discard), 7 (log flood) or 8 "
                "(memory growth)",
                c->s.i[VI_fault_kind]);
        return fmi2Error;
    }
    c->s.model.steps = 0;
    model_initial_outputs(c);
    if (c->s.i[VI_fault_step] == AT_INITIALIZATION) {
        if (c->s.i[VI_fault_kind] == KIND_NAN) c->s.r[V_y] = NAN;
        return misbehave(c, "fmi2ExitInitializationMode", c->s.time);
    }
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    int kind = c->s.i[VI_fault_kind];
    int from_now = c->s.i[VI_fault_step] >= 0 && c->s.model.steps >= c->s.i[VI_fault_step];
    if (c->s.model.steps == c->s.i[VI_fault_step]) {
        fmi2Status status = misbehave(c, "fmi2DoStep", t);
        if (status != fmi2OK) return status;
    }
    if (from_now && kind == KIND_FLOOD) flood(c);
    if (from_now && kind == KIND_GROW && grow(c) != fmi2OK) return fmi2Error;
    c->s.model.steps++;
    c->s.i[VI_steps] = c->s.model.steps;
    c->s.r[V_y] = from_now && kind == KIND_NAN ? NAN : c->s.r[V_u];
    c->s.r[V_clock] = t + h;
    return fmi2OK;
}
