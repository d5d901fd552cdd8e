/* libFuzzer target: the FMU-state deserializer (fmi2DeSerializeFMUstate) and what restoring a
 * state then checks (fmi2SetFMUstate, the model's snapshot check), compiled with one FMU's own
 * sources. Any bytes: refused with fmi2Error, or accepted, in which case the restored instance
 * serializes back to the same bytes and takes a step (or refuses it) without a fault; after every
 * input the instance goes back to a good state. FUZZ_RESOURCES names the FMU's resources folder
 * (a file: URI). Built with ASan and UBSan. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_vars.h"
#define FUZZ_WITH_FMI
#include "fuzz_support.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    fmi2Component c;
    fmi2FMUstate good;
    fmi2ValueReference vr[N_REAL > 0 ? N_REAL : 1];
    double value[N_REAL > 0 ? N_REAL : 1];
    fmi2CallbackFunctions callbacks;
} Harness;

static Harness *harness; /* the fuzzer's process-wide fixture, not part of the FMU */

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    const char *resources = getenv("FUZZ_RESOURCES");
    if (!resources) {
        fprintf(stderr, "fuzz_state: set FUZZ_RESOURCES to the file: URI of the FMU's resources folder\n");
        exit(2);
    }
    static Harness h;
    h.callbacks.logger = quiet;
    h.c =
        fmi2Instantiate("fuzz", fmi2CoSimulation, MODEL_GUID, resources, &h.callbacks, fmi2False, fmi2False);
    if (!h.c || fmi2SetupExperiment(h.c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
        fmi2EnterInitializationMode(h.c) || fmi2ExitInitializationMode(h.c) ||
        fmi2DoStep(h.c, 0.0, 1e-4, fmi2True) || fmi2GetFMUstate(h.c, &h.good)) {
        fprintf(stderr, "fuzz_state: %s does not initialize and step\n", MODEL_IDENTIFIER_STRING);
        exit(2);
    }
    for (int k = 0; k < N_REAL; k++) h.vr[k] = REAL_VR_BASE + (fmi2ValueReference)k;
    harness = &h;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    Harness *h = harness;
    fmi2FMUstate state = NULL;
    if (fmi2DeSerializeFMUstate(h->c, (const fmi2Byte *)data, size, &state) == fmi2OK) {
        if (fmi2SetFMUstate(h->c, state) == fmi2OK) {
            /* a restored state is the state given: it serializes back to the same bytes */
            fmi2FMUstate again = NULL;
            size_t n = 0;
            if (fmi2GetFMUstate(h->c, &again) || fmi2SerializedFMUstateSize(h->c, again, &n) || n != size)
                abort();
            fmi2Byte *bytes = malloc(n);
            if (!bytes || fmi2SerializeFMUstate(h->c, again, bytes, n) || memcmp(bytes, data, n) != 0)
                abort();
            free(bytes);
            fmi2FreeFMUstate(h->c, &again);
            double t = 0.0;
            fmi2GetRealStatus(h->c, fmi2LastSuccessfulTime, &t); /* refused outside stepComplete: t stays 0 */
            fmi2DoStep(h->c, t, 1e-4, fmi2True);
            fmi2GetReal(h->c, h->vr, N_REAL, h->value);
        }
        fmi2FreeFMUstate(h->c, &state);
    }
    if (fmi2SetFMUstate(h->c, h->good) != fmi2OK) abort(); /* the good state is always taken back */
    return 0;
}
