/* RK4 integration of the SRM drive over an interval of constant phase voltages (plant_ode.h).
 * Flux linkages are the electrical states: dpsi/dt = v - R*i(x, psi). The energies and the
 * step integrals ride along as extra states, so they are integrated to the same order. */
#include "plant_ode.h"

#include <math.h>

enum {
    Y_PSI = 0,
    Y_THETA = PLANT_PHASES,
    Y_OMEGA,
    Y_E_IN,
    Y_E_CU,
    Y_E_MECH,
    Y_INT_TE,
    Y_INT_TE_SQ,
    Y_INT_ISQ,
    Y_U_DC,     /* the link capacitor's voltage (R_dc > 0) */
    Y_E_COND,   /* conduction losses */
    Y_E_SW,     /* switching losses of the average model (a carrier edge adds its own at once) */
    Y_E_SOURCE, /* energy from the source behind R_dc */
    Y_E_DC_LOSS,
    Y_V_ERR, /* per phase: the voltage beyond m*U_dc (drops, link sag), for v_mean */
    N_Y = Y_V_ERR + PLANT_PHASES
};
/* The ideal converter on a stiff link integrates only the states up to Y_INT_ISQ (the others
 * stay as packed): today's arithmetic and cost. */
enum { N_Y_IDEAL = Y_U_DC };

/* The mechanics of one RK4 step: the constant load (or held speed), or one of the brake's three
 * regimes, fixed for the step so that its right-hand side is smooth. */
enum { MECH_CONSTANT, MECH_FORWARD, MECH_BACKWARD, MECH_STUCK };

typedef struct {
    const PlantParams *p;
    const PhaseDrive *drive;
    const int *clamped;
    int mech;               /* MECH_* of the present step */
    int ny;                 /* the states integrated: N_Y_IDEAL or N_Y */
    double v[PLANT_PHASES]; /* the ideal path's phase voltages, m*U_dc */
    double *scratch;        /* RK4's stage state, N_Y long; its tail beyond ny stays as packed */
} OdeContext;

/* Electromagnetic torque at y (the sum over the unclamped phases). */
static double torque_at(const OdeContext *ctx, const double y[N_Y])
{
    const MachineData *md = ctx->p->md;
    double T_e = 0.0;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (ctx->clamped[k]) continue;
        int sign;
        double x = md_fold_position(md, y[Y_THETA] - k * md->stroke, &sign);
        double psi = y[Y_PSI + k] > 0.0 ? y[Y_PSI + k] : 0.0;
        T_e += sign * md_lookup(&md->T_xpsi, x, psi);
    }
    return T_e;
}

static double brake_torque(const PlantParams *p) { return fabs(p->T_load); }

/* The brake's regime at a state: moving either way, or at exactly omega = 0, stuck while the
 * drive torque is within the brake's hold, else breaking away in the torque's direction. */
static int brake_regime(const OdeContext *ctx, const double y[N_Y])
{
    const double omega = y[Y_OMEGA];
    if (omega > 0.0) return MECH_FORWARD;
    if (omega < 0.0) return MECH_BACKWARD;
    const double T_e = torque_at(ctx, y), T_b = brake_torque(ctx->p);
    if (fabs(T_e) <= T_b) return MECH_STUCK;
    return T_e > 0.0 ? MECH_FORWARD : MECH_BACKWARD;
}

double plant_edge_scale(const ConverterParams *cv, double u, double i)
{
    return (u / cv->U_sw_ref) * (i / cv->I_sw_ref);
}

/* The phase's conduction drop at current i: 2 switches in mode +1, 2 diodes in mode -1, one of
 * each while it freewheels (mode 0), weighted by the interval's fractions. */
static double conduction_drop(const ConverterParams *cv, const PhaseDrive *d, double i)
{
    const double v_T = cv->V_T0 + cv->r_T * i, v_F = cv->V_F0 + cv->r_F * i;
    const double a_0 = 1.0 - d->a_pos - d->a_neg;
    return 2.0 * d->a_pos * v_T + 2.0 * d->a_neg * v_F + a_0 * (v_T + v_F);
}

/* The mechanics' right-hand side at y for the drive torque T_e. */
static void mechanics(const OdeContext *ctx, const double y[N_Y], double T_e, double dy[N_Y])
{
    const PlantParams *p = ctx->p;
    double omega = y[Y_OMEGA];
    dy[Y_THETA] = omega;
    if (p->held_speed) {
        dy[Y_OMEGA] = 0.0;
    } else if (ctx->mech == MECH_CONSTANT) {
        dy[Y_OMEGA] = (T_e - p->T_load - p->B * omega) / p->J;
    } else if (ctx->mech == MECH_STUCK) {
        dy[Y_OMEGA] = 0.0; /* omega stays exactly 0: the brake takes T_e */
    } else {
        const double T_L = ctx->mech == MECH_FORWARD ? brake_torque(p) : -brake_torque(p);
        dy[Y_OMEGA] = (T_e - T_L - p->B * omega) / p->J;
    }
}

/* The ideal converter on a stiff link: the first N_Y_IDEAL states, today's arithmetic. Returns
 * the total torque at y (for the step's min/max). */
static double rhs_ideal(const OdeContext *ctx, const double y[N_Y], double dy[N_Y])
{
    const PlantParams *p = ctx->p;
    const MachineData *md = p->md;
    double T_e = 0.0, i_sq = 0.0, p_in = 0.0;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (ctx->clamped[k]) {
            dy[Y_PSI + k] = 0.0;
            continue;
        }
        int sign;
        double x = md_fold_position(md, y[Y_THETA] - k * md->stroke, &sign);
        double psi = y[Y_PSI + k] > 0.0 ? y[Y_PSI + k] : 0.0;
        double i, T;
        md_lookup2(&md->i_xpsi, &md->T_xpsi, x, psi, &i, &T);
        if (i < 0.0) i = 0.0;
        dy[Y_PSI + k] = ctx->v[k] - p->R * i;
        T_e += sign * T;
        i_sq += i * i;
        p_in += ctx->v[k] * i;
    }
    mechanics(ctx, y, T_e, dy);
    dy[Y_E_IN] = p_in;
    dy[Y_E_CU] = p->R * i_sq;
    dy[Y_E_MECH] = T_e * y[Y_OMEGA];
    dy[Y_INT_TE] = T_e;
    dy[Y_INT_TE_SQ] = T_e * T_e;
    dy[Y_INT_ISQ] = i_sq;
    return T_e;
}

/* Every state: conduction drops, the average model's switching power, the soft link. */
static double rhs_extended(const OdeContext *ctx, const double y[N_Y], double dy[N_Y])
{
    const PlantParams *p = ctx->p;
    const MachineData *md = p->md;
    const ConverterParams *cv = &p->conv;
    const double U = cv->stiff ? cv->U_s : y[Y_U_DC];
    double T_e = 0.0, i_sq = 0.0, p_in = 0.0, p_cond = 0.0, p_sw = 0.0;
    for (int k = 0; k < PLANT_PHASES; k++) {
        dy[Y_V_ERR + k] = 0.0;
        if (ctx->clamped[k]) {
            dy[Y_PSI + k] = 0.0;
            continue;
        }
        const PhaseDrive *d = &ctx->drive[k];
        int sign;
        double x = md_fold_position(md, y[Y_THETA] - k * md->stroke, &sign);
        double psi = y[Y_PSI + k] > 0.0 ? y[Y_PSI + k] : 0.0;
        double i, T;
        i = md_lookup(&md->i_xpsi, x, psi); /* (md_lookup2's arithmetic; one caller keeps it inlined) */
        T = md_lookup(&md->T_xpsi, x, psi);
        if (i < 0.0) i = 0.0;
        const double v_bridge = d->m * U;
        double v = v_bridge;
        if (!cv->conducting_ideal) {
            const double drop = conduction_drop(cv, d, i);
            v -= drop;
            p_cond += drop * i;
        }
        if (!cv->stiff || !cv->conducting_ideal) dy[Y_V_ERR + k] = v - d->m * cv->U_s;
        dy[Y_PSI + k] = v - p->R * i;
        T_e += sign * T;
        i_sq += i * i;
        p_in += v_bridge * i;
        if (d->sw_rate > 0.0) p_sw += d->sw_rate * plant_edge_scale(cv, U, i);
    }
    mechanics(ctx, y, T_e, dy);
    p_in += p_sw; /* the link supplies the switching losses */
    dy[Y_E_IN] = p_in;
    dy[Y_E_CU] = p->R * i_sq;
    dy[Y_E_MECH] = T_e * y[Y_OMEGA];
    dy[Y_INT_TE] = T_e;
    dy[Y_INT_TE_SQ] = T_e * T_e;
    dy[Y_INT_ISQ] = i_sq;
    dy[Y_E_COND] = p_cond;
    dy[Y_E_SW] = p_sw;
    if (cv->stiff) {
        dy[Y_U_DC] = dy[Y_E_SOURCE] = dy[Y_E_DC_LOSS] = 0.0;
    } else {
        const double i_source = (cv->U_s - U) / cv->R_dc;
        dy[Y_U_DC] = (i_source - p_in / U) / cv->C_dc;
        dy[Y_E_SOURCE] = cv->U_s * i_source;
        dy[Y_E_DC_LOSS] = cv->R_dc * i_source * i_source;
    }
    return T_e;
}

static double rhs(const OdeContext *ctx, const double y[N_Y], double dy[N_Y])
{
    return ctx->ny > N_Y_IDEAL ? rhs_extended(ctx, y, dy) : rhs_ideal(ctx, y, dy);
}

/* One classical RK4 step of length h from y0 into y1 (its first ny states); returns the torque at y0. */
static double rk4(const OdeContext *ctx, const double y0[N_Y], double h, double y1[N_Y])
{
    double k1[N_Y], k2[N_Y], k3[N_Y], k4[N_Y], *y = ctx->scratch;
    const int ny = ctx->ny;
    double T0 = rhs(ctx, y0, k1);
    for (int j = 0; j < ny; j++) y[j] = y0[j] + 0.5 * h * k1[j];
    rhs(ctx, y, k2);
    for (int j = 0; j < ny; j++) y[j] = y0[j] + 0.5 * h * k2[j];
    rhs(ctx, y, k3);
    for (int j = 0; j < ny; j++) y[j] = y0[j] + h * k3[j];
    rhs(ctx, y, k4);
    for (int j = 0; j < ny; j++) y1[j] = y0[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    return T0;
}

/* Does phase k cross zero flux over this step (not clamped, not driven positive, negative at the end)? */
static int crosses(const OdeContext *ctx, const double y1[N_Y], int k)
{
    return !ctx->clamped[k] && ctx->drive[k].m <= 0.0 && y1[Y_PSI + k] < 0.0;
}

/* A quantity that is positive at the start of a step and crosses zero inside it. */
typedef double (*EventFn)(const OdeContext *ctx, const double y[N_Y], int k);

static double flux_of(const OdeContext *ctx, const double y[N_Y], int k)
{
    (void)ctx;
    return y[Y_PSI + k];
}

/* The brake's events: omega reaching zero (forward or backward), |T_e| reaching the hold. */
static double mech_event(const OdeContext *ctx, const double y[N_Y], int k)
{
    (void)k;
    if (ctx->mech == MECH_FORWARD) return y[Y_OMEGA];
    if (ctx->mech == MECH_BACKWARD) return -y[Y_OMEGA];
    return brake_torque(ctx->p) - fabs(torque_at(ctx, y));
}

/* Step length tau in (0, h] at which the RK4 map puts f at zero (Illinois regula falsi). */
static double locate_event(const OdeContext *ctx, const double y0[N_Y], double h, EventFn f, int k,
                           double scale)
{
    double a = 0.0, fa = f(ctx, y0, k), b = h, y[N_Y];
    rk4(ctx, y0, h, y);
    double fb = f(ctx, y, k);
    int side = 0;
    const double tol = 1e-13 * (fabs(fa) + scale);
    for (int iter = 0; iter < 60 && b - a > 1e-16; iter++) {
        double c = (a * fb - b * fa) / (fb - fa);
        rk4(ctx, y0, c, y);
        double fc = f(ctx, y, k);
        if (fabs(fc) <= tol) return c;
        if (fc > 0.0) { /* root lies in (c, b] */
            a = c;
            fa = fc;
            if (side == -1) fb *= 0.5;
            side = -1;
        } else {
            b = c;
            fb = fc;
            if (side == 1) fa *= 0.5;
            side = 1;
        }
    }
    return b;
}

static double locate_zero_flux(const OdeContext *ctx, const double y0[N_Y], double h, int k)
{
    return locate_event(ctx, y0, h, flux_of, k, 1e-12);
}

/* The phase that reaches zero flux first within the step of length h, and when (tau in (0, h]);
 * -1 if none does. Each crossing phase is located, so the earliest wins whatever its index. */
static int first_zero_flux(const OdeContext *ctx, const double y0[N_Y], const double y1[N_Y], double h,
                           double *tau)
{
    int first = -1;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (!crosses(ctx, y1, k)) continue;
        double t = locate_zero_flux(ctx, y0, h, k);
        if (!(t > 0.0)) t = h * 1e-12; /* keep time moving forward */
        if (t > h) t = h;
        if (first < 0 || t < *tau) {
            first = k;
            *tau = t;
        }
    }
    return first;
}

static void pack(const PlantState *s, double y[N_Y])
{
    for (int k = 0; k < PLANT_PHASES; k++) y[Y_PSI + k] = s->psi[k];
    y[Y_THETA] = s->theta;
    y[Y_OMEGA] = s->omega;
    y[Y_E_IN] = s->E_in;
    y[Y_E_CU] = s->E_cu;
    y[Y_E_MECH] = s->E_mech;
    y[Y_INT_TE] = 0.0;
    y[Y_INT_TE_SQ] = 0.0;
    y[Y_INT_ISQ] = 0.0;
    y[Y_U_DC] = s->u_dc;
    y[Y_E_COND] = s->E_cond;
    y[Y_E_SW] = s->E_sw;
    y[Y_E_SOURCE] = s->E_source;
    y[Y_E_DC_LOSS] = s->E_dc_loss;
    for (int k = 0; k < PLANT_PHASES; k++) y[Y_V_ERR + k] = 0.0;
}

/* Phase currents at y (0 for a clamped phase), for the current sensor. */
static void currents_at(const PlantParams *p, const int clamped[PLANT_PHASES], const double y[N_Y],
                        double i[PLANT_PHASES])
{
    const MachineData *md = p->md;
    for (int k = 0; k < PLANT_PHASES; k++) {
        i[k] = 0.0;
        if (clamped[k] || !(y[Y_PSI + k] > 0.0)) continue;
        int sign;
        double x = md_fold_position(md, y[Y_THETA] - k * md->stroke, &sign);
        i[k] = md_lookup(&md->i_xpsi, x, y[Y_PSI + k]);
        if (i[k] < 0.0) i[k] = 0.0;
    }
}

/* The first-order current sensor over a piece of length h whose current goes from i0 to i1:
 * the exact response to a current linear over the piece (stable for any bandwidth). */
static void sense(const PlantParams *p, double h, const double i0[PLANT_PHASES],
                  const double i1[PLANT_PHASES], double i_s[PLANT_PHASES])
{
    const double a = p->w_sense * h, e = exp(-a);
    const double g = a > 1e-8 ? -expm1(-a) / a : 1.0 - 0.5 * a; /* (1 - e^-a) / a */
    for (int k = 0; k < PLANT_PHASES; k++) i_s[k] = i1[k] + (i_s[k] - i0[k]) * e - (i1[k] - i0[k]) * g;
}

static void note_torque(StepAccumulator *acc, double T_e)
{
    if (T_e < acc->T_e_min) acc->T_e_min = T_e;
    if (T_e > acc->T_e_max) acc->T_e_max = T_e;
}

/* Does the average model spend switching power on any phase? */
static int drive_switches(const PhaseDrive drive[PLANT_PHASES])
{
    for (int k = 0; k < PLANT_PHASES; k++)
        if (drive[k].sw_rate > 0.0) return 1;
    return 0;
}

/* A phase is clamped while it has no flux and nothing drives flux into it. */
static void update_clamps(PlantState *s, const PhaseDrive drive[PLANT_PHASES])
{
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (drive[k].m > 0.0)
            s->clamped[k] = 0;
        else if (s->psi[k] <= 0.0)
            s->clamped[k] = 1;
        if (s->clamped[k]) s->psi[k] = 0.0;
    }
}

/* The ideal part of the phase voltages over a piece of length h (the rest rides in Y_V_ERR). */
static void add_volt_seconds(const PlantParams *p, const PlantState *s, const PhaseDrive drive[PLANT_PHASES],
                             double h, StepAccumulator *acc)
{
    for (int q = 0; q < PLANT_PHASES; q++)
        if (!s->clamped[q]) acc->int_v[q] += drive[q].m * p->conv.U_s * h;
}

void plant_integrate(const PlantParams *p, PlantState *s, const PhaseDrive drive[PLANT_PHASES], double dt,
                     StepAccumulator *acc)
{
    if (acc->stalled) return; /* the step was given up */
    double y[N_Y], y1[N_Y], i0[PLANT_PHASES], i1[PLANT_PHASES];
    const int extended = !p->conv.stiff || !p->conv.conducting_ideal || drive_switches(drive);
    double scratch[N_Y];
    OdeContext ctx = {p, drive, s->clamped, MECH_CONSTANT, extended ? N_Y : N_Y_IDEAL, {0.0}, scratch};
    for (int k = 0; k < PLANT_PHASES; k++) ctx.v[k] = drive[k].m * p->conv.U_s;
    const int brake = p->load_mode == LOAD_BRAKE && !p->held_speed;
    const int sensing = p->w_sense > 0.0;
    int forced = -1; /* the regime right after a breakaway, whatever |T_e| rounds to there */
    update_clamps(s, drive);
    pack(s, y);
    pack(s, scratch);
    if (sensing) currents_at(p, s->clamped, y, i0);
    double n = ceil(dt / p->max_substep - 1e-9); /* a double: no overflow for any dt */
    /* at the speed the interval starts with (a free rotor that speeds up beyond the range within a
     * step is refused after it, model_do_step) */
    double n_theta = ceil(fabs(y[Y_OMEGA]) * dt / PLANT_THETA_SUBSTEP - 1e-9);
    if (!(n_theta <= PLANT_THETA_SUBSTEPS)) n_theta = PLANT_THETA_SUBSTEPS; /* NaN too */
    if (n < n_theta) n = n_theta;
    if (n < 1.0) n = 1.0;
    /* Substep ends are fractions of dt, so the interval ends exactly at dt. */
    double done = 0.0;
    for (double j = 1.0; j <= n; j += 1.0) {
        double target = (j == n) ? dt : dt * j / n;
        while (done < target) {
            double h = target - done, piece = h;
            if (brake) ctx.mech = forced >= 0 ? forced : brake_regime(&ctx, y);
            forced = -1;
            note_torque(acc, rk4(&ctx, y, h, y1));
            double tau = h;
            int k = first_zero_flux(&ctx, y, y1, h, &tau);
            /* The brake's event, if it comes first: omega through zero, or the breakaway. */
            int mech = 0;
            if (brake && mech_event(&ctx, y1, 0) < 0.0) {
                double t_m = locate_event(&ctx, y, h, mech_event, 0, ctx.mech == MECH_STUCK ? 1e-3 : 1e-9);
                if (!(t_m > 0.0)) t_m = h * 1e-12;
                if (t_m > h) t_m = h;
                if (k < 0 || t_m < tau) {
                    mech = 1;
                    k = -1;
                    tau = t_m;
                }
            }
            if (k >= 0 || mech) {
                if (++acc->events > PLANT_MAX_EVENTS) {
                    acc->stalled = 1;
                    break;
                }
                rk4(&ctx, y, tau, y1);
                add_volt_seconds(p, s, drive, tau, acc);
                piece = tau;
                if (k >= 0) {
                    y1[Y_PSI + k] = 0.0;
                    s->clamped[k] = 1;
                    acc->clamp_events++;
                } else if (ctx.mech == MECH_STUCK) {
                    forced = torque_at(&ctx, y1) > 0.0 ? MECH_FORWARD : MECH_BACKWARD;
                } else {
                    y1[Y_OMEGA] = 0.0; /* land exactly at standstill; the regime is decided there */
                }
                done = (tau >= h) ? target : done + tau;
            } else {
                add_volt_seconds(p, s, drive, h, acc);
                done = target;
            }
            for (int q = 0; q < ctx.ny; q++) y[q] = y1[q];
            if (sensing) {
                currents_at(p, s->clamped, y, i1);
                sense(p, piece, i0, i1, s->i_sense);
                for (int q = 0; q < PLANT_PHASES; q++) i0[q] = i1[q];
            }
        }
        if (acc->stalled) break;
    }
    for (int k = 0; k < PLANT_PHASES; k++)
        s->psi[k] = s->clamped[k] ? 0.0 : (y[Y_PSI + k] > 0.0 ? y[Y_PSI + k] : 0.0);
    s->theta = y[Y_THETA];
    s->omega = y[Y_OMEGA];
    s->E_in = y[Y_E_IN];
    s->E_cu = y[Y_E_CU];
    s->E_mech = y[Y_E_MECH];
    acc->int_T_e += y[Y_INT_TE];
    acc->int_T_e_sq += y[Y_INT_TE_SQ];
    acc->int_i_sq += y[Y_INT_ISQ];
    if (!extended) return;
    s->u_dc = y[Y_U_DC];
    s->E_cond = y[Y_E_COND];
    s->E_sw = y[Y_E_SW];
    s->E_source = y[Y_E_SOURCE];
    s->E_dc_loss = y[Y_E_DC_LOSS];
    for (int k = 0; k < PLANT_PHASES; k++) acc->int_v_err[k] += y[Y_V_ERR + k];
}

void plant_phase_quantities(const PlantParams *p, const PlantState *s, double i[PLANT_PHASES],
                            double T[PLANT_PHASES])
{
    const MachineData *md = p->md;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (s->clamped[k] || s->psi[k] <= 0.0) {
            i[k] = 0.0;
            T[k] = 0.0;
            continue;
        }
        int sign;
        double x = md_fold_position(md, s->theta - k * md->stroke, &sign);
        md_lookup2(&md->i_xpsi, &md->T_xpsi, x, s->psi[k], &i[k], &T[k]);
        if (i[k] < 0.0) i[k] = 0.0;
        T[k] *= sign;
    }
}

double plant_field_energy(const PlantParams *p, const PlantState *s)
{
    const MachineData *md = p->md;
    double W = 0.0;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (s->psi[k] <= 0.0) continue;
        int sign;
        double x = md_fold_position(md, s->theta - k * md->stroke, &sign);
        W += md_lookup(&md->Wf_xpsi, x, s->psi[k]);
    }
    return W;
}
