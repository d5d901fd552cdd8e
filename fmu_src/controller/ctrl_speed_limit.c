/* DPTCController: speed limit and fallback hysteresis (see ctrl_speed_limit.h). */
#include "ctrl_speed_limit.h"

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
