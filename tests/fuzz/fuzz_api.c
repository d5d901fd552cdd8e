/* libFuzzer target: the FMI 2.0 Co-Simulation API of one FMU, compiled with that FMU's own sources
 * and model_vars.h (build_scripts/fuzz.py: api_SRMPlant, api_DPTCController; -DFUZZ_PLANT for the
 * plant). The input bytes are a program: each operation is one opcode byte and its arguments (see
 * `run_operation`), decoded into FMI calls with values: set inputs and parameters in any state,
 * setup, enter and exit initialization, doStep with any h (bounded: at most H_MAX and TIME_BUDGET
 * simulated seconds per input), get Real/Integer/Boolean, get/set/free FMU state, serialize and
 * deserialize, reset, terminate. After every call the harness checks, and aborts (a finding) if not:
 *   - the status is one the call may return (never fmi2Pending or fmi2Fatal; fmi2Discard only from
 *     the status queries), a call outside the states the standard allows (the harness's own copy of
 *     the FMI 2.0 table, STATE_RULES, with the FMUs' documented leniencies) returns fmi2Error and leaves
 *     the state as it was, and an allowed call leaves the state the standard's transitions give
 *     (an error in a call that touches variables or the clock: the error state; a refused FMU state
 *     or log category: no change). The state is read from the instance (white box: the harness is
 *     compiled with the FMU layer);
 *   - every Real read with fmi2OK is finite;
 *   - the plant: after every fmi2OK doStep, |E_in - E_cu - E_cond - E_sw - E_mech - W_field| <=
 *     ENERGY_TOLERANCE * max(|E_in|, ENERGY_FLOOR);
 *   - a restored state reproduces: get a state, run k steps, set the state, run the same k steps:
 *     the same statuses and every output bit for bit; a serialized and deserialized state is taken
 *     and serializes back to the same bytes.
 * Each input starts from fmi2Reset of one instance made in LLVMFuzzerInitialize (instantiation
 * loads the machine data, 0.3 to 2.3 MB of text: too slow per input). FUZZ_RESOURCES names the
 * FMU's resources folder (a file: URI), FUZZ_MACHINE_DATA (optional) the absolute path of a small
 * machine-data file the sequences may select. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "build_fingerprint.h"
#include "fmi2_cs.h"
#ifdef FUZZ_PLANT
#include "plant_ode.h"
#endif
#define FUZZ_WITH_FMI
#include "fuzz_support.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define H_MAX 2.55e-3         /* the largest h decoded (bounded so one input stays fast) */
#define TIME_BUDGET 10e-3     /* simulated seconds of steps per input, then doStep is skipped */
#define MAX_OPERATIONS 256    /* per input */
#define REPLAY_MAX_STEPS 4    /* k of the restore check */
#define N_STATES 2            /* FMU-state slots of the harness */
#define ENERGY_TOLERANCE 5e-3 /* of max(|E_in|, ENERGY_FLOOR); see docs/robustness.md */
#define ENERGY_FLOOR 1.0      /* J; see docs/robustness.md */

#define ANY (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)

/* The FMI 2.0 Co-Simulation table (FMI 2.0.4 section 4.2.4), written again here and not taken from
 * fmi2_cs.c, so that a mistake there is a finding: the states in which a call is allowed, and
 * whether an fmi2Error of the allowed call puts the instance in the error state. Get* right after
 * instantiation and fmi2Terminate after an error are the FMUs' documented leniencies. */
typedef enum {
    F_SET_DEBUG_LOGGING,
    F_SETUP_EXPERIMENT,
    F_ENTER_INITIALIZATION,
    F_EXIT_INITIALIZATION,
    F_TERMINATE,
    F_RESET,
    F_GET,
    F_SET,
    F_DO_STEP,
    F_CANCEL_STEP,
    F_GET_STATUS,
    F_STATE, /* get/set/free/serialize/deserialize an FMU state */
    N_FUNCTIONS
} Function;

static const struct {
    int allowed;
    int error_is_fault; /* an fmi2Error of the allowed call enters the error state */
} STATE_RULES[N_FUNCTIONS] = {
    [F_SET_DEBUG_LOGGING] = {ANY, 0},
    [F_SETUP_EXPERIMENT] = {ST_INSTANTIATED, 1},
    [F_ENTER_INITIALIZATION] = {ST_INSTANTIATED, 1},
    [F_EXIT_INITIALIZATION] = {ST_INITIALIZATION, 1},
    [F_TERMINATE] = {ST_STEP_COMPLETE | ST_ERROR, 1},
    [F_RESET] = {ANY, 1},
    [F_GET] = {ANY, 1},
    [F_SET] = {ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE, 1},
    [F_DO_STEP] = {ST_STEP_COMPLETE, 1},
    [F_CANCEL_STEP] = {0, 0},
    [F_GET_STATUS] = {ST_STEP_COMPLETE | ST_TERMINATED, 0},
    [F_STATE] = {ANY, 0},
};

typedef struct {
    fmi2FMUstate state;
    int call_state; /* the call-sequence state the FMU state holds */
} Slot;

typedef struct {
    const uint8_t *data;
    size_t size, at;
} Reader;

typedef struct {
    fmi2Component c;
    fmi2CallbackFunctions callbacks;
    const char *small_machine_data; /* FUZZ_MACHINE_DATA, or "" */
    Slot slot[N_STATES];
    int expected;     /* the call-sequence state the harness expects */
    double time_used; /* simulated seconds stepped in this input */
    double r[SLOTS(N_REAL)];
    int i[SLOTS(N_INTEGER)];
    int b[SLOTS(N_BOOLEAN)];
    fmi2ValueReference vr_r[SLOTS(N_REAL)], vr_i[SLOTS(N_INTEGER)], vr_b[SLOTS(N_BOOLEAN)];
} Harness;

static Harness *harness; /* the fuzzer's process-wide fixture, not part of the FMU */

static void violated(const char *what, int detail)
{
    fprintf(stderr, "fuzz_api: %s: invariant violated: %s (%d)\n", MODEL_IDENTIFIER_STRING, what, detail);
    abort();
}

static uint8_t next_byte(Reader *in) { return in->at < in->size ? in->data[in->at++] : 0; }

static double next_double(Reader *in)
{
    uint8_t bytes[8] = {0};
    for (int k = 0; k < 8; k++) bytes[k] = next_byte(in);
    double x;
    memcpy(&x, bytes, sizeof x);
    return x;
}

static double fmu_time(const Harness *h) { return ((const FmuInstance *)h->c)->s.time; }

static int actual_state(const Harness *h) { return ((const FmuInstance *)h->c)->s.call_state; }

/* The status and the state after a call of `function` from the expected state; aborts on a
 * violation and updates the expected state. `ok_state`: the state a successful call leaves. */
static void check_call(Harness *h, Function function, fmi2Status status, int ok_state)
{
    const int before = h->expected;
    if (status == fmi2Pending || status == fmi2Fatal) violated("fmi2Pending or fmi2Fatal returned", status);
    if (status == fmi2Discard && function != F_GET_STATUS)
        violated("fmi2Discard outside a status query", function);
    if (!(STATE_RULES[function].allowed & before)) {
        if (status != fmi2Error) violated("a call outside its states did not return fmi2Error", function);
        if (actual_state(h) != before) violated("a refused call changed the state", function);
        return;
    }
    if (status == fmi2Error) {
        h->expected = STATE_RULES[function].error_is_fault ? ST_ERROR : before;
    } else {
        h->expected = ok_state;
    }
    if (actual_state(h) != h->expected) violated("the state after the call is not the table's", function);
}

static void check_reals_finite(const Harness *h, fmi2Status status)
{
    if (status != fmi2OK) return;
    for (int k = 0; k < N_REAL; k++)
        if (!isfinite(h->r[k])) violated("a Real read with fmi2OK is not finite", k);
}

/* Reads every variable into r, i, b; returns the worst status. */
static fmi2Status read_all(Harness *h)
{
    fmi2Status s = fmi2GetReal(h->c, h->vr_r, N_REAL, h->r);
    check_call(h, F_GET, s, h->expected);
    check_reals_finite(h, s);
    fmi2Status t = fmi2GetInteger(h->c, h->vr_i, N_INTEGER, h->i);
    check_call(h, F_GET, t, h->expected);
    fmi2Status u = fmi2GetBoolean(h->c, h->vr_b, N_BOOLEAN, h->b);
    check_call(h, F_GET, u, h->expected);
    return s > t ? (s > u ? s : u) : (t > u ? t : u);
}

#ifdef FUZZ_PLANT
static void check_energy(Harness *h)
{
    if (fmi2GetReal(h->c, h->vr_r, N_REAL, h->r) != fmi2OK) violated("fmi2GetReal after an OK step", 0);
    const FmuInstance *inst = h->c;
    if (inst->res.md != inst->res.shipped) return; /* FUZZ_MACHINE_DATA's 7 x 7 tables: too coarse */
    /* a free rotor under the brake beyond the plant's speed range is not refused (its event budget
     * ends a chattering brake): the substeps do not follow it there */
    if (inst->s.i[VI_load_mode] == LOAD_BRAKE && !(fabs(inst->s.model.plant.omega) <= PLANT_OMEGA_MAX))
        return;
    /* beyond the flux axis the tables are extrapolated (logged by the plant): no balance there */
    const MdAxis *flux = &inst->res.md->ax_psi;
    for (int k = 0; k < PLANT_PHASES; k++)
        if (!(fabs(inst->s.model.plant.psi[k]) <= flux->v[flux->n - 1])) return;
    const double *r = h->r;
    const double residual = r[V_E_in] - r[V_E_cu] - r[V_E_cond] - r[V_E_sw] - r[V_E_mech] - r[V_W_field];
    const double scale = fabs(r[V_E_in]) > ENERGY_FLOOR ? fabs(r[V_E_in]) : ENERGY_FLOOR;
    if (!(fabs(residual) <= ENERGY_TOLERANCE * scale)) {
        fprintf(stderr,
                "fuzz_api: energy residual %.6g J of E_in %.6g J (E_cu %g, E_cond %g, E_sw %g, E_mech %g, "
                "W_field %g)\n",
                residual, r[V_E_in], r[V_E_cu], r[V_E_cond], r[V_E_sw], r[V_E_mech], r[V_W_field]);
        violated("energy balance", 0);
    }
}
#endif

/* h of a doStep: common steps, the faults (0, negative, NaN, infinite, below the resolution) and
 * any value up to H_MAX. */
static double decode_h(Reader *in)
{
    static const double table[] = {1e-4,
                                   1e-4,
                                   1e-4,
                                   0.0,
                                   -1e-4,
                                   NAN,
                                   INFINITY,
                                   1e-300,
                                   1e-12,
                                   5e-5,
                                   2.5e-4,
                                   1e-3,
                                   1e-4 * (1 + 1e-9),
                                   3.3e-5,
                                   2.55e-3,
                                   -0.0};
    const uint8_t mode = next_byte(in);
    if (mode < 0xF0) return table[mode % (sizeof table / sizeof table[0])];
    const double x = next_double(in); /* any double, folded into |h| <= H_MAX (sign and NaN kept) */
    return isfinite(x) && fabs(x) > H_MAX ? fmod(x, H_MAX) : x;
}

/* A Real value for variable `slot`: its start value, scaled, a special value, or raw bytes. */
static double decode_real(Reader *in, int slot)
{
    static const double factor[] = {0.0,  0.5,  2.0,  -1.0, 10.0, 0.1,   1e-3,  1e3,
                                    1.01, 0.99, -0.5, 4.0,  0.25, 100.0, -10.0, 1e-6};
    static const double special[] = {0.0,    1.0,  -1.0, NAN,     INFINITY, -INFINITY, 1e300, -1e300,
                                     5e-324, 1e-9, 0.5,  DBL_MAX, -0.0,     1e-6,      1e6,   0.05};
    const double start = slot < N_REAL ? REAL_VARS[slot].real_start : 1.0;
    const uint8_t mode = next_byte(in), arg = next_byte(in);
    switch (mode % 8) {
    case 0: return start;
    case 1: return start * factor[arg % 16];
    case 2: return special[arg % 16];
    case 3: return next_double(in);
    case 4: return (int8_t)arg / 32.0;                                            /* a duty, a current */
    case 5: return (int8_t)arg * 2.0;                                             /* a speed, a torque */
    default: return start + (start != 0.0 ? start : 1.0) * ((int8_t)arg / 256.0); /* near the start */
    }
}

static int decode_int(Reader *in, int start)
{
    static const int special[] = {0,  1,  -1,  2, 3, 4, 5, 10, 100, 10000, 10001, 2147483647, -2147483647 - 1,
                                  12, 16, 1024};
    const uint8_t mode = next_byte(in), arg = next_byte(in);
    switch (mode % 4) {
    case 0: return start;
    case 1: return start + (int8_t)arg % 8;
    case 2: return special[arg % 16];
    default: return (int8_t)arg;
    }
}

/* A value reference of the given type: a variable of it (any causality), or one that is not. */
static fmi2ValueReference decode_vr(Reader *in, unsigned base, int n, int *slot)
{
    const uint8_t k = next_byte(in);
    *slot = n > 0 ? k % (n + 1) : 0;
    if (n > 0 && *slot < n) return base + (fmi2ValueReference)*slot;
    *slot = n;
    /* past the type's last one, far off, or another type's first (value references are per type) */
    const fmi2ValueReference wrong[] = {base + (fmi2ValueReference)n, 9999u, 4000000000u,
                                        (base + 1000u) % 4000u};
    return wrong[k % 4];
}

/* The work of a step, bounded: a carrier period or substep the FMU allows, but below what keeps an
 * input fast, is raised to that (the FMU's own bounds, 1e-6 s and 1e-9 s, are still tried with
 * values below them, which it refuses). */
static double bounded(int slot, double x)
{
#ifdef FUZZ_PLANT
    if (slot == V_T_pwm && x >= 1e-6 && x < 1e-5) return 1e-5;
    if (slot == V_max_substep && x >= 1e-9 && x < 1e-6) return 1e-6;
    if (slot == V_f_sense && x > 1e6 && x <= 1e8) return 1e6;
#endif
    (void)slot;
    return x;
}

static void do_step(Harness *h, double t, double step)
{
    const int before = h->expected;
    const fmi2Status s = fmi2DoStep(h->c, t, step, fmi2False);
    check_call(h, F_DO_STEP, s, ST_STEP_COMPLETE);
    if (!(before & ST_STEP_COMPLETE)) return;
    if (!isfinite(step) || !(step > 0.0)) {
        if (s != fmi2Error) violated("doStep with h <= 0, NaN or infinite did not fail", 0);
        return;
    }
    if (s == fmi2OK) {
        if (fmu_time(h) != t + step) violated("an OK doStep did not end at t + h", 0);
        h->time_used += step;
#ifdef FUZZ_PLANT
        check_energy(h);
#endif
    }
}

/* Restore check: get a state, run k steps, set the state, run the same k steps: the same
 * statuses and outputs, bit for bit. */
static void replay_check(Harness *h, Reader *in)
{
    const int k_steps = 1 + next_byte(in) % REPLAY_MAX_STEPS;
    double steps[REPLAY_MAX_STEPS];
    for (int k = 0; k < k_steps; k++) steps[k] = decode_h(in);
    fmi2FMUstate state = NULL;
    fmi2Status s = fmi2GetFMUstate(h->c, &state);
    check_call(h, F_STATE, s, h->expected);
    if (s != fmi2OK) return;
    const int start_state = h->expected;
    const double start_time = fmu_time(h);
    const double used = h->time_used;
    fmi2Status first[REPLAY_MAX_STEPS];
    double r[REPLAY_MAX_STEPS][SLOTS(N_REAL)];
    int i[REPLAY_MAX_STEPS][SLOTS(N_INTEGER)];
    for (int pass = 0; pass < 2; pass++) {
        for (int k = 0; k < k_steps; k++) {
            if (h->time_used > TIME_BUDGET) break;
            fmi2Status st = fmi2DoStep(h->c, fmu_time(h), steps[k], fmi2False);
            check_call(h, F_DO_STEP, st, ST_STEP_COMPLETE);
            if (st == fmi2OK && isfinite(steps[k]) && steps[k] > 0.0) h->time_used += steps[k];
            read_all(h);
            if (pass == 0) {
                first[k] = st;
                memcpy(r[k], h->r, sizeof h->r);
                memcpy(i[k], h->i, sizeof h->i);
            } else if (st != first[k] || memcmp(r[k], h->r, sizeof h->r) != 0 ||
                       memcmp(i[k], h->i, sizeof h->i) != 0) {
                violated("a restored state does not reproduce its steps bit for bit", k);
            }
        }
        if (pass == 0) {
            s = fmi2SetFMUstate(h->c, state);
            check_call(h, F_STATE, s, start_state);
            if (s != fmi2OK) violated("a state just taken is refused", 0);
            if (fmu_time(h) != start_time) violated("a restored state has another time", 0);
            h->time_used = used;
        }
    }
    fmi2FreeFMUstate(h->c, &state);
}

/* Serialize slot `k`'s state, optionally flip one byte, deserialize it into a new state, check it
 * serializes back to the same bytes, and keep it in the other slot. */
static void serialize_check(Harness *h, Reader *in)
{
    const int from = next_byte(in) % N_STATES, flip = next_byte(in), where = next_byte(in);
    Slot *src = &h->slot[from], *dst = &h->slot[1 - from];
    if (!src->state) return;
    size_t n = 0;
    fmi2Status s = fmi2SerializedFMUstateSize(h->c, src->state, &n);
    check_call(h, F_STATE, s, h->expected);
    if (s != fmi2OK) violated("fmi2SerializedFMUstateSize refused a state of this FMU", 0);
    fmi2Byte *bytes = malloc(n), *again = malloc(n);
    if (!bytes || !again) abort();
    s = fmi2SerializeFMUstate(h->c, src->state, bytes, n);
    check_call(h, F_STATE, s, h->expected);
    if (s != fmi2OK) violated("fmi2SerializeFMUstate refused a state of this FMU", 0);
    /* a flipped byte in the header (magic, version, lengths, GUID) or the fingerprint must be refused */
    const size_t header = n - sizeof(FmuSnapshot) - (sizeof BUILD_FINGERPRINT - 1);
    const int corrupt = flip >= 0xE0;
    const size_t at = (where % 2) ? where % header : n - 1 - where % (sizeof BUILD_FINGERPRINT - 1);
    if (corrupt) bytes[at] ^= (fmi2Byte)(1 + flip % 255);
    fmi2FMUstate state = NULL;
    s = fmi2DeSerializeFMUstate(h->c, bytes, n, &state);
    check_call(h, F_STATE, s, h->expected);
    if (corrupt) {
        if (s == fmi2OK) violated("a state with a corrupt header or fingerprint was taken", (int)at);
    } else {
        if (s != fmi2OK) violated("a state this FMU serialized was refused", 0);
        if (fmi2SerializeFMUstate(h->c, state, again, n) != fmi2OK || memcmp(bytes, again, n) != 0)
            violated("a deserialized state does not serialize back to the same bytes", 0);
        fmi2FreeFMUstate(h->c, &dst->state);
        dst->state = state;
        dst->call_state = src->call_state;
        state = NULL;
    }
    if (state) fmi2FreeFMUstate(h->c, &state);
    free(bytes);
    free(again);
}

static void set_real(Harness *h, Reader *in)
{
    int slot;
    const fmi2ValueReference vr = decode_vr(in, REAL_VR_BASE, N_REAL, &slot);
    const double value = bounded(slot, decode_real(in, slot));
    const int before = h->expected;
    const fmi2Status s = fmi2SetReal(h->c, &vr, 1, &value);
    check_call(h, F_SET, s, before);
    if (!(STATE_RULES[F_SET].allowed & before)) return;
    const int settable =
        slot < N_REAL && (REAL_VARS[slot].causality == CAUS_INPUT ||
                          (REAL_VARS[slot].causality == CAUS_PARAMETER &&
                           (before != ST_STEP_COMPLETE || REAL_VARS[slot].variability == VAR_TUNABLE)));
    if ((!settable || !isfinite(value)) && s != fmi2Error)
        violated("fmi2SetReal of a variable that cannot be set now, or of a non-finite value, did not fail",
                 slot);
}

static void set_int(Harness *h, Reader *in, int boolean)
{
    int slot;
    const int n = boolean ? N_BOOLEAN : N_INTEGER;
    const fmi2ValueReference vr = decode_vr(in, boolean ? BOOLEAN_VR_BASE : INTEGER_VR_BASE, n, &slot);
    const VarInfo *v = slot < n ? (boolean ? &BOOLEAN_VARS[slot] : &INTEGER_VARS[slot]) : NULL;
    const int value = decode_int(in, v ? v->int_start : 0);
    const int before = h->expected;
    const fmi2Status s =
        boolean ? fmi2SetBoolean(h->c, &vr, 1, &value) : fmi2SetInteger(h->c, &vr, 1, &value);
    check_call(h, F_SET, s, before);
    if (!(STATE_RULES[F_SET].allowed & before)) return;
    const int settable =
        v && (v->causality == CAUS_INPUT || (v->causality == CAUS_PARAMETER &&
                                             (before != ST_STEP_COMPLETE || v->variability == VAR_TUNABLE)));
    if (!settable && s != fmi2Error)
        violated("setting an Integer or Boolean that cannot be set now did not fail", slot);
}

static void set_string(Harness *h, Reader *in)
{
    /* the shipped tables (""), a small file (FUZZ_MACHINE_DATA: the loader and the lookups on
     * other tables), a name that is not a path and a missing file (refused at exitInitialization),
     * none */
    const char *const values[] = {"", h->small_machine_data, "machine_data.txt",
                                  "/nonexistent/machine_data.txt", NULL};
    int slot;
    const fmi2ValueReference vr = decode_vr(in, STRING_VR_BASE, N_STRING, &slot);
    const fmi2String value = values[next_byte(in) % 5];
    const fmi2Status s = fmi2SetString(h->c, &vr, 1, &value);
    check_call(h, F_SET, s, h->expected);
}

static void state_operation(Harness *h, Reader *in, int which)
{
    Slot *slot = &h->slot[next_byte(in) % N_STATES];
    fmi2Status s;
    switch (which) {
    case 0: /* get (into the slot's state, reusing it, or a new one) */
        s = fmi2GetFMUstate(h->c, &slot->state);
        check_call(h, F_STATE, s, h->expected);
        if (s != fmi2OK) violated("fmi2GetFMUstate failed", 0);
        slot->call_state = h->expected;
        break;
    case 1: /* set */
        if (!slot->state) break;
        s = fmi2SetFMUstate(h->c, slot->state);
        check_call(h, F_STATE, s, slot->call_state);
        break;
    default: /* free */
        s = fmi2FreeFMUstate(h->c, &slot->state);
        check_call(h, F_STATE, s, h->expected);
        if (slot->state) violated("fmi2FreeFMUstate left the pointer", 0);
        break;
    }
}

static void status_queries(Harness *h, Reader *in)
{
    const fmi2StatusKind kind = (fmi2StatusKind)(next_byte(in) % 4);
    fmi2Status st;
    fmi2Real r;
    fmi2Boolean b;
    fmi2Integer i;
    fmi2String str;
    check_call(h, F_GET_STATUS, fmi2GetStatus(h->c, kind, &st), h->expected);
    check_call(h, F_GET_STATUS, fmi2GetRealStatus(h->c, kind, &r), h->expected);
    check_call(h, F_GET_STATUS, fmi2GetIntegerStatus(h->c, kind, &i), h->expected);
    check_call(h, F_GET_STATUS, fmi2GetBooleanStatus(h->c, kind, &b), h->expected);
    check_call(h, F_GET_STATUS, fmi2GetStringStatus(h->c, kind, &str), h->expected);
    check_call(h, F_CANCEL_STEP, fmi2CancelStep(h->c), h->expected);
}

/* One operation; returns 0 at the end of the input. */
static int run_operation(Harness *h, Reader *in)
{
    if (in->at >= in->size) return 0;
    const uint8_t op = next_byte(in);
    fmi2Status s;
    switch (op % 24) {
    case 0:
    case 1:
    case 2: set_real(h, in); break;
    case 3: set_int(h, in, 0); break;
    case 4: set_int(h, in, 1); break;
    case 5: set_string(h, in); break;
    case 6: {
        static const double starts[] = {0.0, 0.0, 1e-3, -1.0, 100.0, NAN, 1e15, INFINITY};
        const uint8_t a = next_byte(in);
        const double start = starts[a % 8];
        const double stop = (a & 0x40) ? start - 1.0 : start + 1.0;
        s = fmi2SetupExperiment(h->c, fmi2False, 0.0, start, (a & 0x80) ? fmi2True : fmi2False, stop);
        check_call(h, F_SETUP_EXPERIMENT, s, ST_INSTANTIATED);
        break;
    }
    case 7:
        check_call(h, F_ENTER_INITIALIZATION, fmi2EnterInitializationMode(h->c), ST_INITIALIZATION);
        break;
    case 8: check_call(h, F_EXIT_INITIALIZATION, fmi2ExitInitializationMode(h->c), ST_STEP_COMPLETE); break;
    case 9:
    case 10:
    case 11:
    case 12: { /* doStep from the FMU's time, or a time off it */
        const uint8_t a = next_byte(in);
        const double step = decode_h(in);
        if (h->time_used > TIME_BUDGET) break;
        double t = fmu_time(h);
        if (a >= 0xF8) t += (a & 1) ? 1e-4 : -1e-9;
        do_step(h, t, step);
        break;
    }
    case 13: read_all(h); break;
    case 14: state_operation(h, in, 0); break;
    case 15: state_operation(h, in, 1); break;
    case 16: state_operation(h, in, 2); break;
    case 17: serialize_check(h, in); break;
    case 18: replay_check(h, in); break;
    case 19: check_call(h, F_RESET, fmi2Reset(h->c), ST_INSTANTIATED); break;
    case 20:
        s = fmi2Terminate(h->c);
        check_call(h, F_TERMINATE, s, h->expected == ST_ERROR ? ST_ERROR : ST_TERMINATED);
        break;
    case 21: status_queries(h, in); break;
    case 22: { /* NULL arrays: nvr 0 is legal, nvr > 0 a fault */
        const size_t n = next_byte(in) % 2;
        s = fmi2SetReal(h->c, NULL, n, NULL);
        check_call(h, F_SET, s, h->expected);
        if ((STATE_RULES[F_SET].allowed & h->expected) && n == 0 && s != fmi2OK) violated("nvr 0 refused", 0);
        break;
    }
    default: { /* debug logging with a known or an unknown category */
        const fmi2String categories[] = {(next_byte(in) & 1) ? "logStatusError" : "noSuchCategory"};
        s = fmi2SetDebugLogging(h->c, fmi2True, 1, categories);
        check_call(h, F_SET_DEBUG_LOGGING, s, h->expected);
        break;
    }
    }
    return 1;
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    const char *resources = getenv("FUZZ_RESOURCES");
    if (!resources) {
        fprintf(stderr, "fuzz_api: set FUZZ_RESOURCES to the file: URI of the FMU's resources folder\n");
        exit(2);
    }
    static Harness h;
    h.callbacks.logger = quiet;
    h.small_machine_data = getenv("FUZZ_MACHINE_DATA") ? getenv("FUZZ_MACHINE_DATA") : "";
    h.c =
        fmi2Instantiate("fuzz", fmi2CoSimulation, MODEL_GUID, resources, &h.callbacks, fmi2False, fmi2False);
    if (!h.c) {
        fprintf(stderr, "fuzz_api: %s does not instantiate\n", MODEL_IDENTIFIER_STRING);
        exit(2);
    }
    for (int k = 0; k < N_REAL; k++) h.vr_r[k] = REAL_VR_BASE + (fmi2ValueReference)k;
    for (int k = 0; k < N_INTEGER; k++) h.vr_i[k] = INTEGER_VR_BASE + (fmi2ValueReference)k;
    for (int k = 0; k < N_BOOLEAN; k++) h.vr_b[k] = BOOLEAN_VR_BASE + (fmi2ValueReference)k;
    harness = &h;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    Harness *h = harness;
    Reader in = {data, size, 0};
    /* every input starts from the state instantiation leaves, also the machine data it selects */
    static const char *const shipped[] = {""};
    const fmi2ValueReference md = STRING_VR_BASE;
    if (fmi2Reset(h->c) != fmi2OK || fmi2SetString(h->c, &md, 1, shipped) != fmi2OK ||
        fmi2SetDebugLogging(h->c, fmi2False, 0, NULL) != fmi2OK)
        violated("fmi2Reset did not bring the instance back", 0);
    h->expected = ST_INSTANTIATED;
    h->time_used = 0.0;
    for (int n = 0; n < MAX_OPERATIONS && run_operation(h, &in); n++) {
    }
    for (int k = 0; k < N_STATES; k++) {
        fmi2FreeFMUstate(h->c, &h->slot[k].state);
        h->slot[k].call_state = 0;
    }
    return 0;
}
