/* Loader and bilinear lookups for srm-machine-data files (docs/machine-data-format.md).
 * The whole file is read into memory and parsed line by line so every fault can be reported
 * with its file and line. */
#include "machine_data.h"

#include <ctype.h>
#include <limits.h>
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
    char *text_end; /* the NUL after the text */
    int line;       /* number of the line last returned */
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

/* Next line with its comment cut and blanks trimmed; skips empty lines. NULL at end of file.
 * memchr, not strchr and strlen: one fast pass for the line end, one over the line for '#'. */
static char *next_line(Parser *p)
{
    while (p->cursor && *p->cursor) {
        char *start = p->cursor;
        char *end = memchr(start, '\n', (size_t)(p->text_end - start));
        if (end) {
            *end = '\0';
            p->cursor = end + 1;
        } else {
            end = p->text_end;
            p->cursor = NULL;
        }
        p->line++;
        char *hash = memchr(start, '#', (size_t)(end - start));
        if (hash) {
            *hash = '\0';
            end = hash;
        }
        while (isspace((unsigned char)*start)) start++;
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

/* isspace in the C locale, inline (the hot path calls it for every character between numbers). */
static int blank(char c) { return c == ' ' || (c >= '\t' && c <= '\r'); }

/* The number at s, as strtod reads it, and where it ends. The files hold short decimals (the
 * generator writes 12 significant digits): those with at most 15 significant digits and a decimal
 * exponent within +-22 are m * 10^e or m / 10^-e with m and 10^|e| exact doubles, and one IEEE
 * multiplication or division rounds correctly, so the result is the correctly rounded value
 * strtod gives (Clinger's fast path), bit for bit, at a fraction of its cost. Anything else (more
 * digits, a larger exponent, inf, nan, hex) goes to strtod itself. */
static double read_number(const char *s, char **end)
{
    static const double POW10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                   1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
    const char *c = s;
    const int negative = *c == '-';
    if (*c == '-' || *c == '+') c++;
    const char *first = c;
    while (*c == '0') c++;    /* leading zeros are not significant */
    unsigned long long m = 0; /* wraps past 20 digits, which go to strtod anyway */
    const char *digits = c;
    while ((unsigned)(*c - '0') < 10u) m = m * 10 + (unsigned)(*c++ - '0');
    long significant = c - digits, exponent = 0;
    int any = c != first;
    if (*c == '.') {
        const char *point = ++c;
        if (significant == 0)
            while (*c == '0') c++; /* 0.000123: zeros after the point are not significant either */
        const char *fraction = c;
        while ((unsigned)(*c - '0') < 10u) m = m * 10 + (unsigned)(*c++ - '0');
        significant += c - fraction;
        exponent = -(long)(c - point);
        any = any || c != point;
    }
    if (!any || significant > 15) return strtod(s, end);
    if (*c == 'e' || *c == 'E') {
        const char *e = c + 1;
        const int e_negative = *e == '-';
        if (*e == '-' || *e == '+') e++;
        if ((unsigned)(*e - '0') >= 10u) return strtod(s, end);
        long value = 0;
        while ((unsigned)(*e - '0') < 10u && value < 100000) value = value * 10 + (*e++ - '0');
        exponent += e_negative ? -value : value;
        c = e;
    }
    /* what ends anywhere but at a blank (0x10, 1.5x) is strtod's to judge, as before */
    if (exponent < -22 || exponent > 22 || (*c && !blank(*c))) return strtod(s, end);
    double v = (double)m; /* exact: m < 10^15 < 2^53 */
    v = exponent < 0 ? v / POW10[-exponent] : v * POW10[exponent];
    *end = (char *)c;
    return negative ? -v : v;
}

/* Which bytes the tables were read from, for a saved FMU state: FNV-1a over 8-byte words (read
 * little-endian whatever the platform, so every binary of an FMU gives the same value) with a
 * shift after each product to fold the high bits back, then over the last bytes one by one.
 * Word-wise, as a byte-wise FNV-1a was half the cost of loading the plant's 2.3 MB. */
static unsigned long long checksum(const char *text, size_t size)
{
    const unsigned long long prime = 1099511628211ull;
    unsigned long long hash = 1469598103934665603ull;
    const unsigned char *b = (const unsigned char *)text;
    size_t k = 0;
    for (; k + 8 <= size; k += 8) {
        const unsigned char *q = b + k; /* one 8-byte load where the target is little-endian */
        const unsigned long long w = (unsigned long long)q[0] | (unsigned long long)q[1] << 8 |
                                     (unsigned long long)q[2] << 16 | (unsigned long long)q[3] << 24 |
                                     (unsigned long long)q[4] << 32 | (unsigned long long)q[5] << 40 |
                                     (unsigned long long)q[6] << 48 | (unsigned long long)q[7] << 56;
        hash = (hash ^ w) * prime;
        hash ^= hash >> 32;
    }
    for (; k < size; k++) hash = (hash ^ b[k]) * prime;
    return hash;
}

/* Parses exactly n numbers from one line into out (the tokens are counted only for the message
 * when there are not n). */
static int parse_numbers(Parser *p, const char *what, int n, double *out)
{
    char *s = next_line(p);
    if (!s) return fault(p, "end of file while reading %s: expected %d numbers", what, n);
    char *line = s;
    for (int k = 0; k < n; k++) {
        char *end;
        while (blank(*s)) s++;
        if (!*s) return fault(p, "%s: expected %d numbers, found %d", what, n, count_tokens(line));
        double v = read_number(s, &end);
        if (end == s || (*end && !blank(*end))) {
            if (count_tokens(line) != n)
                return fault(p, "%s: expected %d numbers, found %d", what, n, count_tokens(line));
            return fault(p, "%s: value %d must be a number, found '%.*s'", what, k + 1, quoted_length(s), s);
        }
        if (!isfinite(v)) {
            if (count_tokens(line) != n)
                return fault(p, "%s: expected %d numbers, found %d", what, n, count_tokens(line));
            return fault(p, "%s: value %d must be finite, found '%.*s'", what, k + 1, quoted_length(s), s);
        }
        out[k] = v;
        s = end;
    }
    while (blank(*s)) s++;
    if (*s) return fault(p, "%s: expected %d numbers, found %d", what, n, count_tokens(line));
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
    md->stroke = 2.0 * M_PI / ((double)md->phases * md->rotor_poles); /* fuzz: an int product overflowed */
    md->inv_period = 1.0 / (2.0 * md->half_pitch);
    return 0;
}

/* ---------------------------------------------------------------- the packed form
 * The tables of a text file as the loader read them, written by the build next to the file
 * (build_scripts/build_fmu.py, md_pack.c; docs/machine-data-format.md): the loader takes them
 * instead of parsing the text when the packed file names the text's size and checksum, and is
 * whole (its own checksum at the end); otherwise it parses the text as always. All integers are
 * 64-bit little-endian, the doubles their IEEE bits as such. */
static const char PACKED_MAGIC[] = "srm-md-packed-1"; /* and its NUL: 16 bytes */

enum { N_AXES = 4, N_TABLES = 8, NAME_BYTES = 256 };

static MdAxis *axes_of(MachineData *md, int k)
{
    MdAxis *axes[N_AXES] = {&md->ax_x, &md->ax_i, &md->ax_psi, &md->ax_T};
    return axes[k];
}

/* The tables in file order, with the index of each one's second axis (the first is x). */
static MdTable *table_of(MachineData *md, int k, int *y_axis)
{
    MdTable *tables[N_TABLES] = {&md->psi_xi, &md->T_xi,    &md->Wc_xi,  &md->i_xpsi,
                                 &md->T_xpsi, &md->Wf_xpsi, &md->psi_xT, &md->i_xT};
    static const int y_axes[N_TABLES] = {1, 1, 1, 2, 2, 2, 3, 3};
    *y_axis = y_axes[k];
    return tables[k];
}

static void put_u64(unsigned char *b, unsigned long long v)
{
    for (int j = 0; j < 8; j++) b[j] = (unsigned char)(v >> (8 * j));
}

static unsigned long long get_u64(const unsigned char *b)
{
    unsigned long long v = 0;
    for (int j = 7; j >= 0; j--) v = v << 8 | b[j];
    return v;
}

static void put_double(unsigned char *b, double x)
{
    unsigned long long bits;
    memcpy(&bits, &x, sizeof bits);
    put_u64(b, bits);
}

static double get_double(const unsigned char *b)
{
    const unsigned long long bits = get_u64(b);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* n doubles from their little-endian IEEE bits at b: one copy where the host is little-endian. */
static void get_doubles(const unsigned char *b, double *out, size_t n)
{
    const unsigned one = 1;
    unsigned char first;
    memcpy(&first, &one, 1);
    if (first == 1) {
        memcpy(out, b, 8 * n);
        return;
    }
    for (size_t j = 0; j < n; j++) out[j] = get_double(b + 8 * j);
}

/* The packed file of a text file: machine_data.txt -> machine_data.bin, anything else + ".bin". */
static char *packed_path(const char *path)
{
    const size_t n = strlen(path);
    char *out = malloc(n + 5);
    if (!out) return NULL;
    memcpy(out, path, n + 1);
    if (n > 4 && strcmp(path + n - 4, ".txt") == 0)
        memcpy(out + n - 4, ".bin", 5);
    else
        memcpy(out + n, ".bin", 5);
    return out;
}

static size_t packed_header_bytes(void) { return sizeof PACKED_MAGIC + 5 * 8 + NAME_BYTES + N_AXES * 8; }

/* Frees what a failed reading of the packed form allocated, so the text is parsed from scratch. */
static void clear_tables(MachineData *md)
{
    for (int k = 0; k < N_AXES; k++) {
        free(axes_of(md, k)->v);
        memset(axes_of(md, k), 0, sizeof(MdAxis));
    }
    for (int k = 0; k < N_TABLES; k++) {
        int y;
        MdTable *t = table_of(md, k, &y);
        free(t->data);
        memset(t, 0, sizeof *t);
    }
}

/* The packed form of the text of `text_size` bytes with checksum md->checksum into md; 0 if it
 * was there, whole and of this text, else -1 with md as it was. */
static int load_packed(const char *path, long text_size, MachineData *md)
{
    char *name = packed_path(path);
    FILE *f = name ? fopen(name, "rb") : NULL;
    free(name);
    if (!f) return -1;
    long size = -1;
    if (fseek(f, 0, SEEK_END) == 0) size = ftell(f);
    unsigned char *b = size > 0 && fseek(f, 0, SEEK_SET) == 0 ? malloc((size_t)size) : NULL;
    const int read = b && fread(b, 1, (size_t)size, f) == (size_t)size;
    fclose(f);
    const size_t header = packed_header_bytes();
    if (!read || (size_t)size < header + 8 || memcmp(b, PACKED_MAGIC, sizeof PACKED_MAGIC) != 0 ||
        get_u64(b + (size_t)size - 8) != checksum((const char *)b, (size_t)size - 8)) {
        free(b);
        return -1;
    }
    const unsigned char *h = b + sizeof PACKED_MAGIC;
    unsigned long long n[N_AXES], doubles = 0;
    int ok = get_u64(h) == (unsigned long long)text_size && get_u64(h + 8) == md->checksum;
    for (int k = 0; k < N_AXES; k++) {
        n[k] = get_u64(h + 40 + NAME_BYTES + 8 * k);
        ok = ok && n[k] >= 2 && n[k] <= 1000000;
        doubles += n[k];
    }
    for (int k = 0; ok && k < N_TABLES; k++) {
        int y;
        table_of(md, k, &y);
        doubles += n[0] * n[y];
    }
    ok = ok && (size_t)size == header + 8 * doubles + 8;
    if (ok) {
        /* positive ints, as the text's records, before they are cast */
        for (int k = 0; k < 3; k++)
            ok = ok && get_u64(h + 16 + 8 * k) >= 1 && get_u64(h + 16 + 8 * k) <= INT_MAX;
    }
    if (ok) {
        md->phases = (int)get_u64(h + 16);
        md->stator_poles = (int)get_u64(h + 24);
        md->rotor_poles = (int)get_u64(h + 32);
        memcpy(md->name, h + 40, NAME_BYTES);
        md->name[NAME_BYTES - 1] = '\0';
    }
    const unsigned char *v = b + header;
    for (int k = 0; ok && k < N_AXES; k++) {
        MdAxis *a = axes_of(md, k);
        a->n = (int)n[k];
        a->v = malloc(sizeof(double) * n[k]);
        ok = a->v != NULL;
        if (!ok) break;
        get_doubles(v, a->v, (size_t)n[k]);
        v += 8 * n[k];
        axis_finish(a);
    }
    for (int k = 0; ok && k < N_TABLES; k++) {
        int y;
        MdTable *t = table_of(md, k, &y);
        const unsigned long long cells = n[0] * n[y];
        t->x = axes_of(md, 0);
        t->y = axes_of(md, y);
        t->data = malloc(sizeof(double) * cells);
        ok = t->data != NULL;
        if (!ok) break;
        get_doubles(v, t->data, (size_t)cells);
        v += 8 * cells;
    }
    free(b);
    if (!ok) {
        clear_tables(md);
        md->phases = md->stator_poles = md->rotor_poles = 0;
        md->name[0] = '\0';
        return -1;
    }
    return 0;
}

int md_write_packed(const MachineData *md, const char *path)
{
    MachineData *m = (MachineData *)md; /* read only: the accessors take a non-const pointer */
    size_t doubles = 0;
    for (int k = 0; k < N_AXES; k++) doubles += (size_t)axes_of(m, k)->n;
    for (int k = 0; k < N_TABLES; k++) {
        int y;
        table_of(m, k, &y);
        doubles += (size_t)axes_of(m, 0)->n * (size_t)axes_of(m, y)->n;
    }
    const size_t header = packed_header_bytes(), size = header + 8 * doubles + 8;
    unsigned char *b = calloc(1, size);
    if (!b) return -1;
    memcpy(b, PACKED_MAGIC, sizeof PACKED_MAGIC);
    unsigned char *h = b + sizeof PACKED_MAGIC;
    put_u64(h, (unsigned long long)md->text_size);
    put_u64(h + 8, md->checksum);
    put_u64(h + 16, (unsigned long long)md->phases);
    put_u64(h + 24, (unsigned long long)md->stator_poles);
    put_u64(h + 32, (unsigned long long)md->rotor_poles);
    memcpy(h + 40, md->name, strlen(md->name)); /* zero-padded: the same bytes on every build */
    unsigned char *v = b + header;
    for (int k = 0; k < N_AXES; k++) {
        const MdAxis *a = axes_of(m, k);
        put_u64(h + 40 + NAME_BYTES + 8 * k, (unsigned long long)a->n);
        for (int j = 0; j < a->n; j++, v += 8) put_double(v, a->v[j]);
    }
    for (int k = 0; k < N_TABLES; k++) {
        int y;
        const MdTable *t = table_of(m, k, &y);
        const size_t cells = (size_t)t->x->n * (size_t)t->y->n;
        for (size_t j = 0; j < cells; j++, v += 8) put_double(v, t->data[j]);
    }
    put_u64(b + size - 8, checksum((const char *)b, size - 8));
    FILE *f = fopen(path, "wb");
    const int ok = f && fwrite(b, 1, size, f) == size;
    free(b);
    if (f && fclose(f) != 0) return -1;
    return ok ? 0 : -1;
}

/* The tables of `text` (size bytes, NUL-terminated, malloc'd; freed here) named `name` in
 * messages; packed_source: the text file whose packed form may stand in for the parse (NULL:
 * always parse, as for bytes in memory). */
static MachineData *parse_owned(const char *name, char *text, size_t size, const char *packed_source,
                                char *err, size_t err_len)
{
    MachineData *md = calloc(1, sizeof *md);
    if (!md) {
        free(text);
        snprintf(err, err_len, "%s:0: out of memory", name);
        return NULL;
    }
    if (memchr(text, '\0', size)) {
        free(text);
        free(md);
        snprintf(err, err_len, "%s:0: not a text file (NUL byte)", name);
        return NULL;
    }
    const unsigned long long hash = checksum(text, size);
    md->checksum = hash ? hash : 1;
    md->text_size = size;
    if (packed_source && load_packed(packed_source, (long)size, md) == 0) {
        md->packed = 1;
        md->half_pitch = M_PI / md->rotor_poles;
        md->stroke =
            2.0 * M_PI / ((double)md->phases * md->rotor_poles); /* fuzz: an int product overflowed */
        md->inv_period = 1.0 / (2.0 * md->half_pitch);
        free(text);
        return md;
    }
    Parser p = {.path = name,
                .text = text,
                .cursor = text,
                .text_end = text + size,
                .err = err,
                .err_len = err_len,
                .size = size};
    int rc = parse(&p, md);
    free(text);
    if (rc) {
        md_free(md);
        return NULL;
    }
    return md;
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
    text[size] = '\0';
    return parse_owned(path, text, (size_t)size, path, err, err_len);
}

MachineData *md_parse(const char *name, const char *bytes, size_t size, char *err, size_t err_len)
{
    char *text = malloc(size + 1);
    if (!text) {
        snprintf(err, err_len, "%s:0: out of memory", name);
        return NULL;
    }
    if (size) memcpy(text, bytes, size);
    text[size] = '\0';
    return parse_owned(name, text, size, NULL, err, err_len);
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
