/* Runs a libFuzzer target over the files named on the command line, once each, without libFuzzer:
 * the regression-corpus replay of `make test` (tests/test_fuzz_smoke.py), built with gcc and
 * ASan+UBSan. Prints the number of inputs run. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));

int main(int argc, char **argv)
{
    if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
    int done = 0;
    for (int k = 1; k < argc; k++) {
        FILE *f = fopen(argv[k], "rb");
        if (!f) {
            fprintf(stderr, "cannot open %s\n", argv[k]);
            return 2;
        }
        static uint8_t data[1 << 22];
        size_t size = fread(data, 1, sizeof data, f);
        fclose(f);
        /* a copy of exactly the input's size, so ASan sees a read past its end */
        uint8_t *copy = malloc(size ? size : 1);
        if (!copy) return 2;
        for (size_t j = 0; j < size; j++) copy[j] = data[j];
        LLVMFuzzerTestOneInput(copy, size);
        free(copy);
        done++;
    }
    printf("replayed %d inputs\n", done);
    return 0;
}
