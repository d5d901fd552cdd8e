/* DPTCController: the four torque-control methods, one file each, all of type MethodFn. */
#ifndef METHODS_H
#define METHODS_H

#include "ctrl_types.h"

void method_ditc(const ControlPeriod *cp, int *fallback, MethodDecision *out);      /* method_ditc.c */
void method_fcs_mptc(const ControlPeriod *cp, int *fallback, MethodDecision *out);  /* method_fcs_mptc.c */
void method_pwm_ditc(const ControlPeriod *cp, int *fallback, MethodDecision *out);  /* method_pwm_ditc.c */
void method_dptc(const ControlPeriod *cp, int *fallback, MethodDecision *out);      /* method_dptc.c */

#endif
