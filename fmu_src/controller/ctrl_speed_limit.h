/* DPTCController: DPTC's speed limit and its hysteresis switch to PWM-DITC (torque-control.md
 * "Speed-limit switching", the paper's (29)-(31)). */
#ifndef CTRL_SPEED_LIMIT_H
#define CTRL_SPEED_LIMIT_H

#include "ctrl_types.h"

/* Reported when no outgoing phase carries flux (no limit): 1e4 rad/s, about 95,000 rpm. */
#define OMEGA_LIM_UNBOUNDED 1e4

/* omega_lim = (U_dc + R*i_out)*(S - x_out)/psi_out from the outgoing phase's sampled state: the
 * speed at which demagnetising with -U_dc from now just reaches zero flux at alignment. 0 past
 * alignment with flux left; OMEGA_LIM_UNBOUNDED (also the cap) with no flux. */
double speed_limit(const CtrlParams *p, const PhaseState *outgoing);

/* Hysteresis: enter the fallback when omega > omega_lim, leave it when omega < h*omega_lim. */
int speed_limit_fallback(int fallback, double omega, double omega_lim, double hysteresis);

#endif
