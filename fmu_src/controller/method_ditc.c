/* DPTCController, method 1: DITC, direct instantaneous torque control (the paper's ref. [24]) as a
 * two-band hysteresis on the estimated total torque, sampled once per control period. The
 * incoming (main) phase switches between +1 and 0 on the inner band dT1, the outgoing phase
 * between 0 and -1 on the outer band dT2; inside a band a phase keeps its previous state.
 * Phases outside the conduction window theta_on..theta_off are demagnetised. */
#include "methods.h"

#include "ctrl_estimation.h"
#include "ctrl_phase_roles.h"

void method_ditc(const ControlPeriod *cp, MethodDecision *out)
{
    const CtrlParams *p = cp->p;
    const PhaseRoles *r = &cp->roles;
    /* The torque at the base instant: with delay compensation the torque when the new states
     * take effect, t_(k+1). */
    double T = 0.0;
    for (int k = 0; k < CTRL_PHASES; k++) T += cp->ph[k].T_base;
    const double T_ref = cp->T_ref;
    for (int k = 0; k < CTRL_PHASES; k++) out->duty[k] = -1.0;
    if (roles_in_window(p, &cp->ph[r->incoming])) {
        double keep = cp->duty_prev[r->incoming];
        out->duty[r->incoming] = T < T_ref - p->dT1 ? 1.0 : T > T_ref + p->dT1 ? 0.0 : keep;
    }
    if (roles_in_window(p, &cp->ph[r->outgoing])) {
        double keep = cp->duty_prev[r->outgoing];
        out->duty[r->outgoing] = T < T_ref - p->dT2 ? 0.0 : T > T_ref ? -1.0 : keep;
    }
    /* DITC allocates nothing: report the torque each phase is predicted to make under its state. */
    for (int k = 0; k < CTRL_PHASES; k++)
        out->T_phase_ref[k] = est_torque_next(p, &cp->ph[k], est_flux_next(p, &cp->ph[k], out->duty[k]));
    out->strategy = METHOD_DITC;
    out->alloc_index = -1;
}
