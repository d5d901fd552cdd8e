/* Finding and opening the container runtime beside the shim (see shim_runtime.h). */
#if !defined(_WIN32) && !defined(__APPLE__)
#define _GNU_SOURCE /* dladdr is a GNU extension in glibc's dlfcn.h */
#endif
#include "shim_runtime.h"

#include <stdio.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
#include <dlfcn.h>
#endif

/* An object of the shim's own image: dladdr and GetModuleHandleEx find the file that holds it.
 * (An object, not a function: ISO C converts no function pointer to void *.) */
static const char SHIM_ANCHOR = 0;

/* The start of the extension of the file name at the end of `path` (its end if it has none). */
static size_t extension_start(const char *path, size_t length)
{
    for (size_t k = length; k > 0; k--) {
        char c = path[k - 1];
        if (c == '.') return k - 1;
        if (c == '/' || c == '\\') break;
    }
    return length;
}

/* Writes `own` with SHIM_RUNTIME_SUFFIX before its extension into `out`: 0, or -1 if it does
 * not fit. */
static int runtime_name(const char *own, char *out, size_t out_size)
{
    size_t length = strlen(own), dot = extension_start(own, length);
    int n = snprintf(out, out_size, "%.*s%s%s", (int)dot, own, SHIM_RUNTIME_SUFFIX, own + dot);
    return n < 0 || (size_t)n >= out_size ? -1 : 0;
}

#ifdef _WIN32

void *shim_open_runtime(char *path, size_t path_size, char *why, size_t why_size)
{
    HMODULE self = NULL;
    wchar_t own[MAX_PATH * 8], wide[MAX_PATH * 8 + 16];
    char own_utf8[sizeof own];
    path[0] = '\0';
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(const void *)&SHIM_ANCHOR, &self)) {
        snprintf(why, why_size, "cannot find the shim's own library (error %lu)",
                 (unsigned long)GetLastError());
        return NULL;
    }
    DWORD length = GetModuleFileNameW(self, own, sizeof own / sizeof own[0]);
    if (length == 0 || length >= sizeof own / sizeof own[0] ||
        !WideCharToMultiByte(CP_UTF8, 0, own, -1, own_utf8, (int)sizeof own_utf8, NULL, NULL)) {
        snprintf(why, why_size, "cannot read the shim's own file name (error %lu)",
                 (unsigned long)GetLastError());
        return NULL;
    }
    if (runtime_name(own_utf8, path, path_size) != 0 ||
        !MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, (int)(sizeof wide / sizeof wide[0]))) {
        snprintf(why, why_size, "the path of the shim's library is too long");
        return NULL;
    }
    /* the runtime's own dependencies are looked for beside it first, as for the shim itself */
    HMODULE library = LoadLibraryExW(wide, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (!library) {
        DWORD error = GetLastError();
        snprintf(why, why_size, "%s (LoadLibrary error %lu)",
                 error == ERROR_MOD_NOT_FOUND ? "the file or a library it needs was not found"
                                              : "cannot load it",
                 (unsigned long)error);
    }
    return (void *)library;
}

void shim_close_runtime(void *library)
{
    if (library) FreeLibrary((HMODULE)library);
}

int shim_find_function(void *library, const char *name, void *function, size_t size)
{
    FARPROC symbol = GetProcAddress((HMODULE)library, name);
    if (!symbol || size != sizeof symbol) return -1;
    memcpy(function, &symbol, size);
    return 0;
}

#else

void *shim_open_runtime(char *path, size_t path_size, char *why, size_t why_size)
{
    Dl_info info;
    path[0] = '\0';
    if (!dladdr(&SHIM_ANCHOR, &info) || !info.dli_fname) {
        snprintf(why, why_size, "cannot find the shim's own library (dladdr failed)");
        return NULL;
    }
    if (runtime_name(info.dli_fname, path, path_size) != 0) {
        snprintf(why, why_size, "the path of the shim's library is too long");
        return NULL;
    }
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        const char *error = dlerror();
        size_t length = strlen(path);
        /* glibc's reason starts with the path, which the message names already */
        if (error && strncmp(error, path, length) == 0 && strncmp(error + length, ": ", 2) == 0)
            error += length + 2;
        snprintf(why, why_size, "%s", error ? error : "dlopen failed");
    }
    return library;
}

void shim_close_runtime(void *library)
{
    if (library) dlclose(library);
}

/* dlsym gives an object pointer: ISO C converts it to no function type, and the platforms give
 * both one representation, so the bytes are copied. */
int shim_find_function(void *library, const char *name, void *function, size_t size)
{
    void *symbol = dlsym(library, name);
    if (!symbol || size != sizeof symbol) return -1;
    memcpy(function, &symbol, size);
    return 0;
}

#endif
