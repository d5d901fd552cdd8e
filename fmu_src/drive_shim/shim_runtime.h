/* The platform side of the drive FMU's shim (drive_shim.c): finds the container runtime beside
 * the shim's own library file, opens it and looks up its functions. dladdr on POSIX,
 * GetModuleHandleEx and GetModuleFileName on Windows: the shim's own file says where it is, so
 * nothing depends on the resource URI or the working directory. No global mutable state. */
#ifndef SHIM_RUNTIME_H
#define SHIM_RUNTIME_H

#include <stddef.h>

/* What the runtime's file is called beside the shim: the shim's own name with this before its
 * extension (binaries/linux64/SRMDrive.so -> binaries/linux64/SRMDrive_container.so). */
#define SHIM_RUNTIME_SUFFIX "_container"

/* Opens the runtime beside the shim's library: its handle, or NULL with the reason in `why`.
 * `path` receives the runtime's path (UTF-8) whenever the shim's own could be found, for the
 * messages, so it names the file that is missing. */
void *shim_open_runtime(char *path, size_t path_size, char *why, size_t why_size);

/* Closes a handle shim_open_runtime gave. */
void shim_close_runtime(void *library);

/* Copies the address of the function `name` of the library into the function pointer at
 * `function` (of `size` bytes): 0, or -1 if the library has no such function. */
int shim_find_function(void *library, const char *name, void *function, size_t size);

#endif
