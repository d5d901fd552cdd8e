/* The native stepping kernel (see srm_kernel.h): the Python master's Jacobi and Gauss-Seidel
 * loops (srm_cosim/cosim/algorithm.py) and its observer's row choice (srm_cosim/cosim/observer.py)
 * in C. Built with the FMUs' flags, -ffp-contract=off among them: the unit conversion is a
 * product rounded to double and then a sum, as numpy computes factor * x + offset. */
#include "srm_kernel.h"

int srm_kernel_abi(void) { return SRM_KERNEL_ABI; }

/* The Real and Integer rows of point k, as Observer._row chooses them: every decimation-th point
 * its own row, the stop time the last row, any other point one of two scratch rows (alternating,
 * so the rows of t_k and t_k+1 never coincide; Integer outputs are never inputs and need one). */
static void rows_of(const SrmSystem *s, long k, double **real, fmi2Integer **integer)
{
    long r, i;
    if (k % s->decimation == 0) {
        r = i = k / s->decimation;
    } else if (k == s->steps) {
        r = i = s->rows - 1;
    } else {
        r = s->rows + k % 2;
        i = s->rows;
    }
    *real = s->real + (size_t)r * s->real_width;
    *integer = s->integer + (size_t)i * s->int_width;
}

static int fail(SrmOutcome *out, long k, int status, int call, size_t member)
{
    out->completed = k;
    out->status = status;
    out->call = call;
    out->member = (long)member;
    out->step = k;
    return status;
}

/* The member's calls, FMI 2.0 or FMI 3.0 (srm_kernel.h). */
static inline int set_reals(const SrmMember *f, const fmi2ValueReference *vrs, size_t n, const double *values)
{
    if (f->fmi3) return f->set_float64(f->component, vrs, n, values, n);
    return (int)f->set_real(f->component, vrs, n, values);
}

static inline int get_reals(const SrmMember *f, const fmi2ValueReference *vrs, size_t n, double *values)
{
    if (f->fmi3) return f->get_float64(f->component, vrs, n, values, n);
    return (int)f->get_real(f->component, vrs, n, values);
}

static inline int do_step(const SrmMember *f, double t, double h, SrmOutcome *out)
{
    if (!f->fmi3) return (int)f->do_step(f->component, t, h, fmi2True);
    bool event = false, terminate = false, early = false;
    double last = t;
    int status = f->do_step3(f->component, t, h, true, &event, &terminate, &early, &last);
    if (status > fmi2Warning || !(event || terminate || early)) return status;
    out->flags = (event ? 1 : 0) | (terminate ? 2 : 0) | (early ? 4 : 0);
    out->last_time = last;
    return fmi2Error;
}

/* fmi2GetReal of member m into row, then its unit conversion within the same row. */
static int get_outputs(const SrmMember *m, double *row)
{
    int status = get_reals(m, m->output_vrs, m->output_count, row + m->column);
    if (status > fmi2Warning || m->conv_count == 0) return status;
    const double *x = row + m->conv_source;
    double *y = row + m->conv_column;
    for (size_t j = 0; j < m->conv_count; j++) {
        double v = m->factor[j] * x[j];
        if (m->has_offset) v = v + m->offset[j];
        y[j] = v;
    }
    return status;
}

static int get_integers(const SrmSystem *s, fmi2Integer *row, long k, SrmOutcome *out)
{
    for (size_t m = 0; m < s->member_count; m++) {
        const SrmMember *f = &s->members[m];
        if (f->int_count == 0) continue;
        int status =
            f->fmi3 ? f->get_int32(f->component, f->int_vrs, f->int_count, row + f->int_column, f->int_count)
                    : (int)f->get_integer(f->component, f->int_vrs, f->int_count, row + f->int_column);
        if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_GET_INTEGER, m);
    }
    return 0;
}

/* fmi2SetReal of the feeds of member m: a feed from an FMU before m in stepping order reads the
 * row `advanced`, every other one the row `now` (Jacobi passes the row of t_k as both;
 * Gauss-Seidel passes as `advanced` the row of t_k+1, which those FMUs have written already). */
static inline int set_inputs(const SrmMember *f, size_t m, const double *now, const double *advanced)
{
    for (size_t j = 0; j < f->feed_count; j++) {
        const SrmFeed *feed = &f->feeds[j];
        const double *row = feed->source < m ? advanced : now;
        int status = set_reals(f, feed->vrs, feed->count, row + feed->column);
        if (status > fmi2Warning) return status;
    }
    return fmi2OK;
}

/* Step k: from t_k (the row `now`) to t_k+1 (the rows `next` and `inext`). */
typedef struct {
    double t;
    double *now, *next;
    fmi2Integer *inext;
} Step;

static inline Step step_of(const SrmSystem *s, long k)
{
    Step step;
    fmi2Integer *inow;
    step.t = s->t0 + (double)k * s->h;
    rows_of(s, k, &step.now, &inow);
    rows_of(s, k + 1, &step.next, &step.inext);
    return step;
}

static int jacobi(const SrmSystem *s, long k0, long k1, SrmOutcome *out)
{
    for (long k = k0; k < k1; k++) {
        const Step p = step_of(s, k);
        for (size_t m = 0; m < s->member_count; m++) {
            int status = set_inputs(&s->members[m], m, p.now, p.now);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_SET_REAL, m);
        }
        for (size_t m = 0; m < s->member_count; m++) {
            const SrmMember *f = &s->members[m];
            int status = do_step(f, p.t, s->h, out);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_DO_STEP, m);
        }
        for (size_t m = 0; m < s->member_count; m++) {
            int status = get_outputs(&s->members[m], p.next);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_GET_REAL, m);
        }
        if (get_integers(s, p.inext, k, out)) return out->status;
    }
    return 0;
}

static int gauss_seidel(const SrmSystem *s, long k0, long k1, SrmOutcome *out)
{
    for (long k = k0; k < k1; k++) {
        const Step p = step_of(s, k);
        for (size_t m = 0; m < s->member_count; m++) {
            const SrmMember *f = &s->members[m];
            int status = set_inputs(f, m, p.now, p.next);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_SET_REAL, m);
            status = do_step(f, p.t, s->h, out);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_DO_STEP, m);
            status = get_outputs(f, p.next);
            if (status > fmi2Warning) return fail(out, k, status, SRM_CALL_GET_REAL, m);
        }
        if (get_integers(s, p.inext, k, out)) return out->status;
    }
    return 0;
}

int srm_kernel_advance(const SrmSystem *system, long k0, long k1, SrmOutcome *outcome)
{
    outcome->status = 0;
    outcome->call = 0;
    outcome->member = -1;
    outcome->step = -1;
    outcome->flags = 0;
    outcome->last_time = 0.0;
    int status =
        system->gauss_seidel ? gauss_seidel(system, k0, k1, outcome) : jacobi(system, k0, k1, outcome);
    if (status == 0) outcome->completed = k1;
    return status;
}
