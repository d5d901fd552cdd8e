/* DPTCController: estimation and one-period predictions (see ctrl_estimation.h). Every lookup
 * goes through the shared machine-data library, so plant and controller read tables alike. */
#include "ctrl_estimation.h"

#include <math.h>

#define PENALTY_SCALE 1e6

double est_phase_position(const MachineData *md, double theta, int p)
{
    return md_wrap_position(md, theta - p * md->stroke);
}

void est_phase_states(const CtrlParams *p, const double i[CTRL_PHASES], double theta, double omega,
                      const double duty_prev[CTRL_PHASES], PhaseState ph[CTRL_PHASES])
{
    const MachineData *md = p->md;
    /* Positions are computed from theta each time (never x + omega*Ts on a wrapped value), so
     * the three instants of a phase stay consistent with one another. */
    const double theta_base = p->delay_compensation ? theta + omega * p->Ts : theta;
    const double theta_next = theta_base + omega * p->Ts;
    for (int k = 0; k < CTRL_PHASES; k++) {
        PhaseState *s = &ph[k];
        int sign;
        s->x = est_phase_position(md, theta, k);
        s->i = i[k] > 0.0 ? i[k] : 0.0; /* a current cannot be negative; a reading below 0 is offset */
        double xf = md_fold_position(md, s->x, &sign);
        double T;
        md_lookup2(&md->psi_xi, &md->T_xi, xf, s->i, &s->psi, &T);
        s->T = sign * T;
        s->x_base = est_phase_position(md, theta_base, k);
        if (p->delay_compensation) {
            /* The duty computed last period acts during [t_k, t_(k+1)]: propagate through it. */
            double psi = s->psi + p->Ts * (duty_prev[k] * p->U_dc - p->R * s->i);
            s->psi_base = psi > 0.0 ? psi : 0.0;
            double xb = md_fold_position(md, s->x_base, &sign), ib, Tb;
            md_lookup2(&md->i_xpsi, &md->T_xpsi, xb, s->psi_base, &ib, &Tb);
            s->i_base = ib > 0.0 ? ib : 0.0;
            s->T_base = sign * Tb;
        } else {
            s->psi_base = s->psi;
            s->i_base = s->i;
            s->T_base = s->T;
        }
        s->x_next_fold = md_fold_position(md, est_phase_position(md, theta_next, k), &s->sign_next);
    }
}

double est_flux_next(const CtrlParams *p, const PhaseState *ph, double d)
{
    double psi = ph->psi_base + p->Ts * (d * p->U_dc - p->R * ph->i_base);
    return psi > 0.0 ? psi : 0.0;
}

void est_current_torque_next(const CtrlParams *p, const PhaseState *ph, double psi, double *i, double *T)
{
    double cur, torque;
    md_lookup2(&p->md->i_xpsi, &p->md->T_xpsi, ph->x_next_fold, psi, &cur, &torque);
    *i = cur > 0.0 ? cur : 0.0;
    *T = ph->sign_next * torque;
}

double est_torque_next(const CtrlParams *p, const PhaseState *ph, double psi)
{
    return ph->sign_next * md_lookup(&p->md->T_xpsi, ph->x_next_fold, psi);
}

void est_reachable(const CtrlParams *p, const PhaseState *ph, ReachableRange *r)
{
    r->psi_max = est_flux_next(p, ph, 1.0);
    r->psi_min = est_flux_next(p, ph, -1.0);
    r->T_at_max = est_torque_next(p, ph, r->psi_max);
    r->T_at_min = est_torque_next(p, ph, r->psi_min);
    r->T_const = est_torque_next(p, ph, ph->psi_base);
}

double est_flux_for_torque(const CtrlParams *p, const PhaseState *ph, double T)
{
    if (ph->sign_next < 0 || !(T > 0.0)) return 0.0;
    double psi = md_lookup(&p->md->psi_xT, ph->x_next_fold, T);
    return psi > 0.0 ? psi : 0.0;
}

double est_current_for_flux(const CtrlParams *p, const PhaseState *ph, double psi)
{
    double i = md_lookup(&p->md->i_xpsi, ph->x_next_fold, psi);
    return i > 0.0 ? i : 0.0;
}

double est_duty_for_flux(const CtrlParams *p, const PhaseState *ph, double psi_target)
{
    double d = ((psi_target - ph->psi_base) / p->Ts + p->R * ph->i_base) / p->U_dc;
    return d > 1.0 ? 1.0 : d < -1.0 ? -1.0 : d;
}

double est_current_penalty(double i, double i_max)
{
    return i > i_max ? PENALTY_SCALE * (1.0 + (i - i_max)) : 0.0;
}
