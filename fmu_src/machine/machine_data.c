/* Loader and bilinear lookups for srm-machine-data files (docs/machine-data-format.md).
 * The whole file is read into memory and parsed line by line so every fault can be reported
 * with its file and line. */
#include "machine_data.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    const char *path;
    char *text;       /* whole file, lines terminated in place */
    char *cursor;
    int line;         /* number of the line last returned */
    char *err;
    size_t err_len;
} Parser;

static int fault(Parser *p, const char *fmt, ...)
{
    char what[512];
    va_list args;
    va_start(args, fmt);
    vsnprintf(what, sizeof what, fmt, args);
    va_end(args);
    snprintf(p->err, p->err_len, "%s:%d: %s", p->path, p->line, what);
    return -1;
}

/* Next line with its comment cut and blanks trimmed; skips empty lines. NULL at end of file. */
static char *next_line(Parser *p)
{
    while (p->cursor && *p->cursor) {
        char *start = p->cursor;
        char *nl = strchr(start, '\n');
        if (nl) { *nl = '\0'; p->cursor = nl + 1; } else { p->cursor = NULL; }
        p->line++;
        char *hash = strchr(start, '#');
        if (hash) *hash = '\0';
        while (isspace((unsigned char)*start)) start++;
        char *end = start + strlen(start);
        while (end > start && isspace((unsigned char)end[-1])) *--end = '\0';
        if (*start) return start;
    }
    return NULL;
}

/* Parses exactly n numbers from one line into out. */
static int parse_numbers(Parser *p, const char *what, int n, double *out)
{
    char *s = next_line(p);
    if (!s) return fault(p, "end of file while reading %s: expected %d numbers", what, n);
    for (int k = 0; k < n; k++) {
        char *end;
        while (isspace((unsigned char)*s)) s++;
        if (!*s) return fault(p, "%s: expected %d numbers, found %d", what, n, k);
        double v = strtod(s, &end);
        if (end == s || (*end && !isspace((unsigned char)*end)))
            return fault(p, "%s: value %d is not a number", what, k + 1);
        if (!isfinite(v)) return fault(p, "%s: value %d is not finite", what, k + 1);
        out[k] = v;
        s = end;
    }
    while (isspace((unsigned char)*s)) s++;
    if (*s) return fault(p, "%s: expected %d numbers, found more", what, n);
    return 0;
}

static void axis_finish(MdAxis *a)
{
    a->step = (a->v[a->n - 1] - a->v[0]) / (a->n - 1);
    a->inv_step = 1.0 / a->step;
    a->uniform = 1;
    for (int k = 1; k < a->n; k++)
        if (fabs((a->v[k] - a->v[k - 1]) - a->step) > 1e-9 * fabs(a->step)) a->uniform = 0;
}

typedef struct { const char *name, *unit; MdAxis *axis; double scale; } AxisSpec;
typedef struct { const char *name, *unit, *x_axis, *y_axis; MdTable *table; int increasing; } TableSpec;

static int read_axis(Parser *p, const AxisSpec *spec, int n, double half_pitch_deg)
{
    MdAxis *a = spec->axis;
    if (a->v) return fault(p, "axis '%s' appears twice", spec->name);
    if (n < 2) return fault(p, "axis '%s' needs at least 2 points, got %d", spec->name, n);
    a->n = n;
    a->v = malloc(sizeof(double) * (size_t)n);
    if (!a->v) return fault(p, "out of memory");
    char what[64];
    snprintf(what, sizeof what, "axis '%s'", spec->name);
    if (parse_numbers(p, what, n, a->v)) return -1;
    if (a->v[0] != 0.0) return fault(p, "axis '%s' must start at 0, starts at %g", spec->name, a->v[0]);
    for (int k = 1; k < n; k++)
        if (!(a->v[k] > a->v[k - 1]))
            return fault(p, "axis '%s' must be strictly increasing (value %d: %g after %g)", spec->name,
                         k + 1, a->v[k], a->v[k - 1]);
    if (spec->axis == a && strcmp(spec->name, "x") == 0 &&
        fabs(a->v[n - 1] - half_pitch_deg) > 1e-9 * half_pitch_deg)
        return fault(p, "axis 'x' must end at the aligned position S = 180/rotor_poles = %g deg, ends at %g",
                     half_pitch_deg, a->v[n - 1]);
    for (int k = 0; k < n; k++) a->v[k] *= spec->scale;
    axis_finish(a);
    return 0;
}

static int read_table(Parser *p, const TableSpec *spec, int rows, int cols, const MdAxis *x, const MdAxis *y)
{
    MdTable *t = spec->table;
    if (t->data) return fault(p, "table '%s' appears twice", spec->name);
    if (!x->v || !y->v)
        return fault(p, "table '%s' must come after its axes '%s' and '%s'", spec->name, spec->x_axis,
                     spec->y_axis);
    if (rows != x->n || cols != y->n)
        return fault(p, "table '%s' must be %d x %d (axes '%s' x '%s'), header says %d x %d", spec->name,
                     x->n, y->n, spec->x_axis, spec->y_axis, rows, cols);
    t->x = x;
    t->y = y;
    t->data = malloc(sizeof(double) * (size_t)rows * (size_t)cols);
    if (!t->data) return fault(p, "out of memory");
    for (int r = 0; r < rows; r++) {
        char what[96];
        snprintf(what, sizeof what, "table '%s' row %d", spec->name, r + 1);
        double *row = t->data + (size_t)r * (size_t)cols;
        if (parse_numbers(p, what, cols, row)) return -1;
        if (spec->increasing)
            for (int k = 1; k < cols; k++)
                if (!(row[k] > row[k - 1]))
                    return fault(p, "%s: must be strictly increasing along '%s' (value %d: %g after %g)", what,
                                 spec->y_axis, k + 1, row[k], row[k - 1]);
    }
    return 0;
}

static int parse(Parser *p, MachineData *md)
{
    char *s = next_line(p);
    if (!s || strcmp(s, "srm-machine-data 1") != 0)
        return fault(p, "the first record must be 'srm-machine-data 1'");
    AxisSpec axes[] = {{"x", "deg", &md->ax_x, M_PI / 180.0}, {"i", "A", &md->ax_i, 1.0},
                       {"psi", "Wb", &md->ax_psi, 1.0}, {"T", "N.m", &md->ax_T, 1.0}};
    TableSpec tables[] = {
        {"psi_xi", "Wb", "x", "i", &md->psi_xi, 1},   {"T_xi", "N.m", "x", "i", &md->T_xi, 0},
        {"Wc_xi", "J", "x", "i", &md->Wc_xi, 0},      {"i_xpsi", "A", "x", "psi", &md->i_xpsi, 1},
        {"T_xpsi", "N.m", "x", "psi", &md->T_xpsi, 0}, {"Wf_xpsi", "J", "x", "psi", &md->Wf_xpsi, 0},
        {"psi_xT", "Wb", "x", "T", &md->psi_xT, 0},   {"i_xT", "A", "x", "T", &md->i_xT, 0}};
    const int n_axes = (int)(sizeof axes / sizeof axes[0]);
    const int n_tables = (int)(sizeof tables / sizeof tables[0]);
    int have_name = 0, ended = 0, seen_phases = 0, seen_stator = 0, seen_rotor = 0;
    while ((s = next_line(p)) != NULL) {
        char key[32] = "", name[32] = "", unit[32] = "";
        int a = 0, b = 0, consumed = 0;
        if (ended) return fault(p, "nothing but comments may follow 'end'");
        sscanf(s, "%31s%n", key, &consumed);
        const char *rest = s + consumed;
        while (isspace((unsigned char)*rest)) rest++;
        if (strcmp(key, "name") == 0) {
            if (have_name) return fault(p, "'name' appears twice");
            if (!*rest) return fault(p, "'name' needs the machine's name");
            snprintf(md->name, sizeof md->name, "%s", rest);
            have_name = 1;
        } else if (strcmp(key, "phases") == 0 || strcmp(key, "stator_poles") == 0 ||
                   strcmp(key, "rotor_poles") == 0) {
            char extra;
            int *seen = key[0] == 'p' ? &seen_phases : key[0] == 's' ? &seen_stator : &seen_rotor;
            if (*seen) return fault(p, "'%s' appears twice", key);
            if (md->ax_x.v) return fault(p, "'%s' must come before the axes", key);
            *seen = 1;
            if (sscanf(rest, "%d %c", &a, &extra) != 1 || a < 1)
                return fault(p, "'%s' needs one positive integer", key);
            if (key[0] == 'p') md->phases = a;
            else if (key[0] == 's') md->stator_poles = a;
            else md->rotor_poles = a;
        } else if (strcmp(key, "source") == 0) {
            /* informative only */
        } else if (strcmp(key, "axis") == 0) {
            char extra;
            if (sscanf(rest, "%31s %31s %d %c", name, unit, &a, &extra) != 3)
                return fault(p, "expected 'axis <name> <unit> <n>'");
            if (md->rotor_poles < 1) return fault(p, "'rotor_poles' must come before the axes");
            int k = 0;
            while (k < n_axes && strcmp(axes[k].name, name) != 0) k++;
            if (k == n_axes) return fault(p, "unknown axis '%s' (expected x, i, psi or T)", name);
            if (strcmp(axes[k].unit, unit) != 0)
                return fault(p, "axis '%s' must be in %s, not %s", name, axes[k].unit, unit);
            if (read_axis(p, &axes[k], a, 180.0 / md->rotor_poles)) return -1;
        } else if (strcmp(key, "table") == 0) {
            char extra;
            if (sscanf(rest, "%31s %31s %d %d %c", name, unit, &a, &b, &extra) != 4)
                return fault(p, "expected 'table <name> <unit> <rows> <cols>'");
            int k = 0;
            while (k < n_tables && strcmp(tables[k].name, name) != 0) k++;
            if (k == n_tables) return fault(p, "unknown table '%s'", name);
            if (strcmp(tables[k].unit, unit) != 0)
                return fault(p, "table '%s' must be in %s, not %s", name, tables[k].unit, unit);
            const MdAxis *x = &md->ax_x, *y = NULL;
            for (int j = 0; j < n_axes; j++)
                if (strcmp(axes[j].name, tables[k].y_axis) == 0) y = axes[j].axis;
            if (read_table(p, &tables[k], a, b, x, y)) return -1;
        } else if (strcmp(key, "end") == 0) {
            ended = 1;
        } else {
            return fault(p, "unknown record '%s'", key);
        }
    }
    if (!ended) return fault(p, "the file must close with 'end' (truncated?)");
    if (!have_name) return fault(p, "the 'name' record is missing");
    if (md->phases < 1 || md->rotor_poles < 1) return fault(p, "'phases' and 'rotor_poles' are required");
    for (int k = 0; k < n_axes; k++)
        if (!axes[k].axis->v) return fault(p, "axis '%s' is missing", axes[k].name);
    for (int k = 0; k < n_tables; k++)
        if (!tables[k].table->data) return fault(p, "table '%s' is missing", tables[k].name);
    md->half_pitch = M_PI / md->rotor_poles;
    md->stroke = 2.0 * M_PI / (md->phases * md->rotor_poles);
    md->inv_period = 1.0 / (2.0 * md->half_pitch);
    return 0;
}

MachineData *md_load(const char *path, char *err, size_t err_len)
{
    Parser p = {path, NULL, NULL, 0, err, err_len};
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, err_len, "%s:0: cannot open the machine-data file", path);
        return NULL;
    }
    long size = -1;
    if (fseek(f, 0, SEEK_END) == 0) size = ftell(f);
    if (size < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        snprintf(err, err_len, "%s:0: cannot read the machine-data file", path);
        return NULL;
    }
    p.text = malloc((size_t)size + 1);
    MachineData *md = calloc(1, sizeof *md);
    if (!p.text || !md || fread(p.text, 1, (size_t)size, f) != (size_t)size) {
        fclose(f);
        free(p.text);
        free(md);
        snprintf(err, err_len, "%s:0: cannot read the machine-data file", path);
        return NULL;
    }
    fclose(f);
    p.text[size] = '\0';
    if (memchr(p.text, '\0', (size_t)size)) {
        free(p.text);
        free(md);
        snprintf(err, err_len, "%s:0: not a text file (NUL byte)", path);
        return NULL;
    }
    unsigned long long hash = 1469598103934665603ull;
    for (long k = 0; k < size; k++) hash = (hash ^ (unsigned char)p.text[k]) * 1099511628211ull;
    md->checksum = hash ? hash : 1;
    p.cursor = p.text;
    int rc = parse(&p, md);
    free(p.text);
    if (rc) {
        md_free(md);
        return NULL;
    }
    return md;
}

void md_free(MachineData *md)
{
    if (!md) return;
    MdAxis *axes[] = {&md->ax_x, &md->ax_i, &md->ax_psi, &md->ax_T};
    MdTable *tables[] = {&md->psi_xi, &md->T_xi, &md->Wc_xi, &md->i_xpsi,
                         &md->T_xpsi, &md->Wf_xpsi, &md->psi_xT, &md->i_xT};
    for (size_t k = 0; k < sizeof axes / sizeof axes[0]; k++) free(axes[k]->v);
    for (size_t k = 0; k < sizeof tables / sizeof tables[0]; k++) free(tables[k]->data);
    free(md);
}

