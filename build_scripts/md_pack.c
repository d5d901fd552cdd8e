/* The build tool that writes the packed form of a srm-machine-data file
 * (fmu_src/machine/machine_data.c, docs/machine-data-format.md): loads the text with the FMUs' own
 * loader, every check included, and writes what it read. Compiled and run by build_fmu.py, which
 * ships the result next to the text in an FMU's resources.
 *
 * usage: md_pack <machine_data.txt> <machine_data.bin> */
#include <stdio.h>

#include "machine_data.h"

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s <machine_data.txt> <packed output>\n", argv[0]);
        return 1;
    }
    char err[600];
    MachineData *md = md_load(argv[1], err, sizeof err);
    if (!md) {
        fprintf(stderr, "md_pack: %s\n", err);
        return 2;
    }
    const int failed = md_write_packed(md, argv[2]);
    md_free(md);
    if (failed) fprintf(stderr, "md_pack: cannot write %s\n", argv[2]);
    return failed ? 3 : 0;
}
