/* Times SRMPlant's fmi2DoStep through the real FMI interface: the FMU's shared library is
 * loaded with the host layer's loader (fmu_src/host/fmi2_host.h), run at 400 rpm held speed with
 * carrier PWM and an angle-based duty pattern that keeps two phases conducting, and each 100 us
 * step is timed separately. Value references come from the generated model_vars.h, the single
 * source of truth. Compiled by benchmarks.drivers; run by `make bench` and tests/test_memory.py.
 * usage: plant_bench <SRMPlant.so> <resources file: URI> <steps> [max_substep|-] [r<vr>=<value> ...]
 * (the settings after the substep: e.g. a drive preset's converter parameters, benchmarks/run.py) */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#include "fmi2_host.h"
#include "model_vars.h"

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
static int time_steps(const HostFmi2 *fmi, fmi2Component c, int steps, double *cost, double *conducting)
{
    const fmi2ValueReference duty_vr[] = {V_duty_1, V_duty_2, V_duty_3};
    const fmi2ValueReference out_vr[] = {V_theta, V_i_1, V_i_2, V_i_3};
    const double h = 1e-4;
    double out[4] = {0}, duty[3];
    for (int k = -WARMUP; k < steps; k++) {
        commutation_duties(out[0], duty);
        CHECK(fmi->SetReal(c, duty_vr, 3, duty));
        double t0 = now();
        fmi2Status s = fmi->DoStep(c, (k + WARMUP) * h, h, fmi2True);
        double t1 = now();
        if (s > fmi2Warning) {
            fprintf(stderr, "doStep failed\n");
            return 3;
        }
        CHECK(fmi->GetReal(c, out_vr, 4, out));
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
        fprintf(stderr,
                "usage: %s <SRMPlant.so> <resources URI> <steps> [max_substep|-] [r<vr>=<value> ...]\n",
                argv[0]);
        return 1;
    }
    static HostFmi2 fmi;
    if (host_load(&fmi, argv[1])) return 2;
    int steps = atoi(argv[3]);
    fmi2Component c = host_instantiate(&fmi, "bench", MODEL_GUID, argv[2]);
    if (!c) return 3;
    /* held speed (speed_mode 1) at 400 rpm, carrier PWM (pwm_mode 1), and the substep if given */
    static HostItems items = {.setting = {{'i', INTEGER_VR_BASE + VI_speed_mode, 1.0, NULL},
                                          {'i', INTEGER_VR_BASE + VI_pwm_mode, 1.0, NULL},
                                          {'r', REAL_VR_BASE + V_omega_set, 400.0 * M_PI / 30.0, NULL}},
                              .n_setting = 3};
    if (argc > 4 && argv[4][0] != '-')
        items.setting[items.n_setting++] =
            (HostSetting){'r', REAL_VR_BASE + V_max_substep, atof(argv[4]), NULL};
    if (argc > 5 && host_read_items(argc - 5, argv + 5, "r", &items)) return 1;
    CHECK(host_initialize(&fmi, c, 0.0, fmi2False, 0.0, &items));

    double *cost = malloc(sizeof(double) * (size_t)steps), conducting = 0.0;
    if (!cost) return 4;
    int failed = time_steps(&fmi, c, steps, cost, &conducting);
    if (failed) return failed;
    qsort(cost, (size_t)steps, sizeof cost[0], compare);
    printf("%.4f %.4f %.4f %.3f\n", cost[steps / 2] * 1e6, cost[steps / 10] * 1e6, cost[steps * 9 / 10] * 1e6,
           conducting);
    fmi.FreeInstance(c);
    free(cost);
    host_unload(&fmi);
    return 0;
}
