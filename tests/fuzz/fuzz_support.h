/* What the libFuzzer targets of tests/fuzz/ share: a logger that drops every message (the FMU
 * targets), and a lookup of every machine table everywhere, NaN and outside the axes included
 * (the machine-data targets); each target defines FUZZ_WITH_FMI or FUZZ_WITH_MACHINE_DATA first. */
#ifndef FUZZ_SUPPORT_H
#define FUZZ_SUPPORT_H

#include <math.h>
#include <stddef.h>

#ifdef FUZZ_WITH_FMI
static void quiet(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                  fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
}
#endif

#ifdef FUZZ_WITH_MACHINE_DATA
static void look_up(const MachineData *md)
{
    const MdTable *tables[] = {&md->psi_xi, &md->T_xi,    &md->Wc_xi,  &md->i_xpsi,
                               &md->T_xpsi, &md->Wf_xpsi, &md->psi_xT, &md->i_xT};
    const double S = md->half_pitch;
    const double xs[] = {-1.0, 0.0, 0.5 * S, S, 2.0 * S, 1e9, NAN};
    volatile double sink = 0.0;
    for (size_t t = 0; t < sizeof tables / sizeof tables[0]; t++) {
        const MdAxis *y = tables[t]->y;
        const double ys[] = {-1.0, y->v[0], 0.5 * (y->v[0] + y->v[y->n - 1]), y->v[y->n - 1], 1e9, NAN};
        for (size_t a = 0; a < sizeof xs / sizeof xs[0]; a++)
            for (size_t b = 0; b < sizeof ys / sizeof ys[0]; b++) {
                int sign;
                sink += md_lookup(tables[t], md_fold_position(md, xs[a], &sign), ys[b]);
            }
    }
    double va, vb;
    md_lookup2(&md->i_xpsi, &md->T_xpsi, 0.3 * S, 0.5, &va, &vb);
    sink += va + vb;
    (void)sink;
}
#endif

#endif
