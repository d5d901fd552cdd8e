/* libFuzzer target: the machine-data loader (fmu_src/machine/machine_data.c, md_parse) on any
 * bytes. A file it accepts is looked up everywhere, edges, outside the axes and NaN included; a file
 * it refuses must come with a message "<file>:<line>: <reason>". Built with ASan and UBSan. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "machine_data.h"
#define FUZZ_WITH_MACHINE_DATA
#include "fuzz_support.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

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
