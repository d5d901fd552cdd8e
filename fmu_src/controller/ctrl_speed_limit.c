/* DPTCController: speed limit and fallback hysteresis (see ctrl_speed_limit.h). */
#include "ctrl_speed_limit.h"

#include "ctrl_estimation.h"

double speed_limit(const CtrlParams *p, const PhaseState *outgoing)
{
    const double S = p->md->half_pitch;
    if (!(outgoing->psi > 0.0)) return OMEGA_LIM_UNBOUNDED;
    if (outgoing->x >= S) return 0.0;
    double w = (p->U_dc + p->R * outgoing->i) * (S - outgoing->x) / outgoing->psi;
    return w < OMEGA_LIM_UNBOUNDED ? w : OMEGA_LIM_UNBOUNDED;
}

int speed_limit_fallback(int fallback, double omega, double omega_lim, double hysteresis)
{
    if (!fallback) return omega > omega_lim;
    return !(omega < hysteresis * omega_lim);
}

double speed_boundary(const CtrlParams *p, double T_ref)
{
    const MachineData *md = p->md;
    const double S = md->half_pitch, x_c = p->theta_on + md->stroke;
    if (!(T_ref > 0.0)) return OMEGA_LIM_UNBOUNDED;
    if (x_c >= S) return 0.0;
    double psi_c = md_lookup(&md->psi_xT, x_c, T_ref);
    if (!(psi_c > 0.0)) return OMEGA_LIM_UNBOUNDED;
    double i_c = md_lookup(&md->i_xpsi, x_c, psi_c);
    if (i_c < 0.0) i_c = 0.0;
    double w = (p->U_dc + p->R * i_c) * (S - x_c) / psi_c;
    return w < OMEGA_LIM_UNBOUNDED ? w : OMEGA_LIM_UNBOUNDED;
}

double speed_limit_of_period(const CtrlParams *p, const PhaseState *outgoing, double T_ref)
{
    return p->speed_limit == SPEED_LIMIT_BOUNDARY ? speed_boundary(p, T_ref) : speed_limit(p, outgoing);
}
