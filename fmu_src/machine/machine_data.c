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
    char *text; /* whole file, lines terminated in place */
    char *cursor;
    int line; /* number of the line last returned */
    char *err;
    size_t err_len;
    size_t size; /* of the whole text */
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
        if (nl) {
            *nl = '\0';
            p->cursor = nl + 1;
        } else {
            p->cursor = NULL;
        }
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

/* Length of the blank-separated token at s. */
static int token_length(const char *s)
{
    int n = 0;
    while (s[n] && !isspace((unsigned char)s[n])) n++;
    return n;
}

/* How much of the token at s a message quotes: enough to find it, short enough to fit. */
static int quoted_length(const char *s)
{
    const int n = token_length(s);
    return n > 40 ? 40 : n;
}

static int count_tokens(const char *s)
{
    int n = 0;
    while (*s) {
        while (isspace((unsigned char)*s)) s++;
        if (!*s) break;
        n++;
        s += token_length(s);
    }
    return n;
}

/* Parses exactly n numbers from one line into out. */
static int parse_numbers(Parser *p, const char *what, int n, double *out)
{
    char *s = next_line(p);
    if (!s) return fault(p, "end of file while reading %s: expected %d numbers", what, n);
    const int found = count_tokens(s);
    if (found != n) return fault(p, "%s: expected %d numbers, found %d", what, n, found);
    for (int k = 0; k < n; k++) {
        char *end;
        while (isspace((unsigned char)*s)) s++;
        double v = strtod(s, &end);
        if (end == s || (*end && !isspace((unsigned char)*end)))
            return fault(p, "%s: value %d must be a number, found '%.*s'", what, k + 1, quoted_length(s), s);
        if (!isfinite(v))
            return fault(p, "%s: value %d must be finite, found '%.*s'", what, k + 1, quoted_length(s), s);
        out[k] = v;
        s = end;
    }
    return 0;
}

/* How many numbers the file can hold at most (each takes a character and a blank): what a
 * record's announced size is checked against before anything is allocated for it. A file cut
 * short is still reported where it ends. */
static size_t values_left(const Parser *p) { return p->size / 2 + 1; }

static void axis_finish(MdAxis *a)
{
    a->step = (a->v[a->n - 1] - a->v[0]) / (a->n - 1);
    a->inv_step = 1.0 / a->step;
    a->uniform = 1;
    for (int k = 1; k < a->n; k++)
        if (fabs((a->v[k] - a->v[k - 1]) - a->step) > 1e-9 * fabs(a->step)) a->uniform = 0;
}

/* What the format expects of each axis and table; `line` is where it was read (0: not yet). */
typedef struct {
    const char *name, *unit;
    MdAxis *axis;
    double scale;
    int line;
} AxisSpec;
typedef struct {
    const char *name, *unit, *y_axis;
    MdTable *table;
    int increasing;
    int line;
} TableSpec;

static int read_axis(Parser *p, AxisSpec *spec, int n, double half_pitch_deg)
{
    MdAxis *a = spec->axis;
    if (spec->line) return fault(p, "axis '%s' appears twice (first on line %d)", spec->name, spec->line);
    spec->line = p->line;
    if (n < 2) return fault(p, "axis '%s' needs at least 2 points, got %d", spec->name, n);
    if ((size_t)n > values_left(p))
        return fault(p, "axis '%s' announces %d points, more than the file holds", spec->name, n);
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
    if (strcmp(spec->name, "x") == 0 && fabs(a->v[n - 1] - half_pitch_deg) > 1e-9 * half_pitch_deg)
        return fault(p, "axis 'x' must end at the aligned position S = 180/rotor_poles = %g deg, ends at %g",
                     half_pitch_deg, a->v[n - 1]);
    for (int k = 0; k < n; k++) a->v[k] *= spec->scale;
    axis_finish(a);
    return 0;
}

static int read_table(Parser *p, TableSpec *spec, int rows, int cols, const MdAxis *x, const MdAxis *y)
{
    MdTable *t = spec->table;
    if (spec->line) return fault(p, "table '%s' appears twice (first on line %d)", spec->name, spec->line);
    spec->line = p->line;
    if (!x->v || !y->v)
        return fault(p, "table '%s' must come after its axes 'x' and '%s'", spec->name, spec->y_axis);
    if (rows != x->n || cols != y->n)
        return fault(p, "table '%s' must be %d x %d (axes 'x' x '%s'), header says %d x %d", spec->name, x->n,
                     y->n, spec->y_axis, rows, cols);
    if ((size_t)rows * (size_t)cols > values_left(p))
        return fault(p, "table '%s' announces %d x %d values, more than the file holds", spec->name, rows,
                     cols);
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
                    return fault(p, "%s: must be strictly increasing along '%s' (value %d: %g after %g)",
                                 what, spec->y_axis, k + 1, row[k], row[k - 1]);
    }
    return 0;
}

/* The header records: each at most once; the integers before the axes. */
enum { REC_NAME, REC_PHASES, REC_STATOR_POLES, REC_ROTOR_POLES, REC_SOURCE, N_HEADER_RECORDS };
static const char *const HEADER_RECORDS[N_HEADER_RECORDS] = {"name", "phases", "stator_poles", "rotor_poles",
                                                             "source"};

static int read_header_record(Parser *p, MachineData *md, int record, const char *rest, int *seen_line)
{
    const char *key = HEADER_RECORDS[record];
    if (seen_line[record]) return fault(p, "'%s' appears twice (first on line %d)", key, seen_line[record]);
    seen_line[record] = p->line;
    if (record == REC_NAME) {
        if (!*rest) return fault(p, "'name' needs the machine's name");
        snprintf(md->name, sizeof md->name, "%s", rest);
        return 0;
    }
    if (record == REC_SOURCE) { /* informative only, but not empty */
        if (!*rest) return fault(p, "'source' needs a description of where the tables come from");
        return 0;
    }
    /* x is checked against S = 180/rotor_poles as it is read */
    if (md->ax_x.v) return fault(p, "'%s' must come before the axes", key);
    int value = 0;
    char extra;
    if (sscanf(rest, "%d %c", &value, &extra) != 1 || value < 1)
        return fault(p, "'%s' needs one positive integer, found '%.40s'", key, rest);
    if (record == REC_PHASES)
        md->phases = value;
    else if (record == REC_STATOR_POLES)
        md->stator_poles = value;
    else
        md->rotor_poles = value;
    return 0;
}

/* An `axis <name> <unit> <n>` record (line s, after the key: rest) and the line of values after it. */
static int axis_record(Parser *p, const MachineData *md, AxisSpec *axes, int n_axes, const char *s,
                       const char *rest)
{
    char name[32] = "", unit[32] = "", extra;
    int n = 0;
    if (sscanf(rest, "%31s %31s %d %c", name, unit, &n, &extra) != 3)
        return fault(p, "expected 'axis <name> <unit> <n>', found '%.60s'", s);
    if (md->rotor_poles < 1) return fault(p, "'rotor_poles' must come before the axes");
    int k = 0;
    while (k < n_axes && strcmp(axes[k].name, name) != 0) k++;
    if (k == n_axes) return fault(p, "unknown axis '%s' (expected x, i, psi or T)", name);
    if (strcmp(axes[k].unit, unit) != 0)
        return fault(p, "axis '%s' must be in %s, not %s", name, axes[k].unit, unit);
    return read_axis(p, &axes[k], n, 180.0 / md->rotor_poles);
}

/* A `table <name> <unit> <rows> <cols>` record and its rows, over the x axis and its second axis. */
static int table_record(Parser *p, MachineData *md, TableSpec *tables, int n_tables, const AxisSpec *axes,
                        int n_axes, const char *s, const char *rest)
{
    char name[32] = "", unit[32] = "", extra;
    int rows = 0, cols = 0;
    if (sscanf(rest, "%31s %31s %d %d %c", name, unit, &rows, &cols, &extra) != 4)
        return fault(p, "expected 'table <name> <unit> <rows> <cols>', found '%.60s'", s);
    int k = 0;
    while (k < n_tables && strcmp(tables[k].name, name) != 0) k++;
    if (k == n_tables)
        return fault(p,
                     "unknown table '%s' (expected psi_xi, T_xi, Wc_xi, i_xpsi, T_xpsi, Wf_xpsi, "
                     "psi_xT or i_xT)",
                     name);
    if (strcmp(tables[k].unit, unit) != 0)
        return fault(p, "table '%s' must be in %s, not %s", name, tables[k].unit, unit);
    const MdAxis *y = NULL;
    for (int j = 0; j < n_axes; j++)
        if (strcmp(axes[j].name, tables[k].y_axis) == 0) y = axes[j].axis;
    return read_table(p, &tables[k], rows, cols, &md->ax_x, y);
}

/* At `end`: every required header record, axis and table was read. */
static int check_complete(Parser *p, const int seen_line[], const AxisSpec *axes, int n_axes,
                          const TableSpec *tables, int n_tables)
{
    if (!seen_line[REC_NAME]) return fault(p, "the 'name' record is missing (expected before the axes)");
    if (!seen_line[REC_PHASES]) return fault(p, "the 'phases' record is missing (expected before the axes)");
    for (int k = 0; k < n_axes; k++)
        if (!axes[k].line) return fault(p, "axis '%s' is missing (expected before 'end')", axes[k].name);
    for (int k = 0; k < n_tables; k++)
        if (!tables[k].line) return fault(p, "table '%s' is missing (expected before 'end')", tables[k].name);
    return 0;
}

static int parse(Parser *p, MachineData *md)
{
    char *s = next_line(p);
    if (!s) return fault(p, "the file is empty: the first record must be 'srm-machine-data 1'");
    if (strcmp(s, "srm-machine-data 1") != 0)
        return fault(p, "the first record must be 'srm-machine-data 1', found '%.40s'", s);
    AxisSpec axes[] = {{"x", "deg", &md->ax_x, M_PI / 180.0, 0},
                       {"i", "A", &md->ax_i, 1.0, 0},
                       {"psi", "Wb", &md->ax_psi, 1.0, 0},
                       {"T", "N.m", &md->ax_T, 1.0, 0}};
    TableSpec tables[] = {
        {"psi_xi", "Wb", "i", &md->psi_xi, 1, 0},    {"T_xi", "N.m", "i", &md->T_xi, 0, 0},
        {"Wc_xi", "J", "i", &md->Wc_xi, 0, 0},       {"i_xpsi", "A", "psi", &md->i_xpsi, 1, 0},
        {"T_xpsi", "N.m", "psi", &md->T_xpsi, 0, 0}, {"Wf_xpsi", "J", "psi", &md->Wf_xpsi, 0, 0},
        {"psi_xT", "Wb", "T", &md->psi_xT, 0, 0},    {"i_xT", "A", "T", &md->i_xT, 0, 0}};
    const int n_axes = (int)(sizeof axes / sizeof axes[0]);
    const int n_tables = (int)(sizeof tables / sizeof tables[0]);
    int seen_line[N_HEADER_RECORDS] = {0};
    int end_line = 0;
    while ((s = next_line(p)) != NULL) {
        char key[32] = "";
        int consumed = 0;
        if (end_line)
            return fault(p, "nothing but comments may follow 'end' (line %d), found '%.40s'", end_line, s);
        sscanf(s, "%31s%n", key, &consumed);
        const char *rest = s + consumed;
        while (isspace((unsigned char)*rest)) rest++;
        int record = 0;
        while (record < N_HEADER_RECORDS && strcmp(HEADER_RECORDS[record], key) != 0) record++;
        if (record < N_HEADER_RECORDS) {
            if (read_header_record(p, md, record, rest, seen_line)) return -1;
        } else if (strcmp(key, "axis") == 0) {
            if (axis_record(p, md, axes, n_axes, s, rest)) return -1;
        } else if (strcmp(key, "table") == 0) {
            if (table_record(p, md, tables, n_tables, axes, n_axes, s, rest)) return -1;
        } else if (strcmp(key, "end") == 0) {
            if (*rest) return fault(p, "'end' must stand alone on its line, found '%.40s' after it", rest);
            end_line = p->line;
        } else {
            return fault(
                p,
                "unknown record '%s' (expected name, phases, stator_poles, rotor_poles, source, axis, "
                "table or end)",
                key);
        }
    }
    if (!end_line) return fault(p, "the file must close with 'end' (truncated?)");
    p->line = end_line; /* what is missing is found missing at 'end' */
    if (check_complete(p, seen_line, axes, n_axes, tables, n_tables)) return -1;
    md->half_pitch = M_PI / md->rotor_poles;
    md->stroke = 2.0 * M_PI / (md->phases * md->rotor_poles);
    md->inv_period = 1.0 / (2.0 * md->half_pitch);
    return 0;
}

MachineData *md_load(const char *path, char *err, size_t err_len)
{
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
    char *text = malloc((size_t)size + 1);
    if (!text || fread(text, 1, (size_t)size, f) != (size_t)size) {
        fclose(f);
        free(text);
        snprintf(err, err_len, "%s:0: cannot read the machine-data file", path);
        return NULL;
    }
    fclose(f);
    MachineData *md = md_parse(path, text, (size_t)size, err, err_len);
    free(text);
    return md;
}

MachineData *md_parse(const char *name, const char *bytes, size_t size, char *err, size_t err_len)
{
    Parser p = {name, NULL, NULL, 0, err, err_len, size};
    p.text = malloc(size + 1);
    MachineData *md = calloc(1, sizeof *md);
    if (!p.text || !md) {
        free(p.text);
        free(md);
        snprintf(err, err_len, "%s:0: out of memory", name);
        return NULL;
    }
    if (size) memcpy(p.text, bytes, size);
    p.text[size] = '\0';
    if (memchr(p.text, '\0', size)) {
        free(p.text);
        free(md);
        snprintf(err, err_len, "%s:0: not a text file (NUL byte)", name);
        return NULL;
    }
    unsigned long long hash = 1469598103934665603ull;
    for (size_t k = 0; k < size; k++) hash = (hash ^ (unsigned char)p.text[k]) * 1099511628211ull;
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
    MdTable *tables[] = {&md->psi_xi, &md->T_xi,    &md->Wc_xi,  &md->i_xpsi,
                         &md->T_xpsi, &md->Wf_xpsi, &md->psi_xT, &md->i_xT};
    for (size_t k = 0; k < sizeof axes / sizeof axes[0]; k++) free(axes[k]->v);
    for (size_t k = 0; k < sizeof tables / sizeof tables[0]; k++) free(tables[k]->data);
    free(md);
}
