/* The native stepping kernel of the Python master (docs/master.md, "The stepping kernel"): runs
 * steps k0 .. k1-1 of a fixed-step Jacobi or Gauss-Seidel co-simulation over FMUs that the master
 * has loaded and instantiated, writing their outputs into its recording rows. The same FMI calls
 * in the same order on the same addresses as the Python loop (srm_cosim/cosim/algorithm.py), so
 * the two give bit-identical results; it returns at the first status above fmi2Warning with the
 * step, the call and the FMU, and the master reports the failure as its own loop does.
 *
 * The layouts below are mirrored by ctypes structures in srm_cosim/cosim/kernel.py; SRM_KERNEL_ABI
 * is checked at load. The fmi2 entry points have the types of the standard's fmi2FunctionTypes.h
 * (fmi2Status an int enum, fmi2ValueReference an unsigned int, fmi2Integer an int). An FMI 3.0
 * Co-Simulation member (`fmi3` set) is called through fmi3SetFloat64 / fmi3GetFloat64 /
 * fmi3GetInt32 / fmi3DoStep instead, with the types of fmi3FunctionTypes.h spelled out below
 * (fmi3Status an int enum, fmi3ValueReference a uint32, fmi3Boolean a C99 bool): the master
 * gives the kernel only FMI 3.0 members whose stepped variables are Float64 and Int32 scalars,
 * whose value references are the FMU's own. No global state: everything a call needs is in its
 * arguments. */
#ifndef SRM_KERNEL_H
#define SRM_KERNEL_H

#include <stdbool.h>
#include <stddef.h>

#include "fmi2FunctionTypes.h"

#define SRM_KERNEL_ABI 2

/* The FMI 3.0 functions the kernel calls (fmi3FunctionTypes.h) */
typedef int SrmFmi3SetFloat64(void *instance, const unsigned int *vrs, size_t nvr, const double *values,
                              size_t nvalues);
typedef int SrmFmi3GetFloat64(void *instance, const unsigned int *vrs, size_t nvr, double *values,
                              size_t nvalues);
typedef int SrmFmi3GetInt32(void *instance, const unsigned int *vrs, size_t nvr, int *values, size_t nvalues);
typedef int SrmFmi3DoStep(void *instance, double t, double h, bool no_set_state_prior,
                          bool *event_handling_needed, bool *terminate_simulation, bool *early_return,
                          double *last_successful_time);

/* The inputs of one FMU fed by one source FMU: a contiguous block of a row. */
typedef struct {
    size_t source; /* index of the source FMU in the stepping order */
    size_t column; /* first column of the block */
    const fmi2ValueReference *vrs;
    size_t count;
} SrmFeed;

/* One FMU in stepping order. */
typedef struct {
    fmi2Component component;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2DoStepTYPE *do_step;
    const fmi2ValueReference *output_vrs; /* the Real outputs it writes per step, from `column` on */
    size_t output_count;
    size_t column;
    const fmi2ValueReference *int_vrs; /* the Integer outputs it writes per step, from `int_column` on */
    size_t int_count;
    size_t int_column;
    const SrmFeed *feeds;
    size_t feed_count;
    /* unit conversion: row[conv_column + j] = factor[j] * row[conv_source + j] (+ offset[j] when
     * has_offset), right after its fmi2GetReal; conv_count 0 for none */
    size_t conv_count;
    size_t conv_source;
    size_t conv_column;
    const double *factor;
    const double *offset;
    int has_offset;
    /* an FMI 3.0 Co-Simulation member: these instead of the fmi2 entry points above */
    int fmi3;
    SrmFmi3SetFloat64 *set_float64;
    SrmFmi3GetFloat64 *get_float64;
    SrmFmi3GetInt32 *get_int32;
    SrmFmi3DoStep *do_step3;
} SrmMember;

/* The system and its recording matrices (row-major, C-contiguous). */
typedef struct {
    const SrmMember *members;
    size_t member_count;
    int gauss_seidel; /* 0: Jacobi, 1: Gauss-Seidel */
    double t0, h;     /* the communication points are t0 + k*h */
    long steps;       /* the run's number of steps (the stop time is point `steps`) */
    long decimation;  /* record every n-th point */
    long rows; /* recorded rows; the Real matrix has rows + 2 (two scratch rows), the Integer one rows + 1 */
    double *real;
    size_t real_width; /* doubles per Real row */
    fmi2Integer *integer;
    size_t int_width; /* ints per Integer row */
} SrmSystem;

/* Which call failed. */
enum { SRM_CALL_SET_REAL = 0, SRM_CALL_DO_STEP = 1, SRM_CALL_GET_REAL = 2, SRM_CALL_GET_INTEGER = 3 };

typedef struct {
    long completed; /* the last communication point whose outputs are recorded */
    int status;     /* 0 when every step ran, else the failing call's status (> fmi2Warning) */
    int call;       /* SRM_CALL_* of the failing call */
    long member;    /* the FMU of the failing call, in stepping order */
    long step;      /* k of the failing step: it went from t0 + k*h */
    /* an FMI 3.0 fmi3DoStep that returned OK with a flag the master does not honour (it runs
     * without Event Mode or early return): fails as fmi2Error with these bits set, 1
     * eventHandlingNeeded, 2 terminateSimulation, 4 earlyReturn, and its lastSuccessfulTime */
    int flags;
    double last_time;
} SrmOutcome;

#if defined(_WIN32)
#define SRM_KERNEL_EXPORT __declspec(dllexport)
#else
#define SRM_KERNEL_EXPORT __attribute__((visibility("default")))
#endif

SRM_KERNEL_EXPORT int srm_kernel_abi(void);

/* Steps k0 .. k1-1. Returns outcome->status. */
SRM_KERNEL_EXPORT int srm_kernel_advance(const SrmSystem *system, long k0, long k1, SrmOutcome *outcome);

#endif
