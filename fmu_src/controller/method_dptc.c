/* DPTCController, method 4: direct predictive torque control, the paper's proposal (section 4,
 * its (18)-(31)). During commutation it builds n_alloc + 1 allocations that all sum to T_ref and
 * lie in both phases' reachable ranges, and applies the one with the least predicted copper loss.
 * Above the speed limit it falls back to PWM-DITC, with hysteresis. */
#include "methods.h"

#include <math.h>

#include "ctrl_allocation.h"
#include "ctrl_estimation.h"
#include "ctrl_phase_roles.h"
#include "ctrl_speed_limit.h"

/* The allocation set, described by its incoming-phase torques T_in(j) = clamp(T0 + step*j, lo, hi);
 * the outgoing phase takes T_ref - T_in(j). The spec's reading never clamps (lo, hi infinite). */
typedef struct {
    double T0, step, lo, hi;
} AllocationSet;

static double clamp_to(double v, double lo, double hi) { return v < lo ? lo : v > hi ? hi : v; }

static double candidate(const AllocationSet *set, int j)
{
    double T = set->T0 + set->step * j;
    if (set->lo > set->hi) return set->hi; /* no allocation is reachable: the fast end */
    return clamp_to(T, set->lo, set->hi);
}

/* Steps 5-6: commutation factor (18) and the modified boundaries (19)-(24). CHOICE (beyond the
 * spec): the slow end is clamped into the modified range, so every candidate is reachable
 * whenever T_ref is (the paper's claim); the spec's unclamped slow end may lie outside it. */
static AllocationSet allocation_set_spec(double T_ref, const ReachableRange *in, const ReachableRange *out,
                                         int n)
{
    const double lambda = T_ref - (in->T_const + out->T_const);
    AllocationSet set;
    set.lo = -HUGE_VAL;
    set.hi = HUGE_VAL;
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

/* alloc_set = 1, the symmetric reading of (20)-(24): steps of j/n of the maximum change from the
 * constant-flux torque of the phase that moves first (the incoming one for lambda >= 0, the
 * outgoing one for lambda < 0), the other phase taking the rest, each candidate clamped so that
 * the other phase's torque stays within its reachable range. j = 0 keeps the first phase's flux,
 * j = n is the spec's fast end. */
static AllocationSet allocation_set_symmetric(double T_ref, const ReachableRange *in,
                                              const ReachableRange *out, int n)
{
    const double lambda = T_ref - (in->T_const + out->T_const);
    AllocationSet set;
    if (lambda >= 0.0) {
        double T_in_max =
            in->T_at_max < T_ref - out->T_at_min ? in->T_at_max : T_ref - out->T_at_min; /* (19) */
        double d_max = T_in_max - in->T_const;                                           /* (20) */
        set.T0 = in->T_const;
        set.step = d_max / n;
        set.lo = T_ref - out->T_at_max; /* T_out <= T_out,max */
        set.hi = T_in_max;
    } else {
        double T_out_min =
            out->T_at_min > T_ref - in->T_at_max ? out->T_at_min : T_ref - in->T_at_max; /* (22) */
        double d_max = T_out_min - out->T_const;                                         /* (23) */
        /* T_out(j) = T_out_c + d_max*j/n within [T_out_min, T_ref - T_in,min], in incoming terms: */
        set.T0 = T_ref - out->T_const;
        set.step = -d_max / n;
        set.lo = in->T_at_min; /* T_out <= T_ref - T_in,min */
        set.hi = T_ref - T_out_min;
    }
    return set;
}

void method_dptc(const ControlPeriod *cp, int *fallback, MethodDecision *out)
{
    const CtrlParams *p = cp->p;
    *fallback = p->speed_limit == SPEED_LIMIT_OFF
                    ? 0
                    : speed_limit_fallback(*fallback, cp->omega, cp->omega_lim, p->speed_hysteresis);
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
    AllocationSet set = p->alloc_set == ALLOC_SET_SYMMETRIC
                            ? allocation_set_symmetric(cp->T_ref, &r_in, &r_out, n)
                            : allocation_set_spec(cp->T_ref, &r_in, &r_out, n);
    /* Steps 7-8: cost (25)-(28) on the predicted phase currents only; the first minimum wins. */
    double best_J = 0.0, best_T_in = 0.0, best_psi_in = 0.0, best_psi_out = 0.0;
    int best = -1;
    for (int j = 0; j <= n; j++) {
        double T_in = candidate(&set, j), T_out = cp->T_ref - T_in;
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
