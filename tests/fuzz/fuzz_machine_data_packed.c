/* libFuzzer target: the packed machine-data reader (fmu_src/machine/machine_data.c, load_packed:
 * the tables of a text file as the build wrote them, docs/machine-data-format.md), which md_load
 * takes instead of parsing the text when the packed file names the text's size and checksum and is
 * whole. The input is the packed file next to a small text file (FUZZ_MACHINE_DATA); before it is
 * written, the harness sets the text's size and checksum in its header and the file's own checksum
 * at its end, so that mutations reach past those checks (the axes' and tables' sizes, the poles,
 * the values). Whatever md_load returns is then looked up everywhere, NaN and outside the axes
 * included; a refused packed file must leave the text parsed instead. machine_data.c is included so
 * the harness uses the loader's own checksum and byte order. Built with ASan and UBSan. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "machine_data.c"
#define FUZZ_WITH_MACHINE_DATA
#include "fuzz_support.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    char text_path[4096], packed_path[4096];
    size_t text_size;
    unsigned long long text_checksum;
} Fixture;

static Fixture *fixture; /* the fuzzer's process-wide fixture */

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static Fixture f;
    const char *source = getenv("FUZZ_MACHINE_DATA");
    char folder[] = "/tmp/fuzz_md_packed.XXXXXX";
    FILE *in = source ? fopen(source, "rb") : NULL;
    if (!in || !mkdtemp(folder)) {
        fprintf(stderr, "fuzz_machine_data_packed: set FUZZ_MACHINE_DATA to a machine-data text file\n");
        exit(2);
    }
    static char text[1 << 20];
    f.text_size = fread(text, 1, sizeof text, in);
    fclose(in);
    snprintf(f.text_path, sizeof f.text_path, "%s/machine_data.txt", folder);
    snprintf(f.packed_path, sizeof f.packed_path, "%s/machine_data.bin", folder);
    FILE *out = fopen(f.text_path, "wb");
    if (!out || fwrite(text, 1, f.text_size, out) != f.text_size || fclose(out) != 0) exit(2);
    const unsigned long long hash = checksum(text, f.text_size);
    f.text_checksum = hash ? hash : 1; /* as parse_owned stores it */
    fixture = &f;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const Fixture *f = fixture;
    unsigned char *b = malloc(size ? size : 1);
    if (!b) abort();
    memcpy(b, data, size);
    const size_t at = sizeof PACKED_MAGIC;
    if (size >= at + 16 + 8) {
        put_u64(b + at, (unsigned long long)f->text_size);
        put_u64(b + at + 8, f->text_checksum);
        put_u64(b + size - 8, checksum((const char *)b, size - 8));
    }
    FILE *out = fopen(f->packed_path, "wb");
    if (!out || fwrite(b, 1, size, out) != size || fclose(out) != 0) abort();
    free(b);
    char err[600] = "";
    MachineData *md = md_load(f->text_path, err, sizeof err);
    if (!md) abort(); /* the text is good: a bad packed file must fall back to it */
    look_up(md);
    md_free(md);
    return 0;
}
