/* Helpers of the shared FMI layer (see fmu_util.h). */
#include "fmu_util.h"

#include <stdlib.h>
#include <string.h>

char *fmu_strdup(const char *src)
{
    if (!src) return NULL;
    size_t n = strlen(src) + 1;
    char *dst = malloc(n);
    if (dst) memcpy(dst, src, n);
    return dst;
}

void fmu_escape_percent(const char *src, char *dst, size_t dst_len)
{
    size_t k = 0;
    if (dst_len == 0) return;
    for (; *src && k + 2 < dst_len; src++) {
        if (*src == '%') dst[k++] = '%';
        dst[k++] = *src;
    }
    dst[k] = '\0';
}

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

char *fmu_uri_to_path(const char *uri)
{
    if (!uri || strncmp(uri, "file:", 5) != 0) return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "///", 3) == 0)
        p += 2; /* file:///abs -> /abs */
    else if (strncmp(p, "//localhost/", 12) == 0)
        p += 11; /* file://localhost/abs -> /abs */
    else if (strncmp(p, "//", 2) == 0)
        return NULL; /* a remote host is not a local file */
#ifdef _WIN32
    /* file:///C:/dir is the drive path C:/dir, not /C:/dir (what fmpy and most Windows
     * importers pass); elsewhere /C:/dir is an ordinary absolute path and stays */
    if (p[0] == '/' && ((p[1] >= 'A' && p[1] <= 'Z') || (p[1] >= 'a' && p[1] <= 'z')) && p[2] == ':') p++;
#endif
    size_t n = strlen(p);
    char *path = malloc(n + 2);
    if (!path) return NULL;
    size_t k = 0;
    for (size_t j = 0; j < n; j++) {
        int hi, lo;
        if (p[j] == '%' && j + 2 < n && (hi = hex_value(p[j + 1])) >= 0 && (lo = hex_value(p[j + 2])) >= 0) {
            path[k++] = (char)(hi * 16 + lo);
            j += 2;
        } else {
            path[k++] = p[j];
        }
    }
    if (k == 0 || path[k - 1] != '/') path[k++] = '/';
    path[k] = '\0';
    return path;
}

char *fmu_path_join(const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    char *out = malloc(a + b + 1);
    if (!out) return NULL;
    memcpy(out, dir, a);
    memcpy(out + a, name, b + 1);
    return out;
}
