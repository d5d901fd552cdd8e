/* DPTCController: allocation helpers (see ctrl_allocation.h). */
#include "ctrl_allocation.h"

#include "ctrl_estimation.h"

void alloc_pwm_ditc(double T_ref, const ReachableRange *in, const ReachableRange *out, double *T_in,
                    double *T_out)
{
    if (T_ref - in->T_at_max >= out->T_at_min) {
        *T_in = in->T_at_max < T_ref ? in->T_at_max : T_ref;
        *T_out = T_ref - *T_in;
    } else {
        *T_out = out->T_at_min;
        *T_in = T_ref - *T_out;
    }
}

void alloc_apply_fluxes(const ControlPeriod *cp, double T_in, double psi_in, double T_out, double psi_out,
                        MethodDecision *out)
{
    const PhaseRoles *r = &cp->roles;
    out->duty[r->incoming] = est_duty_for_flux(cp->p, &cp->ph[r->incoming], psi_in);
    out->duty[r->outgoing] = est_duty_for_flux(cp->p, &cp->ph[r->outgoing], psi_out);
    out->duty[r->third] = -1.0;
    out->T_phase_ref[r->incoming] = T_in;
    out->T_phase_ref[r->outgoing] = T_out;
    out->T_phase_ref[r->third] = 0.0;
}

void alloc_apply(const ControlPeriod *cp, double T_in, double T_out, MethodDecision *out)
{
    const PhaseRoles *r = &cp->roles;
    double psi_in = est_flux_for_torque(cp->p, &cp->ph[r->incoming], T_in);
    double psi_out = est_flux_for_torque(cp->p, &cp->ph[r->outgoing], T_out);
    alloc_apply_fluxes(cp, T_in, psi_in, T_out, psi_out, out);
}

void alloc_single_phase(const ControlPeriod *cp, MethodDecision *out)
{
    const PhaseRoles *r = &cp->roles;
    const PhaseState *o = &cp->ph[r->outgoing];
    double T_out = est_torque_next(cp->p, o, est_flux_next(cp->p, o, -1.0));
    double T_in = cp->T_ref - T_out;
    double psi_in = est_flux_for_torque(cp->p, &cp->ph[r->incoming], T_in);
    alloc_apply_fluxes(cp, T_in, psi_in, T_out, 0.0, out);
    out->duty[r->outgoing] = -1.0; /* exactly, not the rounded duty of the zero-flux target */
    out->alloc_index = -1;
}
