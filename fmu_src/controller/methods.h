/* DPTCController: the four torque-control methods, one file each. Three decide from the
 * ControlPeriod alone (MethodFn); DPTC has its own entry, as it also keeps its speed-limit
 * fallback flag from one period to the next. */
#ifndef METHODS_H
#define METHODS_H

#include "ctrl_types.h"

void method_ditc(const ControlPeriod *cp, MethodDecision *out);     /* method_ditc.c */
void method_fcs_mptc(const ControlPeriod *cp, MethodDecision *out); /* method_fcs_mptc.c */
void method_pwm_ditc(const ControlPeriod *cp, MethodDecision *out); /* method_pwm_ditc.c */

/* method_dptc.c. `fallback` is the speed-limit hysteresis flag (ModelState), read and updated
 * here: 1 while PWM-DITC stands in for DPTC. */
void method_dptc(const ControlPeriod *cp, int *fallback, MethodDecision *out);

#endif
