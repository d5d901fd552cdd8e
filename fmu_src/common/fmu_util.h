/* Small helpers of the shared FMI layer: message formatting without varargs at the logger,
 * resource-URI decoding, string copies. No global state. */
#ifndef FMU_UTIL_H
#define FMU_UTIL_H

#include <stddef.h>

/* Copies src into a new heap string (NULL stays NULL). */
char *fmu_strdup(const char *src);

/* Replaces every '%' by "%%" so the text can be passed as the logger's format string. */
void fmu_escape_percent(const char *src, char *dst, size_t dst_len);

/* Decodes a resource location URI (file:///abs, file:/abs, file://localhost/abs, percent-encoded)
 * into a directory path that ends in '/' (on Windows, file:///C:/dir gives C:/dir/). Returns a heap
 * string, or NULL if it is not a file URI. */
char *fmu_uri_to_path(const char *uri);

/* Joins a directory (ending in '/') and a file name into a new heap string. */
char *fmu_path_join(const char *dir, const char *name);

#endif
