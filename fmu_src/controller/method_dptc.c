/* DPTCController, method 4: direct predictive torque control, the paper's proposal (section 4,
 * its (18)-(31)). During commutation it builds n_alloc + 1 allocations that all sum to T_ref and
 * lie in both phases' reachable ranges, and applies the one with the least predicted copper loss.
 * Above the speed limit it falls back to PWM-DITC, with hysteresis. */
#include "methods.h"

#include "ctrl_allocation.h"
#include "ctrl_estimation.h"
#include "ctrl_phase_roles.h"
#include "ctrl_speed_limit.h"

/* The allocation set, described by its incoming-phase torques T_in(j) = T0 + step*j; the outgoing
 * phase takes T_ref - T_in(j). */
typedef struct {
    double T0, step;
} AllocationSet;

/* Steps 5-6: commutation factor (18) and the modified boundaries (19)-(24). CHOICE (beyond the
 * spec): the slow end is clamped into the modified range, so every candidate is reachable
 * whenever T_ref is (the paper's claim); the spec's unclamped slow end may lie outside it. */
static AllocationSet allocation_set(double T_ref, const ReachableRange *in, const ReachableRange *out, int n)
{
    const double lambda = T_ref - (in->T_const + out->T_const);
    AllocationSet set;
    if (lambda >= 0.0) {
        /* Flux too low: raise the incoming phase first, by lambda (slow) up to its bound (fast). */
        double T_in_max = in->T_at_max < T_ref - out->T_at_min ? in->T_at_max : T_ref - out->T_at_min;
        double d_max = T_in_max - in->T_const;
        double d_slow = lambda < d_max ? lambda : d_max;
        set.T0 = in->T_const + d_slow;
        set.step = (d_max - d_slow) / n;
    } else {
        /* Torque too high: lower the outgoing phase first, by lambda (slow) down to its bound. */
        double T_out_min = out->T_at_min > T_ref - in->T_at_max ? out->T_at_min : T_ref - in->T_at_max;
        double d_max = T_out_min - out->T_const;
        double d_slow = lambda > d_max ? lambda : d_max;
        /* In incoming-phase terms: T_in = T_ref - (T_out_c + d). */
        set.T0 = T_ref - (out->T_const + d_slow);
        set.step = -(d_max - d_slow) / n;
    }
    return set;
}

void method_dptc(const ControlPeriod *cp, int *fallback, MethodDecision *out)
{
    const CtrlParams *p = cp->p;
    *fallback = speed_limit_fallback(*fallback, cp->omega, cp->omega_lim, p->speed_hysteresis);
    if (*fallback) {
        method_pwm_ditc(cp, out);
        return;
    }
    out->strategy = METHOD_DPTC;
    const PhaseState *in = &cp->ph[cp->roles.incoming], *o = &cp->ph[cp->roles.outgoing];
    if (!roles_commutating(o)) {
        alloc_single_phase(cp, out);
        return;
    }
    ReachableRange r_in, r_out;
    est_reachable(p, in, &r_in);
    est_reachable(p, o, &r_out);
    const int n = p->n_alloc;
    AllocationSet set = allocation_set(cp->T_ref, &r_in, &r_out, n);
    /* Steps 7-8: cost (25)-(28) on the predicted phase currents only; the first minimum wins. */
    double best_J = 0.0, best_T_in = 0.0, best_psi_in = 0.0, best_psi_out = 0.0;
    int best = -1;
    for (int j = 0; j <= n; j++) {
        double T_in = set.T0 + set.step * j, T_out = cp->T_ref - T_in;
        double psi_in = est_flux_for_torque(p, in, T_in), psi_out = est_flux_for_torque(p, o, T_out);
        double i_in = est_current_for_flux(p, in, psi_in), i_out = est_current_for_flux(p, o, psi_out);
        double J = i_in * i_in + i_out * i_out + est_current_penalty(i_in, p->i_max) +
                   est_current_penalty(i_out, p->i_max);
        if (best < 0 || J < best_J) {
            best = j;
            best_J = J;
            best_T_in = T_in;
            best_psi_in = psi_in;
            best_psi_out = psi_out;
        }
    }
    alloc_apply_fluxes(cp, best_T_in, best_psi_in, cp->T_ref - best_T_in, best_psi_out, out);
    out->alloc_index = best;
}
