/* DPTCController: phase roles (see ctrl_phase_roles.h). */
#include "ctrl_phase_roles.h"

#include <math.h>

PhaseRoles roles_at(const CtrlParams *p, double theta, double omega)
{
    const MachineData *md = p->md;
    /* one rotor pole pitch = 3 strokes for a three-phase machine */
    double theta_base = p->delay_compensation ? theta + omega * p->Ts : theta;
    double r = md_wrap_position(md, theta_base - p->theta_on);
    /* clamped as a double: a NaN or far-off angle (|theta| ~ 1e300 wraps to garbage) never reaches
     * the int conversion out of range */
    const double q = floor(r / md->stroke);
    int sector = !(q > 0.0) ? 0 : q > CTRL_PHASES - 1 ? CTRL_PHASES - 1 : (int)q;
    /* Phase q (0-based) is in sector (sector - q) mod 3: the incoming one is in sector 0. */
    PhaseRoles roles;
    roles.incoming = sector;
    roles.outgoing = (sector + CTRL_PHASES - 1) % CTRL_PHASES;
    roles.third = (sector + CTRL_PHASES - 2) % CTRL_PHASES;
    return roles;
}

int roles_in_window(const CtrlParams *p, const PhaseState *ph)
{
    return ph->x_base >= p->theta_on && ph->x_base < p->theta_off;
}

int roles_commutating(const PhaseState *outgoing)
{
    return outgoing->psi_base > 0.0 && outgoing->sign_next > 0;
}
