/* Fault (test FMU): holds u over each step like Probe (y the u it held, clock the step's end
 * time), and at step number fault_step (0-based) fails the way fault_kind says: 1 returns
 * fmi2Error, 2 returns fmi2Fatal, 3 crashes the process with a segmentation fault. For the
 * master's fault tests (tests/test_master_faults.py). */
#include <signal.h>

#include "fmi2_cs.h"

void model_initial_outputs(FmuInstance *c)
{
    c->s.r[V_y] = c->s.r[V_u];
    c->s.r[V_clock] = c->s.time;
    c->s.i[VI_steps] = 0;
}

fmi2Status model_exit_initialization(FmuInstance *c)
{
    if (c->s.i[VI_fault_kind] < 0 || c->s.i[VI_fault_kind] > 3) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2ExitInitializationMode: parameter 'fault_kind' = %d must be 0 (none), 1 (fmi2Error), 2 "
                "(fmi2Fatal) or 3 (segmentation fault)",
                c->s.i[VI_fault_kind]);
        return fmi2Error;
    }
    c->s.model.steps = 0;
    model_initial_outputs(c);
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    if (c->s.model.steps == c->s.i[VI_fault_step]) {
        switch (c->s.i[VI_fault_kind]) {
        case 1:
            fmu_log(c, fmi2Error, LOG_logStatusError,
                    "fmi2DoStep: step %d at t = %g s fails on purpose (fmi2Error)", c->s.model.steps, t);
            return fmi2Error;
        case 2:
            fmu_log(c, fmi2Fatal, LOG_logStatusError,
                    "fmi2DoStep: step %d at t = %g s fails on purpose (fmi2Fatal)", c->s.model.steps, t);
            return fmi2Fatal;
        case 3:
            raise(SIGSEGV);   /* what a wild pointer brings, without undefined behaviour in the source */
            return fmi2Fatal; /* reached only if the signal is ignored */
        default: break;
        }
    }
    c->s.model.steps++;
    c->s.i[VI_steps] = c->s.model.steps;
    c->s.r[V_y] = c->s.r[V_u];
    c->s.r[V_clock] = t + h;
    return fmi2OK;
}
