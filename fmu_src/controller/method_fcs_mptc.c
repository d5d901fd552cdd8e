/* DPTCController, method 2: FCS-MPTC, finite-control-set model predictive torque control (the
 * paper's ref. [31]). The incoming and outgoing phases each take a converter state s in
 * {-1, 0, 1} for the whole period (9 candidates, the third phase -1); each candidate is predicted
 * one period ahead and the minimum of
 *     J = (T_ref - T+)^2 + lambda_i*sum(i+^2) + lambda_sw*sum|s - s_prev| + penalty(i+ > i_max)
 * is applied (sums over the two switched phases; the first minimum wins). */
#include "methods.h"

#include <math.h>

#include "ctrl_estimation.h"

#define N_STATES 3

void method_fcs_mptc(const ControlPeriod *cp, MethodDecision *out)
{
    const CtrlParams *p = cp->p;
    const int in = cp->roles.incoming, o = cp->roles.outgoing, third = cp->roles.third;
    static const double STATE[N_STATES] = {-1.0, 0.0, 1.0};
    double i_in[N_STATES], T_in[N_STATES], i_out[N_STATES], T_out[N_STATES];
    for (int s = 0; s < N_STATES; s++) {
        est_current_torque_next(p, &cp->ph[in], est_flux_next(p, &cp->ph[in], STATE[s]), &i_in[s], &T_in[s]);
        est_current_torque_next(p, &cp->ph[o], est_flux_next(p, &cp->ph[o], STATE[s]), &i_out[s], &T_out[s]);
    }
    const double T_third = est_torque_next(p, &cp->ph[third], est_flux_next(p, &cp->ph[third], -1.0));
    double best_J = 0.0;
    int best_a = -1, best_b = -1;
    for (int a = 0; a < N_STATES; a++) {
        for (int b = 0; b < N_STATES; b++) {
            double e = cp->T_ref - (T_in[a] + T_out[b] + T_third);
            double J =
                e * e + p->lambda_i * (i_in[a] * i_in[a] + i_out[b] * i_out[b]) +
                p->lambda_sw * (fabs(STATE[a] - cp->duty_prev[in]) + fabs(STATE[b] - cp->duty_prev[o])) +
                est_current_penalty(i_in[a], p->i_max) + est_current_penalty(i_out[b], p->i_max);
            if (best_a < 0 || J < best_J) {
                best_J = J;
                best_a = a;
                best_b = b;
            }
        }
    }
    out->duty[in] = STATE[best_a];
    out->duty[o] = STATE[best_b];
    out->duty[third] = -1.0;
    out->T_phase_ref[in] = T_in[best_a];
    out->T_phase_ref[o] = T_out[best_b];
    out->T_phase_ref[third] = T_third;
    out->strategy = METHOD_FCS_MPTC;
    out->alloc_index = -1;
}
