/* The FMI side of machine data (see md_fmu.h). */
#include "md_fmu.h"
#include "fmu_util.h"

#include <stdlib.h>
#include <string.h>

static MachineData *load(FmuInstance *c, const char *path, const char *origin, int phases)
{
    char err[600];
    MachineData *md = md_load(path, err, sizeof err);
    if (!md) {
        fmu_log(c, fmi2Error, LOG_logStatusError, "%s: invalid machine data: %s", origin, err);
        return NULL;
    }
    if (md->phases != phases) {
        fmu_log(c, fmi2Error, LOG_logStatusError, "%s: %s describes %d phases, %s has %d", origin, path,
                md->phases, MODEL_IDENTIFIER_STRING, phases);
        md_free(md);
        return NULL;
    }
    return md;
}

fmi2Status md_fmu_load_shipped(FmuInstance *c, int phases)
{
    if (!c->resource_dir) return fmi2OK; /* machine_data must then be given as a parameter */
    char *path = fmu_path_join(c->resource_dir, MACHINE_DATA_RESOURCE);
    if (!path) return fmi2Error;
    c->res.shipped = load(c, path, "fmi2Instantiate", phases);
    free(path);
    if (!c->res.shipped) return fmi2Error;
    c->res.md = c->res.shipped;
    return fmi2OK;
}

int md_fmu_select(FmuInstance *c, const char *given, int phases)
{
    if (given && *given) {
        char *path = NULL;
        if (strncmp(given, "file:", 5) == 0) {
            path = fmu_uri_to_path(given);
            if (path) path[strlen(path) - 1] = '\0'; /* a file, not a directory */
        } else if (given[0] == '/') {
            path = fmu_strdup(given);
        }
        if (!path) {
            fmu_log(c, fmi2Error, LOG_logStatusError,
                    "fmi2ExitInitializationMode: parameter 'machine_data' = '%s' must be an absolute path "
                    "or a file: URI",
                    given);
            return 0;
        }
        c->res.md = NULL; /* never left pointing at freed tables */
        md_free(c->res.user);
        c->res.user = load(c, path, "fmi2ExitInitializationMode", phases);
        free(path);
        if (!c->res.user) return 0;
        c->res.md = c->res.user;
    } else {
        c->res.md = c->res.shipped;
    }
    if (!c->res.md) {
        fmu_log(c, fmi2Error, LOG_logStatusError,
                "fmi2ExitInitializationMode: no machine data: the resources folder was not given at "
                "instantiation and the parameter 'machine_data' is empty");
        return 0;
    }
    return 1;
}

void md_fmu_free(FmuInstance *c)
{
    md_free(c->res.shipped);
    md_free(c->res.user);
    c->res.shipped = c->res.user = NULL;
    c->res.md = NULL;
}

void md_fmu_reset(FmuInstance *c)
{
    md_free(c->res.user);
    c->res.user = NULL;
    c->res.md = c->res.shipped;
}

int md_fmu_matches(FmuInstance *c, unsigned long long checksum)
{
    if (checksum == 0) return 1;
    if (c->res.md && c->res.md->checksum == checksum) return 1;
    fmu_log(c, fmi2Error, LOG_logStatusError,
            "fmi2SetFMUstate: the state was saved with other machine data than this instance has loaded "
            "(initialize this instance with the same machine_data first)");
    return 0;
}
