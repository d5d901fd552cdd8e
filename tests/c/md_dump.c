/* Prints the tables of a srm-machine-data file as the C loader read them: one line per table,
 * its name, then every value in C99's hexadecimal floating-point form (%a, every bit), then
 * "source packed" or "source text" (whether the packed form next to the file was taken). For the
 * tests that the loader's number parser reads exactly what strtod, and Python's float, read, and
 * that the packed form gives the same tables (tests/test_machine_data.py).
 *
 * usage: md_dump <machine_data.txt> */
#include <stdio.h>

#include "machine_data.h"

static void dump(const char *name, const MdTable *t)
{
    printf("%s", name);
    for (int k = 0; k < t->x->n * t->y->n; k++) printf(" %a", t->data[k]);
    printf("\n");
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s <machine_data.txt>\n", argv[0]);
        return 1;
    }
    char err[600];
    MachineData *md = md_load(argv[1], err, sizeof err);
    if (!md) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    dump("psi_xi", &md->psi_xi);
    dump("T_xi", &md->T_xi);
    dump("Wc_xi", &md->Wc_xi);
    dump("i_xpsi", &md->i_xpsi);
    dump("T_xpsi", &md->T_xpsi);
    dump("Wf_xpsi", &md->Wf_xpsi);
    dump("psi_xT", &md->psi_xT);
    dump("i_xT", &md->i_xT);
    printf("source %s\n", md->packed ? "packed" : "text");
    md_free(md);
    return 0;
}
