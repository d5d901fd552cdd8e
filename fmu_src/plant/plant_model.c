/* SRMPlant: the model hooks of the shared FMI layer. Parameters and inputs come from the
 * generated variable slots; each communication step is split at the PWM edges and handed to the
 * integrator (plant_ode.c). */
#include "fmi2_cs.h"
#include "fmu_util.h"
#include "md_fmu.h"
#include "plant_ode.h"

#include <math.h>
#include <stdlib.h>

#ifndef M_PI /* C99 does not define it; POSIX does */
#define M_PI 3.14159265358979323846
#endif
#include <string.h>

#define MAX_EDGES 160 /* 4 carrier periods: 2 edges per phase and period, each with its dead-time end */

static const int V_DUTY[PLANT_PHASES] = {V_duty_1, V_duty_2, V_duty_3};
static const int V_I[PLANT_PHASES] = {V_i_1, V_i_2, V_i_3};
static const int V_PSI[PLANT_PHASES] = {V_psi_1, V_psi_2, V_psi_3};
static const int V_TPH[PLANT_PHASES] = {V_T_phase_1, V_T_phase_2, V_T_phase_3};
static const int V_VMEAN[PLANT_PHASES] = {V_v_mean_1, V_v_mean_2, V_v_mean_3};
static const int V_ISENSE[PLANT_PHASES] = {V_i_sense_1, V_i_sense_2, V_i_sense_3};
enum { TOP = 0, BOTTOM = 1 }; /* the switches of a phase leg */

static PlantParams params_of(const FmuInstance *c)
{
    PlantParams p;
    p.md = c->res.md;
    p.R = c->s.r[V_R];
    p.J = c->s.r[V_J];
    p.B = c->s.r[V_B];
    p.T_load = c->s.r[V_T_load];
    p.load_mode = c->s.i[VI_load_mode];
    p.held_speed = c->s.i[VI_speed_mode] == 1;
    p.max_substep = c->s.r[V_max_substep];
    const double *r = c->s.r;
    ConverterParams *cv = &p.conv;
    cv->V_T0 = r[V_V_T0];
    cv->r_T = r[V_r_T];
    cv->V_F0 = r[V_V_F0];
    cv->r_F = r[V_r_F];
    cv->E_on = r[V_E_on];
    cv->E_off = r[V_E_off];
    cv->E_rr = r[V_E_rr];
    cv->U_sw_ref = r[V_U_sw_ref];
    cv->I_sw_ref = r[V_I_sw_ref];
    cv->U_s = r[V_U_dc];
    cv->R_dc = r[V_R_dc];
    cv->C_dc = r[V_C_dc];
    cv->conducting_ideal = cv->V_T0 == 0.0 && cv->r_T == 0.0 && cv->V_F0 == 0.0 && cv->r_F == 0.0;
    cv->stiff = cv->R_dc == 0.0;
    /* RK4 is stable on the link's R_dc*C_dc only with substeps well inside it */
    if (!cv->stiff && 0.25 * cv->R_dc * cv->C_dc < p.max_substep) p.max_substep = 0.25 * cv->R_dc * cv->C_dc;
    p.w_sense = 2.0 * M_PI * r[V_f_sense];
    return p;
}

fmi2Status model_instantiate(FmuInstance *c) { return md_fmu_load_shipped(c, PLANT_PHASES); }

void model_free_resources(FmuInstance *c) { md_fmu_free(c); }

void model_reset_resources(FmuInstance *c) { md_fmu_reset(c); }

fmi2Status model_filter_real(FmuInstance *c, int slot, double *value)
{
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (slot != V_DUTY[k] || (*value >= -1.0 && *value <= 1.0)) continue;
        fmu_log(c, fmi2Warning, LOG_logStatusWarning, "'%s' = %g is outside -1..1 and saturates",
                REAL_VARS[slot].name, *value);
        *value = *value > 1.0 ? 1.0 : -1.0;
        return fmi2Warning;
    }
    return fmi2OK;
}

/* Writes every output from the plant state and the step accumulator (h = 0: no step yet). */
static void write_outputs(FmuInstance *c, const StepAccumulator *acc, double h)
{
    PlantParams p = params_of(c);
    const PlantState *s = &c->s.model.plant;
    double i[PLANT_PHASES], T[PLANT_PHASES], T_e = 0.0, i_sq = 0.0;
    const int ideal = p.conv.conducting_ideal && p.conv.stiff;
    if (p.md) {
        plant_phase_quantities(&p, s, i, T);
    } else {
        for (int k = 0; k < PLANT_PHASES; k++) i[k] = T[k] = 0.0;
    }
    for (int k = 0; k < PLANT_PHASES; k++) {
        c->s.r[V_I[k]] = i[k];
        c->s.r[V_PSI[k]] = s->psi[k];
        c->s.r[V_TPH[k]] = T[k];
        c->s.r[V_VMEAN[k]] = h > 0.0 ? (ideal ? acc->int_v[k] : acc->int_v[k] + acc->int_v_err[k]) / h : 0.0;
        c->s.r[V_ISENSE[k]] = p.w_sense > 0.0 ? s->i_sense[k] : i[k];
        T_e += T[k];
        i_sq += i[k] * i[k];
    }
    c->s.r[V_T_e] = T_e;
    c->s.r[V_T_e_mean] = h > 0.0 ? acc->int_T_e / h : T_e;
    c->s.r[V_T_e_min] = h > 0.0 ? (acc->T_e_min < T_e ? acc->T_e_min : T_e) : T_e;
    c->s.r[V_T_e_max] = h > 0.0 ? (acc->T_e_max > T_e ? acc->T_e_max : T_e) : T_e;
    c->s.r[V_i_sq_mean] = h > 0.0 ? acc->int_i_sq / h : i_sq;
    c->s.r[V_T_e_sq_mean] = h > 0.0 ? acc->int_T_e_sq / h : T_e * T_e;
    c->s.r[V_theta] = s->theta;
    c->s.r[V_omega] = s->omega;
    c->s.r[V_P_cu] = p.R * i_sq;
    c->s.r[V_E_in] = s->E_in;
    c->s.r[V_E_cu] = s->E_cu;
    c->s.r[V_E_mech] = s->E_mech;
    c->s.r[V_W_field] = p.md ? plant_field_energy(&p, s) : 0.0;
    c->s.r[V_u_dc] = p.conv.stiff ? p.conv.U_s : s->u_dc;
    c->s.r[V_E_cond] = s->E_cond;
    c->s.r[V_E_sw] = s->E_sw;
    c->s.r[V_E_source] = p.conv.stiff ? s->E_in : s->E_source;
    c->s.r[V_E_dc_loss] = s->E_dc_loss;
}

static void initial_state(FmuInstance *c)
{
    PlantState *s = &c->s.model.plant;
    memset(s, 0, sizeof *s);
    s->theta = c->s.r[V_theta_0];
    s->omega = c->s.i[VI_speed_mode] == 1 ? c->s.r[V_omega_set] : c->s.r[V_omega_0];
    s->u_dc = c->s.r[V_U_dc];
    for (int k = 0; k < PLANT_PHASES; k++) {
        s->clamped[k] = 1;
        /* freewheeling gates (duty 0), every switch commanded on long ago */
        s->gate_cmd[k][TOP] = s->gate_on[k][TOP] = 1;
        s->gate_cmd[k][BOTTOM] = s->gate_on[k][BOTTOM] = 0;
        s->on_since[k][TOP] = s->on_since[k][BOTTOM] = -1e300;
    }
    c->s.model.W_field_0 = 0.0;
}

void model_initial_outputs(FmuInstance *c)
{
    initial_state(c);
    write_outputs(c, NULL, 0.0);
}

/* Physical parameter ranges; the carrier and the substep are bounded so that a step's work
 * stays finite (1 MHz carrier at most, 1 ns substeps at least). */
static int check_parameters(FmuInstance *c, const char *function)
{
    const double *r = c->s.r;
    struct {
        int slot;
        int ok;
        const char *expected;
    } checks[] = {
        {V_U_dc, r[V_U_dc] > 0.0, "> 0"},
        /* a phase resistance far above the machine's (0.9 Ohm) makes the phase ODE too stiff for the
         * substeps (the fuzzer: R = 1e227 Ohm gave E_cu > E_in) */
        {V_R, r[V_R] >= 0.0 && r[V_R] <= 10.0, ">= 0 and <= 10 Ohm"},
        {V_J, r[V_J] > 0.0, "> 0"},
        {V_B, r[V_B] >= 0.0, ">= 0"},
        {V_T_pwm, r[V_T_pwm] >= 1e-6 && r[V_T_pwm] <= 1.0, "within 1e-6..1 s"},
        {V_max_substep, r[V_max_substep] >= 1e-9 && r[V_max_substep] <= 1.0, "within 1e-9..1 s"},
        {V_theta_0, isfinite(r[V_theta_0]) && fabs(r[V_theta_0]) < 1e6, "finite, |theta_0| < 1e6 rad"},
        {V_omega_0, fabs(r[V_omega_0]) <= PLANT_OMEGA_MAX, "within -1e5..1e5 rad/s"},
        /* a drop near the link voltage would leave nothing to drive the phase */
        {V_V_T0, r[V_V_T0] >= 0.0 && r[V_V_T0] <= 0.1 * r[V_U_dc], "within 0..U_dc/10"},
        {V_r_T, r[V_r_T] >= 0.0 && r[V_r_T] <= 10.0, "within 0..10 Ohm"},
        {V_V_F0, r[V_V_F0] >= 0.0 && r[V_V_F0] <= 0.1 * r[V_U_dc], "within 0..U_dc/10"},
        {V_r_F, r[V_r_F] >= 0.0 && r[V_r_F] <= 10.0, "within 0..10 Ohm"},
        {V_t_dead, r[V_t_dead] >= 0.0 && r[V_t_dead] <= 0.25 * r[V_T_pwm], "within 0..T_pwm/4"},
        {V_E_on, r[V_E_on] >= 0.0 && r[V_E_on] <= 1.0, "within 0..1 J"},
        {V_E_off, r[V_E_off] >= 0.0 && r[V_E_off] <= 1.0, "within 0..1 J"},
        {V_E_rr, r[V_E_rr] >= 0.0 && r[V_E_rr] <= 1.0, "within 0..1 J"},
        {V_U_sw_ref, r[V_U_sw_ref] > 0.0 && isfinite(r[V_U_sw_ref]), "> 0 and finite"},
        {V_I_sw_ref, r[V_I_sw_ref] > 0.0 && isfinite(r[V_I_sw_ref]), "> 0 and finite"},
        {V_R_dc, r[V_R_dc] >= 0.0 && r[V_R_dc] <= 1e3, "within 0..1000 Ohm (0: a stiff link)"},
        {V_C_dc,
         r[V_R_dc] == 0.0 ? r[V_C_dc] >= 0.0 && isfinite(r[V_C_dc])
                          : r[V_C_dc] <= 10.0 && r[V_R_dc] * r[V_C_dc] >= 1e-6,
         /* the substeps stay above R_dc*C_dc/4: a faster link than 1 us is a stiff one */
         "within 0..10 F, and with R_dc > 0 large enough that R_dc*C_dc >= 1e-6 s (a faster link is a stiff "
         "one: R_dc = 0)"},
        {V_f_sense, r[V_f_sense] >= 0.0 && r[V_f_sense] <= 1e8, "within 0..1e8 Hz (0: an exact sensor)"},
    };
    for (size_t k = 0; k < sizeof checks / sizeof checks[0]; k++) {
        if (checks[k].ok) continue;
        const VarInfo *v = &REAL_VARS[checks[k].slot];
        fmu_log(c, fmi2Error, LOG_logStatusError, "%s: parameter '%s' = %g%s%s must be %s", function, v->name,
                c->s.r[checks[k].slot], VAR_UNIT_SUFFIX(v), VAR_UNIT(v), checks[k].expected);
        return 0;
    }
    if (c->s.i[VI_pwm_mode] != 0 && c->s.i[VI_pwm_mode] != 1) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "%s: parameter 'pwm_mode' = %d must be 0 (average) or 1 (carrier)", function,
                c->s.i[VI_pwm_mode]);
        return 0;
    }
    if (c->s.i[VI_speed_mode] != 0 && c->s.i[VI_speed_mode] != 1) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "%s: parameter 'speed_mode' = %d must be 0 (free) or 1 (held)", function,
                c->s.i[VI_speed_mode]);
        return 0;
    }
    if (c->s.i[VI_load_mode] != LOAD_CONSTANT && c->s.i[VI_load_mode] != LOAD_BRAKE) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "%s: parameter 'load_mode' = %d must be 0 (constant) or 1 (brake)", function,
                c->s.i[VI_load_mode]);
        return 0;
    }
    return 1;
}

fmi2Status model_exit_initialization(FmuInstance *c)
{
    if (!check_parameters(c, "fmi2ExitInitializationMode") ||
        !md_fmu_select(c, c->str[VS_machine_data], PLANT_PHASES))
        return fmi2Error;
    initial_state(c);
    PlantParams p = params_of(c);
    c->s.model.W_field_0 = plant_field_energy(&p, &c->s.model.plant);
    c->s.model.machine_checksum = c->res.md->checksum;
    write_outputs(c, NULL, 0.0);
    return fmi2OK;
}

fmi2Status model_check_snapshot(FmuInstance *c)
{
    /* Only a state that can step is checked: in initialization mode the parameters are not checked
     * yet (fmi2ExitInitializationMode does), and after termination or an error nothing steps; such a
     * state taken from this instance must be taken back (fuzz_api: a state taken in initialization
     * mode with a parameter not yet refused was itself refused). */
    if (c->s.call_state != ST_STEP_COMPLETE) return fmi2OK;
    if (!check_parameters(c, "fmi2SetFMUstate") || !md_fmu_matches(c, c->s.model.machine_checksum))
        return fmi2Error;
    return fmi2OK;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Switching edges of the centre-aligned carrier inside (t, t+h), as offsets from t, sorted.
 * Carrier period k starts at t0 + k*T_pwm (never accumulated). */
static int carrier_edges(const FmuInstance *c, double t, double h, double *edges, int max_edges)
{
    const double T_pwm = c->s.r[V_T_pwm], t0 = c->s.start_time;
    int n = 0;
    double k0 = floor((t - t0) / T_pwm) - 1.0;
    /* counted periods, not k += 1 until past t + h: at a clock far from t0 (a restored state), k + 1
     * rounds to k and such a loop would never end */
    const int periods = (int)ceil(h / T_pwm) + 2;
    for (int j = 0; j <= periods && n < max_edges - 2 * PLANT_PHASES; j++) {
        double start = t0 + (k0 + j) * T_pwm;
        if (!(start < t + h)) break;
        for (int q = 0; q < PLANT_PHASES; q++) {
            double d = fabs(c->s.r[V_DUTY[q]]);
            if (d <= 0.0 || d >= 1.0) continue;
            double on = start + 0.5 * (1.0 - d) * T_pwm - t, off = start + 0.5 * (1.0 + d) * T_pwm - t;
            if (on > 0.0 && on < h) edges[n++] = on;
            if (off > 0.0 && off < h) edges[n++] = off;
        }
    }
    qsort(edges, (size_t)n, sizeof edges[0], compare_doubles);
    return n;
}

/* The commanded gates of a phase at carrier position u (0..1) for duty d: mode +1 (both on) or
 * -1 (both off) for the middle |d| of the period, freewheeling (top on, bottom off) otherwise. */
static void commanded_gates(double d, double u, int g[2])
{
    const double m = fabs(d);
    const int in = u >= 0.5 * (1.0 - m) && u < 0.5 * (1.0 + m);
    g[TOP] = d >= 0.0 || !in;
    g[BOTTOM] = d > 0.0 && in;
}

static double mode_of(const int g[2])
{
    if (g[TOP] && g[BOTTOM]) return 1.0;
    if (!g[TOP] && !g[BOTTOM]) return -1.0;
    return 0.0; /* one switch and one diode */
}

static int edge_losses_on(const ConverterParams *cv)
{
    return cv->E_on > 0.0 || cv->E_off > 0.0 || cv->E_rr > 0.0;
}

/* The energy of a switching edge of phase q (from gates `was` to `now`) leaves the link at once. */
static void switch_edge(const PlantParams *p, PlantState *s, int q, const int was[2], const int now[2])
{
    const ConverterParams *cv = &p->conv;
    double E_unit = 0.0;
    for (int sw = 0; sw < 2; sw++) {
        if (now[sw] && !was[sw]) E_unit += cv->E_on + cv->E_rr; /* and its diode's recovery */
        if (!now[sw] && was[sw]) E_unit += cv->E_off;
    }
    if (E_unit == 0.0) return;
    double i[PLANT_PHASES], T[PLANT_PHASES];
    plant_phase_quantities(p, s, i, T);
    const double u = cv->stiff ? cv->U_s : s->u_dc, E = E_unit * plant_edge_scale(cv, u, i[q]);
    if (!(E > 0.0)) return;
    s->E_sw += E;
    s->E_in += E;
    if (!cv->stiff) {
        const double u2 = u * u - 2.0 * E / cv->C_dc;
        s->u_dc = u2 > 0.0 ? sqrt(u2) : 0.0;
    }
}

/* The bridge's drive of every phase in carrier mode over the interval that starts at absolute
 * time t_a and has its middle at carrier offset tau from t: the commanded gates, each switch
 * turned on t_dead after its command, the switching energy of every edge taken at t_a. */
static void carrier_drive(FmuInstance *c, const PlantParams *p, double t, double tau, double t_a,
                          PhaseDrive drive[PLANT_PHASES])
{
    const double T_pwm = c->s.r[V_T_pwm], t0 = c->s.start_time, t_dead = c->s.r[V_t_dead];
    PlantState *s = &c->s.model.plant;
    double u = (t - t0 + tau) / T_pwm;
    u -= floor(u); /* position in the carrier period, 0..1 */
    const double t_mid = t + tau;
    const int gated = t_dead > 0.0 || edge_losses_on(&p->conv); /* else the commanded gates are the gates */
    for (int q = 0; q < PLANT_PHASES; q++) {
        if (!gated) {
            const double d = c->s.r[V_DUTY[q]], m = fabs(d);
            const int on = u >= 0.5 * (1.0 - m) && u < 0.5 * (1.0 + m);
            drive[q].m = on ? (d > 0.0 ? 1.0 : -1.0) : 0.0;
            drive[q].a_pos = drive[q].m > 0.0 ? 1.0 : 0.0;
            drive[q].a_neg = drive[q].m < 0.0 ? 1.0 : 0.0;
            drive[q].sw_rate = 0.0;
            continue;
        }
        int g[2], on[2];
        commanded_gates(c->s.r[V_DUTY[q]], u, g);
        for (int sw = 0; sw < 2; sw++) {
            if (g[sw] && !s->gate_cmd[q][sw]) s->on_since[q][sw] = t_a;
            s->gate_cmd[q][sw] = g[sw];
            on[sw] = g[sw] && !(t_dead > 0.0 && t_mid - s->on_since[q][sw] < t_dead);
        }
        if (edge_losses_on(&p->conv) &&
            (on[TOP] != s->gate_on[q][TOP] || on[BOTTOM] != s->gate_on[q][BOTTOM]))
            switch_edge(p, s, q, s->gate_on[q], on);
        s->gate_on[q][TOP] = on[TOP];
        s->gate_on[q][BOTTOM] = on[BOTTOM];
        drive[q].m = mode_of(on);
        drive[q].a_pos = drive[q].m > 0.0 ? 1.0 : 0.0;
        drive[q].a_neg = drive[q].m < 0.0 ? 1.0 : 0.0;
        drive[q].sw_rate = 0.0;
    }
}

/* The average model's drive of a phase with duty d: the dead time shortens a positive pulse and
 * lengthens a negative one (the top switch turns on late) by t_dead per period; a chopping
 * phase switches twice per period. */
static PhaseDrive average_drive(const FmuInstance *c, double d)
{
    const double T_pwm = c->s.r[V_T_pwm], t_dead = c->s.r[V_t_dead];
    PhaseDrive pd;
    pd.m = d;
    if (t_dead > 0.0 && fabs(d) < 1.0 && d != 0.0) {
        pd.m = d - t_dead / T_pwm;
        if (d > 0.0 && pd.m < 0.0) pd.m = 0.0;
        if (pd.m < -1.0) pd.m = -1.0;
    }
    pd.a_pos = pd.m > 0.0 ? pd.m : 0.0;
    pd.a_neg = pd.m < 0.0 ? -pd.m : 0.0;
    const double E_cycle = c->s.r[V_E_on] + c->s.r[V_E_rr] + c->s.r[V_E_off];
    pd.sw_rate = (pd.m != 0.0 && fabs(pd.m) < 1.0) ? E_cycle / T_pwm : 0.0;
    return pd;
}

static fmi2Status integrate_step(FmuInstance *c, double t, double h, StepAccumulator *acc)
{
    PlantParams p = params_of(c);
    PlantState *s = &c->s.model.plant;
    if (p.held_speed) s->omega = c->s.r[V_omega_set];
    PhaseDrive drive[PLANT_PHASES];
    const double T_pwm = c->s.r[V_T_pwm], t_dead = c->s.r[V_t_dead];
    if (c->s.i[VI_pwm_mode] == 0) {
        for (int q = 0; q < PLANT_PHASES; q++) drive[q] = average_drive(c, c->s.r[V_DUTY[q]]);
        double done = 0.0; /* in pieces of at most 4 carrier periods, like carrier mode */
        while (done < h) {
            double chunk = h - done > 4.0 * T_pwm ? 4.0 * T_pwm : h - done;
            plant_integrate(&p, s, drive, chunk, acc);
            done = (chunk == h - done) ? h : done + chunk;
        }
        return fmi2OK;
    }
    /* Carrier mode: integrate piecewise between edges (and the dead time's delayed turn-ons); a
     * long step is done carrier period by carrier period so the edge buffer stays bounded. */
    double done = 0.0;
    while (done < h) {
        double chunk = h - done > 4.0 * T_pwm ? 4.0 * T_pwm : h - done;
        double edges[MAX_EDGES + 1];
        int n = carrier_edges(c, t + done, chunk, edges, MAX_EDGES / 2 - 8); /* room for the late edges */
        if (t_dead > 0.0) {
            const int commanded = n;
            for (int e = -1; e < commanded;
                 e++) { /* -1: the chunk's start, where a new duty may turn a switch on */
                double late = (e < 0 ? 0.0 : edges[e]) + t_dead;
                if (late < chunk) edges[n++] = late;
            }
            for (int q = 0; q < PLANT_PHASES; q++)
                for (int sw = 0; sw < 2; sw++) { /* turn-ons commanded before the chunk */
                    double late = s->on_since[q][sw] + t_dead - (t + done);
                    if (late > 0.0 && late < chunk) edges[n++] = late;
                }
            qsort(edges, (size_t)n, sizeof edges[0], compare_doubles);
        }
        edges[n] = chunk;
        double a = 0.0;
        for (int e = 0; e <= n; e++) {
            double b = edges[e];
            if (b - a <= 1e-12 * T_pwm && e < n) continue; /* coincident edges */
            if (b > a) {
                carrier_drive(c, &p, t + done, 0.5 * (a + b), t + done + a, drive);
                plant_integrate(&p, s, drive, b - a, acc);
            }
            a = b;
        }
        done = (chunk == h - done) ? h : done + chunk;
    }
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    double outputs_before[N_REAL]; /* put back if the step leaves an output non-finite */
    memcpy(outputs_before, c->s.r, sizeof outputs_before);
    /* a held speed beyond the range (a free rotor's is its own: the substeps follow it, the event
     * budget ends a chattering brake) */
    if (c->s.i[VI_speed_mode] == 1 && !(fabs(c->s.r[V_omega_set]) <= PLANT_OMEGA_MAX)) {
        fmu_log(
            c, fmi2Error, LOG_logStatusError,
            "fmi2DoStep: omega_set = %g rad/s at t = %.9g s is beyond the plant's range |omega| <= %g rad/s: "
            "the state would have diverged",
            c->s.r[V_omega_set], t, PLANT_OMEGA_MAX);
        return fmi2Error;
    }
    StepAccumulator acc;
    memset(&acc, 0, sizeof acc);
    acc.T_e_min = INFINITY;
    acc.T_e_max = -INFINITY;
    fmi2Status status = integrate_step(c, t, h, &acc);
    if (status != fmi2OK) return status;
    if (acc.stalled) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2DoStep: the step from t = %.9g s was given up after %d events (zero flux, the brake's "
                "standstill and breakaway): the mechanics chatter; J = %g kg.m2 is too small for the brake "
                "torque or max_substep = %g s too large",
                t, PLANT_MAX_EVENTS, c->s.r[V_J], c->s.r[V_max_substep]);
        return fmi2Error;
    }
    const PlantState *s = &c->s.model.plant;
    const char *bad = NULL;
    for (int k = 0; k < PLANT_PHASES && !bad; k++)
        if (!isfinite(s->psi[k])) bad = REAL_VARS[V_PSI[k]].name;
    if (!bad && !isfinite(s->theta)) bad = "theta";
    if (!bad && !isfinite(s->omega)) bad = "omega";
    /* a free rotor against a constant load beyond the range (the fuzzer: T_load = -1e300 N.m gave
     * omega = 1e294 rad/s with fmi2OK); against the brake the event budget decides
     * (tests/test_plant_load.py's chattering rotor passes such speeds on its way there) */
    if (!bad && c->s.i[VI_load_mode] == LOAD_CONSTANT && !(fabs(s->omega) <= PLANT_OMEGA_MAX)) bad = "omega";
    if (bad) {
        fmu_log(c, fmi2Error, LOG_logStatusError, "fmi2DoStep: state '%s' diverged at t = %.9g s", bad,
                t + h);
        return fmi2Error;
    }
    if (acc.clamp_events)
        fmu_log(c, fmi2OK, LOG_logEvents, "t = %.9g s: %d phase(s) reached zero flux and were clamped", t + h,
                acc.clamp_events);
    write_outputs(c, &acc, h);
    /* every output finite, or the step is an error naming the first that is not (as the controller's) */
    for (int k = 0; k < N_REAL; k++) {
        if (REAL_VARS[k].causality != CAUS_OUTPUT || isfinite(c->s.r[k])) continue;
        fmu_log(c, fmi2Error, LOG_logStatusError, "fmi2DoStep: output '%s' = %g at t = %.9g s is not finite",
                REAL_VARS[k].name, c->s.r[k], t + h);
        memcpy(c->s.r, outputs_before, sizeof outputs_before); /* read after the error: finite */
        return fmi2Error;
    }
    /* Beyond the flux axis the tables are extrapolated and the energy accounting drifts (the fuzzer
     * found 1.6 % of E_in at 1.1 x the axis): said under logEvents; the status stays fmi2OK, as
     * importers and tests run drives there (tests/test_fmi3_builds.py's duty 0.8 at 400 rpm) */
    const MdAxis *flux = &c->res.md->ax_psi;
    for (int k = 0; k < PLANT_PHASES; k++) {
        if (fabs(s->psi[k]) <= flux->v[flux->n - 1]) continue;
        fmu_log(c, fmi2OK, LOG_logEvents,
                "t = %.9g s: '%s' = %g Wb is beyond the machine data's flux axis (%g Wb): the tables are "
                "extrapolated",
                t + h, REAL_VARS[V_PSI[k]].name, s->psi[k], flux->v[flux->n - 1]);
        break;
    }
    return fmi2OK;
}
