/* DPTCController: flux and torque estimation from the samples, delay compensation, and the
 * one-period predictions every method builds on (forward-Euler flux model on the controller's
 * own tables, torque-control.md "Every period" and "Delay compensation"). */
#ifndef CTRL_ESTIMATION_H
#define CTRL_ESTIMATION_H

#include "ctrl_types.h"

/* Phase position mod(theta - p*stroke, 2S) in [0, 2S), p = 0..2. */
double est_phase_position(const MachineData *md, double theta, int p);

/* Fills ph[] from the sampled currents, angle and speed. With delay compensation the base
 * instant is t_(k+1), reached by propagating the duties in effect (duty_prev) for one period. */
void est_phase_states(const CtrlParams *p, const double i[CTRL_PHASES], double theta, double omega,
                      const double duty_prev[CTRL_PHASES], PhaseState ph[CTRL_PHASES]);

/* Flux at the planning instant under duty d from the base instant, never below zero (diodes). */
double est_flux_next(const CtrlParams *p, const PhaseState *ph, double d);

/* Current and signed torque at the planning instant for a flux there. */
void est_current_torque_next(const CtrlParams *p, const PhaseState *ph, double psi, double *i, double *T);

/* Signed torque at the planning instant for a flux there. */
double est_torque_next(const CtrlParams *p, const PhaseState *ph, double psi);

/* Reachable range at the planning instant (d = +1 and d = -1) and the constant-flux torque. */
void est_reachable(const CtrlParams *p, const PhaseState *ph, ReachableRange *r);

/* Flux target for a phase torque T at the planning instant, LUT psi(x_next, T). A torque <= 0,
 * or any torque in the generating half, maps to zero flux: no flux is the least torque there. */
double est_flux_for_torque(const CtrlParams *p, const PhaseState *ph, double T);

/* Current at the planning instant for a flux there, LUT i(x_next, psi). */
double est_current_for_flux(const CtrlParams *p, const PhaseState *ph, double psi);

/* Duty that brings the flux from the base instant to psi_target in one period, clipped to -1..1:
 * d = ((psi* - psi)/Ts + R*i)/U_dc. */
double est_duty_for_flux(const CtrlParams *p, const PhaseState *ph, double psi_target);

/* Penalty of a predicted current above i_max: 0 below, else 1e6*(1 + (i - i_max)/1 A), so any
 * feasible candidate beats every infeasible one and, if none is feasible, the smallest excess wins. */
double est_current_penalty(double i, double i_max);

#endif
