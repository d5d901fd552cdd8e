/* libFuzzer target: the machine-data loader (fmu_src/machine/machine_data.c, md_parse) on any
 * bytes. A file it accepts is looked up everywhere, edges, outside the axes and NaN included; a file
 * it refuses must come with a message "<file>:<line>: <reason>". Built with ASan and UBSan. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "machine_data.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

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

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[600] = "";
    MachineData *md = md_parse("fuzz.txt", (const char *)data, size, err, sizeof err);
    if (md) {
        look_up(md);
        md_free(md);
    } else if (strncmp(err, "fuzz.txt:", 9) != 0 || !strstr(err + 9, ": ")) {
        abort(); /* refused without saying where and why */
    }
    return 0;
}
