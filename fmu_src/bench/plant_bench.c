/* Times SRMPlant's fmi2DoStep through the real FMI interface: the FMU's shared library is
 * loaded with dlopen, run at 400 rpm held speed with carrier PWM and an angle-based duty
 * pattern that keeps two phases conducting, and each 100 us step is timed separately.
 * Value references come from the generated model_vars.h, the single source of truth.
 * usage: plant_bench <SRMPlant.so> <resources file: URI> <steps> [max_substep] */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#include "bench_dl.h"
#include "fmi2Functions.h"
#include "model_vars.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

#define LOAD(name) BENCH_LOAD(lib, name)
#define WARMUP 2000 /* untimed steps first, so the timed ones start from a running drive */
#define CHECK(call)                                \
    do {                                           \
        if ((call) > fmi2Warning) {                \
            fprintf(stderr, "%s failed\n", #call); \
            return 3;                              \
        }                                          \
    } while (0)

/* The law the bench drives the plant with: each phase on at duty 0.45 for 20 deg of its 45 deg
 * period from the unaligned position, then demagnetised. theta [rad]. */
static void commutation_duties(double theta, double duty[3])
{
    const double deg = M_PI / 180.0;
    for (int p = 0; p < 3; p++) {
        double x = fmod(theta - p * 15.0 * deg, 45.0 * deg);
        if (x < 0) x += 45.0 * deg;
        duty[p] = (x >= 0.0 && x < 20.0 * deg) ? 0.45 : -1.0;
    }
}

/* WARMUP untimed steps, then `steps` timed fmi2DoStep calls: their wall times go to cost[], the
 * mean number of conducting phases to *conducting. Returns 0, or the exit code of a failure. */
static int time_steps(fmi2Component c, fmi2SetRealTYPE *SetReal, fmi2DoStepTYPE *DoStep,
                      fmi2GetRealTYPE *GetReal, int steps, double *cost, double *conducting)
{
    const fmi2ValueReference duty_vr[] = {V_duty_1, V_duty_2, V_duty_3};
    const fmi2ValueReference out_vr[] = {V_theta, V_i_1, V_i_2, V_i_3};
    const double h = 1e-4;
    double out[4] = {0}, duty[3];
    for (int k = -WARMUP; k < steps; k++) {
        commutation_duties(out[0], duty);
        CHECK(SetReal(c, duty_vr, 3, duty));
        double t0 = now();
        fmi2Status s = DoStep(c, (k + WARMUP) * h, h, fmi2True);
        double t1 = now();
        if (s > fmi2Warning) {
            fprintf(stderr, "doStep failed\n");
            return 3;
        }
        CHECK(GetReal(c, out_vr, 4, out));
        if (k >= 0) {
            cost[k] = t1 - t0;
            *conducting += (out[1] > 0) + (out[2] > 0) + (out[3] > 0);
        }
    }
    *conducting /= steps;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: %s <SRMPlant.so> <resources URI> <steps> [max_substep]\n", argv[0]);
        return 1;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    LOAD(Instantiate);
    LOAD(SetupExperiment);
    LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode);
    LOAD(SetReal);
    LOAD(GetReal);
    LOAD(SetInteger);
    LOAD(DoStep);
    LOAD(FreeInstance);
    int steps = atoi(argv[3]);
    const fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = Instantiate("bench", fmi2CoSimulation, MODEL_GUID, argv[2], &cb, fmi2False, fmi2False);
    if (!c) return 3;
    CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(EnterInitializationMode(c));
    const fmi2ValueReference int_vr[] = {INTEGER_VR_BASE + VI_speed_mode, INTEGER_VR_BASE + VI_pwm_mode};
    const fmi2Integer int_val[] = {1, 1};
    CHECK(SetInteger(c, int_vr, 2, int_val));
    const double omega = 400.0 * M_PI / 30.0;
    fmi2ValueReference vr = REAL_VR_BASE + V_omega_set;
    CHECK(SetReal(c, &vr, 1, &omega));
    if (argc > 4) {
        double substep = atof(argv[4]);
        vr = REAL_VR_BASE + V_max_substep;
        CHECK(SetReal(c, &vr, 1, &substep));
    }
    CHECK(ExitInitializationMode(c));

    double *cost = malloc(sizeof(double) * (size_t)steps), conducting = 0.0;
    if (!cost) return 4;
    int failed = time_steps(c, SetReal, DoStep, GetReal, steps, cost, &conducting);
    if (failed) return failed;
    qsort(cost, (size_t)steps, sizeof cost[0], compare);
    printf("%.4f %.4f %.4f %.3f\n", cost[steps / 2] * 1e6, cost[steps / 10] * 1e6, cost[steps * 9 / 10] * 1e6,
           conducting);
    FreeInstance(c);
    free(cost);
    return 0;
}
