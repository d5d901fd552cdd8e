/* Probe (test FMU): holds u over each step; y reports it, clock the step's end time, t_start the
 * communication point it was given. A step at or after fail_at fails (for the master's failure tests). */
#include "fmi2_cs.h"

void model_initial_outputs(FmuInstance *c)
{
    c->s.r[V_y] = c->s.r[V_u];
    c->s.r[V_clock] = c->s.time;
    c->s.r[V_t_start] = c->s.time;
}

fmi2Status model_exit_initialization(FmuInstance *c)
{
    model_initial_outputs(c);
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    if (t >= c->s.r[V_fail_at]) {
        fmu_log(c, fmi2Error, LOG_logStatusError, "fmi2DoStep: failing on purpose at t = %g s (fail_at)", t);
        return fmi2Error;
    }
    c->s.r[V_t_start] = t;
    c->s.r[V_y] = c->s.r[V_u];
    c->s.r[V_clock] = t + h;
    return fmi2OK;
}
