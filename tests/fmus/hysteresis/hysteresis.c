/* HysteresisController (test FMU): inside [angle_on, angle_off) after a phase's unaligned
 * position the phase is switched on below current_ref - band and freewheels above
 * current_ref + band; outside the window it is demagnetised (-1). Sampled at the start of each
 * step, the command is output at its end: the one-period delay of a real controller. */
#include <math.h>
#include "fmi2_cs.h"

static const int V_CURRENT[3] = {V_phase_current_1, V_phase_current_2, V_phase_current_3};
static const int V_GATE[3] = {V_gate_1, V_gate_2, V_gate_3};

void model_initial_outputs(FmuInstance *c)
{
    for (int p = 0; p < 3; p++) c->s.r[V_GATE[p]] = -1.0;
}

fmi2Status model_exit_initialization(FmuInstance *c)
{
    if (!(c->s.r[V_band] >= 0.0) || !(c->s.r[V_rotor_pitch] > 0.0) ||
        !(c->s.r[V_angle_on] < c->s.r[V_angle_off])) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "parameters: need band >= 0, rotor_pitch > 0 and angle_on < angle_off");
        return fmi2Error;
    }
    for (int p = 0; p < 3; p++) c->s.model.gate[p] = -1.0;
    model_initial_outputs(c);
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    (void)t;
    (void)h;
    const double pitch = c->s.r[V_rotor_pitch], ref = c->s.r[V_current_ref], band = c->s.r[V_band];
    for (int p = 0; p < 3; p++) {
        double x = fmod(c->s.r[V_rotor_angle] - p * c->s.r[V_stroke], pitch);
        if (x < 0.0) x += pitch;
        double i = c->s.r[V_CURRENT[p]], g = c->s.model.gate[p];
        if (x >= c->s.r[V_angle_on] && x < c->s.r[V_angle_off]) {
            if (i < ref - band)
                g = 1.0;
            else if (i > ref + band)
                g = 0.0;
            else if (g < 0.0)
                g = 1.0;
        } else {
            g = -1.0;
        }
        c->s.model.gate[p] = g;
        c->s.r[V_GATE[p]] = g;
    }
    return fmi2OK;
}
