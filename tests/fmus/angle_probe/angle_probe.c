/* AngleProbe (test FMU): holds its inputs over each step and reports them at its end, in the
 * units it declares (deg, degC), so the master's unit conversions can be checked against a known
 * answer; temperature_kelvin is the same temperature in K, a source for an offset conversion. */
#include "fmi2_cs.h"

/* kelvin at 0 degC: the offset of the degC unit in the model description */
#define KELVIN_AT_ZERO_CELSIUS 273.15

static void report_held_inputs(FmuInstance *c)
{
    c->s.r[V_angle_received] = c->s.r[V_rotor_angle];
    c->s.r[V_temperature_received] = c->s.r[V_temperature];
    c->s.r[V_temperature_kelvin] = c->s.r[V_temperature] + KELVIN_AT_ZERO_CELSIUS;
}

void model_initial_outputs(FmuInstance *c) { report_held_inputs(c); }

fmi2Status model_exit_initialization(FmuInstance *c)
{
    report_held_inputs(c);
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    (void)t;
    (void)h;
    report_held_inputs(c);
    return fmi2OK;
}
