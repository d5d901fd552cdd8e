/* The closed loop of plant and controller for a long run, in C so that nothing but the two FMUs
 * runs (and valgrind sees only them): the master's Jacobi coupling (outputs at t_k, then both
 * step over [t_k, t_k + h]), t_k = k h. Every `sample` steps it prints one line:
 *   <k> <t_k+1> <the largest |FMU time - (k+1) h| so far, in ulps of (k+1) h: plant> <controller>
 *   <E_in> <E_cu> <E_mech> <W_field> <omega> <resident set size in kB>
 * (build_scripts/soak.py reads them).
 *
 * usage: soak <plant library> <plant URI> <plant GUID> <controller library> <controller URI>
 *             <controller GUID> <steps> <h> <sample> <value references> [setting]...
 *   value references, comma-separated: plant duty[1..3], i[1..3], theta, omega, E_in, E_cu,
 *     E_mech, W_field; controller i[1..3], theta, omega, duty[1..3]  (20 numbers)
 *   setting: p or c (which FMU), then an item of the host layer (fmu_src/host/fmi2_host.h),
 *     r<vr>=<value> or i<vr>=<value>, set in initialization mode */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2_host.h"

#define N_VR 20

typedef struct {
    HostFmi2 fmi;
    fmi2Component c;
    HostItems items; /* settings only */
} Fmu;

/* Loads, instantiates and initializes one of the two FMUs; 0, or the exit status of a failure. */
static int start(Fmu *f, const char *library, const char *name, const char *uri, const char *guid)
{
    if (host_load(&f->fmi, library)) return 2;
    f->c = host_instantiate(&f->fmi, name, guid, uri);
    if (!f->c || host_initialize(&f->fmi, f->c, 0.0, fmi2False, 0.0, &f->items) != fmi2OK) return 3;
    return 0;
}

static long rss_kb(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    long pages = 0, resident = 0;
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = -1;
    fclose(f);
    return resident * 4; /* 4 kB pages */
}

/* How far the FMU's own clock is from (k+1) h, in units in the last place of (k+1) h. */
static double clock_offset(const Fmu *f, double t)
{
    double own = 0.0;
    f->fmi.GetRealStatus(f->c, fmi2LastSuccessfulTime, &own);
    return (own - t) / (nextafter(t, INFINITY) - t);
}

int main(int argc, char **argv)
{
    if (argc < 11) {
        fprintf(stderr,
                "usage: %s <plant lib> <URI> <GUID> <controller lib> <URI> <GUID> <steps> <h> <sample> "
                "<vrs> [setting]...\n",
                argv[0]);
        return 2;
    }
    static Fmu plant, ctrl;
    const long steps = atol(argv[7]), sample = atol(argv[9]);
    const double h = atof(argv[8]);
    fmi2ValueReference vr[N_VR];
    char *list = argv[10];
    for (int k = 0; k < N_VR; k++) {
        char *end;
        vr[k] = (fmi2ValueReference)strtoul(list, &end, 10);
        if (end == list || (k < N_VR - 1 && *end != ',')) return 2;
        list = end + 1;
    }
    for (int k = 11; k < argc; k++) { /* p or c, then a setting item */
        Fmu *f = argv[k][0] == 'p' ? &plant : argv[k][0] == 'c' ? &ctrl : NULL;
        if (!f || host_read_item(argv[k] + 1, "ri", &f->items)) return 2;
    }
    int rc = start(&plant, argv[1], "plant", argv[2], argv[3]);
    if (rc || (rc = start(&ctrl, argv[4], "controller", argv[5], argv[6]))) return rc;
    const fmi2ValueReference *p_duty = vr, *p_meas = vr + 3, *p_energy = vr + 8, *c_meas = vr + 12,
                             *c_duty = vr + 17;
    double meas[5], duty[3], energy[4], drift_p = 0.0, drift_c = 0.0;
    for (long k = 0; k < steps; k++) {
        const double t = (double)k * h;
        /* Jacobi: both read at t_k, then both step */
        if (plant.fmi.GetReal(plant.c, p_meas, 5, meas) || ctrl.fmi.GetReal(ctrl.c, c_duty, 3, duty) ||
            ctrl.fmi.SetReal(ctrl.c, c_meas, 5, meas) > fmi2Warning ||
            plant.fmi.SetReal(plant.c, p_duty, 3, duty) > fmi2Warning)
            return 5;
        if (ctrl.fmi.DoStep(ctrl.c, t, h, fmi2True) || plant.fmi.DoStep(plant.c, t, h, fmi2True)) {
            fprintf(stderr, "step %ld at t = %.17g failed\n", k, t);
            return 5;
        }
        const double t1 = (double)(k + 1) * h;
        drift_p = fmax(drift_p, fabs(clock_offset(&plant, t1)));
        drift_c = fmax(drift_c, fabs(clock_offset(&ctrl, t1)));
        if ((k + 1) % sample == 0) {
            if (plant.fmi.GetReal(plant.c, p_energy, 4, energy)) return 5;
            printf("%ld %.17g %g %g %.17g %.17g %.17g %.17g %.17g %ld\n", k + 1, t1, drift_p, drift_c,
                   energy[0], energy[1], energy[2], energy[3], meas[4], rss_kb());
            fflush(stdout);
        }
    }
    plant.fmi.Terminate(plant.c);
    ctrl.fmi.Terminate(ctrl.c);
    plant.fmi.FreeInstance(plant.c);
    ctrl.fmi.FreeInstance(ctrl.c);
    host_unload(&plant.fmi);
    host_unload(&ctrl.fmi);
    return 0;
}
