/* DPTCController: the model hooks of the shared FMI layer. One doStep is one control period:
 * sample the inputs, update the speed PI, estimate at the planning instant, let the selected
 * method decide, and output the duties for the next period. */
#include "fmi2_cs.h"
#include "md_fmu.h"
#include "fmu_util.h"

#include <math.h>

#ifndef M_PI /* C99 does not define it; POSIX does */
#define M_PI 3.14159265358979323846
#endif
#include <stdlib.h>
#include <string.h>

#include "ctrl_estimation.h"
#include "ctrl_phase_roles.h"
#include "ctrl_sensors.h"
#include "ctrl_speed_limit.h"
#include "ctrl_speed_pi.h"
#include "methods.h"

static const int V_I[CTRL_PHASES] = {V_i_1, V_i_2, V_i_3};
static const int V_I_MEAS[CTRL_PHASES] = {V_i_meas_1, V_i_meas_2, V_i_meas_3};
static const int V_DUTY[CTRL_PHASES] = {V_duty_1, V_duty_2, V_duty_3};
static const int V_DUTY_0[CTRL_PHASES] = {V_duty_0_1, V_duty_0_2, V_duty_0_3};
static const int V_T_PHASE_REF[CTRL_PHASES] = {V_T_ref_phase_1, V_T_ref_phase_2, V_T_ref_phase_3};
static const MethodFn METHODS[] = {method_ditc, method_fcs_mptc, method_pwm_ditc}; /* by method - 1 */

static CtrlParams params_of(const FmuInstance *c)
{
    const double *r = c->s.r;
    CtrlParams p;
    p.md = c->res.md;
    p.Ts = r[V_Ts];
    p.U_dc = r[V_U_dc];
    p.R = r[V_R];
    p.theta_on = r[V_theta_on];
    p.theta_off = r[V_theta_off];
    p.dT1 = r[V_dT1];
    p.dT2 = r[V_dT2];
    p.lambda_i = r[V_lambda_i];
    p.lambda_sw = r[V_lambda_sw];
    p.i_max = r[V_i_max];
    p.speed_hysteresis = r[V_speed_hysteresis];
    p.n_alloc = c->s.i[VI_n_alloc];
    p.alloc_set = c->s.i[VI_alloc_set];
    p.speed_limit = c->s.i[VI_speed_limit];
    p.delay_compensation = c->s.b[VB_delay_compensation];
    return p;
}

static CurrentSensor current_sensor_of(const FmuInstance *c)
{
    const double *r = c->s.r;
    CurrentSensor s = {r[V_i_gain], r[V_i_offset], r[V_i_noise_rms], c->s.i[VI_adc_bits], r[V_adc_range]};
    return s;
}

static SpeedPi speed_pi_of(const FmuInstance *c)
{
    SpeedPi pi = {c->s.r[V_Kp], c->s.r[V_Ki], c->s.r[V_T_max], c->s.r[V_Ts]};
    return pi;
}

/* ---------------------------------------------------------------- machine data */

fmi2Status model_instantiate(FmuInstance *c) { return md_fmu_load_shipped(c, CTRL_PHASES); }

void model_free_resources(FmuInstance *c) { md_fmu_free(c); }

void model_reset_resources(FmuInstance *c) { md_fmu_reset(c); }

/* ---------------------------------------------------------------- parameters */

#define ADC_BITS_MAX 24
#define ENCODER_COUNTS_MAX (1 << 24) /* beyond, one count is below 4e-7 rad: no encoder is finer */

static int reject_real(FmuInstance *c, int slot, const char *expected)
{
    const VarInfo *v = &REAL_VARS[slot];
    fmu_log(c, fmi2Error, LOG_logStatusError,
            "fmi2ExitInitializationMode: parameter '%s' = %g%s%s must be %s", v->name, c->s.r[slot],
            VAR_UNIT_SUFFIX(v), VAR_UNIT(v), expected);
    return 0;
}

static int reject_integer(FmuInstance *c, int slot, const char *expected)
{
    fmu_log(c, fmi2Error, LOG_logStatusError, "fmi2ExitInitializationMode: parameter '%s' = %d must be %s",
            INTEGER_VARS[slot].name, c->s.i[slot], expected);
    return 0;
}

static int check_parameters(FmuInstance *c)
{
    const double *r = c->s.r;
    const int method = c->s.i[VI_method];
    if (method < METHOD_DITC || method > METHOD_DPTC)
        return reject_integer(c, VI_method, "1 (DITC), 2 (FCS-MPTC), 3 (PWM-DITC) or 4 (DPTC)");
    if (c->s.i[VI_control_mode] != 0 && c->s.i[VI_control_mode] != 1)
        return reject_integer(c, VI_control_mode, "0 (speed) or 1 (torque)");
    /* bounded: n_alloc + 1 allocations are costed every commutation period */
    if (c->s.i[VI_n_alloc] < 1 || c->s.i[VI_n_alloc] > 10000)
        return reject_integer(c, VI_n_alloc, "within 1..10000");
    if (c->s.i[VI_alloc_set] != ALLOC_SET_SPEC && c->s.i[VI_alloc_set] != ALLOC_SET_SYMMETRIC)
        return reject_integer(c, VI_alloc_set, "0 (the spec's reading) or 1 (symmetric)");
    if (c->s.i[VI_speed_limit] < SPEED_LIMIT_OFF || c->s.i[VI_speed_limit] > SPEED_LIMIT_BOUNDARY)
        return reject_integer(c, VI_speed_limit, "0 (off), 1 (per-period omega_lim) or 2 (speed boundary)");
    if (c->s.i[VI_adc_bits] < 0 || c->s.i[VI_adc_bits] > ADC_BITS_MAX)
        return reject_integer(c, VI_adc_bits, "within 0..24 (0: no quantisation)");
    if (c->s.i[VI_encoder_counts] < 0 || c->s.i[VI_encoder_counts] > ENCODER_COUNTS_MAX)
        return reject_integer(c, VI_encoder_counts,
                              "within 0..16777216 (2^24) counts per revolution (0: exact theta)");
    struct {
        int slot;
        int ok;
        const char *expected;
    } checks[] = {
        {V_Ts, r[V_Ts] > 0.0, "> 0"},
        {V_U_dc, r[V_U_dc] > 0.0, "> 0"},
        {V_R, r[V_R] >= 0.0, ">= 0"},
        {V_Kp, r[V_Kp] >= 0.0, ">= 0"},
        {V_Ki, r[V_Ki] >= 0.0, ">= 0"},
        {V_T_max, r[V_T_max] > 0.0, "> 0"},
        {V_T_ref_0, r[V_T_ref_0] >= 0.0 && r[V_T_ref_0] <= r[V_T_max], "within 0..T_max"},
        {V_dT1, r[V_dT1] >= 0.0, ">= 0"},
        {V_dT2, r[V_dT2] >= 0.0, ">= 0"},
        {V_lambda_i, r[V_lambda_i] >= 0.0, ">= 0"},
        {V_lambda_sw, r[V_lambda_sw] >= 0.0, ">= 0"},
        {V_i_max, r[V_i_max] > 0.0, "> 0"},
        {V_speed_hysteresis, r[V_speed_hysteresis] > 0.0 && r[V_speed_hysteresis] <= 1.0, "within (0, 1]"},
        {V_i_gain, r[V_i_gain] > 0.0 && isfinite(r[V_i_gain]), "> 0 and finite (1: no gain error)"},
        {V_i_offset, isfinite(r[V_i_offset]), "finite"},
        {V_i_noise_rms, r[V_i_noise_rms] >= 0.0 && isfinite(r[V_i_noise_rms]),
         ">= 0 and finite (0: no noise)"},
        {V_adc_range, r[V_adc_range] >= 0.0 && isfinite(r[V_adc_range]),
         ">= 0 and finite (0 with adc_bits = 0: no saturation)"},
        {V_adc_range, c->s.i[VI_adc_bits] == 0 || r[V_adc_range] > 0.0,
         "> 0 when adc_bits > 0 (the ADC's full scale is +-adc_range)"},
        {V_speed_filter_tau, r[V_speed_filter_tau] >= 0.0 && isfinite(r[V_speed_filter_tau]),
         ">= 0 and finite (0: no filter)"},
    };
    for (size_t k = 0; k < sizeof checks / sizeof checks[0]; k++)
        if (!checks[k].ok) return reject_real(c, checks[k].slot, checks[k].expected);
    const int discrete = method == METHOD_DITC || method == METHOD_FCS_MPTC;
    for (int k = 0; k < CTRL_PHASES; k++) {
        double d = r[V_DUTY_0[k]];
        if (!(d >= -1.0 && d <= 1.0)) return reject_real(c, V_DUTY_0[k], "within -1..1");
        if (discrete && d != -1.0 && d != 0.0 && d != 1.0)
            return reject_real(c, V_DUTY_0[k], "-1, 0 or 1 for a switching-state method (DITC, FCS-MPTC)");
    }
    return 1;
}

/* Angle checks that need the machine (S and the stroke), theta_on first: a turn-on angle given
 * in degrees by mistake is reported as such, not as a theta_off below it. The messages give
 * both units, since the model description shows angles in deg. */
static int check_angles(FmuInstance *c)
{
    const MachineData *md = c->res.md;
    const double on = c->s.r[V_theta_on], off = c->s.r[V_theta_off], deg = 180.0 / M_PI;
    const double last_off = on + 2.0 * md->stroke; /* at most two phases conduct */
    if (!(on >= 0.0 && on < md->half_pitch)) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2ExitInitializationMode: parameter 'theta_on' = %g rad (%g deg) is outside [0, %g) rad "
                "(0..%g deg: unaligned to aligned)",
                on, on * deg, md->half_pitch, md->half_pitch * deg);
        return 0;
    }
    if (!(off > on && off <= last_off)) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2ExitInitializationMode: parameter 'theta_off' = %g rad (%g deg) is outside (%g, %g] rad "
                "(%g..%g deg: after theta_on, within two strokes of it)",
                off, off * deg, on, last_off, on * deg, last_off * deg);
        return 0;
    }
    return 1;
}

/* ---------------------------------------------------------------- initialization */

static void initial_state_and_outputs(FmuInstance *c)
{
    ModelState *m = &c->s.model;
    m->integrator = c->s.r[V_T_ref_0];
    m->fallback = 0;
    for (int k = 0; k < CTRL_PHASES; k++) {
        m->duty_prev[k] = c->s.r[V_DUTY_0[k]];
        c->s.r[V_DUTY[k]] = m->duty_prev[k];
        c->s.r[V_T_PHASE_REF[k]] = 0.0;
    }
    c->s.r[V_T_ref] = c->s.r[V_T_ref_0];
    c->s.r[V_T_est] = 0.0;
    c->s.r[V_omega_lim] = OMEGA_LIM_UNBOUNDED;
    c->s.i[VI_strategy] = c->s.i[VI_method];
    c->s.i[VI_alloc_index] = -1;
    /* the sensors: nothing sampled yet (the readings are 0 before the first step, like T_est);
     * the generator starts from its seed, the speed estimate at the first step */
    noise_seed(&m->noise, c->s.i[VI_noise_seed]);
    m->encoder_count_prev = 0.0;
    m->omega_est = 0.0;
    m->encoder_started = 0;
    for (int k = 0; k < CTRL_PHASES; k++) c->s.r[V_I_MEAS[k]] = 0.0;
    c->s.r[V_theta_meas] = 0.0;
    c->s.r[V_omega_est] = 0.0;
}

void model_initial_outputs(FmuInstance *c) { initial_state_and_outputs(c); }

fmi2Status model_exit_initialization(FmuInstance *c)
{
    if (!check_parameters(c) || !md_fmu_select(c, c->str[VS_machine_data], CTRL_PHASES) || !check_angles(c))
        return fmi2Error;
    initial_state_and_outputs(c);
    c->s.model.machine_checksum = c->res.md->checksum;
    if (c->s.i[VI_encoder_counts] == 0 && c->s.r[V_speed_filter_tau] > 0.0)
        fmu_log(c, fmi2Warning, LOG_logStatusWarning,
                "fmi2ExitInitializationMode: parameter 'speed_filter_tau' = %g s has no effect with "
                "encoder_counts = 0 (the omega input is used as it is)",
                c->s.r[V_speed_filter_tau]);
    return fmi2OK;
}

/* The sensors' memory of a restored state that can step, as this FMU leaves it after
 * initialization: a generator state of all zeros would never leave zero (the polar method would
 * then loop forever), so such a state was not made by this FMU. */
static int check_sensor_state(FmuInstance *c)
{
    const ModelState *m = &c->s.model;
    const char *why = NULL;
    if (c->s.call_state != ST_STEP_COMPLETE) return 1; /* not seeded before initialization ends */
    if ((m->noise.word[0] | m->noise.word[1] | m->noise.word[2] | m->noise.word[3]) == 0)
        why = "the noise generator's state is all zero";
    else if ((m->noise.has_spare != 0 && m->noise.has_spare != 1) || !isfinite(m->noise.spare))
        why = "the noise generator's pending deviate is invalid";
    else if ((m->encoder_started != 0 && m->encoder_started != 1) || !isfinite(m->omega_est) ||
             !(fabs(m->encoder_count_prev) <= ENCODER_COUNT_LIMIT) ||
             m->encoder_count_prev != floor(m->encoder_count_prev))
        why = "the encoder's count or speed estimate is invalid";
    if (!why) return 1;
    fmu_log(c, fmi2Error, LOG_logStatusError, "the restored FMU state is corrupt: %s", why);
    return 0;
}

fmi2Status model_check_snapshot(FmuInstance *c)
{
    /* Only a state that can step is checked: in initialization mode the parameters are not checked
     * yet (fmi2ExitInitializationMode does), and after termination or an error nothing steps; such a
     * state taken from this instance must be taken back (fuzz_api: a state taken in initialization
     * mode with a parameter not yet refused was itself refused). */
    if (c->s.call_state != ST_STEP_COMPLETE) return fmi2OK;
    if (!check_parameters(c) || !md_fmu_matches(c, c->s.model.machine_checksum) || !check_angles(c) ||
        !check_sensor_state(c))
        return fmi2Error;
    return fmi2OK;
}

/* ---------------------------------------------------------------- sensors */

/* The angle and speed the controller uses this period: the inputs themselves without an encoder;
 * with one, the count edge below theta and the M-method estimate (count difference over the last
 * period / Ts), low-pass filtered. The first step has no previous count: it takes the omega input
 * as the estimate (docs/controller.md "The sensor chain": an operating-point start is not kicked). */
static int sense_motion(FmuInstance *c, double t, double *theta, double *omega)
{
    ModelState *m = &c->s.model;
    const int counts = c->s.i[VI_encoder_counts];
    if (counts == 0) {
        *theta = c->s.r[V_theta];
        *omega = c->s.r[V_omega];
        return 1;
    }
    const double Ts = c->s.r[V_Ts], tau = c->s.r[V_speed_filter_tau], step = encoder_step(counts);
    double count;
    if (!encoder_count(c->s.r[V_theta], step, &count)) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2DoStep: theta = %g rad at t = %.9g s is beyond the encoder's range (2^50 counts of "
                "2 pi/%d rad)",
                c->s.r[V_theta], t, counts);
        return 0;
    }
    if (!m->encoder_started) {
        m->omega_est = c->s.r[V_omega];
        m->encoder_started = 1;
    } else {
        const double omega_m = (count - m->encoder_count_prev) * step / Ts;
        if (tau > 0.0)
            m->omega_est += -expm1(-Ts / tau) * (omega_m - m->omega_est); /* exact for a step held over Ts */
        else
            m->omega_est = omega_m;
    }
    m->encoder_count_prev = count;
    *theta = encoder_angle(count, step);
    *omega = m->omega_est;
    return 1;
}

/* ---------------------------------------------------------------- one control period */

fmi2Status model_do_step(FmuInstance *c, double t, double h)
{
    double outputs_before[N_REAL]; /* put back if the step leaves an output non-finite */
    memcpy(outputs_before, c->s.r, sizeof outputs_before);
    const double Ts = c->s.r[V_Ts];
    /* The master's step may differ from Ts by rounding only (t_(k+1) - t_k of a t0 + k*h clock). */
    if (fabs(h - Ts) > 1e-6 * Ts) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2DoStep: communication step %.9g s at t = %.9g s differs from the control period Ts = "
                "%.9g s: "
                "DPTCController is a sampled controller and needs h = Ts "
                "(canHandleVariableCommunicationStepSize=\"false\")",
                h, t, Ts);
        return fmi2Error;
    }
    ModelState *m = &c->s.model;
    const CtrlParams p = params_of(c);
    const SpeedPi pi = speed_pi_of(c);
    const CurrentSensor sensor = current_sensor_of(c);
    double theta;
    ControlPeriod cp;
    cp.p = &p;
    if (!sense_motion(c, t, &theta, &cp.omega)) return fmi2Error;
    cp.T_ref = c->s.i[VI_control_mode] == 0
                   ? speed_pi_step(&pi, &m->integrator, c->s.r[V_omega_ref], cp.omega)
                   : speed_pi_clamp(&pi, c->s.r[V_T_ref_in]);
    double i[CTRL_PHASES];
    for (int k = 0; k < CTRL_PHASES; k++) {
        i[k] = sensor_current_reading(&sensor, c->s.r[V_I[k]], &m->noise);
        cp.duty_prev[k] = m->duty_prev[k];
    }
    est_phase_states(&p, i, theta, cp.omega, m->duty_prev, cp.ph);
    cp.roles = roles_at(&p, theta, cp.omega);
    cp.omega_lim = speed_limit_of_period(&p, &cp.ph[cp.roles.outgoing], cp.T_ref);

    const int method = c->s.i[VI_method];
    const int was_fallback = m->fallback;
    MethodDecision d;
    if (method == METHOD_DPTC)
        method_dptc(&cp, &m->fallback, &d);
    else
        METHODS[method - 1](&cp, &d);
    if (m->fallback != was_fallback)
        fmu_log(c, fmi2OK, LOG_logEvents, "t = %.9g s: DPTC %s (omega = %.6g rad/s, omega_lim = %.6g rad/s)",
                t, m->fallback ? "falls back to PWM-DITC" : "resumes", cp.omega, cp.omega_lim);

    double T_est = 0.0;
    for (int k = 0; k < CTRL_PHASES; k++) {
        m->duty_prev[k] = d.duty[k];
        c->s.r[V_DUTY[k]] = d.duty[k];
        c->s.r[V_T_PHASE_REF[k]] = d.T_phase_ref[k];
        T_est += cp.ph[k].T;
    }
    c->s.r[V_T_ref] = cp.T_ref;
    c->s.r[V_T_est] = T_est;
    c->s.r[V_omega_lim] = cp.omega_lim;
    c->s.i[VI_strategy] = d.strategy;
    c->s.i[VI_alloc_index] = d.alloc_index;
    for (int k = 0; k < CTRL_PHASES; k++) c->s.r[V_I_MEAS[k]] = i[k];
    c->s.r[V_theta_meas] = theta;
    c->s.r[V_omega_est] = cp.omega;
    /* every output finite, or the step is an error naming the first that is not (the fuzzer: an
     * input current of 1.8e308 A, finite, made T_est infinite with fmi2OK) */
    for (int k = 0; k < N_REAL; k++) {
        if (REAL_VARS[k].causality != CAUS_OUTPUT || isfinite(c->s.r[k])) continue;
        fmu_log(c, fmi2Error, LOG_logStatusError, "fmi2DoStep: output '%s' = %g at t = %.9g s is not finite",
                REAL_VARS[k].name, c->s.r[k], t);
        memcpy(c->s.r, outputs_before, sizeof outputs_before); /* read after the error: finite */
        return fmi2Error;
    }
    return fmi2OK;
}
