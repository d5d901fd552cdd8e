/* Looking up the fmi2 functions of an FMU's shared library opened with dlopen, for the bench
 * drivers. Included by plant_bench.c and controller_bench.c only. */
#ifndef BENCH_DL_H
#define BENCH_DL_H

#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

/* Declares `fmi2<name>TYPE *name` and looks it up in `lib`; returns 2 from the caller if it is
 * missing. dlsym gives an object pointer, which ISO C cannot convert to a function pointer;
 * POSIX guarantees both have one representation, so the bytes are copied instead of cast. */
#define BENCH_LOAD(lib, name)                           \
    fmi2##name##TYPE *name = NULL;                      \
    do {                                                \
        void *symbol = dlsym(lib, "fmi2" #name);        \
        if (!symbol) {                                  \
            fprintf(stderr, "missing fmi2" #name "\n"); \
            return 2;                                   \
        }                                               \
        memcpy(&name, &symbol, sizeof name);            \
    } while (0)

#endif
