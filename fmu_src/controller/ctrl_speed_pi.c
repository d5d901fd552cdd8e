/* DPTCController: PI speed loop with clamp, anti-windup and preload (see ctrl_speed_pi.h). */
#include "ctrl_speed_pi.h"

#define RPM_PER_RAD_S 9.549296585513721 /* 60 / (2 pi) */

double speed_pi_clamp(const SpeedPi *pi, double T) { return T < 0.0 ? 0.0 : T > pi->T_max ? pi->T_max : T; }

double speed_pi_step(const SpeedPi *pi, double *integrator, double omega_ref, double omega)
{
    const double error_rpm = (omega_ref - omega) * RPM_PER_RAD_S;
    const double trial = *integrator + pi->Ki * pi->Ts * error_rpm;
    const double unclamped = pi->Kp * error_rpm + trial;
    const int winding_up = (unclamped > pi->T_max && error_rpm > 0.0) || (unclamped < 0.0 && error_rpm < 0.0);
    if (!winding_up) *integrator = speed_pi_clamp(pi, trial);
    return speed_pi_clamp(pi, pi->Kp * error_rpm + *integrator);
}
