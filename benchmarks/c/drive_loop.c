/* A plain C co-simulation loop: the FMI calls the master makes, in the order it makes them, on the
 * same FMUs with the same start values and the same row layout, with no master around them. The
 * floor the master's stepping is measured against (`make bench`), and the independent loop the
 * master's results are checked against bit for bit (tests/test_kernel.py). The plan (which FMUs,
 * their start values, the row layout) is written by benchmarks.kernel from a Master.
 *
 * usage: drive_loop <plan file> [rows]
 *   rows: print every point's Real row (%a, every bit) after the timings
 *
 * The plan, one record a line (numbers in %a or decimal, as strtod reads them):
 *   system <jacobi|gauss-seidel> <t0> <h> <steps> <stop time> <width> <int width> <fmu count>
 *   fmu <library> <resources URI> <GUID> <instance name>
 *   set <item>     a start value, an item of the host layer (fmi2_host.h): r<vr>=<value>,
 *                  i<vr>=<value>, b<vr>=<0|1> or s<vr>=<text to the line end>
 *   out <column> <count> <vr>...      (its fmi2GetReal)
 *   int <column> <count> <vr>...      (its fmi2GetInteger)
 *   feed <source> <column> <count> <vr>...
 * Prints: "setup <seconds>" per FMU (instantiate to exit initialization mode), then
 * "loop <seconds>" for all steps, then the rows if asked. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_host.h"

#define MAX_FMUS 8
#define MAX_FEEDS 8
#define MAX_VRS 256

typedef struct {
    size_t column, count;
    fmi2ValueReference vr[MAX_VRS];
} Block;

typedef struct {
    size_t source;
    Block block;
} Feed;

typedef struct {
    char library[4096], resources[4096], guid[256], name[256];
    HostFmi2 fmi;
    fmi2Component component;
    Block out, ints;
    Feed feeds[MAX_FEEDS];
    size_t feed_count;
    HostItems starts; /* settings only */
} Fmu;

typedef struct {
    int gauss_seidel;
    double t0, h, stop;
    long steps;
    size_t width, int_width, fmu_count;
    Fmu fmu[MAX_FMUS];
} Plan;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Reads "<column> <count> <vr>..." from s into b; 0 if it fits. */
static int read_block(const char *s, Block *b)
{
    int n = 0;
    if (sscanf(s, "%zu %zu%n", &b->column, &b->count, &n) != 2 || b->count > MAX_VRS) return -1;
    s += n;
    for (size_t k = 0; k < b->count; k++) {
        unsigned vr;
        if (sscanf(s, "%u%n", &vr, &n) != 1) return -1;
        b->vr[k] = vr;
        s += n;
    }
    return 0;
}

/* The whole of a file, NUL-terminated (NULL if it cannot be read): the plan's lines are read in
 * place and its start values point into it. */
static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    long size = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    char *text = size >= 0 && fseek(f, 0, SEEK_SET) == 0 ? malloc((size_t)size + 1) : NULL;
    if (text && fread(text, 1, (size_t)size, f) == (size_t)size) {
        text[size] = '\0';
    } else {
        free(text);
        text = NULL;
    }
    fclose(f);
    return text;
}

/* Reads the plan from its text, whose lines it ends in place; 0 if it is complete. */
static int read_plan(char *text, Plan *p)
{
    char coupling[32];
    Fmu *fmu = NULL;
    size_t fmus = 0;
    for (char *line = text, *end; *line; line = end) {
        end = line + strcspn(line, "\n");
        if (*end) *end++ = '\0';
        int n = 0;
        if (sscanf(line, "system %31s %lf %lf %ld %lf %zu %zu %zu", coupling, &p->t0, &p->h, &p->steps,
                   &p->stop, &p->width, &p->int_width, &p->fmu_count) == 8) {
            p->gauss_seidel = strcmp(coupling, "gauss-seidel") == 0;
            if (p->fmu_count > MAX_FMUS) return -1;
        } else if (strncmp(line, "fmu ", 4) == 0) {
            if (fmus == p->fmu_count) return -1;
            fmu = &p->fmu[fmus++];
            if (sscanf(line, "fmu %4095s %4095s %255s %255s", fmu->library, fmu->resources, fmu->guid,
                       fmu->name) != 4)
                return -1;
        } else if (!fmu) {
            return -1;
        } else if (strncmp(line, "set ", 4) == 0) {
            if (host_read_item(line + 4, "ribs", &fmu->starts)) return -1;
        } else if (strncmp(line, "out ", 4) == 0) {
            if (read_block(line + 4, &fmu->out)) return -1;
        } else if (strncmp(line, "int ", 4) == 0) {
            if (read_block(line + 4, &fmu->ints)) return -1;
        } else if (strncmp(line, "feed ", 5) == 0) {
            Feed *feed = &fmu->feeds[fmu->feed_count];
            if (fmu->feed_count == MAX_FEEDS || sscanf(line + 5, "%zu%n", &feed->source, &n) != 1 ||
                read_block(line + 5 + n, &feed->block))
                return -1;
            fmu->feed_count++;
        } else if (line[0]) {
            fprintf(stderr, "cannot read the plan line '%.60s'\n", line);
            return -1;
        }
    }
    return fmus == p->fmu_count && fmus > 0 ? 0 : -1;
}

/* Loads, instantiates and initializes one FMU; 0 on success. */
static int start(Fmu *f, double t0, double stop)
{
    if (host_load(&f->fmi, f->library)) return 2;
    f->component = host_instantiate(&f->fmi, f->name, f->guid, f->resources);
    if (!f->component) return 3;
    return host_initialize(&f->fmi, f->component, t0, fmi2True, stop, &f->starts) > fmi2Warning ? 4 : 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s <plan file> [rows]\n", argv[0]);
        return 1;
    }
    static Plan plan;
    char *text = read_file(argv[1]);
    if (!text || read_plan(text, &plan)) {
        fprintf(stderr, "cannot read the plan %s\n", argv[1]);
        return 1;
    }
    const int print_rows = argc > 2 && strcmp(argv[2], "rows") == 0;
    for (size_t m = 0; m < plan.fmu_count; m++) {
        const double t = now();
        int rc = start(&plan.fmu[m], plan.t0, plan.stop);
        if (rc) return rc;
        printf("setup %.9f\n", now() - t);
    }
    /* every point's row, as the master keeps them with decimation 1 */
    const size_t points = (size_t)plan.steps + 1;
    double *real = calloc(points * (plan.width ? plan.width : 1), sizeof *real);
    fmi2Integer *integer = calloc(points * (plan.int_width ? plan.int_width : 1), sizeof *integer);
    if (!real || !integer) return 6;
    for (size_t m = 0; m < plan.fmu_count; m++) {
        Fmu *u = &plan.fmu[m];
        if (u->fmi.GetReal(u->component, u->out.vr, u->out.count, real + u->out.column) > fmi2Warning)
            return 5;
        if (u->ints.count && u->fmi.GetInteger(u->component, u->ints.vr, u->ints.count,
                                               integer + u->ints.column) > fmi2Warning)
            return 5;
    }
    const double t_loop = now();
    for (long k = 0; k < plan.steps; k++) {
        const double t = plan.t0 + (double)k * plan.h;
        double *row = real + (size_t)k * plan.width, *next = row + plan.width;
        fmi2Integer *inext = integer + (size_t)(k + 1) * plan.int_width;
        for (size_t m = 0; m < plan.fmu_count; m++) { /* Jacobi: every input from t_k first */
            Fmu *u = &plan.fmu[m];
            for (size_t j = 0; j < u->feed_count && !plan.gauss_seidel; j++) {
                const Block *b = &u->feeds[j].block;
                if (u->fmi.SetReal(u->component, b->vr, b->count, row + b->column) > fmi2Warning) return 5;
            }
        }
        for (size_t m = 0; m < plan.fmu_count; m++) {
            Fmu *u = &plan.fmu[m];
            for (size_t j = 0; j < u->feed_count && plan.gauss_seidel; j++) {
                const Block *b = &u->feeds[j].block;
                const double *from = u->feeds[j].source < m ? next : row;
                if (u->fmi.SetReal(u->component, b->vr, b->count, from + b->column) > fmi2Warning) return 5;
            }
            if (u->fmi.DoStep(u->component, t, plan.h, fmi2True) > fmi2Warning) return 5;
            if (plan.gauss_seidel &&
                u->fmi.GetReal(u->component, u->out.vr, u->out.count, next + u->out.column) > fmi2Warning)
                return 5;
        }
        for (size_t m = 0; m < plan.fmu_count && !plan.gauss_seidel; m++) {
            Fmu *u = &plan.fmu[m];
            if (u->fmi.GetReal(u->component, u->out.vr, u->out.count, next + u->out.column) > fmi2Warning)
                return 5;
        }
        for (size_t m = 0; m < plan.fmu_count; m++) {
            Fmu *u = &plan.fmu[m];
            if (u->ints.count && u->fmi.GetInteger(u->component, u->ints.vr, u->ints.count,
                                                   inext + u->ints.column) > fmi2Warning)
                return 5;
        }
    }
    printf("loop %.9f\n", now() - t_loop);
    for (size_t k = 0; print_rows && k < points; k++) {
        for (size_t j = 0; j < plan.width; j++) printf(j ? " %a" : "%a", real[k * plan.width + j]);
        printf("\n");
    }
    free(real);
    free(integer);
    free(text);
    return 0;
}
