/* The host side of FMI 2.0 Co-Simulation (see fmi2_host.h). */
#include "fmi2_host.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
#include <dlfcn.h>
#endif

/* ---------------------------------------------------------------------------------- loader */

static void *open_library(const char *path)
{
#ifdef _WIN32
    void *library = (void *)LoadLibraryA(path);
    if (!library) fprintf(stderr, "cannot load %s: error %lu\n", path, (unsigned long)GetLastError());
#else
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
#endif
    return library;
}

static void close_library(void *library)
{
#ifdef _WIN32
    FreeLibrary((HMODULE)library);
#else
    dlclose(library);
#endif
}

/* Copies the address of `name` into the function pointer at `function` (of `size` bytes); 0 if
 * found. dlsym gives an object pointer and GetProcAddress a FARPROC: ISO C converts neither to
 * another function type, and both platforms give them one representation, so bytes are copied. */
static int find_function(void *library, const char *name, void *function, size_t size)
{
#ifdef _WIN32
    FARPROC symbol = GetProcAddress((HMODULE)library, name);
#else
    void *symbol = dlsym(library, name);
#endif
    if (!symbol || size != sizeof symbol) return -1;
    memcpy(function, &symbol, size);
    return 0;
}

int host_load(HostFmi2 *fmi, const char *path)
{
    memset(fmi, 0, sizeof *fmi);
    fmi->library = open_library(path);
    if (!fmi->library) return -1;
    const char *missing = NULL;
#define HOST_FIND(name) \
    if (!missing && find_function(fmi->library, "fmi2" #name, &fmi->name, sizeof fmi->name)) missing = #name;
    HOST_FMI2_FUNCTIONS(HOST_FIND)
#undef HOST_FIND
    if (!missing) return 0;
    fprintf(stderr, "%s has no fmi2%s\n", path, missing);
    host_unload(fmi);
    return -1;
}

void host_unload(HostFmi2 *fmi)
{
    if (fmi->library) close_library(fmi->library);
    memset(fmi, 0, sizeof *fmi);
}

/* ---------------------------------------------------------------------------------- logger */

void host_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                 fmi2String message, ...)
{
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", instance ? instance : "?", (int)status, category ? category : "");
    vfprintf(stderr, message ? message : "", args);
    fputc('\n', stderr);
    va_end(args);
}

const fmi2CallbackFunctions HOST_CALLBACKS = {host_logger, calloc, free, NULL, NULL};

fmi2Component host_instantiate(const HostFmi2 *fmi, fmi2String name, fmi2String guid, fmi2String resources)
{
    return fmi->Instantiate(name, fmi2CoSimulation, guid, resources, &HOST_CALLBACKS, fmi2False, fmi2False);
}

/* ---------------------------------------------------------------------------------- items */

/* An s item: s<vr>=<text to the end>. */
static int read_text(const char *item, HostSetting *s)
{
    unsigned vr;
    int n = 0;
    if (sscanf(item + 1, "%u=%n", &vr, &n) != 1 || n == 0) return -1;
    s->vr = vr;
    s->text = item + 1 + n;
    return 0;
}

/* An r, i or b item: <kind><vr>=<value> with nothing after the value. */
static int read_value(const char *item, HostSetting *s)
{
    unsigned vr;
    int n = 0;
    if (sscanf(item + 1, "%u=%lf%n", &vr, &s->value, &n) != 2 || item[1 + n] != '\0') return -1;
    s->vr = vr;
    return 0;
}

static int read_setting(const char *item, HostItems *items)
{
    if (items->n_setting == HOST_MAX_ITEMS) return -1;
    HostSetting *s = &items->setting[items->n_setting];
    s->kind = item[0];
    s->value = 0.0;
    s->text = NULL;
    if (s->kind == 's' ? read_text(item, s) : read_value(item, s)) return -1;
    items->n_setting++;
    return 0;
}

static int read_input(const char *item, HostItems *items)
{
    unsigned vr;
    double lo, hi;
    int n = 0;
    if (items->n_input == HOST_MAX_ITEMS || sscanf(item + 1, "%u=%lf:%lf%n", &vr, &lo, &hi, &n) != 3 ||
        item[1 + n] != '\0')
        return -1;
    items->input_vr[items->n_input] = vr;
    items->input_lo[items->n_input] = lo;
    items->input_hi[items->n_input++] = hi;
    return 0;
}

static int read_output(const char *item, HostItems *items)
{
    unsigned vr;
    int n = 0;
    if (items->n_output == HOST_MAX_ITEMS || sscanf(item + 1, "%u%n", &vr, &n) != 1 || item[1 + n] != '\0')
        return -1;
    items->output_vr[items->n_output++] = vr;
    return 0;
}

int host_read_item(const char *item, const char *kinds, HostItems *items)
{
    const char kind = item[0];
    int failed = -1;
    if (kind && strchr(kinds, kind)) {
        if (strchr("ribs", kind))
            failed = read_setting(item, items);
        else if (kind == 'u')
            failed = read_input(item, items);
        else if (kind == 'o')
            failed = read_output(item, items);
    }
    if (failed) fprintf(stderr, "cannot read %s\n", item);
    return failed;
}

int host_read_items(int argc, char **argv, const char *kinds, HostItems *items)
{
    for (int k = 0; k < argc; k++)
        if (host_read_item(argv[k], kinds, items)) return -1;
    return 0;
}

static fmi2Status apply_setting(const HostFmi2 *fmi, fmi2Component c, const HostSetting *s)
{
    const fmi2Integer integer = (fmi2Integer)s->value;
    const fmi2Boolean boolean = s->value != 0.0;
    const fmi2String text = s->text;
    switch (s->kind) {
    case 'r': return fmi->SetReal(c, &s->vr, 1, &s->value);
    case 'i': return fmi->SetInteger(c, &s->vr, 1, &integer);
    case 'b': return fmi->SetBoolean(c, &s->vr, 1, &boolean);
    default: return fmi->SetString(c, &s->vr, 1, &text);
    }
}

static fmi2Status worse(fmi2Status a, fmi2Status b) { return a > b ? a : b; }

fmi2Status host_apply_settings(const HostFmi2 *fmi, fmi2Component c, const HostItems *items)
{
    fmi2Status worst = fmi2OK;
    for (size_t k = 0; k < items->n_setting && worst <= fmi2Warning; k++)
        worst = worse(worst, apply_setting(fmi, c, &items->setting[k]));
    return worst;
}

fmi2Status host_initialize(const HostFmi2 *fmi, fmi2Component c, double start, fmi2Boolean stop_defined,
                           double stop, const HostItems *items)
{
    fmi2Status worst = fmi->SetupExperiment(c, fmi2False, 0.0, start, stop_defined, stop);
    if (worst <= fmi2Warning) worst = worse(worst, fmi->EnterInitializationMode(c));
    if (worst <= fmi2Warning && items) worst = worse(worst, host_apply_settings(fmi, c, items));
    if (worst <= fmi2Warning) worst = worse(worst, fmi->ExitInitializationMode(c));
    return worst;
}
