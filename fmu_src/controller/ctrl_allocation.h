/* DPTCController: torque allocation between the incoming and outgoing phases, shared by
 * PWM-DITC and DPTC, and the conversion of an allocation into duties through flux targets. */
#ifndef CTRL_ALLOCATION_H
#define CTRL_ALLOCATION_H

#include "ctrl_types.h"

/* The predictive PWM-DITC rule (torque-control.md "Method 3"): the incoming phase has priority,
 * the outgoing one tracks the rest, re-allocated when the outgoing one cannot come down enough. */
void alloc_pwm_ditc(double T_ref, const ReachableRange *in, const ReachableRange *out, double *T_in,
                    double *T_out);

/* Outside commutation: the outgoing phase is demagnetised (d = -1) and the incoming phase takes
 * T_ref minus the torque the outgoing one still makes at psi_min (0 once it has no flux, < 0 past
 * alignment). Fills the whole decision. */
void alloc_single_phase(const ControlPeriod *cp, MethodDecision *out);

/* Duties for an allocation whose flux targets are known; the third phase is demagnetised. */
void alloc_apply_fluxes(const ControlPeriod *cp, double T_in, double psi_in, double T_out, double psi_out,
                        MethodDecision *out);

/* Duties for an allocation (flux targets looked up here). */
void alloc_apply(const ControlPeriod *cp, double T_in, double T_out, MethodDecision *out);

#endif
