/* DPTCController: which phase is incoming, outgoing and demagnetised this period
 * (torque-control.md "Phase roles"), and the DITC conduction window. */
#ifndef CTRL_PHASE_ROLES_H
#define CTRL_PHASE_ROLES_H

#include "ctrl_types.h"

/* Roles at the base instant: the incoming phase has x in [theta_on, theta_on + stroke), the
 * outgoing one the next stroke, the third the last. One sector index decides all three, so the
 * roles are always a permutation even when a phase sits exactly on a boundary. */
PhaseRoles roles_at(const CtrlParams *p, double theta, double omega);

/* 1 if the phase's base position lies in the conduction window [theta_on, theta_off). */
int roles_in_window(const CtrlParams *p, const PhaseState *ph);

/* 1 while the outgoing phase still carries flux and its planning position is before alignment:
 * the two-phase (commutation) allocation applies. Otherwise the incoming phase carries T_ref alone
 * and the outgoing phase is demagnetised. */
int roles_commutating(const PhaseState *outgoing);

#endif
