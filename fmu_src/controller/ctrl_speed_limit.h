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

/* speed_limit = 2, the paper's "speed boundary": the speed limit of the operating point, from the
 * machine tables, T_ref and theta_on only. At the start of a commutation the outgoing phase sits at
 * x_c = theta_on + stroke carrying T_ref alone, with psi_c = LUT psi(x_c, T_ref) and
 * i_c = LUT i(x_c, psi_c); omega_b = (U_dc + R*i_c)*(S - x_c)/psi_c is the highest speed at which
 * -U_dc from there still empties it by alignment. 0 when x_c >= S; OMEGA_LIM_UNBOUNDED (also the
 * cap) for T_ref <= 0. */
double speed_boundary(const CtrlParams *p, double T_ref);

/* The limit the switch compares the speed with this period, by p->speed_limit: the per-period
 * speed_limit() for SPEED_LIMIT_OFF (reported only) and SPEED_LIMIT_PERIOD, speed_boundary() for
 * SPEED_LIMIT_BOUNDARY. */
double speed_limit_of_period(const CtrlParams *p, const PhaseState *outgoing, double T_ref);

/* Hysteresis: enter the fallback when omega > omega_lim, leave it when omega < h*omega_lim. */
int speed_limit_fallback(int fallback, double omega, double omega_lim, double hysteresis);

#endif
