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
 *   setting: p or c (which FMU), then r<vr>=<value> or i<vr>=<value>, set in initialization mode */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_dl.h"

#define N_VR 20
#define MAX_SETTINGS 32

typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2GetRealTYPE *GetReal;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2DoStepTYPE *DoStep;
    fmi2TerminateTYPE *Terminate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2Component c;
    fmi2ValueReference real_vr[MAX_SETTINGS], int_vr[MAX_SETTINGS];
    double real[MAX_SETTINGS];
    int integer[MAX_SETTINGS];
    size_t n_real, n_int;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

static int load(const char *path, Fmu *f)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return 2;
    }
    BENCH_LOAD(lib, Instantiate);
    BENCH_LOAD(lib, SetupExperiment);
    BENCH_LOAD(lib, EnterInitializationMode);
    BENCH_LOAD(lib, ExitInitializationMode);
    BENCH_LOAD(lib, SetReal);
    BENCH_LOAD(lib, SetInteger);
    BENCH_LOAD(lib, GetReal);
    BENCH_LOAD(lib, GetRealStatus);
    BENCH_LOAD(lib, DoStep);
    BENCH_LOAD(lib, Terminate);
    BENCH_LOAD(lib, FreeInstance);
    f->Instantiate = Instantiate;
    f->SetupExperiment = SetupExperiment;
    f->EnterInitializationMode = EnterInitializationMode;
    f->ExitInitializationMode = ExitInitializationMode;
    f->SetReal = SetReal;
    f->SetInteger = SetInteger;
    f->GetReal = GetReal;
    f->GetRealStatus = GetRealStatus;
    f->DoStep = DoStep;
    f->Terminate = Terminate;
    f->FreeInstance = FreeInstance;
    return 0;
}

static int start(Fmu *f, const char *name, const char *uri, const char *guid, const fmi2CallbackFunctions *cb)
{
    f->c = f->Instantiate(name, fmi2CoSimulation, guid, uri, cb, fmi2False, fmi2False);
    if (!f->c) return 3;
    if (f->SetupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || f->EnterInitializationMode(f->c) ||
        f->SetReal(f->c, f->real_vr, f->n_real, f->real) ||
        f->SetInteger(f->c, f->int_vr, f->n_int, f->integer) || f->ExitInitializationMode(f->c))
        return 3;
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
    f->GetRealStatus(f->c, fmi2LastSuccessfulTime, &own);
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
    if (load(argv[1], &plant) || load(argv[4], &ctrl)) return 2;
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
    for (int k = 11; k < argc; k++) {
        Fmu *f = argv[k][0] == 'p' ? &plant : argv[k][0] == 'c' ? &ctrl : NULL;
        unsigned v;
        double value;
        int n = 0;
        if (!f || f->n_real == MAX_SETTINGS || f->n_int == MAX_SETTINGS) return 2;
        if (sscanf(argv[k] + 1, "r%u=%lf%n", &v, &value, &n) == 2 && argv[k][1 + n] == '\0') {
            f->real_vr[f->n_real] = v;
            f->real[f->n_real++] = value;
        } else if (sscanf(argv[k] + 1, "i%u=%lf%n", &v, &value, &n) == 2 && argv[k][1 + n] == '\0') {
            f->int_vr[f->n_int] = v;
            f->integer[f->n_int++] = (int)value;
        } else {
            fprintf(stderr, "cannot read %s\n", argv[k]);
            return 2;
        }
    }
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    if (start(&plant, "plant", argv[2], argv[3], &callbacks) ||
        start(&ctrl, "controller", argv[5], argv[6], &callbacks))
        return 3;
    const fmi2ValueReference *p_duty = vr, *p_meas = vr + 3, *p_energy = vr + 8, *c_meas = vr + 12,
                             *c_duty = vr + 17;
    double meas[5], duty[3], energy[4], drift_p = 0.0, drift_c = 0.0;
    for (long k = 0; k < steps; k++) {
        const double t = (double)k * h;
        /* Jacobi: both read at t_k, then both step */
        if (plant.GetReal(plant.c, p_meas, 5, meas) || ctrl.GetReal(ctrl.c, c_duty, 3, duty) ||
            ctrl.SetReal(ctrl.c, c_meas, 5, meas) > fmi2Warning ||
            plant.SetReal(plant.c, p_duty, 3, duty) > fmi2Warning)
            return 5;
        if (ctrl.DoStep(ctrl.c, t, h, fmi2True) || plant.DoStep(plant.c, t, h, fmi2True)) {
            fprintf(stderr, "step %ld at t = %.17g failed\n", k, t);
            return 5;
        }
        const double t1 = (double)(k + 1) * h;
        drift_p = fmax(drift_p, fabs(clock_offset(&plant, t1)));
        drift_c = fmax(drift_c, fabs(clock_offset(&ctrl, t1)));
        if ((k + 1) % sample == 0) {
            if (plant.GetReal(plant.c, p_energy, 4, energy)) return 5;
            printf("%ld %.17g %g %g %.17g %.17g %.17g %.17g %.17g %ld\n", k + 1, t1, drift_p, drift_c,
                   energy[0], energy[1], energy[2], energy[3], meas[4], rss_kb());
            fflush(stdout);
        }
    }
    plant.Terminate(plant.c);
    ctrl.Terminate(ctrl.c);
    plant.FreeInstance(plant.c);
    ctrl.FreeInstance(ctrl.c);
    return 0;
}
