/* DPTCController, method 3: predictive PWM-DITC (the paper's section 3.2, its ref. [36]).
 * During commutation the incoming phase takes as much of T_ref as it can reach in one period and
 * the outgoing phase tracks the rest; duties follow from the flux targets. */
#include "methods.h"

#include "ctrl_allocation.h"
#include "ctrl_estimation.h"
#include "ctrl_phase_roles.h"

void method_pwm_ditc(const ControlPeriod *cp, MethodDecision *out)
{
    out->strategy = METHOD_PWM_DITC;
    out->alloc_index = -1;
    const PhaseState *in = &cp->ph[cp->roles.incoming], *o = &cp->ph[cp->roles.outgoing];
    if (!roles_commutating(o)) {
        alloc_single_phase(cp, out);
        return;
    }
    ReachableRange r_in, r_out;
    est_reachable(cp->p, in, &r_in);
    est_reachable(cp->p, o, &r_out);
    double T_in, T_out;
    alloc_pwm_ditc(cp->T_ref, &r_in, &r_out, &T_in, &T_out);
    alloc_apply(cp, T_in, T_out, out);
}
