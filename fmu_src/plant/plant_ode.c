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
    N_Y
};

typedef struct {
    const PlantParams *p;
    const double *v; /* commanded phase voltages */
    const int *clamped;
} OdeContext;

/* Right-hand side; also returns the total torque at y (for the step's min/max). */
static double rhs(const OdeContext *ctx, const double y[N_Y], double dy[N_Y])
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
    double omega = y[Y_OMEGA];
    dy[Y_THETA] = omega;
    dy[Y_OMEGA] = p->held_speed ? 0.0 : (T_e - p->T_load - p->B * omega) / p->J;
    dy[Y_E_IN] = p_in;
    dy[Y_E_CU] = p->R * i_sq;
    dy[Y_E_MECH] = T_e * omega;
    dy[Y_INT_TE] = T_e;
    dy[Y_INT_TE_SQ] = T_e * T_e;
    dy[Y_INT_ISQ] = i_sq;
    return T_e;
}

/* One classical RK4 step of length h from y0 into y1; returns the torque at y0. */
static double rk4(const OdeContext *ctx, const double y0[N_Y], double h, double y1[N_Y])
{
    double k1[N_Y], k2[N_Y], k3[N_Y], k4[N_Y], y[N_Y];
    double T0 = rhs(ctx, y0, k1);
    for (int j = 0; j < N_Y; j++) y[j] = y0[j] + 0.5 * h * k1[j];
    rhs(ctx, y, k2);
    for (int j = 0; j < N_Y; j++) y[j] = y0[j] + 0.5 * h * k2[j];
    rhs(ctx, y, k3);
    for (int j = 0; j < N_Y; j++) y[j] = y0[j] + h * k3[j];
    rhs(ctx, y, k4);
    for (int j = 0; j < N_Y; j++) y1[j] = y0[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    return T0;
}

/* Does phase k cross zero flux over this step (not clamped, not driven positive, negative at the end)? */
static int crosses(const OdeContext *ctx, const double y1[N_Y], int k)
{
    return !ctx->clamped[k] && ctx->v[k] <= 0.0 && y1[Y_PSI + k] < 0.0;
}

/* Step length tau in (0, h] at which the RK4 map puts psi_k at zero (Illinois regula falsi). */
static double locate_zero_flux(const OdeContext *ctx, const double y0[N_Y], double h, int k)
{
    double a = 0.0, fa = y0[Y_PSI + k], b = h, y[N_Y];
    rk4(ctx, y0, h, y);
    double fb = y[Y_PSI + k];
    int side = 0;
    const double tol = 1e-13 * (fabs(y0[Y_PSI + k]) + 1e-12);
    for (int iter = 0; iter < 60 && b - a > 1e-16; iter++) {
        double c = (a * fb - b * fa) / (fb - fa);
        rk4(ctx, y0, c, y);
        double fc = y[Y_PSI + k];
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
}

static void note_torque(StepAccumulator *acc, double T_e)
{
    if (T_e < acc->T_e_min) acc->T_e_min = T_e;
    if (T_e > acc->T_e_max) acc->T_e_max = T_e;
}

/* A phase is clamped while it has no flux and nothing drives flux into it. */
static void update_clamps(PlantState *s, const double v_cmd[PLANT_PHASES])
{
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (v_cmd[k] > 0.0)
            s->clamped[k] = 0;
        else if (s->psi[k] <= 0.0)
            s->clamped[k] = 1;
        if (s->clamped[k]) s->psi[k] = 0.0;
    }
}

void plant_integrate(const PlantParams *p, PlantState *s, const double v_cmd[PLANT_PHASES], double dt,
                     StepAccumulator *acc)
{
    double y[N_Y], y1[N_Y];
    OdeContext ctx = {p, v_cmd, s->clamped};
    update_clamps(s, v_cmd);
    pack(s, y);
    double n = ceil(dt / p->max_substep - 1e-9); /* a double: no overflow for any dt */
    if (n < 1.0) n = 1.0;
    /* Substep ends are fractions of dt, so the interval ends exactly at dt. */
    double done = 0.0;
    for (double j = 1.0; j <= n; j += 1.0) {
        double target = (j == n) ? dt : dt * j / n;
        while (done < target) {
            double h = target - done;
            note_torque(acc, rk4(&ctx, y, h, y1));
            double tau = h;
            int k = first_zero_flux(&ctx, y, y1, h, &tau);
            if (k >= 0) {
                rk4(&ctx, y, tau, y1);
                for (int q = 0; q < PLANT_PHASES; q++)
                    if (!s->clamped[q]) acc->int_v[q] += v_cmd[q] * tau;
                y1[Y_PSI + k] = 0.0;
                s->clamped[k] = 1;
                acc->clamp_events++;
                done = (tau >= h) ? target : done + tau;
            } else {
                for (int q = 0; q < PLANT_PHASES; q++)
                    if (!s->clamped[q]) acc->int_v[q] += v_cmd[q] * h;
                done = target;
            }
            for (int q = 0; q < N_Y; q++) y[q] = y1[q];
        }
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
